//! Recording: frame-exact, deterministic for a seed, streamed to disk without leftovers.

mod common;

use std::sync::Arc;

use bevy::math::UVec2;
use common::render_lock;
use streetlife::app::headless::{HeadlessApp, HeadlessConfig};
use streetlife::app::record::{RecordOptions, frame_name, record};
use streetlife::demo::{self, DemoParams};
use streetlife::render::plugin::builtin_assets;
use streetlife::simulate::SimSettings;

fn config(seed: u64) -> HeadlessConfig {
    let scene = demo::render(&DemoParams {
        width: 320,
        height: 180,
        ..Default::default()
    });
    HeadlessConfig {
        rig: Arc::new(scene.into()),
        assets: builtin_assets(),
        settings: SimSettings {
            pedestrians: 8,
            cars: 2,
            ..Default::default()
        },
        seed,
        size: UVec2::new(320, 180),
        fps: 15,
        render: Default::default(),
    }
}

fn frames(seed: u64, n: u64) -> Vec<Vec<u8>> {
    let mut app = HeadlessApp::new(config(seed), 16);
    let out = app
        .render_frames(n)
        .unwrap()
        .into_iter()
        .map(|f| f.image.into_raw())
        .collect();
    app.exit();
    out
}

#[test]
fn same_seed_same_frames_and_time_moves_on() {
    let _lock = render_lock();
    let a = frames(7, 6);
    let b = frames(7, 6);
    assert_eq!(a.len(), 6);
    for (i, (fa, fb)) in a.iter().zip(&b).enumerate() {
        assert!(
            fa == fb,
            "frame {i} differs between two runs with the same seed"
        );
    }
    assert_ne!(a[0], a[5], "agents move between frame 0 and 5");
    let c = frames(8, 1);
    assert_ne!(a[0], c[0], "another seed places other agents");
}

#[test]
fn frame_n_shows_simulation_time_n_over_fps() {
    let _lock = render_lock();
    let mut app = HeadlessApp::new(config(5), 16);
    app.render_frames(7).unwrap();
    let world = app.app.world();
    // 15 fps: 4 steps of 1/60 s per frame; frame 0 is t = 0, frame 6 is t = 6/15 s.
    assert_eq!(
        world.resource::<streetlife::simulate::SimClock>().steps,
        6 * 4
    );
    let t = world
        .resource::<bevy::time::Time<bevy::time::Virtual>>()
        .elapsed();
    assert!(
        (t.as_secs_f64() - 6.0 / 15.0).abs() < 1e-6,
        "virtual time {t:?}"
    );
    app.exit();
}

#[test]
fn record_writes_every_frame_and_refuses_to_overwrite() {
    let _lock = render_lock();
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("rec");
    let opts = RecordOptions {
        seconds: 0.4,
        out: out.clone(),
        force: false,
        mp4: true,
        progress: false,
    };
    let report = record(config(3), &opts).unwrap();
    assert_eq!(report.frames, 6);
    for i in 0..6 {
        let img = image::open(out.join(frame_name(i))).unwrap();
        assert_eq!((img.width(), img.height()), (320, 180));
    }
    if which_ffmpeg() {
        assert!(out.join("video.mp4").metadata().unwrap().len() > 1000);
    }
    // Only the output folder, no staging folder, is left.
    let names: Vec<_> = std::fs::read_dir(tmp.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, vec![std::ffi::OsString::from("rec")]);
    let before = std::fs::read(out.join(frame_name(0))).unwrap();
    let e = record(config(3), &opts).unwrap_err().to_string();
    assert!(e.contains("exists already"), "{e}");
    assert_eq!(std::fs::read(out.join(frame_name(0))).unwrap(), before);
}

fn which_ffmpeg() -> bool {
    std::process::Command::new("ffmpeg")
        .arg("-version")
        .output()
        .is_ok_and(|o| o.status.success())
}
