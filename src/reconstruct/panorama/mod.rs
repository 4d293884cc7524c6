//! 360-degree panoramas: an equirectangular image split into six 90-degree cube faces, the four
//! side faces reconstructed as scenes with one shared ground plane and sun.
//!
//! Steps:
//! 1. Check the image is 2:1 (an equirectangular panorama spans 360 x 180 degrees).
//! 2. [`cube_face`]: resample each face (front, right, back, left, up, down), square, 90
//!    degrees, a quarter of the panorama's width across.
//! 3. The shared ground: world up from each side face's vanishing points, turned into the
//!    panorama's frame and averaged (else a level camera); the camera height from the people
//!    and cars the detector finds on every side face (one estimate from them all, see
//!    [`height::viewpoint`]), else the option or default.
//! 4. Each side face reconstructed with that plane ([`ReconstructOptions::ground_plane`]);
//!    then one sun for all: the median of the faces' estimates turned into the panorama's frame,
//!    diffuse if most faces see no ground shadow.
//! 5. Written as a panorama folder: `panorama.json` (faces, their axes, the shared plane and
//!    sun), each side face a scene folder (`front/`, `right/`, ...), the up and down faces as
//!    images, and `clean_plate_360.png`, the faces' clean plates stitched back ([`to_equirect`]).
//!
//! The panorama's frame is the front face's camera frame (OpenCV: X right, Y down, Z forward);
//! the front face looks at the panorama's centre column.

pub mod rig;
pub mod sky;

use std::path::Path;

use anyhow::{Context, bail};
use glam::{Mat3, Vec2, Vec3};
use image::{Rgb, RgbImage};
use serde::{Deserialize, Serialize};

use crate::reconstruct::{
    self as reconstruct, ReconstructOptions, camera, hdr, height, photo, plane, segments, sun,
    vanishing,
};
use crate::scene::io::{self, Overwrite};
use crate::scene::{GroundPlane, Intrinsics, LightKind, Scene, Sun};

/// The `format` field of panorama.json.
pub const PANORAMA_FORMAT: &str = "streetlife-panorama";
pub const PANORAMA_VERSION: u32 = 1;

/// How far from exactly 2:1 an equirectangular image may be (width / height).
const ASPECT_TOLERANCE: f32 = 0.01;
/// Smallest face side, pixels: below it there is nothing to reconstruct.
const MIN_FACE: u32 = 64;

/// One cube face: its name and its camera axes in the panorama's frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Face {
    pub name: &'static str,
    /// Image right, image down and forward (the optical axis), panorama frame.
    pub right: Vec3,
    pub down: Vec3,
    pub forward: Vec3,
}

impl Face {
    /// Face camera coordinates to the panorama's frame.
    pub fn rotation(&self) -> Mat3 {
        Mat3::from_cols(self.right, self.down, self.forward)
    }

    /// Whether the face looks at the horizon (reconstructed as a scene).
    pub fn is_side(&self) -> bool {
        self.forward.y == 0.0
    }
}

/// The six faces, side faces first (turning right from the front), then up and down.
pub const FACES: [Face; 6] = [
    Face {
        name: "front",
        right: Vec3::X,
        down: Vec3::Y,
        forward: Vec3::Z,
    },
    Face {
        name: "right",
        right: Vec3::NEG_Z,
        down: Vec3::Y,
        forward: Vec3::X,
    },
    Face {
        name: "back",
        right: Vec3::NEG_X,
        down: Vec3::Y,
        forward: Vec3::NEG_Z,
    },
    Face {
        name: "left",
        right: Vec3::Z,
        down: Vec3::Y,
        forward: Vec3::NEG_X,
    },
    Face {
        name: "up",
        right: Vec3::X,
        down: Vec3::Z,
        forward: Vec3::NEG_Y,
    },
    Face {
        name: "down",
        right: Vec3::X,
        down: Vec3::NEG_Z,
        forward: Vec3::Y,
    },
];

/// Whether an image of this size is an equirectangular panorama (2:1).
pub fn is_equirectangular(w: u32, h: u32) -> bool {
    h > 0 && ((w as f32 / h as f32) - 2.0).abs() <= 2.0 * ASPECT_TOLERANCE
}

/// Direction (panorama frame) of an equirectangular pixel; the centre column looks forward.
pub fn pixel_direction(px: Vec2, w: u32, h: u32) -> Vec3 {
    let lon = ((px.x + 0.5) / w as f32 - 0.5) * std::f32::consts::TAU;
    let lat = (0.5 - (px.y + 0.5) / h as f32) * std::f32::consts::PI;
    Vec3::new(lat.cos() * lon.sin(), -lat.sin(), lat.cos() * lon.cos())
}

/// Equirectangular pixel of a direction (panorama frame).
pub fn direction_pixel(d: Vec3, w: u32, h: u32) -> Vec2 {
    let d = d.normalize();
    let lon = d.x.atan2(d.z);
    let lat = (-d.y).clamp(-1.0, 1.0).asin();
    Vec2::new(
        (lon / std::f32::consts::TAU + 0.5) * w as f32 - 0.5,
        (0.5 - lat / std::f32::consts::PI) * h as f32 - 0.5,
    )
}

/// The intrinsics of a `size` x `size` 90-degree face.
pub fn face_intrinsics(size: u32) -> Intrinsics {
    Intrinsics::centred(size, size, 0.5 * size as f32)
}

/// Bilinear sample of an equirectangular image at pixel coordinates `p`: columns wrap around
/// (longitude), rows clamp.
fn bilinear(img: &RgbImage, p: Vec2) -> Rgb<u8> {
    let (w, h) = (img.width() as i64, img.height() as i64);
    let (x0, y0) = (p.x.floor(), p.y.floor());
    let (fx, fy) = (p.x - x0, p.y - y0);
    let at = |x: i64, y: i64| {
        let x = x.rem_euclid(w) as u32;
        let y = y.clamp(0, h - 1) as u32;
        img.get_pixel(x, y).0.map(|c| c as f32)
    };
    let (x0, y0) = (x0 as i64, y0 as i64);
    let (a, b, c, d) = (
        at(x0, y0),
        at(x0 + 1, y0),
        at(x0, y0 + 1),
        at(x0 + 1, y0 + 1),
    );
    Rgb([0, 1, 2].map(|i| {
        let top = a[i] + (b[i] - a[i]) * fx;
        let bottom = c[i] + (d[i] - c[i]) * fx;
        (top + (bottom - top) * fy).round().clamp(0.0, 255.0) as u8
    }))
}

/// Resample one cube face, `size` pixels square.
pub fn cube_face(pano: &RgbImage, face: &Face, size: u32) -> RgbImage {
    let k = face_intrinsics(size);
    let r = face.rotation();
    let (w, h) = pano.dimensions();
    RgbImage::from_fn(size, size, |x, y| {
        let d = r * k.ray(Vec2::new(x as f32, y as f32));
        bilinear(pano, direction_pixel(d, w, h))
    })
}

/// Stitch six faces (in [`FACES`] order) back into a `w` x `w/2` equirectangular image.
pub fn to_equirect(faces: &[RgbImage; 6], w: u32) -> RgbImage {
    rig::EquirectMap::new(faces[0].width(), w).stitch(faces)
}

/// One face as recorded in panorama.json.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FaceRecord {
    pub name: String,
    /// The face camera's axes in the panorama's frame (its rotation's columns).
    pub right: Vec3,
    pub down: Vec3,
    pub forward: Vec3,
    /// The face image (relative to the panorama folder).
    pub image: String,
    /// Its scene folder, for the side faces.
    pub scene: Option<String>,
}

/// Everything in panorama.json.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PanoramaMeta {
    pub format: String,
    pub version: u32,
    pub source: String,
    pub width: u32,
    pub height: u32,
    pub face_size: u32,
    /// Shared by every face, in the panorama's frame.
    pub ground_plane: GroundPlane,
    pub sun: Sun,
    pub faces: Vec<FaceRecord>,
    /// The faces' clean plates stitched back into an equirectangular image.
    pub clean_plate_360: String,
    pub estimators: std::collections::BTreeMap<String, String>,
}

/// A reconstructed panorama in memory.
pub struct Panorama {
    pub meta: PanoramaMeta,
    /// The six face images, in [`FACES`] order (clean plates for the side faces).
    pub faces: [RgbImage; 6],
    /// The side faces' scenes, in [`FACES`] order.
    pub scenes: Vec<Scene>,
    pub clean_plate_360: RgbImage,
}

/// Reconstruct an equirectangular panorama file.
pub fn reconstruct_panorama(path: &Path, opts: &ReconstructOptions) -> anyhow::Result<Panorama> {
    let p = photo::load(path)?;
    let mut opts = opts.clone();
    if opts.capture.is_none() {
        opts.capture = p.exif.as_ref().and_then(sun::capture_from_exif);
    }
    if opts.exposure_ev100.is_none() {
        opts.exposure_ev100 = p.exif.as_ref().and_then(super::exposure::from_exif);
    }
    reconstruct_equirect(
        p.image,
        p.radiance.as_ref(),
        &opts,
        &path.display().to_string(),
    )
}

/// Reconstruct a decoded equirectangular panorama; with its HDR radiance, the sky gives the sun.
pub fn reconstruct_equirect(
    pano: RgbImage,
    radiance: Option<&hdr::HdrImage>,
    opts: &ReconstructOptions,
    source: &str,
) -> anyhow::Result<Panorama> {
    let (w, h) = pano.dimensions();
    if !is_equirectangular(w, h) {
        bail!(
            "{source} is {w}x{h}, {:.3}:1; an equirectangular panorama is 2:1 (360 x 180 degrees). Give the whole panorama, or leave out --panorama to treat it as a photo",
            w as f32 / h as f32
        );
    }
    if let Some(d) = &opts.depth_map {
        bail!(
            "--depth-map {} cannot be used with --panorama: a depth map belongs to one perspective photo, not to the panorama's cube faces; leave it out",
            d.display()
        );
    }
    let size = (w / 4).min(opts.max_side);
    if size < MIN_FACE {
        bail!(
            "{source} is {w}x{h}: its cube faces would be {size} pixels, too small to reconstruct (at least {} pixels wide)",
            4 * MIN_FACE
        );
    }
    let faces: Vec<RgbImage> = FACES.iter().map(|f| cube_face(&pano, f, size)).collect();
    let k = face_intrinsics(size);
    let sides: Vec<usize> = (0..FACES.len()).filter(|&i| FACES[i].is_side()).collect();

    // World up: the side faces' vanishing points, in the panorama's frame.
    let mut ups = Vec::new();
    for &i in &sides {
        let segs = segments::detect_segments(&faces[i], &segments::SegmentParams::default());
        if let Some(up) = vanishing::camera_up(&k, &segs, &vanishing::VanishingParams::default()) {
            ups.push(FACES[i].rotation() * up.up);
        }
    }
    let (up, up_note) = shared_up(&ups);
    // Camera height: people and cars on every side face.
    let mut objects = Vec::new();
    let mut detector_note = String::new();
    if opts.camera_height.is_none() {
        for &i in &sides {
            let (dets, note) = reconstruct::detect(&faces[i], opts)?;
            detector_note = note;
            let unit = plane::plane_from_up(FACES[i].rotation().transpose() * up, 1.0);
            objects.extend(height::standing(&dets, &k, &unit, (size, size)));
        }
    }
    // One estimate from all the side faces' people and cars; the shared up is kept.
    let (camera_height, height_note) = match (
        opts.camera_height,
        height::viewpoint(&objects, None, 0.0),
    ) {
        (Some(hc), _) => (hc, format!("option --camera-height: {hc} m")),
        (None, Some(e)) => (
            e.height,
            format!(
                "from the side faces' {} people and {} cars and a prior of {} m (Hoiem et al.): {:.2} m",
                e.people,
                e.cars,
                height::PRIOR_HEIGHT,
                e.height
            ),
        ),
        (None, None) => (
            reconstruct::DEFAULT_CAMERA_HEIGHT,
            format!(
                "default {} m ({detector_note})",
                reconstruct::DEFAULT_CAMERA_HEIGHT
            ),
        ),
    };
    let shared = plane::plane_from_up(up, camera_height);

    // Each side face with the shared plane; the sun options turned to each face's view.
    let mut scenes = Vec::new();
    for &i in &sides {
        let r = FACES[i].rotation();
        let mut face_opts = opts.clone();
        face_opts.ground_plane = Some(rotate_plane(&shared, &r.transpose()));
        face_opts.horizon_y = None;
        if let Some(az) = opts.sun_azimuth_deg {
            // Azimuth is measured from each face's view direction.
            let yaw = FACES[i].forward.x.atan2(FACES[i].forward.z).to_degrees();
            face_opts.sun_azimuth_deg = Some(az - yaw);
        }
        if let Some(c) = &opts.capture {
            let yaw = FACES[i].forward.x.atan2(FACES[i].forward.z).to_degrees();
            let mut c = *c;
            c.heading_deg = c.heading_deg.map(|h| h + yaw as f64);
            face_opts.capture = Some(c);
        }
        let focal = camera::Focal {
            f_px: k.fx,
            source: "a 90-degree cube face of the panorama".into(),
        };
        let name = format!("{source} ({} face)", FACES[i].name);
        let scene = reconstruct::reconstruct_image(faces[i].clone(), focal, &face_opts, &name)
            .with_context(|| format!("the panorama's {} face", FACES[i].name))?;
        scenes.push(scene);
    }
    let sky = radiance
        .filter(|_| opts.sun_azimuth_deg.is_none() && opts.sun_elevation_deg.is_none())
        .and_then(|r| sky::sun_from_sky(r, up));
    let (sun, sun_note) = match sky {
        Some(sky) => sky::from_sky(&shared, &sky),
        None => shared_sun(&scenes, &sides, &shared),
    };
    for (scene, &i) in scenes.iter_mut().zip(&sides) {
        let rt = FACES[i].rotation().transpose();
        scene.meta.sun = Sun {
            colour: crate::scene::LightColour::default(),
            direction: (rt * sun.direction).normalize(),
            ..sun
        };
        scene.meta.provenance.estimators.insert(
            "sun".into(),
            format!("shared by the panorama's faces: {sun_note}"),
        );
    }

    let mut face_images: [RgbImage; 6] = std::array::from_fn(|i| faces[i].clone());
    for (scene, &i) in scenes.iter().zip(&sides) {
        face_images[i] = scene.clean_plate.clone();
    }
    let clean_plate_360 = to_equirect(&face_images, w);
    let meta = PanoramaMeta {
        format: PANORAMA_FORMAT.into(),
        version: PANORAMA_VERSION,
        source: source.into(),
        width: w,
        height: h,
        face_size: size,
        ground_plane: shared,
        sun,
        faces: FACES
            .iter()
            .map(|f| FaceRecord {
                name: f.name.into(),
                right: f.right,
                down: f.down,
                forward: f.forward,
                image: format!("faces/{}.png", f.name),
                scene: f.is_side().then(|| f.name.to_string()),
            })
            .collect(),
        clean_plate_360: "clean_plate_360.png".into(),
        estimators: [
            ("up".to_string(), up_note),
            ("camera_height".into(), height_note),
            ("sun".into(), sun_note),
        ]
        .into_iter()
        .collect(),
    };
    Ok(Panorama {
        meta,
        faces: face_images,
        scenes,
        clean_plate_360,
    })
}

/// The plane seen from a rotated camera: `r` maps the old camera frame to the new one.
pub fn rotate_plane(p: &GroundPlane, r: &Mat3) -> GroundPlane {
    let n = *r * p.normal();
    GroundPlane {
        a: n.x,
        b: n.y,
        c: n.z,
    }
}

/// The faces' up directions averaged, else level; a note for the provenance.
fn shared_up(ups: &[Vec3]) -> (Vec3, String) {
    let level = Vec3::NEG_Y;
    // Faces whose up is far from the others' (a facade's lines mistaken for verticals) are
    // left out: only those within 15 degrees of level count, as street panoramas are levelled.
    let good: Vec<Vec3> = ups
        .iter()
        .copied()
        .filter(|u| u.dot(level) > 15f32.to_radians().cos())
        .collect();
    if good.is_empty() {
        return (
            level,
            format!(
                "level (vanishing points on {} side faces, none within 15 degrees of level)",
                ups.len()
            ),
        );
    }
    let up = good.iter().sum::<Vec3>().normalize();
    let tilt = up.dot(level).clamp(-1.0, 1.0).acos().to_degrees();
    (
        up,
        format!(
            "vanishing points of {} side faces, averaged: {tilt:.1} degrees from level",
            good.len()
        ),
    )
}

/// One sun for every face: directional if most side faces say so, its direction the median
/// (per component) of theirs in the panorama's frame, its strength and k their medians.
fn shared_sun(scenes: &[Scene], sides: &[usize], plane: &GroundPlane) -> (Sun, String) {
    let directional: Vec<(Vec3, &Sun)> = scenes
        .iter()
        .zip(sides)
        .filter(|(s, _)| s.meta.sun.kind == LightKind::Directional)
        .map(|(s, &i)| (FACES[i].rotation() * s.meta.sun.direction, &s.meta.sun))
        .collect();
    let pick = |f: &dyn Fn(&Sun) -> f32, v: &[&Sun]| {
        let mut xs: Vec<f32> = v.iter().map(|s| f(s)).collect();
        median(&mut xs).unwrap_or(0.0)
    };
    if directional.len() * 2 <= scenes.len() {
        let all: Vec<&Sun> = scenes.iter().map(|s| &s.meta.sun).collect();
        let Some(diffuse) = scenes
            .iter()
            .map(|s| s.meta.sun)
            .find(|s| s.kind == LightKind::Diffuse)
            .or(scenes.first().map(|s| s.meta.sun))
        else {
            return (
                reconstruct::sun_from_angles(plane, 135.0, 45.0),
                "default".into(),
            );
        };
        return (
            Sun {
                colour: crate::scene::LightColour::default(),
                kind: LightKind::Diffuse,
                direction: plane.up(),
                confidence: pick(&|s| s.confidence, &all),
                ..diffuse
            },
            format!(
                "diffuse: {} of {} side faces see no sharp ground shadows",
                scenes.len() - directional.len(),
                scenes.len()
            ),
        );
    }
    let suns: Vec<&Sun> = directional.iter().map(|d| d.1).collect();
    // Only the best-founded directions count: a face's default (no options, no EXIF) is
    // relative to its own view, so defaults of different faces disagree; the front face's
    // is the panorama's default.
    let best = suns.iter().map(|s| s.confidence).fold(0.0, f32::max);
    let chosen: Vec<Vec3> = if best > 0.0 {
        directional
            .iter()
            .filter(|d| d.1.confidence >= best)
            .map(|d| d.0)
            .collect()
    } else {
        directional.iter().take(1).map(|d| d.0).collect()
    };
    let axis = |c: usize| {
        let mut xs: Vec<f32> = chosen.iter().map(|d| d[c]).collect();
        median(&mut xs).unwrap_or(0.0)
    };
    let direction = Vec3::new(axis(0), axis(1), axis(2)).normalize();
    (
        Sun {
            colour: crate::scene::LightColour::default(),
            direction,
            intensity: pick(&|s| s.intensity, &suns),
            ambient: pick(&|s| s.ambient, &suns),
            kind: LightKind::Directional,
            shadow_ratio: pick(&|s| s.shadow_ratio, &suns),
            confidence: pick(&|s| s.confidence, &suns),
        },
        format!(
            "directional ({} of {} side faces see sharp shadows), direction the median of {} face estimates of confidence {best:.1}",
            directional.len(),
            scenes.len(),
            chosen.len()
        ),
    )
}

fn median(xs: &mut [f32]) -> Option<f32> {
    if xs.is_empty() {
        return None;
    }
    xs.sort_by(f32::total_cmp);
    Some(xs[xs.len() / 2])
}

/// Save a panorama folder atomically: staged beside `dir`, then renamed into place.
pub fn save(pano: &Panorama, dir: &Path, overwrite: Overwrite) -> anyhow::Result<()> {
    io::write_folder_atomically(dir, overwrite, |root| {
        std::fs::create_dir_all(root.join("faces"))?;
        for (face, img) in FACES.iter().zip(&pano.faces) {
            img.save(root.join(format!("faces/{}.png", face.name)))
                .with_context(|| format!("cannot write the {} face", face.name))?;
        }
        for (scene, face) in pano.scenes.iter().zip(FACES.iter().filter(|f| f.is_side())) {
            io::save(scene, &root.join(face.name), Overwrite::Refuse)?;
        }
        pano.clean_plate_360
            .save(root.join(&pano.meta.clean_plate_360))
            .context("cannot write the 360 clean plate")?;
        std::fs::write(
            root.join("panorama.json"),
            serde_json::to_string_pretty(&pano.meta)?,
        )
        .context("cannot write panorama.json")
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn faces_are_right_handed_rotations() {
        for f in &FACES {
            let r = f.rotation();
            assert!((r.determinant() - 1.0).abs() < 1e-6, "{}", f.name);
            assert!(
                f.right.cross(f.down).abs_diff_eq(f.forward, 1e-6),
                "{}",
                f.name
            );
        }
        // Turning right: the right face looks where the front face's right points.
        assert_eq!(FACES[1].forward, FACES[0].right);
    }

    #[test]
    fn pixel_directions_round_trip() {
        let (w, h) = (1024, 512);
        for (x, y) in [(0.0, 0.0), (511.5, 255.5), (100.0, 400.0), (1023.0, 30.0)] {
            let p = Vec2::new(x, y);
            let back = direction_pixel(pixel_direction(p, w, h), w, h);
            assert!(back.distance(p) < 1e-2, "{p} -> {back}");
        }
        // The centre looks forward, a quarter to the right looks right, the top row up.
        assert!(pixel_direction(Vec2::new(511.5, 255.5), w, h).abs_diff_eq(Vec3::Z, 1e-3));
        assert!(pixel_direction(Vec2::new(767.5, 255.5), w, h).abs_diff_eq(Vec3::X, 1e-2));
        assert!(pixel_direction(Vec2::new(0.0, -0.5), w, h).abs_diff_eq(Vec3::NEG_Y, 1e-3));
    }

    /// A panorama whose colour is a smooth function of direction.
    fn smooth_pano(w: u32) -> RgbImage {
        RgbImage::from_fn(w, w / 2, |x, y| {
            let d = pixel_direction(Vec2::new(x as f32, y as f32), w, w / 2);
            Rgb([0, 1, 2].map(|i| (127.5 + 120.0 * d[i]) as u8))
        })
    }

    #[test]
    fn faces_sample_the_directions_they_look_at() {
        let pano = smooth_pano(512);
        for f in &FACES {
            let img = cube_face(&pano, f, 64);
            let k = face_intrinsics(64);
            for (x, y) in [(0u32, 0u32), (32, 32), (63, 10), (5, 60)] {
                let d = (f.rotation() * k.ray(Vec2::new(x as f32, y as f32))).normalize();
                let want = [0, 1, 2].map(|i| 127.5 + 120.0 * d[i]);
                let got = img.get_pixel(x, y).0;
                for i in 0..3 {
                    assert!(
                        (got[i] as f32 - want[i]).abs() < 4.0,
                        "{} face at ({x}, {y}): {got:?} vs {want:?}",
                        f.name
                    );
                }
            }
        }
    }

    #[test]
    fn faces_stitch_back_into_the_panorama() {
        let pano = smooth_pano(512);
        let faces: [RgbImage; 6] = std::array::from_fn(|i| cube_face(&pano, &FACES[i], 128));
        let back = to_equirect(&faces, 512);
        let worst = pano
            .pixels()
            .zip(back.pixels())
            .map(|(a, b)| {
                (0..3)
                    .map(|i| (a[i] as i32 - b[i] as i32).abs())
                    .max()
                    .unwrap()
            })
            .max()
            .unwrap();
        assert!(worst <= 6, "largest error {worst}");
    }

    #[test]
    fn a_level_plane_turns_with_the_face() {
        let level = plane::plane_from_up(Vec3::NEG_Y, 1.6);
        for f in FACES.iter().filter(|f| f.is_side()) {
            let p = rotate_plane(&level, &f.rotation().transpose());
            assert!((p.camera_height() - 1.6).abs() < 1e-5);
            assert!(p.up().abs_diff_eq(Vec3::NEG_Y, 1e-6), "{}", f.name);
        }
        // Tilted up (toward the front): the back face sees it tilted the other way.
        let tilted = plane::plane_from_up(Vec3::new(0.0, -1.0, -0.1).normalize(), 1.6);
        let back = rotate_plane(&tilted, &FACES[2].rotation().transpose());
        assert!(back.up().z > 0.09);
    }

    #[test]
    fn not_two_to_one_is_refused_with_the_fix() {
        let img = RgbImage::new(1000, 600);
        let err = reconstruct_equirect(img, None, &ReconstructOptions::default(), "x.jpg")
            .err()
            .unwrap()
            .to_string();
        assert!(err.contains("1000x600") && err.contains("2:1") && err.contains("--panorama"));
        let tiny = RgbImage::new(128, 64);
        let err = reconstruct_equirect(tiny, None, &ReconstructOptions::default(), "t.jpg")
            .err()
            .unwrap()
            .to_string();
        assert!(err.contains("too small"), "{err}");
        let with_depth = ReconstructOptions {
            depth_map: Some("d.png".into()),
            ..Default::default()
        };
        let err = reconstruct_equirect(RgbImage::new(512, 256), None, &with_depth, "p.jpg")
            .err()
            .unwrap()
            .to_string();
        assert!(err.contains("--depth-map d.png"), "{err}");
    }
}
