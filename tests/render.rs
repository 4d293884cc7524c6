//! Headless render tests on the CPU Vulkan driver: agents land where the projection says, cast
//! shadows away from the sun that darken the photo by its shadow ratio, and hide behind nearer
//! surfaces of the photo.

mod common;

use bevy::prelude::*;
use common::{empty_app, flat_scene, linear, place_pedestrian, render_lock};
use image::{Rgb, RgbaImage};
use streetlife::app::headless::HeadlessApp;
use streetlife::render::backdrop::{BackdropMaterial, FLAG_CONTACT, FLAG_SHADOWS};
use streetlife::scene::geometry::world_to_pixel;
use streetlife::scene::{GroundFrame, Scene};

const AT: Vec2 = Vec2::new(0.0, -8.0);

/// Cast shadows on or off; contact shadows off (they have a test of their own).
fn set_agent_shadows(app: &mut HeadlessApp, on: bool) {
    set_flags(app, FLAG_CONTACT, false);
    set_flags(app, FLAG_SHADOWS, on);
}

fn set_flags(app: &mut HeadlessApp, flags: u32, on: bool) {
    let mut mats = app
        .app
        .world_mut()
        .resource_mut::<Assets<BackdropMaterial>>();
    for (_, m) in mats.iter_mut() {
        m.set_flag(flags, on);
    }
}

/// Render frame 0 of `scene` with one pedestrian at `AT`.
fn render_one(scene: Scene, shadows: bool) -> RgbaImage {
    let mut app = empty_app(scene, 1);
    place_pedestrian(&mut app, AT, 0.0);
    app.warm_up().unwrap();
    set_agent_shadows(&mut app, shadows);
    let frames = app.render_frames(1).unwrap();
    frames.into_iter().next().unwrap().image
}

fn changed(a: &RgbaImage, plate: &image::RgbImage, x: u32, y: u32) -> bool {
    let p = a.get_pixel(x, y);
    let q = plate.get_pixel(x, y);
    (0..3).any(|c| (p[c] as i32 - q[c] as i32).abs() > 3)
}

/// Bounding box (x0, y0, x1, y1) of pixels that differ from the clean plate.
fn changed_box(img: &RgbaImage, plate: &image::RgbImage) -> Option<(u32, u32, u32, u32)> {
    let mut b: Option<(u32, u32, u32, u32)> = None;
    for y in 0..img.height() {
        for x in 0..img.width() {
            if changed(img, plate, x, y) {
                b = Some(match b {
                    None => (x, y, x, y),
                    Some((x0, y0, x1, y1)) => (x0.min(x), y0.min(y), x1.max(x), y1.max(y)),
                });
            }
        }
    }
    b
}

#[test]
fn agent_pixels_shadow_and_occlusion() {
    let _lock = render_lock();
    let scene = flat_scene(320, 240, 150);
    let k = scene.meta.intrinsics;
    let frame = scene.frame();
    let plate = scene.clean_plate.clone();
    let feet = world_to_pixel(&k, &frame, GroundFrame::on_ground(AT)).unwrap();
    let head = world_to_pixel(&k, &frame, GroundFrame::on_ground(AT) + Vec3::Y * 1.72).unwrap();

    // 1. Without agent shadows, what changes is the agent: where the projection puts it.
    let no_shadow = render_one(scene.clone(), false);
    let (x0, y0, x1, y1) = changed_box(&no_shadow, &plate).expect("the agent is visible");
    assert!(
        (y1 as f32 - feet.y).abs() <= 2.5,
        "feet at row {y1}, projected {}",
        feet.y
    );
    assert!(
        (y0 as f32 - head.y).abs() <= 3.0,
        "head at row {y0}, projected {}",
        head.y
    );
    let centre = 0.5 * (x0 + x1) as f32;
    assert!(
        (centre - feet.x).abs() <= 3.0,
        "agent centred at column {centre}, projected {}",
        feet.x
    );
    // Pixels far from the agent are the clean plate, exactly.
    assert_eq!(
        no_shadow.get_pixel(5, 235).0[..3],
        plate.get_pixel(5, 235).0
    );

    // 2. With shadows: the new dark pixels lie on the ground away from the sun and darken it
    //    by the scene's shadow ratio.
    let with_shadow = render_one(scene.clone(), true);
    let sun = frame.dir_to_world(scene.meta.sun.direction);
    let away = -Vec2::new(sun.x, sun.z).normalize();
    let (mut sum, mut n, mut darkest) = (Vec2::ZERO, 0, 1.0f32);
    for y in 0..240 {
        for x in 0..320 {
            if changed(&with_shadow, &plate, x, y) && !changed(&no_shadow, &plate, x, y) {
                let g = streetlife::scene::geometry::pixel_to_ground(
                    &k,
                    &scene.meta.ground_plane,
                    &frame,
                    Vec2::new(x as f32, y as f32),
                )
                .expect("shadow on the ground");
                sum += g;
                n += 1;
                darkest = darkest.min(linear(with_shadow.get_pixel(x, y)[0]) / linear(150));
            }
        }
    }
    assert!(n > 30, "only {n} shadow pixels");
    let dir = (sum / n as f32 - AT).normalize();
    assert!(
        dir.dot(away) > 0.85,
        "shadow points {dir}, away from the sun is {away}"
    );
    let k_ratio = scene.meta.sun.shadow_ratio;
    assert!(
        (darkest - k_ratio).abs() < 0.06,
        "darkest shadow ratio {darkest}, scene k {k_ratio}"
    );

    // 3. A wall in the photo nearer than the agent hides it; one behind it does not.
    let wall = |depth: f32| {
        let mut s = scene.clone();
        for y in 0..240 {
            for x in (feet.x as u32 - 25)..(feet.x as u32 + 25) {
                s.depth.put_pixel(x, y, image::Luma([depth]));
                s.clean_plate.put_pixel(x, y, Rgb([40, 90, 40]));
                s.labels
                    .put_pixel(x, y, image::Luma([streetlife::scene::Label::Building.id()]));
            }
        }
        s
    };
    let near_wall = wall(4.0);
    let hidden = render_one(near_wall.clone(), true);
    // (Its shadow may still fall on the ground beside the wall: the wall's columns must be intact.)
    let wall_cols = (feet.x as u32 - 25)..(feet.x as u32 + 25);
    let leaks = wall_cols
        .clone()
        .flat_map(|x| (0..240).map(move |y| (x, y)))
        .filter(|&(x, y)| changed(&hidden, &near_wall.clean_plate, x, y))
        .count();
    assert_eq!(leaks, 0, "the agent behind a wall 4 m away must be hidden");
    // Outside the wall the scene renders as usual: the shadow beside the wall still shows.
    assert!(changed_box(&hidden, &near_wall.clean_plate).is_some());
    let far_wall = wall(14.0);
    let shown = render_one(far_wall.clone(), false);
    let (_, fy0, _, fy1) =
        changed_box(&shown, &far_wall.clean_plate).expect("visible before a wall 14 m away");
    assert!((fy1 as f32 - feet.y).abs() <= 2.5 && (fy0 as f32 - head.y).abs() <= 3.0);
}

/// The mean linear brightness of the pixels that differ from the plate, and their count.
fn changed_brightness(img: &RgbaImage, plate: &image::RgbImage) -> (f32, usize) {
    let (mut sum, mut n) = (0.0, 0);
    for (x, y, p) in img.enumerate_pixels() {
        if changed(img, plate, x, y) {
            sum += (0..3).map(|c| linear(p[c])).sum::<f32>();
            n += 1;
        }
    }
    (sum / n.max(1) as f32, n)
}

/// The photo with its ground shadowed over 6 x 8 m around [`AT`] (a building's shadow): the
/// shadow mask set and the plate there `grey`.
fn shaded_around_at(lit: &Scene, grey: u8) -> Scene {
    let (k, frame) = (lit.meta.intrinsics, lit.frame());
    let mut shaded = lit.clone();
    for (x, y, p) in shaded.clean_plate.enumerate_pixels_mut() {
        let g = streetlife::scene::geometry::pixel_to_ground(
            &k,
            &lit.meta.ground_plane,
            &frame,
            Vec2::new(x as f32, y as f32),
        );
        if let Some(g) = g
            && (g - AT).abs().cmplt(Vec2::new(3.0, 4.0)).all()
        {
            shaded.shadow.put_pixel(x, y, image::Luma([255]));
            *p = Rgb([grey; 3]);
        }
    }
    shaded
}

#[test]
fn photo_shadows_fall_on_agents_through_the_occluder() {
    let _lock = render_lock();
    // The sun behind the camera's left shoulder, so the agent's side we see faces it.
    let mut lit = flat_scene(320, 240, 150);
    let frame = lit.frame();
    let to_sun = Vec3::new(-0.5, 40f32.to_radians().tan(), 0.866).normalize();
    lit.meta.sun.direction = frame.rotation.transpose() * to_sun;
    // The photo's ground is shadowed over 6 x 8 m around the agent (a building's shadow).
    let shaded = shaded_around_at(&lit, 95);
    let occ = streetlife::scene::occluder::Occluder::from_scene(&shaded, &Default::default());
    assert!(occ.area() > 40.0, "occluder of {} m2", occ.area());

    let (bright, n_lit) = changed_brightness(&render_one(lit.clone(), false), &lit.clean_plate);
    let in_shadow = render_one(shaded.clone(), false);
    let (dark, n_dark) = changed_brightness(&in_shadow, &shaded.clean_plate);
    assert!(
        n_lit > 100 && n_dark > 100,
        "agent pixels {n_lit} / {n_dark}"
    );
    // Lit by the sun and the sky vs by the sky alone: the photo's k, roughly (the agent's
    // sides face the sun at other angles than the ground).
    assert!(
        dark < 0.75 * bright,
        "agent in the photo's shadow {dark}, in the sun {bright}"
    );

    // With agent shadows on, the occluder's own shadow on the ground is the photo's: nothing
    // but the agent changes (no doubled shadow, no seam along the shadow's border: only what
    // the sun's rays through the agent's box reach may darken the photo).
    let shadows_on = render_one(shaded.clone(), true);
    let (x0, y0, x1, y1) = changed_box(&in_shadow, &shaded.clean_plate).unwrap();
    let stray = shadows_on
        .enumerate_pixels()
        .filter(|&(x, y, _)| {
            let near_agent = x + 3 >= x0 && x <= x1 + 3 && y + 3 >= y0 && y <= y1 + 3;
            !near_agent && changed(&shadows_on, &shaded.clean_plate, x, y)
        })
        .count();
    assert_eq!(stray, 0, "ground pixels darkened twice");
}

/// Contact shadows: under a diffuse sky (no cast shadow) the ground at a person's feet is
/// darker than the plate, falling off with distance, and untouched a few metres away.
#[test]
fn contact_shadows_darken_the_ground_at_the_feet_only() {
    let _lock = render_lock();
    let mut scene = flat_scene(320, 240, 150);
    scene.meta.sun.kind = streetlife::scene::LightKind::Diffuse;
    scene.meta.sun.intensity = 0.0;
    scene.meta.sun.ambient = 1.0;
    let k = scene.meta.intrinsics;
    let frame = scene.frame();
    let plate = scene.clean_plate.clone();
    let render = |contact: bool| {
        let mut app = empty_app(scene.clone(), 1);
        place_pedestrian(&mut app, AT, 0.0);
        app.warm_up().unwrap();
        set_flags(&mut app, FLAG_CONTACT, contact);
        app.render_frames(1).unwrap().remove(0).image
    };
    let (on, off) = (render(true), render(false));
    let luma = |img: &RgbaImage, p: Vec2| {
        let px = img.get_pixel(p.x.round() as u32, p.y.round() as u32);
        linear(px[1])
    };
    let ground = |dx: f32, dz: f32| {
        world_to_pixel(&k, &frame, GroundFrame::on_ground(AT + Vec2::new(dx, dz))).unwrap()
    };
    let plate_luma = linear(plate.get_pixel(0, 239)[1]);
    // Beside the feet (the body hides what is right under them), then further out.
    let near = ground(0.3, 0.0);
    let mid = ground(0.55, 0.0);
    let far = ground(3.0, 0.0);
    assert!(
        (luma(&off, near) - plate_luma).abs() < 0.01,
        "off: the plate"
    );
    let (n, m, f) = (luma(&on, near), luma(&on, mid), luma(&on, far));
    assert!(n < 0.85 * plate_luma, "beside the feet {n} vs {plate_luma}");
    assert!(m > n && m < plate_luma, "falls off: {n} {m}");
    assert!((f - plate_luma).abs() < 0.005, "3 m away untouched: {f}");
}

/// How far above the ground the test slab lies, metres.
const SLAB_LIFT: f32 = 0.03;

/// One frame of `scene` with a level 1.6 m slab of `material` at [`AT`], agents' shadows off.
fn render_with_slab(scene: &Scene, material: StandardMaterial) -> RgbaImage {
    let mut app = empty_app(scene.clone(), 1);
    {
        let world = app.app.world_mut();
        let mesh = world
            .resource_mut::<Assets<Mesh>>()
            .add(Plane3d::default().mesh().size(1.6, 1.6));
        let material = world
            .resource_mut::<Assets<StandardMaterial>>()
            .add(material);
        world.spawn((
            Mesh3d(mesh),
            MeshMaterial3d(material),
            Transform::from_xyz(AT.x, SLAB_LIFT, AT.y),
        ));
    }
    app.warm_up().unwrap();
    set_agent_shadows(&mut app, false);
    app.render_frames(1).unwrap().remove(0).image
}

/// The mean colour of the 5 x 5 pixels about `p`.
fn mean_rgb(img: &RgbaImage, p: Vec2) -> [f32; 3] {
    let mut mean = [0.0f32; 3];
    for dy in -2..=2 {
        for dx in -2..=2 {
            let q = img.get_pixel((p.x as i32 + dx) as u32, (p.y as i32 + dy) as u32);
            for (m, c) in mean.iter_mut().zip(q.0) {
                *m += c as f32 / 25.0;
            }
        }
    }
    mean
}

/// The photo's light on a neutral grey surface: a level grey slab with the ground's own albedo
/// (the photo's lit ground over its irradiance, I cos + A) renders as bright as the lit ground
/// around it, and inside the photo's own shadow (the occluder's) as dark as the shadowed ground,
/// so exposure, sun and sky agree with the photo.
#[test]
fn a_grey_slab_is_as_bright_as_the_ground_in_sun_and_in_shadow() {
    let _lock = render_lock();
    let lit = flat_scene(320, 240, 150);
    let sun = lit.meta.sun;
    let frame = lit.frame();
    let cos = frame.dir_to_world(sun.direction).normalize().y;
    let albedo = linear(150) / (sun.intensity * cos + sun.ambient);
    // The same photo with a building's shadow over 6 x 8 m around the slab, as dark as the
    // sky alone lights it (the photo's k).
    let k_ratio = sun.ambient / (sun.ambient + sun.intensity * cos);
    let shadowed_srgb = {
        let l = linear(150) * k_ratio;
        let s = if l <= 0.0031308 {
            12.92 * l
        } else {
            1.055 * l.powf(1.0 / 2.4) - 0.055
        };
        (s * 255.0).round() as u8
    };
    let shaded = shaded_around_at(&lit, shadowed_srgb);
    let k = lit.meta.intrinsics;
    let slab_pixel = |scene: &Scene| -> (f32, f32) {
        let img = render_with_slab(
            scene,
            StandardMaterial {
                base_color: Color::linear_rgb(albedo, albedo, albedo),
                perceptual_roughness: 1.0,
                reflectance: 0.0,
                ..default()
            },
        );
        let centre = world_to_pixel(&k, &frame, Vec3::new(AT.x, SLAB_LIFT, AT.y)).unwrap();
        let beside = world_to_pixel(&k, &frame, Vec3::new(AT.x + 1.6, 0.0, AT.y)).unwrap();
        let grey = |p: Vec2| mean_rgb(&img, p).iter().sum::<f32>() / 3.0;
        (grey(centre), grey(beside))
    };
    let (in_sun, ground) = slab_pixel(&lit);
    eprintln!("in the sun: slab {in_sun:.1}, ground {ground:.1} (photo 150)");
    assert!(
        (in_sun - 150.0).abs() <= 8.0,
        "a grey slab of the ground's albedo in the sun renders {in_sun:.1}, the lit ground is 150"
    );
    let (in_shadow, ground) = slab_pixel(&shaded);
    eprintln!("in the shadow: slab {in_shadow:.1}, ground {ground:.1} (photo {shadowed_srgb})");
    assert!(
        (in_shadow - shadowed_srgb as f32).abs() <= 8.0,
        "in the photo's shadow it renders {in_shadow:.1}, the shadowed ground is {shadowed_srgb}"
    );
}

/// A perfect mirror.
fn mirror() -> StandardMaterial {
    StandardMaterial {
        base_color: Color::WHITE,
        metallic: 1.0,
        perceptual_roughness: 0.0,
        ..default()
    }
}

/// Glossy agents reflect the photo: a level mirror on the ground 8 m ahead reflects the view
/// 11 degrees above the horizon, which the photo shows as sky; it renders the sky's colour,
/// not the uniform grey of the ambient light.
#[test]
fn a_mirror_on_the_ground_shows_the_photos_sky() {
    let _lock = render_lock();
    let mut scene = flat_scene(320, 240, 150);
    let sky = [110u8, 150, 215];
    for (x, y, p) in scene.clean_plate.enumerate_pixels_mut() {
        if scene.depth.get_pixel(x, y)[0] <= 0.0 {
            *p = Rgb(sky);
        }
    }
    let (frame, k) = (scene.frame(), scene.meta.intrinsics);
    let img = render_with_slab(&scene, mirror());
    let p = world_to_pixel(&k, &frame, Vec3::new(AT.x, SLAB_LIFT, AT.y)).unwrap();
    let mean = mean_rgb(&img, p);
    eprintln!("mirror {mean:?}, sky {sky:?}");
    for c in 0..3 {
        assert!(
            (mean[c] - sky[c] as f32).abs() <= 14.0,
            "the mirror renders {mean:?}, the photo's sky is {sky:?}"
        );
    }
}

/// The reflections keep the photo's directions: with the sky red left of the view's centre and
/// blue right of it, a level mirror's left half (which reflects the view a few degrees left of
/// straight ahead) renders red and its right half blue.
#[test]
fn a_mirror_reflects_the_left_of_the_photo_on_its_left() {
    let _lock = render_lock();
    let mut scene = flat_scene(320, 240, 150);
    let (red, blue) = ([200u8, 60, 50], [50, 80, 210]);
    let cx = scene.meta.intrinsics.cx;
    for (x, y, p) in scene.clean_plate.enumerate_pixels_mut() {
        if scene.depth.get_pixel(x, y)[0] <= 0.0 {
            *p = Rgb(if (x as f32) < cx { red } else { blue });
        }
    }
    let (frame, k) = (scene.frame(), scene.meta.intrinsics);
    let img = render_with_slab(&scene, mirror());
    let at = |dx: f32| world_to_pixel(&k, &frame, Vec3::new(AT.x + dx, SLAB_LIFT, AT.y)).unwrap();
    let (left, right) = (mean_rgb(&img, at(-0.5)), mean_rgb(&img, at(0.5)));
    eprintln!("mirror left {left:?}, right {right:?}");
    for (seen, sky) in [(left, red), (right, blue)] {
        for c in 0..3 {
            assert!(
                (seen[c] - sky[c] as f32).abs() <= 20.0,
                "the mirror's halves render {left:?} and {right:?}, the sky is {red:?} | {blue:?}"
            );
        }
    }
}

/// The backdrop is shaded in full only on the screen tiles the agents' shadows can reach: with a
/// low sun from behind, a person behind the camera casting a long shadow forward, and a wall
/// catching the shadow of a person in front, the frame is the one the full shader gives
/// everywhere, while the tiles cover well under the whole screen.
#[test]
fn the_backdrop_is_shaded_in_full_wherever_an_agent_can_reach() {
    let _lock = render_lock();
    let (w, h) = (320, 240);
    let mut scene = flat_scene(w, h, 150);
    let frame = scene.frame();
    let el = 14f32.to_radians();
    let to_sun = Vec3::new(-0.3, 0.0, 0.95).normalize() * el.cos() + Vec3::Y * el.sin();
    scene.meta.sun.direction = frame.rotation.transpose() * to_sun;
    // A wall along the street's right, 2.5 m from the camera, 6 m high.
    let k = scene.meta.intrinsics;
    let eye = Vec3::Y * frame.height;
    let mut wall = vec![];
    for y in 0..h {
        for x in 0..w {
            let ray = Vec3::new((x as f32 - k.cx) / k.fx, (y as f32 - k.cy) / k.fy, 1.0);
            let dir = frame.dir_to_world(ray);
            if dir.x <= 0.0 {
                continue;
            }
            let t = 2.5 / dir.x;
            let ground = scene.depth.get_pixel(x, y)[0];
            if (eye + dir * t).y < 6.0 && (ground == 0.0 || t < ground) {
                scene.depth.put_pixel(x, y, image::Luma([t]));
                scene.labels.put_pixel(
                    x,
                    y,
                    image::Luma([streetlife::scene::Label::Building.id()]),
                );
                wall.push((x, y));
            }
        }
    }
    let render = |tiles: bool| {
        let mut app = empty_app(scene.clone(), 1);
        app.app
            .world_mut()
            .resource_mut::<streetlife::render::plugin::RenderOptions>()
            .agent_tiles = tiles;
        place_pedestrian(&mut app, Vec2::new(0.0, 1.0), 0.0);
        place_pedestrian(&mut app, Vec2::new(1.5, -8.0), 0.0);
        app.warm_up().unwrap();
        let img = app.render_frames(1).unwrap().remove(0).image;
        let world = app.app.world_mut();
        let coverage = world
            .query::<&streetlife::render::tiles::AgentTiles>()
            .iter(world)
            .map(|t| t.mask.coverage())
            .fold(0.0, f32::max);
        (img, coverage)
    };
    let (tiled, coverage) = render(true);
    let (full, everywhere) = render(false);
    assert!(everywhere > 0.99, "tiles off covers {everywhere}");
    assert!(coverage < 0.6, "the tiles cover {coverage} of the screen");
    let off = tiled
        .pixels()
        .zip(full.pixels())
        .filter(|(a, b)| (0..3).any(|c| a[c].abs_diff(b[c]) > 1))
        .count();
    assert_eq!(off, 0, "pixels that differ from the full shader's frame");
    // The shadows are there: the one cast forward from behind the camera, on the ground ...
    let away = -Vec3::new(to_sun.x, 0.0, to_sun.z).normalize();
    let tip = Vec3::new(0.0, 0.0, 1.0) + away * (0.8 * 1.72 / el.tan());
    let p = world_to_pixel(&k, &frame, tip).expect("the shadow's tip is in view");
    let (x, y) = (p.x.round() as u32, p.y.round() as u32);
    assert!(
        (full.get_pixel(x, y)[1] as i32) < 150 - 20,
        "no shadow at the tip {p}: {:?}",
        full.get_pixel(x, y)
    );
    // ... and the front person's on the wall.
    let on_wall = wall
        .iter()
        .filter(|&&(x, y)| changed(&full, &scene.clean_plate, x, y))
        .count();
    assert!(on_wall > 20, "{on_wall} wall pixels in a shadow");
}

/// The agents' edge anti-aliasing: a person's silhouette against the photo is smoothed (less
/// step between neighbouring pixels along it), their inside keeps its colours, and the photo
/// away from them is untouched to the last bit.
#[test]
fn edge_anti_aliasing_smooths_the_silhouette_and_leaves_the_photo_alone() {
    use streetlife::render::plugin::{AntiAliasing, RenderOptions};
    let _lock = render_lock();
    let scene = flat_scene(320, 240, 150);
    let render = |aa: AntiAliasing| {
        let mut app = empty_app(scene.clone(), 1);
        app.app.world_mut().resource_mut::<RenderOptions>().aa = aa;
        place_pedestrian(&mut app, Vec2::new(0.0, -6.0), 0.6);
        app.warm_up().unwrap();
        set_agent_shadows(&mut app, false);
        let world = app.app.world_mut();
        let edges = world
            .query::<&streetlife::render::edge_aa::AgentEdges>()
            .iter(world)
            .count();
        assert_eq!(edges, usize::from(aa == AntiAliasing::Edges));
        app.render_frames(1).unwrap().remove(0).image
    };
    let off = render(AntiAliasing::Off);
    let smooth = render(AntiAliasing::Edges);
    let plate = &scene.clean_plate;
    let (w, h) = off.dimensions();
    let agent = |x: i32, y: i32| {
        x >= 0 && y >= 0 && x < w as i32 && y < h as i32 && changed(&off, plate, x as u32, y as u32)
    };
    let near_agent =
        |x: i32, y: i32, r: i32| (-r..=r).any(|dy| (-r..=r).any(|dx| agent(x + dx, y + dy)));
    let (mut photo_off, mut inside, mut inside_diff) = (0, 0, 0.0);
    let (mut step_off, mut step_smooth) = (0.0, 0.0);
    let luma = |img: &RgbaImage, x: u32, y: u32| {
        let p = img.get_pixel(x, y);
        (p[0] as f32 + p[1] as f32 + p[2] as f32) / 3.0
    };
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            let (xi, yi) = (x as i32, y as i32);
            if !near_agent(xi, yi, 2) {
                photo_off += usize::from(off.get_pixel(x, y) != smooth.get_pixel(x, y));
            } else if agent(xi, yi) != agent(xi + 1, yi) {
                // Across the silhouette: the step to the right-hand neighbour.
                step_off += (luma(&off, x, y) - luma(&off, x + 1, y)).abs();
                step_smooth += (luma(&smooth, x, y) - luma(&smooth, x + 1, y)).abs();
            }
            let deep = (-2..=2).all(|dy| (-2..=2).all(|dx| agent(xi + dx, yi + dy)));
            if deep {
                inside += 1;
                inside_diff += (luma(&off, x, y) - luma(&smooth, x, y)).abs();
            }
        }
    }
    eprintln!(
        "silhouette steps {step_off:.0} -> {step_smooth:.0}; inside {inside} px, mean change \
         {:.2}",
        inside_diff / inside.max(1) as f32
    );
    assert_eq!(photo_off, 0, "photo pixels changed away from the agent");
    assert!(inside > 100, "the person covers {inside} pixels");
    assert!(
        step_smooth < 0.85 * step_off,
        "silhouette steps {step_off} -> {step_smooth}"
    );
    assert!(inside_diff / (inside as f32) < 6.0);
}

#[test]
fn agents_of_one_model_and_colours_share_their_materials() {
    use bevy::gltf::GltfMaterialName;
    use streetlife::render::agents::ModelOf;
    use streetlife::simulate::Look;
    let _guard = render_lock();
    let mut app = empty_app(flat_scene(160, 120, 128), 1);
    for i in 0..4 {
        place_pedestrian(&mut app, AT + Vec2::new(i as f32 - 1.5, 0.0), 0.0);
    }
    // The last one wears another shirt.
    let green = Color::srgb(0.1, 0.6, 0.2);
    {
        let world = app.app.world_mut();
        let mut looks = world.query::<&mut Look>();
        let mut last = looks.iter_mut(world).last().unwrap();
        last.tint[0] = green;
    }
    app.warm_up().unwrap();
    let world = app.app.world_mut();
    // Each agent's shirt: its material handle and colour, found up the model's hierarchy.
    let mut shirts = Vec::new();
    let mut q = world.query::<(Entity, &MeshMaterial3d<StandardMaterial>, &GltfMaterialName)>();
    let parts: Vec<_> = q
        .iter(world)
        .filter(|(_, _, n)| n.0 == "shirt")
        .map(|(e, m, _)| (e, m.0.clone()))
        .collect();
    for (e, handle) in parts {
        let mut at = e;
        let agent = loop {
            if let Some(m) = world.get::<ModelOf>(at) {
                break m.0;
            }
            at = world
                .get::<ChildOf>(at)
                .expect("a shirt under an agent")
                .parent();
        };
        let tint = world.get::<Look>(agent).unwrap().tint[0];
        let colour = world
            .resource::<Assets<StandardMaterial>>()
            .get(&handle)
            .unwrap()
            .base_color;
        assert_eq!(colour, tint, "the shirt has the agent's colour");
        shirts.push((tint, handle));
    }
    // The model has a near and a far level, each with a shirt.
    assert_eq!(shirts.len(), 8, "two levels of four people's shirts");
    let handles = |c: Color| {
        let mut h: Vec<_> = shirts
            .iter()
            .filter(|s| s.0 == c)
            .map(|s| s.1.id())
            .collect();
        h.sort();
        h.dedup();
        h
    };
    let red = Color::srgb(0.8, 0.1, 0.1);
    // Both levels of detail use the model's one shirt material.
    assert_eq!(handles(red).len(), 1, "three alike share one shirt");
    assert_eq!(handles(green).len(), 1);
    assert!(handles(red).iter().all(|h| !handles(green).contains(h)));
}

/// On a depth map in steps (a depth model's coarse output, scaled up) shown larger than the
/// photo, the contact shadow is one smooth patch, not stripes of shadow and none (a test of
/// the surface's normal from the depth's derivatives turned at each step).
#[test]
fn contact_shadows_are_smooth_on_a_stepped_depth_map() {
    let _lock = render_lock();
    let mut scene = flat_scene(400, 300, 150);
    // Each run of four rows takes its first row's depth.
    let depth = scene.depth.clone();
    for (x, y, d) in scene.depth.enumerate_pixels_mut() {
        *d = *depth.get_pixel(x, y - y % 4);
    }
    scene.meta.sun.kind = streetlife::scene::LightKind::Diffuse;
    scene.meta.sun.intensity = 0.0;
    scene.meta.sun.ambient = 1.0;
    let (k, frame) = (scene.meta.intrinsics, scene.frame());
    let scale = 1.44;
    let size = UVec2::new(576, 432);
    let mut app = common::empty_rig_app(scene.clone().into(), size, 1);
    place_pedestrian(&mut app, AT, 0.0);
    app.warm_up().unwrap();
    set_flags(&mut app, FLAG_CONTACT, true);
    let img = app.render_frames(1).unwrap().remove(0).image;
    let plate = linear(150);
    // Down the image beside the feet, from 0.6 m behind them to 0.6 m in front: how much
    // darker than the plate each output row is.
    let at = |dz: f32| {
        world_to_pixel(&k, &frame, GroundFrame::on_ground(AT + Vec2::new(0.35, dz))).unwrap()
            * scale
    };
    let (top, bottom) = (at(-0.6), at(0.6));
    let x = (0.5 * (top.x + bottom.x)).round() as u32;
    let dark: Vec<f32> = (top.y.round() as u32..=bottom.y.round() as u32)
        .map(|y| plate - linear(img.get_pixel(x, y)[1]))
        .collect();
    assert!(dark.len() >= 6, "{} rows", dark.len());
    let most = dark.iter().copied().fold(0.0, f32::max);
    assert!(most > 0.05, "a contact shadow beside the feet: {dark:?}");
    // No row between two shadowed ones goes back to (nearly) the plate.
    for w in dark.windows(3) {
        assert!(
            w[0].min(w[2]) < 0.01 || w[1] > 0.3 * w[0].min(w[2]),
            "a stripe without shadow: {dark:?}"
        );
    }
}

/// A person's two levels of detail switch where they show `LOD1_MAX_PIXELS` tall in this
/// output: the switch follows the camera's focal length in output pixels, not a fixed distance.
#[test]
fn the_far_level_of_detail_switches_by_the_outputs_focal_length() {
    use bevy::camera::visibility::VisibilityRange;
    use bevy::gltf::GltfMeshName;
    use streetlife::agents::people::{LOD1_SUFFIX, lod1_distance};
    use streetlife::render::plugin::PhotoCamera;
    use streetlife::render::projection::PhotoProjection;
    let _guard = render_lock();
    let mut app = empty_app(flat_scene(160, 120, 128), 1);
    place_pedestrian(&mut app, AT, 0.0);
    app.warm_up().unwrap();
    let world = app.app.world_mut();
    let mut cameras = world.query_filtered::<&Projection, With<PhotoCamera>>();
    let fy = cameras
        .iter(world)
        .find_map(PhotoProjection::of)
        .map(|p| p.output_intrinsics().fy)
        .expect("a photo camera");
    let switch = lod1_distance(fy);
    assert!(switch > 0.0 && switch < 5.0, "{switch} m for fy {fy}");
    let mut meshes = world.query::<(&GltfMeshName, &VisibilityRange)>();
    let (mut near, mut far) = (0, 0);
    for (name, range) in meshes.iter(world) {
        if name.0.ends_with(LOD1_SUFFIX) {
            far += 1;
            assert_eq!(range.start_margin, switch..switch, "{}", name.0);
        } else {
            near += 1;
            assert_eq!(range.end_margin, switch..switch, "{}", name.0);
        }
    }
    assert!(
        near > 0 && far > 0,
        "near {near}, far {far} meshes with a range"
    );
}
