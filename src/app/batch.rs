//! `streetlife batch PHOTOS_DIR -o OUT_DIR [record options]`: every photo and panorama of a
//! folder reconstructed and recorded, one process per photo (the same `streetlife record`
//! command a job runner would start on many machines), as many at once as asked.
//!
//! Steps: list the inputs (`inputs`), skip those whose recording is already complete (its
//! folder holds `record.json`, written last before the folder is renamed into place), run the
//! rest (`--jobs` at a time; a panorama is reconstructed with `--panorama` first), then write
//! the report (`report.json`, `report.md`) and the contact sheet (`index.html`, one frame of
//! each video). A failed photo is reported and the others go on.
//!
//! Scaling out: `--shard K/N` takes the K-th of N deterministic shares of the folder (every
//! N-th input by name, from the K-th), records it into the same OUT_DIR and writes its report
//! to `OUT_DIR/shards/K-of-N.json` instead; any engine can run the N shares (the Ray driver
//! `scripts/ray_batch.sh` does), and `--merge-shards N` then writes the one report and contact
//! sheet a single batch would have written. A share's rerun skips what is complete and clears
//! what its own earlier, killed run left half-written.

use std::collections::VecDeque;
use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use anyhow::{Context, bail};
use serde::Serialize;

use super::record::{REPORT_FILE, RecordReport};

/// Image files batch takes; a 2:1 image (or any .hdr) is a 360-degree panorama.
const IMAGE_EXTENSIONS: [&str; 4] = ["jpg", "jpeg", "png", "hdr"];

/// Options `batch` decides itself and a user may not pass through to `record`.
const OWN_OPTIONS: [&str; 3] = ["-o", "--out", "--force"];

pub struct BatchOptions {
    pub photos: PathBuf,
    pub out: PathBuf,
    pub jobs: usize,
    /// Only this share of the inputs (`--shard K/N`).
    pub shard: Option<Shard>,
    /// Passed to every `streetlife record`.
    pub record_args: Vec<String>,
    /// The streetlife executable to run (this one).
    pub exe: PathBuf,
    pub progress: bool,
}

/// The K-th of N shares of a batch's inputs: every N-th input in name order, from the K-th.
/// Round robin keeps the shares within one input of each other.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// 1-based, as written (`--shard 2/3`).
    pub k: usize,
    pub n: usize,
}

impl Shard {
    pub fn parse(s: &str) -> anyhow::Result<Self> {
        let parsed = s
            .split_once('/')
            .and_then(|(k, n)| Some((k.trim().parse().ok()?, n.trim().parse().ok()?)));
        match parsed {
            Some((k, n)) if n >= 1 && (1..=n).contains(&k) => Ok(Self { k, n }),
            _ => bail!("--shard {s}: expected K/N with 1 <= K <= N, e.g. --shard 2/3"),
        }
    }

    /// Whether the input at `index` (0-based, in name order) is this share's.
    pub fn takes(&self, index: usize) -> bool {
        index % self.n == self.k - 1
    }

    /// Where this share's report goes, inside the output folder.
    pub fn report_path(&self, out: &Path) -> PathBuf {
        out.join("shards")
            .join(format!("{}-of-{}.json", self.k, self.n))
    }
}

/// One input's outcome.
#[derive(Clone, Debug, Serialize, serde::Deserialize)]
pub struct Entry {
    pub name: String,
    pub input: PathBuf,
    pub panorama: bool,
    /// "recorded", "already done" or "failed".
    pub result: String,
    pub error: Option<String>,
    pub report: Option<RecordReport>,
}

/// What a batch did, in input order.
#[derive(Clone, Debug, Serialize, serde::Deserialize)]
pub struct Summary {
    pub photos: PathBuf,
    pub out: PathBuf,
    pub entries: Vec<Entry>,
    pub recorded: usize,
    pub already_done: usize,
    pub failed: usize,
    /// Why the report could not be written (a full disk): the summary is then all there is.
    pub report_error: Option<String>,
}

/// The photos and panoramas (image files) and scene or panorama folders in `dir`, by name.
pub fn inputs(dir: &Path) -> anyhow::Result<Vec<PathBuf>> {
    let read = std::fs::read_dir(dir).with_context(|| {
        format!(
            "{}: cannot read this folder (does it exist?)",
            dir.display()
        )
    })?;
    let mut found: Vec<PathBuf> = read
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            let ext = p
                .extension()
                .and_then(|e| e.to_str())
                .map(str::to_ascii_lowercase);
            let scene = p.join("scene.json").is_file() || p.join("panorama.json").is_file();
            scene || (p.is_file() && ext.is_some_and(|e| IMAGE_EXTENSIONS.contains(&e.as_str())))
        })
        .collect();
    found.sort();
    Ok(found)
}

/// An estimator's description cut to its gist (the full one is in report.json).
fn gist(v: &str) -> String {
    let end = [v.find(": "), v.find(" (")]
        .into_iter()
        .flatten()
        .min()
        .unwrap_or(v.len());
    let mut g: String = v[..end].chars().take(48).collect();
    if g.len() < v[..end].len() {
        g.push_str("...");
    }
    g
}

/// An output name for an input: its file stem, made unique in the batch.
fn names(inputs: &[PathBuf]) -> Vec<String> {
    let mut used = std::collections::BTreeMap::<String, usize>::new();
    inputs
        .iter()
        .map(|p| {
            let stem: String = p
                .file_stem()
                .and_then(|s| s.to_str())
                .unwrap_or("photo")
                .chars()
                .map(|c| {
                    if c.is_alphanumeric() || "-_.".contains(c) {
                        c
                    } else {
                        '_'
                    }
                })
                .collect();
            let n = used.entry(stem.clone()).or_insert(0);
            *n += 1;
            if *n == 1 { stem } else { format!("{stem}-{n}") }
        })
        .collect()
}

/// A recording folder that is complete: its report reads.
fn done(folder: &Path) -> Option<RecordReport> {
    let text = std::fs::read_to_string(folder.join(REPORT_FILE)).ok()?;
    serde_json::from_str(&text).ok()
}

struct Job {
    index: usize,
    steps: VecDeque<Vec<OsString>>,
    child: Option<Child>,
    log: PathBuf,
    /// The end of what the job's processes printed, kept in memory: on a full disk the log
    /// file cannot hold the reason.
    tail: std::sync::Arc<std::sync::Mutex<String>>,
    readers: Vec<std::thread::JoinHandle<()>>,
}

/// How much of a job's output is kept in memory, bytes.
const TAIL_BYTES: usize = 16 * 1024;

impl Job {
    /// Start the next step; false when there is none.
    fn start_next(&mut self, exe: &Path) -> anyhow::Result<bool> {
        let Some(args) = self.steps.pop_front() else {
            return Ok(false);
        };
        let mut cmd = Command::new(exe);
        die_with_parent(&mut cmd);
        let mut child = cmd
            .args(&args)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .with_context(|| format!("cannot start {}", exe.display()))?;
        // Each stream into the log (while the disk takes it) and the in-memory tail.
        let out: [Option<Box<dyn std::io::Read + Send>>; 2] = [
            child.stdout.take().map(|s| Box::new(s) as _),
            child.stderr.take().map(|s| Box::new(s) as _),
        ];
        for stream in out.into_iter().flatten() {
            let (log, tail) = (self.log.clone(), self.tail.clone());
            self.readers.push(std::thread::spawn(move || {
                use std::io::{BufRead, Write};
                let mut file = std::fs::OpenOptions::new()
                    .create(true)
                    .append(true)
                    .open(&log)
                    .ok();
                for line in std::io::BufReader::new(stream).lines() {
                    let Ok(line) = line else { break };
                    if let Some(f) = file.as_mut()
                        && writeln!(f, "{line}").is_err()
                    {
                        file = None;
                    }
                    let mut t = tail.lock().unwrap_or_else(|e| e.into_inner());
                    t.push_str(&line);
                    t.push('\n');
                    if t.len() > 2 * TAIL_BYTES {
                        let cut = t.len() - TAIL_BYTES;
                        let cut = (cut..t.len()).find(|&i| t.is_char_boundary(i)).unwrap_or(0);
                        t.drain(..cut);
                    }
                }
            }));
        }
        self.child = Some(child);
        Ok(true)
    }

    /// What the job printed, once its processes have ended.
    fn output(&mut self) -> String {
        for r in self.readers.drain(..) {
            let _ = r.join();
        }
        self.tail.lock().unwrap_or_else(|e| e.into_inner()).clone()
    }
}

/// A batch killed (its worker gone, a job runner's time limit) takes its recordings with it,
/// so that a rerun of the same share is the only process writing its outputs.
fn die_with_parent(cmd: &mut Command) {
    #[cfg(target_os = "linux")]
    {
        use std::os::unix::process::CommandExt;
        // SAFETY: prctl is async-signal-safe and touches nothing of the parent's.
        unsafe {
            cmd.pre_exec(|| {
                libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL);
                Ok(())
            });
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = cmd;
}

/// Staging folders a killed recording of `name` left in `out` (`record` stages beside its
/// output as `.NAME.recording-*`).
fn stale_staging(out: &Path, name: &str) -> Vec<PathBuf> {
    let prefix = format!(".{name}{}", super::record::STAGING_SUFFIX);
    std::fs::read_dir(out)
        .map(|rd| {
            rd.flatten()
                .map(|e| e.path())
                .filter(|p| {
                    p.file_name()
                        .and_then(|n| n.to_str())
                        .is_some_and(|n| n.starts_with(&prefix))
                })
                .collect()
        })
        .unwrap_or_default()
}

/// The last line of a job's output that says what went wrong.
fn error_of(text: &str) -> String {
    let lines: Vec<&str> = text
        .lines()
        .filter(|l| !l.contains("XDG_RUNTIME_DIR"))
        .collect();
    lines
        .iter()
        .rev()
        .find(|l| l.contains("error"))
        .or(lines.last())
        .map_or("failed without a message".to_string(), |l| {
            l.trim().to_string()
        })
}

pub fn run(opts: &BatchOptions) -> anyhow::Result<Summary> {
    for a in &opts.record_args {
        if OWN_OPTIONS.contains(&a.as_str()) || a.starts_with("--out=") {
            bail!("{a}: batch chooses each recording's folder (OUT_DIR/NAME) itself; leave it out");
        }
    }
    let inputs = inputs(&opts.photos)?;
    if inputs.is_empty() {
        bail!(
            "{}: no photos here (.jpg, .jpeg, .png, .hdr, or scene folders)",
            opts.photos.display()
        );
    }
    let logs = opts.out.join("logs");
    std::fs::create_dir_all(&logs).with_context(|| format!("cannot create {}", logs.display()))?;
    let names = names(&inputs);
    let mut entries: Vec<Entry> = inputs
        .iter()
        .zip(&names)
        .map(|(p, n)| Entry {
            name: n.clone(),
            input: p.clone(),
            panorama: p.is_file() && super::input::is_panorama(p),
            result: String::new(),
            error: None,
            report: done(&opts.out.join(n)),
        })
        .collect();
    if let Some(shard) = opts.shard {
        entries = entries
            .into_iter()
            .enumerate()
            .filter(|(i, _)| shard.takes(*i))
            .map(|(_, e)| e)
            .collect();
    }
    let mut queue: VecDeque<Job> = VecDeque::new();
    for (i, e) in entries.iter_mut().enumerate() {
        // What a killed run of this input left half-written goes (no other process records
        // it: a share's inputs are its own, and a killed batch's recordings die with it).
        if e.report.is_none() {
            for stale in stale_staging(&opts.out, &e.name) {
                let _ = std::fs::remove_dir_all(&stale);
            }
        }
        if e.report.is_some() {
            e.result = "already done".into();
            continue;
        }
        let folder = opts.out.join(&e.name);
        let mut steps = VecDeque::new();
        let mut input: OsString = e.input.clone().into();
        if e.panorama {
            let scene = opts.out.join(".scenes").join(&e.name);
            if !scene.join("panorama.json").is_file() {
                steps.push_back(vec![
                    "reconstruct".into(),
                    input.clone(),
                    "--panorama".into(),
                    "--force".into(),
                    "-o".into(),
                    scene.clone().into(),
                ]);
            }
            input = scene.into();
        }
        let mut record: Vec<OsString> = vec!["record".into(), input, "-o".into(), folder.into()];
        record.extend(opts.record_args.iter().map(OsString::from));
        // A folder left by an interrupted run has no report: it is replaced.
        record.push("--force".into());
        steps.push_back(record);
        queue.push_back(Job {
            index: i,
            steps,
            child: None,
            log: logs.join(format!("{}.log", e.name)),
            tail: Default::default(),
            readers: Vec::new(),
        });
    }

    let bar = if opts.progress {
        indicatif::ProgressBar::new(entries.len() as u64)
    } else {
        indicatif::ProgressBar::hidden()
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{spinner} batch [{bar:40}] {pos}/{len} photos, eta {eta} {msg}",
        )
        .expect("template")
        .progress_chars("=> "),
    );
    bar.inc((entries.len() - queue.len()) as u64);
    let mut running: Vec<Job> = Vec::new();
    while !queue.is_empty() || !running.is_empty() {
        while running.len() < opts.jobs.max(1)
            && let Some(mut job) = queue.pop_front()
        {
            let _ = std::fs::remove_file(&job.log);
            match job.start_next(&opts.exe) {
                Ok(_) => running.push(job),
                Err(e) => {
                    entries[job.index].result = "failed".into();
                    entries[job.index].error = Some(format!("{e:#}"));
                    bar.inc(1);
                }
            }
        }
        std::thread::sleep(Duration::from_millis(100));
        let mut still = Vec::new();
        for mut job in running.drain(..) {
            let status = job.child.as_mut().and_then(|c| c.try_wait().ok().flatten());
            let Some(status) = status else {
                still.push(job);
                continue;
            };
            let e = &mut entries[job.index];
            if !status.success() {
                e.result = "failed".into();
                e.error = Some(error_of(&job.output()));
            } else {
                job.output();
                match job.start_next(&opts.exe) {
                    Ok(true) => {
                        still.push(job);
                        continue;
                    }
                    Ok(false) => match done(&opts.out.join(&e.name)) {
                        Some(r) => {
                            e.result = "recorded".into();
                            e.report = Some(r);
                        }
                        None => {
                            e.result = "failed".into();
                            e.error = Some(format!("no {REPORT_FILE} was written"));
                        }
                    },
                    Err(err) => {
                        e.result = "failed".into();
                        e.error = Some(format!("{err:#}"));
                    }
                }
            }
            bar.inc(1);
            bar.set_message(format!("{}: {}", e.name, e.result));
        }
        running = still;
    }
    bar.finish_and_clear();

    let mut summary = summary_of(&opts.photos, &opts.out, entries);
    // A report that cannot be written (a full disk) loses nothing recorded: the summary is
    // still returned, to be printed, and the same command resumes once there is room.
    let written = match opts.shard {
        Some(shard) => write_shard_report(&summary, &shard.report_path(&opts.out)),
        None => write_reports(&summary),
    };
    if let Err(e) = written {
        summary.report_error = Some(format!("{e:#}"));
    }
    Ok(summary)
}

fn summary_of(photos: &Path, out: &Path, entries: Vec<Entry>) -> Summary {
    let count = |r: &str| entries.iter().filter(|e| e.result == r).count();
    Summary {
        photos: photos.to_path_buf(),
        out: out.to_path_buf(),
        recorded: count("recorded"),
        already_done: count("already done"),
        failed: count("failed"),
        entries,
        report_error: None,
    }
}

fn write_shard_report(s: &Summary, path: &Path) -> anyhow::Result<()> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    crate::scene::io::write_file_atomically(
        path,
        &serde_json::to_vec_pretty(s).expect("the summary serialises"),
    )
}

/// `batch --merge-shards N`: the N shares' reports of `photos` recorded into `out` as one
/// batch's report and contact sheet. An input whose share wrote no report (its runs all
/// failed) is failed with that reason, unless its recording is complete all the same.
pub fn merge_shards(photos: &Path, out: &Path, n: usize) -> anyhow::Result<Summary> {
    if n == 0 {
        bail!("--merge-shards 0: give the number of shares the batch was split into");
    }
    let inputs = inputs(photos)?;
    let names = names(&inputs);
    let mut reported: std::collections::HashMap<String, Entry> = Default::default();
    let mut missing = Vec::new();
    for k in 1..=n {
        let path = Shard { k, n }.report_path(out);
        match std::fs::read(&path) {
            Ok(bytes) => {
                let s: Summary = serde_json::from_slice(&bytes).with_context(|| {
                    format!(
                        "{}: not a shard report (remove it and rerun that share)",
                        path.display()
                    )
                })?;
                for e in s.entries {
                    reported.insert(e.name.clone(), e);
                }
            }
            Err(_) => missing.push(k),
        }
    }
    let entries = inputs
        .iter()
        .zip(&names)
        .enumerate()
        .map(|(i, (input, name))| {
            if let Some(e) = reported.remove(name) {
                return e;
            }
            let report = done(&out.join(name));
            let k = i % n + 1;
            let (result, error) = match (&report, missing.contains(&k)) {
                (Some(_), _) => ("recorded", None),
                (None, true) => ("failed", Some(format!("shard {k}/{n} wrote no report (its run failed; rerun it with --shard {k}/{n})"))),
                (None, false) => ("failed", Some(format!("not in shard {k}/{n}'s report (was the folder changed since?)"))),
            };
            Entry {
                name: name.clone(),
                input: input.clone(),
                panorama: input.is_file() && super::input::is_panorama(input),
                result: result.into(),
                error,
                report,
            }
        })
        .collect();
    let mut summary = summary_of(photos, out, entries);
    if let Err(e) = write_reports(&summary) {
        summary.report_error = Some(format!("{e:#}"));
    }
    Ok(summary)
}

/// `report.json`, `report.md` and `index.html` in the output folder, each written whole.
fn write_reports(s: &Summary) -> anyhow::Result<()> {
    let write = |name: &str, bytes: &[u8]| {
        crate::scene::io::write_file_atomically(&s.out.join(name), bytes)
    };
    write(
        "report.json",
        &serde_json::to_vec_pretty(s).expect("the summary serialises"),
    )?;
    let mut md = format!(
        "# streetlife batch\n\n{} photos from {}: {} recorded, {} already done, {} failed.\n\n\
         | photo | result | people | cars | estimators | error |\n|---|---|---|---|---|---|\n",
        s.entries.len(),
        s.photos.display(),
        s.recorded,
        s.already_done,
        s.failed
    );
    let mut html = String::from(
        "<!doctype html><meta charset=\"utf-8\"><title>streetlife batch</title>\
         <style>body{font-family:sans-serif;background:#222;color:#eee}\
         .c{display:inline-block;margin:6px;width:320px;vertical-align:top}\
         img{width:320px;display:block}.f{color:#f88}</style>\n<h1>streetlife batch</h1>\n",
    );
    html.push_str(&format!(
        "<p>{} recorded, {} already done, {} failed</p>\n",
        s.recorded, s.already_done, s.failed
    ));
    for e in &s.entries {
        let (people, cars, estimators) = match &e.report {
            Some(r) => (
                r.most_pedestrians.to_string(),
                r.most_cars.to_string(),
                r.provenance
                    .estimators
                    .iter()
                    .map(|(k, v)| format!("{k}: {}", gist(v)))
                    .collect::<Vec<_>>()
                    .join("; "),
            ),
            None => ("-".into(), "-".into(), "-".into()),
        };
        let err = e.error.clone().unwrap_or_default();
        let cell = |t: &str| t.replace('|', "/").replace('\n', " ");
        md.push_str(&format!(
            "| {} | {} | {people} | {cars} | {} | {} |\n",
            e.name,
            e.result,
            cell(&estimators),
            cell(&err)
        ));
        let picture = e.report.as_ref().map(|r| {
            let middle = r.frames / 2;
            format!(
                "<a href=\"{0}/\"><img src=\"{0}/{1}\" alt=\"{0}\"></a>",
                html_escape(&e.name),
                super::record::frame_name(middle)
            )
        });
        html.push_str(&format!(
            "<div class=\"c\">{}<b>{}</b> {}: {} people, {} cars{}</div>\n",
            picture.unwrap_or_default(),
            html_escape(&e.name),
            html_escape(&e.result),
            people,
            cars,
            if err.is_empty() {
                String::new()
            } else {
                format!("<div class=\"f\">{}</div>", html_escape(&err))
            }
        ));
    }
    write("report.md", md.as_bytes())?;
    write("index.html", html.as_bytes())
}

fn html_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn output_names_are_unique_and_plain() {
        let n = names(&[
            PathBuf::from("a/street one.jpg"),
            PathBuf::from("b/street one.png"),
            PathBuf::from("c/x.hdr"),
        ]);
        assert_eq!(n, ["street_one", "street_one-2", "x"]);
    }

    #[test]
    fn shards_split_the_inputs_evenly_and_whole() {
        let shards: Vec<Shard> = (1..=3)
            .map(|k| Shard::parse(&format!("{k}/3")).unwrap())
            .collect();
        for i in 0..7 {
            assert_eq!(shards.iter().filter(|s| s.takes(i)).count(), 1, "input {i}");
        }
        let sizes: Vec<usize> = shards
            .iter()
            .map(|s| (0..7).filter(|&i| s.takes(i)).count())
            .collect();
        assert_eq!(sizes, [3, 2, 2]);
        assert!(Shard::parse("1/1").unwrap().takes(5));
        for bad in ["0/3", "4/3", "3", "a/b", "1/0", ""] {
            let e = Shard::parse(bad).unwrap_err().to_string();
            assert!(e.contains("K/N"), "{bad}: {e}");
        }
        let out = Path::new("/o");
        assert_eq!(
            shards[1].report_path(out),
            Path::new("/o/shards/2-of-3.json")
        );
    }

    #[test]
    fn a_killed_recordings_staging_is_found_by_its_name() {
        let d = tempfile::tempdir().unwrap();
        for f in [
            ".kitti.recording-a1",
            ".kitti-2.recording-b2",
            "kitti",
            ".other.recording-c",
        ] {
            std::fs::create_dir(d.path().join(f)).unwrap();
        }
        let got = stale_staging(d.path(), "kitti");
        assert_eq!(got, [d.path().join(".kitti.recording-a1")]);
    }

    #[test]
    fn an_estimators_gist_is_its_name() {
        assert_eq!(gist("classical: darker ground (x)"), "classical");
        assert_eq!(
            gist("streetlife-camvid (/models/a.onnx, 0.1 s)"),
            "streetlife-camvid"
        );
    }

    #[test]
    fn inputs_are_images_and_scene_folders_by_name() {
        let d = tempfile::tempdir().unwrap();
        for f in ["b.JPG", "a.png", "notes.txt", "c.hdr"] {
            std::fs::write(d.path().join(f), b"x").unwrap();
        }
        std::fs::create_dir(d.path().join("scene")).unwrap();
        std::fs::write(d.path().join("scene/scene.json"), b"{}").unwrap();
        std::fs::create_dir(d.path().join("empty")).unwrap();
        let got: Vec<String> = inputs(d.path())
            .unwrap()
            .iter()
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        assert_eq!(got, ["a.png", "b.JPG", "c.hdr", "scene"]);
        assert!(inputs(&d.path().join("missing")).is_err());
    }
}
