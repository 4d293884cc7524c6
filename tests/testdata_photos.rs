//! Every photo in ../shared/testdata reconstructs and records a few frames with agents in them.

mod common;

use std::path::{Path, PathBuf};
use std::sync::Arc;

use bevy::math::UVec2;
use common::render_lock;
use streetlife::app::headless::{HeadlessApp, HeadlessConfig};
use streetlife::reconstruct::{FocalOptions, ReconstructOptions, reconstruct};
use streetlife::render::plugin::builtin_assets;
use streetlife::simulate::SimSettings;

fn photos() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/testdata/photos");
    let mut v: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{} must hold the test photos: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| {
            matches!(
                p.extension().and_then(|e| e.to_str()),
                Some("png" | "jpg" | "jpeg")
            )
        })
        .collect();
    v.sort();
    v
}

#[test]
fn each_test_photo_reconstructs_and_records() {
    let _lock = render_lock();
    let list = photos();
    assert!(
        list.len() >= 5,
        "expected the shared test photos, found {list:?}"
    );
    for photo in list {
        let mut opts = ReconstructOptions {
            max_side: 640,
            ..Default::default()
        };
        let scene = match reconstruct(&photo, &opts) {
            Ok(s) => s,
            Err(e) => {
                // Photos without EXIF focal length need one given; the error must say so.
                assert!(
                    format!("{e:#}").contains("--fov-deg"),
                    "{}: {e:#}",
                    photo.display()
                );
                opts.focal = FocalOptions {
                    fov_deg: Some(60.0),
                    ..Default::default()
                };
                reconstruct(&photo, &opts).unwrap()
            }
        };
        assert!(
            !scene.meta.od_pool.is_empty(),
            "{}: no origins/destinations",
            photo.display()
        );
        let size =
            UVec2::new(scene.width() / 2 * 2, scene.height() / 2 * 2).min(UVec2::new(640, 480));
        let plate = scene.clean_plate.clone();
        let cfg = HeadlessConfig {
            scene: Arc::new(scene),
            assets: builtin_assets(),
            settings: SimSettings {
                pedestrians: 6,
                cars: 0,
                ..Default::default()
            },
            seed: 1,
            size,
            fps: 10,
        };
        let mut app = HeadlessApp::new(cfg, 16);
        let frames = app.render_frames(3).unwrap();
        app.exit();
        assert_eq!(frames.len(), 3);
        assert_ne!(
            frames[0].image.as_raw(),
            frames[2].image.as_raw(),
            "{}: nothing moves",
            photo.display()
        );
        // Agents are drawn: some pixels of frame 0 are not the photo's.
        let differs = frames[0].image.enumerate_pixels().filter(|(x, y, p)| {
            let q = plate.get_pixel((*x).min(plate.width() - 1), (*y).min(plate.height() - 1));
            (0..3).any(|c| (p[c] as i32 - q[c] as i32).abs() > 40)
        });
        assert!(differs.count() > 20, "{}: no agent pixels", photo.display());
    }
}
