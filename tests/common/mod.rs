//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::sync::{Arc, Mutex, MutexGuard};

use bevy::prelude::*;
use glam::Vec3;
use image::{GrayImage, Luma, Rgb, RgbImage};
use streetlife::app::headless::{HeadlessApp, HeadlessConfig};
use streetlife::render::plugin::builtin_assets;
use streetlife::scene::{
    DepthMap, FORMAT_NAME, FORMAT_VERSION, GroundPlane, ImageSize, Intrinsics, Label, LightKind,
    Provenance, Scene, SceneFiles, SceneMeta, Sun,
};
use streetlife::simulate::SimSettings;

/// One renderer at a time: lavapipe on two cores gains nothing from more.
pub fn render_lock() -> MutexGuard<'static, ()> {
    static LOCK: Mutex<()> = Mutex::new(());
    LOCK.lock().unwrap_or_else(|e| e.into_inner())
}

/// A flat grey world: level camera 1.6 m up, ground below the horizon at the plane's depth.
pub fn flat_scene(w: u32, h: u32, grey: u8) -> Scene {
    let k = Intrinsics::from_hfov(w, h, 60.0);
    let plane = GroundPlane::from_pose(1.6, 8f32.to_radians(), 0.0);
    let mut labels = GrayImage::new(w, h);
    let mut depth = DepthMap::new(w, h);
    for y in 0..h {
        for x in 0..w {
            if let Some(z) = plane.depth_at(&k, Vec2::new(x as f32, y as f32)) {
                labels.put_pixel(x, y, Luma([Label::Walkable.id()]));
                depth.put_pixel(x, y, Luma([z]));
            }
        }
    }
    let frame = streetlife::scene::GroundFrame::new(&plane);
    // Sun from the front-left, 40 degrees up: shadows fall back-right, toward the camera.
    let sun_world = Vec3::new(-0.5, 40f32.to_radians().tan(), -0.866).normalize();
    let (intensity, ambient) = (1.0, 0.5);
    let meta = SceneMeta {
        format: FORMAT_NAME.into(),
        version: FORMAT_VERSION,
        image: ImageSize {
            width: w,
            height: h,
        },
        intrinsics: k,
        ground_plane: plane,
        sun: Sun {
            colour: streetlife::scene::LightColour::default(),
            direction: frame.rotation.transpose() * sun_world,
            intensity,
            ambient,
            kind: LightKind::Directional,
            shadow_ratio: ambient / (ambient + intensity * sun_world.y),
            confidence: 1.0,
        },
        lanes: vec![],
        crosswalks: vec![],
        od_pool: vec![],
        street: Default::default(),
        traffic_on_road: false,
        removed: vec![],
        files: SceneFiles::default(),
        provenance: Provenance::default(),
    };
    Scene {
        meta,
        clean_plate: RgbImage::from_pixel(w, h, Rgb([grey, grey, grey])),
        labels,
        depth,
        shadow: GrayImage::new(w, h),
    }
}

/// A headless app over `scene` with no spawned agents (tests place their own).
pub fn empty_app(scene: Scene, seed: u64) -> HeadlessApp {
    let size = UVec2::new(scene.width(), scene.height());
    empty_rig_app(scene.into(), size, seed)
}

/// A standing pedestrian at `at` facing `heading` (radians about up; 0 faces the camera of a
/// photo), placed by hand (no simulation moves it: its speed is 0).
pub fn place_pedestrian(app: &mut HeadlessApp, at: Vec2, heading: f32) {
    use streetlife::simulate::{Look, Motion, Pedestrian};
    app.app.world_mut().spawn((
        Pedestrian {
            goal: at + Vec2::new(0.0, -100.0),
            field: None,
            speed: 0.0,
            height: 1.72,
        },
        Motion {
            position: at,
            velocity: Vec2::ZERO,
            heading,
        },
        Look {
            tint: [Color::srgb(0.8, 0.1, 0.1), Color::srgb(0.1, 0.1, 0.7)],
            scale: 1.0,
            variant: 0,
        },
        Transform::default(),
        Visibility::default(),
    ));
}

/// sRGB 8-bit to linear.
pub fn linear(v: u8) -> f32 {
    let s = v as f32 / 255.0;
    if s <= 0.04045 {
        s / 12.92
    } else {
        ((s + 0.055) / 1.055).powf(2.4)
    }
}

/// A level panorama 1.6 m above grey ground, walkable wherever a side face sees it, lit from
/// the front-left behind the camera.
pub fn flat_panorama(face: u32, grey: u8) -> streetlife::scene::Rig {
    use streetlife::reconstruct::panorama::FACES;
    use streetlife::reconstruct::panorama::rig::{polar_scene, rig};
    let plane = GroundPlane::from_pose(1.6, 0.0, 0.0);
    let sun = Sun {
        colour: streetlife::scene::LightColour::default(),
        // Panorama frame (the front face's camera): up is -Y, forward +Z.
        direction: Vec3::new(-0.4, -0.8, -0.45).normalize(),
        intensity: 1.0,
        ambient: 0.5,
        kind: LightKind::Directional,
        shadow_ratio: 0.4,
        confidence: 1.0,
    };
    let scenes = FACES
        .iter()
        .map(|f| {
            let img = RgbImage::from_pixel(face, face, Rgb([grey, grey, grey]));
            let mut s = polar_scene(img, f, &plane, &sun);
            if f.is_side() {
                for (x, y, d) in s.depth.enumerate_pixels() {
                    if d[0] > 0.0 {
                        s.labels.put_pixel(x, y, Luma([Label::Walkable.id()]));
                    }
                }
            }
            s
        })
        .collect();
    rig(scenes).expect("six faces")
}

/// A headless app over a rig with no spawned agents, frames `size` (2:1 for a panorama).
pub fn empty_rig_app(rig: streetlife::scene::Rig, size: UVec2, seed: u64) -> HeadlessApp {
    let cfg = HeadlessConfig {
        rig: Arc::new(rig),
        assets: builtin_assets(),
        settings: SimSettings {
            pedestrians: 0,
            cars: 0,
            ..Default::default()
        },
        seed,
        size,
        fps: 30,
        render: Default::default(),
    };
    HeadlessApp::new(cfg, 16)
}
