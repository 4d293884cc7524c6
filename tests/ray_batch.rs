//! A batch that outgrows one machine, on a local Ray cluster (scripts/ray_batch.sh): a head and
//! one more worker node, two CPUs in all. Six photos in three shares, one Ray worker killed
//! while its share records: the share runs again, and the merged report names all six, the
//! broken one with its reason, every recording folder whole and nothing half-written.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// A process's parent (from /proc).
fn parent(pid: u32) -> Option<u32> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // The name in brackets may hold spaces: the fields after its closing bracket.
    let rest = &stat[stat.rfind(')')? + 2..];
    rest.split(' ').nth(1)?.parse().ok()
}

fn cmdline(pid: u32) -> String {
    std::fs::read(format!("/proc/{pid}/cmdline"))
        .map(|b| String::from_utf8_lossy(&b).replace('\0', " "))
        .unwrap_or_default()
}

/// The Ray worker running a `streetlife record` under `out` (record -> batch -> worker).
fn recording_worker(out: &Path) -> Option<u32> {
    let out = out.to_str()?;
    for e in std::fs::read_dir("/proc").ok()?.flatten() {
        let Some(pid) = e.file_name().to_str().and_then(|s| s.parse::<u32>().ok()) else {
            continue;
        };
        let cmd = cmdline(pid);
        if !(cmd.contains(" record ") && cmd.contains(out)) {
            continue;
        }
        let worker = parent(pid).and_then(parent)?;
        let w = cmdline(worker);
        if w.contains("ray::") || w.contains("default_worker") {
            return Some(worker);
        }
    }
    None
}

#[test]
fn a_batch_runs_as_shares_on_ray_and_survives_a_killed_worker() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let venv = streetlife::infer::manifest::cache_root().join("ray-venv");
    let python = venv.join("bin/python");
    let has_ray = Command::new(&python)
        .args(["-c", "import ray"])
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !has_ray {
        eprintln!(
            "did not run: Ray is not installed in {} (scripts/setup.sh installs it where pip can; \
             it could not here)",
            venv.display()
        );
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let photos = tmp.path().join("photos");
    std::fs::create_dir_all(&photos).unwrap();
    // Five real photos, smaller (so the test is quick), and one that is not an image.
    let shared = root.join("../shared/testdata/photos");
    let mut names: Vec<PathBuf> = std::fs::read_dir(&shared)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .collect();
    names.sort();
    for p in names.iter().take(5) {
        let img = image::open(p).unwrap();
        let small = img.resize(480, 480, image::imageops::FilterType::Triangle);
        let stem = p.file_stem().unwrap().to_str().unwrap();
        small
            .to_rgb8()
            .save(photos.join(format!("{stem}.png")))
            .unwrap();
    }
    std::fs::write(photos.join("broken.jpg"), "this is not an image").unwrap();
    let out = tmp.path().join("out");

    let address_file = tmp.path().join("ray-address");
    let mut cluster = Command::new(&python)
        .arg(root.join("tests/ray_cluster.py"))
        .arg(&address_file)
        .stdin(Stdio::piped())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while !address_file.exists() {
        if let Ok(Some(status)) = cluster.try_wait() {
            panic!("the local Ray cluster did not start ({status})");
        }
        assert!(
            start.elapsed() < Duration::from_secs(180),
            "no Ray cluster in 180 s"
        );
        std::thread::sleep(Duration::from_millis(200));
    }
    let address = std::fs::read_to_string(&address_file).unwrap();

    let mut driver = Command::new(&python)
        .arg(root.join("scripts/ray_batch.py"))
        .arg(&photos)
        .arg(&out)
        .args(["--shards", "3", "--address", address.trim(), "--streetlife"])
        .arg(env!("CARGO_BIN_EXE_streetlife"))
        .args([
            "--",
            "--seconds",
            "1",
            "--fps",
            "6",
            "--no-mp4",
            "--max-side",
            "480",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Kill the first Ray worker seen recording.
    let start = Instant::now();
    let mut killed = None;
    while killed.is_none()
        && start.elapsed() < Duration::from_secs(300)
        && driver.try_wait().ok().flatten().is_none()
    {
        if let Some(w) = recording_worker(&out) {
            // SAFETY: a plain signal to a process this test's cluster started.
            unsafe { libc::kill(w as i32, libc::SIGKILL) };
            killed = Some(w);
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    let done = driver.wait_with_output().unwrap();
    drop(cluster.stdin.take());
    let _ = cluster.wait();
    let said =
        String::from_utf8_lossy(&done.stdout).to_string() + &String::from_utf8_lossy(&done.stderr);
    assert!(killed.is_some(), "no worker was seen recording: {said}");
    // The broken photo fails its share's batch (exit 1): the driver says so and merges.
    assert!(
        said.contains("ran 2 times"),
        "the killed share ran again: {said}"
    );

    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("report.json")).expect("report.json"))
            .unwrap();
    let entries = report["entries"].as_array().unwrap();
    assert_eq!(entries.len(), 6, "{report}");
    assert_eq!(report["recorded"], 5, "{said}\n{report}");
    assert_eq!(report["failed"], 1);
    let broken = entries.iter().find(|e| e["name"] == "broken").unwrap();
    assert_eq!(broken["result"], "failed");
    assert!(
        broken["error"].as_str().unwrap().contains("not an image"),
        "{broken}"
    );
    for e in entries.iter().filter(|e| e["name"] != "broken") {
        let dir = out.join(e["name"].as_str().unwrap());
        let rec: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.join("record.json")).unwrap()).unwrap();
        let frames = rec["frames"].as_u64().unwrap();
        assert_eq!(frames, 6);
        for i in 0..frames {
            let f = dir.join(format!("frame_{i:06}.png"));
            image::open(&f).unwrap_or_else(|err| panic!("{}: {err}", f.display()));
        }
    }
    // Nothing half-written: no staging folder left by the killed recording.
    let left: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".recording-"))
        .collect();
    assert!(left.is_empty(), "staging left: {left:?}");
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    for e in entries {
        let name = e["name"].as_str().unwrap();
        assert!(md.contains(name) && html.contains(name), "{name}");
    }
}
