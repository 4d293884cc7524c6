//! Record throughput (frames/s) at 640x480 and 1920x1080 with 20 pedestrians and 5 cars, and
//! peak memory over a 600-frame recording; 360-degree recordings of the Dresden panorama
//! (six faces rendered and stitched per frame) at 1024x512 and 2048x1024, and the stitch alone.
//! The agents' cost: the demo at 1280x720 with 20 pedestrians and 5 cars against the same
//! recording with none (the edge anti-aliasing and every refinement on), the cost of each
//! anti-aliasing (edges, MSAA 4, none), the backdrop shaded in full everywhere (no agent tiles),
//! and writing the frames alone. `cargo bench --bench record_throughput`; figures go into BENCHMARKS.md.
//!
//! First, the README's demo command as a user runs it (`streetlife record`: the built-in demo,
//! 5 s at 30 fps, 1280x720, PNG frames and video.mp4, start-up and reconstruction included),
//! wall time of the whole process.
//!
//! Set `STREETLIFE_BENCH_QUICK=1` for a short smoke run, `STREETLIFE_BENCH_ONLY=agents` for the
//! agents' cost only, `STREETLIFE_BENCH_ONLY=demo` for the README's command only.

use std::sync::Arc;
use std::time::Instant;

use bevy::math::UVec2;
use streetlife::app::headless::HeadlessConfig;
use streetlife::app::record::{RecordOptions, record};
use streetlife::demo::{self, DemoParams};
use streetlife::reconstruct::panorama::rig::{self as panorama_rig, EquirectMap};
use streetlife::reconstruct::{ModelChoice, ReconstructOptions, panorama};
use streetlife::render::plugin::{AntiAliasing, RenderOptions, builtin_assets};
use streetlife::scene::Rig;
use streetlife::simulate::SimSettings;

fn peak_rss_mib() -> f64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<f64>().ok())
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

fn run(rig: &Arc<Rig>, size: UVec2, frames: u32, fps: u32) -> (f64, u64) {
    run_with(rig, size, frames, fps, (20, 5), RenderOptions::default())
}

fn run_with(
    rig: &Arc<Rig>,
    size: UVec2,
    frames: u32,
    fps: u32,
    (pedestrians, cars): (usize, usize),
    render: RenderOptions,
) -> (f64, u64) {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = HeadlessConfig {
        rig: rig.clone(),
        assets: builtin_assets(),
        settings: SimSettings {
            pedestrians,
            cars,
            // Everyone in place from the first frame.
            spawn_rate: 100.0,
            car_rate: 100.0,
            ..Default::default()
        },
        seed: 1,
        size,
        fps,
        render,
    };
    let opts = RecordOptions {
        seconds: frames as f32 / fps as f32,
        out: tmp.path().join("out"),
        force: false,
        mp4: false,
        progress: false,
    };
    let t = Instant::now();
    let report = record(cfg, &opts).unwrap();
    (t.elapsed().as_secs_f64(), report.frames)
}

/// Frames per second of recordings of each size; start-up (app, pipeline compilation, model
/// loading) is measured by a 1-frame run and subtracted.
fn throughput(rig: &Arc<Rig>, label: &str, runs: [(UVec2, u32); 2]) {
    for (size, n) in runs {
        let (t1, _) = run(rig, size, 1, 30);
        let (t, frames) = run(rig, size, n, 30);
        let fps = (frames - 1) as f64 / (t - t1).max(1e-6);
        println!(
            "{label} {}x{}: {frames} frames in {t:.1} s (start-up {t1:.1} s): {fps:.2} frames/s",
            size.x, size.y
        );
    }
}

/// Seconds per frame of a recording, start-up (a 1-frame run of the same kind) subtracted.
fn per_frame(
    rig: &Arc<Rig>,
    size: UVec2,
    n: u32,
    agents: (usize, usize),
    render: RenderOptions,
) -> f64 {
    let (t1, _) = run_with(rig, size, 1, 30, agents, render);
    let (t, frames) = run_with(rig, size, n, 30, agents, render);
    (t - t1).max(1e-6) / (frames - 1) as f64
}

/// The agents' cost at 1280x720 as ratios measured in one run.
fn agent_cost(scene: &Arc<Rig>, n: u32) {
    let size = UVec2::new(1280, 720);
    let with = |aa: AntiAliasing, agent_tiles: bool| RenderOptions {
        aa,
        agent_tiles,
        ..Default::default()
    };
    let none = per_frame(scene, size, n, (0, 0), with(AntiAliasing::Edges, true));
    let full = per_frame(scene, size, n, (20, 5), with(AntiAliasing::Edges, true));
    let no_aa = per_frame(scene, size, n, (20, 5), with(AntiAliasing::Off, true));
    let msaa = per_frame(scene, size, n, (20, 5), with(AntiAliasing::Msaa, true));
    let none_msaa = per_frame(scene, size, n, (0, 0), with(AntiAliasing::Msaa, true));
    let none_untiled = per_frame(scene, size, n, (0, 0), with(AntiAliasing::Edges, false));
    let full_untiled = per_frame(scene, size, n, (20, 5), with(AntiAliasing::Edges, false));
    // Writing the frames alone: the PNG encoding every recording does.
    let frame = image::RgbaImage::from_pixel(1280, 720, image::Rgba([120, 110, 100, 255]));
    let noisy = image::RgbaImage::from_fn(1280, 720, |x, y| {
        let v = ((x * 7 + y * 13) % 97) as u8;
        image::Rgba([v, v / 2, 255 - v, 255])
    });
    let tmp = tempfile::tempdir().unwrap();
    let reps = 10;
    let t = Instant::now();
    for i in 0..reps {
        let img = if i % 2 == 0 { &frame } else { &noisy };
        img.save(tmp.path().join(format!("f{i}.png"))).unwrap();
    }
    let write = t.elapsed().as_secs_f64() / reps as f64;
    let ms = |t: f64| 1e3 * t;
    println!(
        "agents 1280x720, ms/frame: no agents {:.0}, 20 pedestrians + 5 cars {:.0}: {:.2}x \
         (edge anti-aliasing); without anti-aliasing {:.0} ({:.2}x); MSAA 4 {:.0} vs {:.0} with \
         no agents ({:.2}x); backdrop in full everywhere: {:.0} vs {:.0} ({:.2}x); writing a PNG \
         frame alone {:.0}",
        ms(none),
        ms(full),
        full / none,
        ms(no_aa),
        no_aa / none,
        ms(msaa),
        ms(none_msaa),
        msaa / none_msaa,
        ms(full_untiled),
        ms(none_untiled),
        full_untiled / none_untiled,
        ms(write)
    );
}

/// The README's `scripts/demo` without its set-up: `streetlife record` into a fresh folder.
fn readme_demo() {
    let tmp = tempfile::tempdir().expect("a temporary folder");
    let out = tmp.path().join("demo");
    let t = Instant::now();
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_streetlife"))
        .args(["record", "-o"])
        .arg(&out)
        .output()
        .expect("streetlife runs");
    let secs = t.elapsed().as_secs_f64();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("record.json")).expect("record.json"))
            .expect("a report");
    println!(
        "README demo (streetlife record): {} frames at 1280x720 in {secs:.1} s, {:.2} frames/s with start-up, {} people and {} cars at most",
        report["frames"],
        report["frames"].as_f64().unwrap_or(0.0) / secs,
        report["most_pedestrians"],
        report["most_cars"]
    );
}

fn main() {
    // `cargo bench` passes --bench; nothing else to parse.
    let quick = std::env::var_os("STREETLIFE_BENCH_QUICK").is_some();
    let only = std::env::var("STREETLIFE_BENCH_ONLY").unwrap_or_default();
    if !quick && (only.is_empty() || only == "demo") {
        readme_demo();
    }
    if only == "demo" {
        return;
    }
    let scene = Arc::new(Rig::single(Arc::new(demo::render(&DemoParams::default()))));
    agent_cost(&scene, if quick { 10 } else { 60 });
    if std::env::var("STREETLIFE_BENCH_ONLY").is_ok_and(|v| v == "agents") {
        return;
    }
    let (n_small, n_large, n_long) = if quick { (20, 5, 40) } else { (120, 30, 600) };
    // Memory first, while nothing larger has run: a short and a long recording at 640x480 have
    // the same peak if memory does not grow with the video's length.
    let (_, short) = run(&scene, UVec2::new(640, 480), n_long / 10, 30);
    let peak_short = peak_rss_mib();
    let (t, frames) = run(&scene, UVec2::new(640, 480), n_long, 30);
    println!(
        "record 640x480: peak RSS {peak_short:.0} MiB after {short} frames, {:.0} MiB after {frames} more ({t:.1} s)",
        peak_rss_mib()
    );
    throughput(
        &scene,
        "record",
        [
            (UVec2::new(640, 480), n_small),
            (UVec2::new(1920, 1080), n_large),
        ],
    );
    // 360 degrees: the Dresden panorama (faces 256 px), one world, six renders per frame.
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/testdata/panoramas/dresden_square_1k.hdr");
    let opts = ReconstructOptions {
        detector: ModelChoice::Off,
        ..Default::default()
    };
    let pano = panorama::reconstruct_panorama(&path, &opts).expect("the test panorama");
    let rig = Arc::new(panorama_rig::from_panorama(pano).unwrap());
    throughput(
        &rig,
        "record 360",
        [
            (UVec2::new(1024, 512), n_small),
            (UVec2::new(2048, 1024), n_large),
        ],
    );
    for w in [1024u32, 2048] {
        let face = w.div_ceil(4);
        let faces = vec![image::RgbaImage::new(face, face); 6];
        let map = EquirectMap::new(face, w);
        let reps = if quick { 3 } else { 20 };
        let t = Instant::now();
        for _ in 0..reps {
            std::hint::black_box(map.stitch(&faces));
        }
        println!(
            "stitch 6 x {face}^2 -> {w}x{}: {:.1} ms",
            w / 2,
            t.elapsed().as_secs_f64() * 1e3 / reps as f64
        );
    }
}
