//! `reconstruct --debug`: overlays a person can check at a glance, written beside the scene.
//!
//! - `horizon.png`: the photo, its line segments (grey), those meeting at the vanishing point
//!   used (green: vertical, orange: the street's), the horizon (red) and the detector's people
//!   (cyan) and vehicles (magenta).
//! - `labels.png`: the label map over the photo.
//! - `shadows.png`: the photo's ground shadows (blue).
//! - `depth.png`: metric depth, near bright, far dark, none black.
//! - `lanes.png`: the lanes (yellow, an arrowhead every 5 m in the driving direction) and
//!   crosswalks (white outlines) drawn on the photo.
//! - `occluder.png`: the photo's ground shadows (blue) and the shadow occluder sheet above them
//!   (orange outlines, at its height), with `occluder.obj`, its mesh in the ground frame.
//! - `bev.png`: the BEV grid (walkable magenta, drivable purple, crosswalk white, obstacle
//!   yellow), lanes (yellow), the occluder seen from above (orange) and the
//!   origins/destinations of pedestrians (cyan).

use std::path::Path;

use anyhow::Context;
use glam::Vec2;
use image::{Rgb, RgbImage};

use super::Diagnostics;
use super::vanishing::UpSource;
use crate::scene::bev::{
    BevConfig, BevGrid, CROSSWALK, DRIVABLE, OBSTACLE, VISIBLE, WALKABLE, to_sim,
};
use crate::scene::occluder::{Occluder, OccluderParams};
use crate::scene::{Label, Scene};

/// Write the overlays into `dir` (created if needed).
pub fn write_overlays(scene: &Scene, diag: &Diagnostics, dir: &Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let save = |name: &str, img: &RgbImage| {
        let path = dir.join(name);
        img.save(&path)
            .with_context(|| format!("cannot write {}", path.display()))
    };
    save("horizon.png", &horizon(scene, diag))?;
    save("labels.png", &labels(scene))?;
    save("shadows.png", &shadows(scene))?;
    save("depth.png", &depth(scene))?;
    let occluder = Occluder::from_scene(scene, &OccluderParams::default());
    save("lanes.png", &lanes(scene))?;
    save("occluder.png", &occluder_overlay(scene, &occluder))?;
    let obj = dir.join("occluder.obj");
    std::fs::write(&obj, occluder.to_obj())
        .with_context(|| format!("cannot write {}", obj.display()))?;
    save("bev.png", &bev(scene, &occluder))?;
    Ok(())
}

fn dimmed(scene: &Scene, keep: f32) -> RgbImage {
    let mut img = scene.clean_plate.clone();
    for p in img.pixels_mut() {
        p.0 = p.0.map(|c| (c as f32 * keep) as u8);
    }
    img
}

/// A line `width` pixels wide, clipped to the image.
fn line(img: &mut RgbImage, a: Vec2, b: Vec2, colour: [u8; 3], width: i32) {
    let n = (a.distance(b).ceil() as usize).max(1);
    for i in 0..=n {
        let p = a.lerp(b, i as f32 / n as f32);
        for dy in -(width / 2)..=(width - 1) / 2 {
            for dx in -(width / 2)..=(width - 1) / 2 {
                let (x, y) = (
                    p.x.round() as i64 + dx as i64,
                    p.y.round() as i64 + dy as i64,
                );
                if x >= 0 && y >= 0 && x < img.width() as i64 && y < img.height() as i64 {
                    img.put_pixel(x as u32, y as u32, Rgb(colour));
                }
            }
        }
    }
}

fn horizon(scene: &Scene, diag: &Diagnostics) -> RgbImage {
    let mut img = dimmed(scene, 0.6);
    let thick = (img.width().max(img.height()) / 500).max(2) as i32;
    for s in &diag.segments {
        line(&mut img, s.a, s.b, [170, 170, 170], 1);
    }
    if let Some(up) = &diag.camera_up {
        let (inliers, colour): (&[usize], _) = match &up.source {
            UpSource::Vertical(vp) => (&vp.inliers, [40, 230, 60]),
            UpSource::Horizon(vp) => (&vp.inliers, [255, 150, 0]),
            UpSource::Accelerometer { .. } => (&[], [0, 0, 0]),
        };
        for &i in inliers {
            let s = diag.segments[i];
            line(&mut img, s.a, s.b, colour, thick);
        }
    }
    // Detected people (cyan) and vehicles (magenta).
    for d in &diag.detections {
        let colour = if d.class.is_vehicle() {
            [255, 60, 220]
        } else {
            [0, 230, 255]
        };
        let (a, b) = (d.min, d.max);
        let (c, e) = (Vec2::new(b.x, a.y), Vec2::new(a.x, b.y));
        for (p, q) in [(a, c), (c, b), (b, e), (e, a)] {
            line(&mut img, p, q, colour, thick);
        }
    }
    let k = scene.meta.intrinsics;
    let plane = scene.meta.ground_plane;
    let w = img.width() as f32;
    if let (Some(y0), Some(y1)) = (plane.horizon_row(&k, 0.0), plane.horizon_row(&k, w - 1.0)) {
        line(
            &mut img,
            Vec2::new(0.0, y0),
            Vec2::new(w - 1.0, y1),
            [255, 40, 40],
            thick,
        );
    }
    img
}

fn labels(scene: &Scene) -> RgbImage {
    let mut img = dimmed(scene, 0.5);
    for (p, l) in img.pixels_mut().zip(scene.labels.pixels()) {
        if let Some(label) = Label::from_id(l[0]).filter(|&l| l != Label::Unknown) {
            let c = label.debug_colour();
            p.0 = [0, 1, 2].map(|i| (p.0[i] as u16 / 2 + c[i] as u16 / 2) as u8);
        }
    }
    img
}

fn shadows(scene: &Scene) -> RgbImage {
    let mut img = scene.clean_plate.clone();
    for (p, m) in img.pixels_mut().zip(scene.shadow.pixels()) {
        if m[0] > 0 {
            p.0 = [p.0[0] / 3, p.0[1] / 3, 160 + p.0[2] / 3];
        }
    }
    img
}

fn depth(scene: &Scene) -> RgbImage {
    RgbImage::from_fn(scene.width(), scene.height(), |x, y| {
        let d = scene.depth.get_pixel(x, y)[0];
        if d <= 0.0 {
            return Rgb([0, 0, 0]);
        }
        // Bright near, dark far, on a log scale from 1 m to 150 m.
        let t = 1.0 - ((d.max(1.0)).ln() / 150f32.ln()).min(1.0);
        Rgb([
            (255.0 * t) as u8,
            (200.0 * t) as u8,
            (80.0 + 120.0 * t) as u8,
        ])
    })
}

/// A 3D polyline (camera coordinates) drawn on the photo, in 0.25 m steps so that pieces
/// behind the camera drop out.
fn polyline_3d(img: &mut RgbImage, scene: &Scene, points: &[glam::Vec3], colour: [u8; 3]) {
    let k = scene.meta.intrinsics;
    let thick = (img.width().max(img.height()) / 400).max(2) as i32;
    for w in points.windows(2) {
        let n = ((w[1] - w[0]).length() / 0.25).ceil().max(1.0) as usize;
        for i in 0..n {
            let a = w[0].lerp(w[1], i as f32 / n as f32);
            let b = w[0].lerp(w[1], (i + 1) as f32 / n as f32);
            if a.z > 0.3
                && b.z > 0.3
                && let (Some(pa), Some(pb)) = (k.project(a), k.project(b))
            {
                line(img, pa, pb, colour, thick);
            }
        }
    }
}

fn lanes(scene: &Scene) -> RgbImage {
    let mut img = dimmed(scene, 0.6);
    let up = scene.meta.ground_plane.up();
    for lane in &scene.meta.lanes {
        polyline_3d(&mut img, scene, &lane.points, [255, 220, 0]);
        // Arrowheads every 5 m along the lane, pointing the way it is driven.
        let mut walked = 0.0;
        for w in lane.points.windows(2) {
            let (a, b) = (w[0], w[1]);
            let len = a.distance(b);
            let mut t = (5.0 - walked % 5.0) % 5.0;
            while t < len {
                let tip = a.lerp(b, t / len);
                let back = (a - b).normalize() * 0.8;
                let side = up.cross(back).normalize() * 0.5;
                polyline_3d(
                    &mut img,
                    scene,
                    &[tip + back + side, tip, tip + back - side],
                    [255, 220, 0],
                );
                t += 5.0;
            }
            walked += len;
        }
    }
    for c in &scene.meta.crosswalks {
        let mut ring = c.polygon.clone();
        ring.extend(c.polygon.first().copied());
        polyline_3d(&mut img, scene, &ring, [255, 255, 255]);
    }
    img
}

fn occluder_overlay(scene: &Scene, occluder: &Occluder) -> RgbImage {
    let mut img = shadows(scene);
    let frame = scene.frame();
    let h = occluder.height;
    for r in &occluder.rects {
        let corners = [
            glam::Vec3::new(r.min.x, h, r.min.y),
            glam::Vec3::new(r.max.x, h, r.min.y),
            glam::Vec3::new(r.max.x, h, r.max.y),
            glam::Vec3::new(r.min.x, h, r.max.y),
            glam::Vec3::new(r.min.x, h, r.min.y),
        ]
        .map(|p| frame.to_camera(p));
        polyline_3d(&mut img, scene, &corners, [255, 140, 0]);
    }
    img
}

fn bev(scene: &Scene, occluder: &Occluder) -> RgbImage {
    let g = BevGrid::from_scene(scene, BevConfig::default());
    let mut img = RgbImage::from_fn(g.size.x, g.size.y, |x, y| {
        let c = g.cells[(y * g.size.x + x) as usize];
        Rgb(if c & OBSTACLE != 0 {
            [220, 220, 0]
        } else if c & CROSSWALK != 0 {
            [240, 240, 240]
        } else if c & DRIVABLE != 0 {
            [128, 64, 128]
        } else if c & WALKABLE != 0 {
            [244, 35, 232]
        } else if c & VISIBLE != 0 {
            [40, 40, 40]
        } else {
            [10, 10, 10]
        })
    });
    let frame = scene.frame();
    let px = |p: Vec2| (p - g.origin) / g.cell;
    for lane in &scene.meta.lanes {
        for w in lane.points.windows(2) {
            let (a, b) = (px(to_sim(&frame, w[0])), px(to_sim(&frame, w[1])));
            line(&mut img, a, b, [255, 220, 0], 2);
        }
    }
    for r in &occluder.rects {
        let (a, b) = (px(r.min), px(r.max));
        let (c, e) = (Vec2::new(b.x, a.y), Vec2::new(a.x, b.y));
        for (p, q) in [(a, c), (c, b), (b, e), (e, a)] {
            line(&mut img, p, q, [255, 140, 0], 1);
        }
    }
    for &p in &scene.meta.od_pool {
        let c = px(to_sim(&frame, p));
        line(&mut img, c - 2.0, c + 2.0, [0, 230, 255], 3);
    }
    img
}
