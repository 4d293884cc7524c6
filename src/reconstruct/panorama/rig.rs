//! A panorama folder as a [`Rig`]: six cameras at one place, one world, one simulation, and the
//! frames stitched back into an equirectangular video.
//!
//! Steps:
//! 1. [`load`]: read `panorama.json`, load the four side faces' scene folders, and make the up and
//!    down faces backdrop-only scenes ([`polar_scene`]): their image, the shared plane's depth
//!    where the down face sees the ground (agents' shadows fall on it, agents under the camera
//!    stand on it), no depth toward the sky, no labels.
//! 2. [`rig`]: each face's ground frame turned into the front face's (the rig's world) through
//!    the faces' axes in the panorama's frame.
//! 3. [`EquirectMap`]: each output pixel's face and face pixel, computed once per output size;
//!    every frame is then six renders and one bilinear lookup per pixel.

use std::path::Path;
use std::sync::Arc;

use anyhow::{Context, bail};
use glam::{Vec2, Vec3};
use image::{GrayImage, RgbImage};

use super::{
    FACES, Face, PANORAMA_FORMAT, PANORAMA_VERSION, Panorama, PanoramaMeta, direction_pixel,
    face_intrinsics, pixel_direction, rotate_plane,
};
use crate::scene::rig::world_from_view;
use crate::scene::{
    DepthMap, FORMAT_NAME, FORMAT_VERSION, GroundPlane, ImageSize, Provenance, Rig, RigOutput,
    RigView, Scene, SceneFiles, SceneMeta, Sun, io,
};

/// The rig of six face scenes in [`FACES`] order; the side faces carry ground.
pub fn rig(scenes: Vec<Scene>) -> anyhow::Result<Rig> {
    if scenes.len() != FACES.len() {
        bail!(
            "a panorama rig needs its {} cube faces, got {}",
            FACES.len(),
            scenes.len()
        );
    }
    let front = scenes[0].frame();
    let front_axes = FACES[0].rotation();
    let views = scenes
        .into_iter()
        .zip(FACES.iter())
        .map(|(scene, face)| RigView {
            name: face.name.into(),
            world_from_view: world_from_view(&front, &front_axes, &scene.frame(), &face.rotation()),
            scene: Arc::new(scene),
            has_ground: face.is_side(),
        })
        .collect();
    Ok(Rig {
        views,
        output: RigOutput::Equirect,
    })
}

/// A face that shows no reconstructed ground (up, down): its image as the backdrop, the
/// shared plane's depth where it sees the ground, none elsewhere (the sky, infinitely far).
pub fn polar_scene(image: RgbImage, face: &Face, plane: &GroundPlane, sun: &Sun) -> Scene {
    let size = image.width();
    let k = face_intrinsics(size);
    let rt = face.rotation().transpose();
    let plane = rotate_plane(plane, &rt);
    let depth = DepthMap::from_fn(size, size, |x, y| {
        image::Luma([plane
            .depth_at(&k, Vec2::new(x as f32, y as f32))
            .unwrap_or(0.0)])
    });
    let meta = SceneMeta {
        format: FORMAT_NAME.into(),
        version: FORMAT_VERSION,
        image: ImageSize {
            width: size,
            height: size,
        },
        intrinsics: k,
        ground_plane: plane,
        sun: Sun {
            colour: crate::scene::LightColour::default(),
            direction: (rt * sun.direction).normalize(),
            ..*sun
        },
        lanes: Vec::new(),
        crosswalks: Vec::new(),
        od_pool: Vec::new(),
        street: Default::default(),
        traffic_on_road: false,
        removed: Vec::new(),
        files: SceneFiles::default(),
        provenance: Provenance {
            source: format!("the panorama's {} face", face.name),
            generator: "streetlife panorama rig".into(),
            estimators: Default::default(),
        },
    };
    Scene {
        meta,
        labels: GrayImage::new(size, size),
        shadow: GrayImage::new(size, size),
        clean_plate: image,
        depth,
    }
}

/// A panorama just reconstructed, as a rig (its side faces' scenes, its up and down faces'
/// images).
pub fn from_panorama(pano: Panorama) -> anyhow::Result<Rig> {
    let mut sides = pano.scenes.into_iter();
    let mut scenes = Vec::new();
    for (face, image) in FACES.iter().zip(pano.faces) {
        let scene = if face.is_side() {
            sides
                .next()
                .context("the panorama has fewer side-face scenes than side faces")?
        } else {
            polar_scene(image, face, &pano.meta.ground_plane, &pano.meta.sun)
        };
        scenes.push(scene);
    }
    rig(scenes)
}

/// Load a panorama folder (written by `reconstruct --panorama`) as a rig.
pub fn load(dir: &Path) -> anyhow::Result<Rig> {
    let json = dir.join("panorama.json");
    let text = std::fs::read_to_string(&json)
        .with_context(|| format!("cannot read {}", json.display()))?;
    let meta: PanoramaMeta = serde_json::from_str(&text).with_context(|| {
        format!(
            "{} is not a panorama description: re-create it with `streetlife reconstruct --panorama`",
            json.display()
        )
    })?;
    if meta.format != PANORAMA_FORMAT || meta.version != PANORAMA_VERSION {
        bail!(
            "{} is {} version {}; this streetlife reads {PANORAMA_FORMAT} version {PANORAMA_VERSION}: re-create it with `streetlife reconstruct --panorama`",
            json.display(),
            meta.format,
            meta.version
        );
    }
    let mut scenes = Vec::new();
    for face in &FACES {
        let record = meta
            .faces
            .iter()
            .find(|f| f.name == face.name)
            .with_context(|| format!("{} names no {} face", json.display(), face.name))?;
        let scene = match &record.scene {
            Some(folder) => io::load(&dir.join(folder))?,
            None => {
                let path = dir.join(&record.image);
                let img = image::open(&path)
                    .with_context(|| {
                        format!("cannot read the {} face {}", face.name, path.display())
                    })?
                    .to_rgb8();
                if img.width() != img.height() || img.width() != meta.face_size {
                    bail!(
                        "{} is {}x{}; the panorama's faces are {} pixels square: re-create the panorama",
                        path.display(),
                        img.width(),
                        img.height(),
                        meta.face_size
                    );
                }
                polar_scene(img, face, &meta.ground_plane, &meta.sun)
            }
        };
        if scene.width() != meta.face_size || scene.height() != meta.face_size {
            bail!(
                "the {} face is {}x{}; the panorama's faces are {} pixels square: re-create the panorama",
                face.name,
                scene.width(),
                scene.height(),
                meta.face_size
            );
        }
        scenes.push(scene);
    }
    rig(scenes)
}

/// Where each pixel of a `width` x `width / 2` equirectangular image comes from: a face of
/// `face_size` pixels and a position on it.
#[derive(Clone, Debug)]
pub struct EquirectMap {
    pub width: u32,
    pub height: u32,
    pub face_size: u32,
    taps: Vec<Tap>,
}

/// One output pixel's bilinear lookup: the top-left source pixel (face, index), whether the
/// right and lower neighbours exist, and the weights of the right and lower ones (1/256ths).
#[derive(Clone, Copy, Debug)]
struct Tap {
    face: u8,
    pixel: u32,
    right: bool,
    down: bool,
    fx: u16,
    fy: u16,
}

impl EquirectMap {
    pub fn new(face_size: u32, width: u32) -> Self {
        let height = width / 2;
        let k = face_intrinsics(face_size);
        let max = Vec2::splat(face_size as f32 - 1.0);
        let samples: Vec<(u8, Vec2)> = (0..height)
            .flat_map(|y| (0..width).map(move |x| (x, y)))
            .map(|(x, y)| {
                let d = pixel_direction(Vec2::new(x as f32, y as f32), width, height);
                // The face the direction meets first: the largest component along a face's axis.
                let (i, face) = FACES
                    .iter()
                    .enumerate()
                    .max_by(|a, b| d.dot(a.1.forward).total_cmp(&d.dot(b.1.forward)))
                    .unwrap_or((0, &FACES[0]));
                let px = k
                    .project(face.rotation().transpose() * d)
                    .unwrap_or(Vec2::splat(0.5 * face_size as f32))
                    .clamp(Vec2::ZERO, max);
                (i as u8, px)
            })
            .collect();
        let taps = samples
            .iter()
            .map(|&(face, p)| {
                let (x0, y0) = (p.x.floor() as u32, p.y.floor() as u32);
                Tap {
                    face,
                    pixel: y0 * face_size + x0,
                    right: x0 + 1 < face_size,
                    down: y0 + 1 < face_size,
                    fx: ((p.x - x0 as f32) * 256.0).round() as u16,
                    fy: ((p.y - y0 as f32) * 256.0).round() as u16,
                }
            })
            .collect();
        Self {
            width,
            height,
            face_size,
            taps,
        }
    }

    /// Stitch six faces (in [`FACES`] order, each `face_size` square) into one image, its rows
    /// shared between two threads.
    pub fn stitch<P>(
        &self,
        faces: &[image::ImageBuffer<P, Vec<u8>>],
    ) -> image::ImageBuffer<P, Vec<u8>>
    where
        P: image::Pixel<Subpixel = u8> + Sync,
    {
        let ch = P::CHANNEL_COUNT as usize;
        let row = self.face_size as usize * ch;
        let mut out = image::ImageBuffer::<P, Vec<u8>>::new(self.width, self.height);
        let fill = |dst: &mut [u8], taps: &[Tap]| {
            for (d, t) in dst.chunks_exact_mut(ch).zip(taps) {
                let src: &[u8] = &faces[t.face as usize];
                let a = t.pixel as usize * ch;
                let b = a + if t.right { ch } else { 0 };
                let c = a + if t.down { row } else { 0 };
                let e = c + (b - a);
                let (fx, fy) = (t.fx as u32, t.fy as u32);
                for (i, v) in d.iter_mut().enumerate() {
                    let top = src[a + i] as u32 * (256 - fx) + src[b + i] as u32 * fx;
                    let bottom = src[c + i] as u32 * (256 - fx) + src[e + i] as u32 * fx;
                    *v = ((top * (256 - fy) + bottom * fy + 32768) >> 16) as u8;
                }
            }
        };
        let half = (self.height as usize).div_ceil(2) * self.width as usize;
        let (top, bottom) = out.split_at_mut(half * ch);
        let (taps_top, taps_bottom) = self.taps.split_at(half.min(self.taps.len()));
        std::thread::scope(|s| {
            s.spawn(|| fill(top, taps_top));
            fill(bottom, taps_bottom);
        });
        out
    }

    /// The face and face pixel that output pixel (x, y) is sampled from.
    pub fn source(&self, x: u32, y: u32) -> (usize, Vec2) {
        let t = self.taps[(y * self.width + x) as usize];
        let at = Vec2::new(
            (t.pixel % self.face_size) as f32 + t.fx as f32 / 256.0,
            (t.pixel / self.face_size) as f32 + t.fy as f32 / 256.0,
        );
        (t.face as usize, at)
    }

    /// The output pixel of a direction in the panorama's frame.
    pub fn pixel_of(&self, d: Vec3) -> Vec2 {
        direction_pixel(d, self.width, self.height)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::bev::{BevConfig, BevGrid, VISIBLE, WALKABLE};
    use crate::scene::{Label, LightKind};
    use image::Luma;

    /// A level panorama 1.6 m above grey ground that is walkable wherever a side face sees it.
    fn flat_rig(size: u32) -> Rig {
        let plane = GroundPlane::from_pose(1.6, 0.0, 0.0);
        let sun = Sun {
            colour: crate::scene::LightColour::default(),
            direction: Vec3::new(0.3, -0.8, -0.5).normalize(),
            intensity: 1.0,
            ambient: 0.5,
            kind: LightKind::Directional,
            shadow_ratio: 0.4,
            confidence: 1.0,
        };
        let scenes = FACES
            .iter()
            .map(|face| {
                let img = RgbImage::from_pixel(size, size, image::Rgb([128, 128, 128]));
                let mut s = polar_scene(img, face, &plane, &sun);
                if face.is_side() {
                    for (x, y, d) in s.depth.enumerate_pixels() {
                        if d[0] > 0.0 {
                            s.labels.put_pixel(x, y, Luma([Label::Walkable.id()]));
                        }
                    }
                }
                s
            })
            .collect();
        rig(scenes).unwrap()
    }

    #[test]
    fn each_face_looks_its_way_in_the_front_faces_world() {
        let rig = flat_rig(64);
        // Ahead of each face (its ground frame's -Z), in the world: front -Z, right +X,
        // back +Z, left -X.
        let ahead = [Vec3::NEG_Z, Vec3::X, Vec3::Z, Vec3::NEG_X];
        for (view, want) in rig.views.iter().zip(ahead) {
            let got = view.to_world(Vec3::NEG_Z);
            assert!(got.abs_diff_eq(want, 1e-4), "{}: {got}", view.name);
            assert!(view.to_world(Vec3::Y).abs_diff_eq(Vec3::Y, 1e-4));
        }
        // The camera's optical axis in the world: the down face looks down, the up face up.
        let axis = |i: usize| rig.views[i].bevy_camera_rotation() * Vec3::NEG_Z;
        assert!(axis(4).abs_diff_eq(Vec3::Y, 1e-4), "up face: {}", axis(4));
        assert!(
            axis(5).abs_diff_eq(Vec3::NEG_Y, 1e-4),
            "down face: {}",
            axis(5)
        );
        assert!(
            axis(1).abs_diff_eq(Vec3::X, 1e-4),
            "right face: {}",
            axis(1)
        );
    }

    #[test]
    fn a_world_point_lands_on_the_stitched_pixel_its_direction_gives() {
        let size = 128;
        let rig = flat_rig(size);
        let map = EquirectMap::new(size, 512);
        let front = rig.views[0].scene.frame();
        for p in [
            Vec3::new(0.0, 0.0, -6.0),
            Vec3::new(6.0, 1.0, 0.5),
            Vec3::new(-3.0, 0.2, 5.0),
            Vec3::new(4.5, 0.9, -4.4),
            Vec3::new(0.5, 0.0, 0.7),
        ] {
            // The pixel of p in the face that sees it, through each view's own camera.
            let (face, px) = rig
                .views
                .iter()
                .enumerate()
                .find_map(|(i, v)| {
                    let s = &v.scene;
                    let cam = s.frame().to_camera(v.from_world(p));
                    let px = s.meta.intrinsics.project(cam)?;
                    let inside = px.cmpge(Vec2::splat(-0.5)).all()
                        && px.cmplt(Vec2::splat(size as f32 - 0.5)).all();
                    inside.then_some((i, px))
                })
                .expect("some face sees every point");
            // The stitched pixel of p's direction samples that face there.
            let dir = front.to_camera(p);
            let out = map.pixel_of(dir).round();
            let (f, at) = map.source(out.x as u32, out.y as u32);
            assert_eq!(f, face, "{p}");
            assert!(
                at.distance(px) < 3.0,
                "{p}: face {face} at {px}, stitched from {at}"
            );
        }
    }

    #[test]
    fn the_ground_runs_on_under_the_camera_and_all_around() {
        let rig = flat_rig(96);
        let bev = BevGrid::from_rig(
            &rig,
            BevConfig {
                half_width: 20.0,
                ..BevConfig::default()
            },
        );
        for p in [
            Vec2::new(0.0, 0.0),
            Vec2::new(1.0, -0.5),
            Vec2::new(-1.5, 1.5),
            Vec2::new(0.0, -10.0),
            Vec2::new(10.0, 3.0),
            Vec2::new(-2.0, 12.0),
            Vec2::new(-15.0, -15.0),
        ] {
            let f = bev.flags_at(p);
            assert!(f & WALKABLE != 0 && f & VISIBLE != 0, "{p}: {f:#b}");
        }
        // A stitched frame of the faces' own images is their grey.
        let faces: Vec<RgbImage> = rig
            .views
            .iter()
            .map(|v| v.scene.clean_plate.clone())
            .collect();
        let pano = EquirectMap::new(96, 256).stitch(&faces);
        assert!(pano.pixels().all(|p| p.0 == [128, 128, 128]));
    }
}
