//! 360-degree rendering on the CPU Vulkan driver: a panorama's six faces render one world and
//! stitch into an equirectangular frame where each agent appears in the direction it stands,
//! whole across the faces' seams.

mod common;

use bevy::prelude::*;
use common::{empty_rig_app, flat_panorama, place_pedestrian, render_lock};
use image::RgbaImage;
use streetlife::reconstruct::panorama::direction_pixel;
use streetlife::render::backdrop::{BackdropMaterial, FLAG_CONTACT, FLAG_SHADOWS};
use streetlife::scene::GroundFrame;

fn changed(img: &RgbaImage, grey: u8, x: u32, y: u32) -> bool {
    let p = img.get_pixel(x, y);
    (0..3).any(|c| (p[c] as i32 - grey as i32).abs() > 3)
}

#[test]
fn agents_appear_all_around_where_their_directions_say() {
    let _lock = render_lock();
    let grey = 140;
    let rig = flat_panorama(256, grey);
    let front = rig.primary().frame();
    let (w, h) = (1024u32, 512u32);
    // Ahead, to the right, behind (across the frame's left and right edges), and on the seam
    // between the front and right faces.
    let spots = [
        Vec2::new(0.0, -5.0),
        Vec2::new(5.0, 0.5),
        Vec2::new(-0.2, 5.0),
        Vec2::new(3.6, -3.6),
    ];
    let mut app = empty_rig_app(rig, UVec2::new(w, h), 1);
    for &s in &spots {
        // Facing the camera, so that every agent shows the same outline.
        place_pedestrian(&mut app, s, (-s.x).atan2(-s.y));
    }
    app.warm_up().unwrap();
    for (_, m) in app
        .app
        .world_mut()
        .resource_mut::<Assets<BackdropMaterial>>()
        .iter_mut()
    {
        m.set_flag(FLAG_SHADOWS | FLAG_CONTACT, false);
    }
    let img = app.render_frames(1).unwrap().remove(0).image;
    assert_eq!(img.dimensions(), (w, h));
    // Far from every agent the frame is the ground's grey and the sky's (the same grey here).
    assert!(!changed(&img, grey, 10, 500) && !changed(&img, grey, 700, 40));

    for s in spots {
        let feet = GroundFrame::on_ground(s);
        let pixel = |p: Vec3| direction_pixel(front.to_camera(p), w, h);
        let (f, top) = (pixel(feet), pixel(feet + Vec3::Y * 1.72));
        // The agent's pixels: changed ones in a window around where it should be (columns as
        // offsets from there, wrapping around the frame's left and right edges).
        let x_mid = f.x.round() as i32;
        let mut cols = std::collections::BTreeSet::new();
        let (mut y0, mut y1) = (u32::MAX, 0);
        for y in 0..h {
            for dx in -30..30 {
                let x = (x_mid + dx).rem_euclid(w as i32) as u32;
                if changed(&img, grey, x, y) {
                    cols.insert(dx);
                    y0 = y0.min(y);
                    y1 = y1.max(y);
                }
            }
        }
        assert!(
            cols.len() >= 6,
            "{s}: {} agent columns near column {}",
            cols.len(),
            f.x
        );
        let (c0, c1) = (*cols.first().unwrap(), *cols.last().unwrap());
        let centre = x_mid as f32 + 0.5 * (c0 + c1) as f32;
        assert!(
            (centre - f.x).abs() <= 3.0,
            "{s}: centred at {centre}, direction says {}",
            f.x
        );
        assert!(
            (y1 as f32 - f.y).abs() <= 3.0,
            "{s}: feet at row {y1}, direction says {}",
            f.y
        );
        assert!(
            (y0 as f32 - top.y).abs() <= 3.0,
            "{s}: head at row {y0}, direction says {}",
            top.y
        );
        // Whole: no column inside the agent missing (a seam would cut it).
        assert_eq!(cols.len() as i32, c1 - c0 + 1, "{s}: columns {cols:?}");
    }
}
