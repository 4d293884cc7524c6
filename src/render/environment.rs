//! The photo as what the agents reflect: an environment map of what the camera sees in every
//! direction. A panorama's faces cover the sphere; a photo covers a window of it, and beyond
//! that it is continued as a street continues: what is behind the camera is the photo mirrored
//! (the street goes on behind, its left side still on the left), and past the photo's edges
//! the edge pixels go on outward (the facade at a street's side, the sky over the top). Glossy
//! paint and glass then show the photo's facades, trees and sky, where a map by elevation
//! alone gave every flat window one uniform grey.
//!
//! The map's diffuse part is the sky's light, uniform as the ambient light it replaces (the
//! agents' model stays `albedo * (I cos + A)`, [`super::lighting`]), and Bevy's ambient light is
//! switched off while the map is on: its specular term is a uniform grey scaled by the diffuse
//! calibration, which lit rough black trim and tyres a hazy grey.
//!
//! Steps: [`Surroundings::from_rig`] (a latitude-longitude image of linear colour, each texel
//! the photo's pixels that look that way, filtered to the texel's size),
//! [`Surroundings::blurred`] once per mip level (wider for rougher surfaces, as Bevy reads mip
//! `roughness * (levels - 1)`), [`specular_cubemap`]; [`diffuse_cubemap`] from the sun's
//! ambient term (rewritten when the sun is edited).

use std::f32::consts::{FRAC_PI_2, PI, TAU};

use bevy::asset::RenderAssetUsages;
use bevy::light::EnvironmentMapLight;
use bevy::prelude::*;
use bevy::render::render_resource::{
    Extent3d, TextureDimension, TextureFormat, TextureViewDescriptor, TextureViewDimension,
};
use image::RgbImage;

use crate::reconstruct::shadows::linear;
use crate::scene::{GroundFrame, Intrinsics, Rig, Sun};

/// Side of the cube map's largest faces, texels (its mips go down to 1): about 0.7 degrees a
/// texel, sharp enough for a clear coat's reflections.
pub const FACE: u32 = 128;
/// Rows of the latitude-longitude image (twice as many columns): the faces' resolution.
const ROWS: usize = 256;

/// One photo and its camera in the world: the clean plate, its intrinsics, its ground frame
/// and the rotation from that frame into the rig's world.
pub type WorldPhoto<'a> = (&'a RgbImage, Intrinsics, GroundFrame, Mat3);

/// Linear RGB radiance (the photo's units) by direction in the world: a latitude-longitude
/// image, row 0 looking straight up, column 0 along -Z (the photo's view) and azimuth growing
/// toward +X.
#[derive(Clone, Debug, PartialEq)]
pub struct Surroundings {
    pub width: usize,
    pub height: usize,
    pub texels: Vec<Vec3>,
}

/// The world direction at elevation `e` and azimuth `a` (radians, 0 along -Z, +PI/2 along +X).
fn direction(e: f32, a: f32) -> Vec3 {
    Vec3::new(e.cos() * a.sin(), e.sin(), -e.cos() * a.cos())
}

/// A photo's camera as the lookup needs it: its plate shrunk to about the map's texel (so one
/// sample stands for the pixels it covers) and the world-to-camera rotation.
struct Lookup {
    plate: Vec<Vec3>,
    width: u32,
    height: u32,
    k: Intrinsics,
    camera_from_world: Mat3,
}

impl Lookup {
    fn new((plate, k, frame, world_from_view): WorldPhoto, texel: f32) -> Option<Self> {
        let (w, h) = (plate.width(), plate.height());
        if w == 0 || h == 0 {
            return None;
        }
        // The plate's pixel at its centre spans 1 / fx radians.
        let scale = (1.0 / k.fx / texel).clamp(1e-3, 1.0);
        let (sw, sh) = (
            ((w as f32 * scale).round() as u32).max(1),
            ((h as f32 * scale).round() as u32).max(1),
        );
        let small = if (sw, sh) == (w, h) {
            plate.clone()
        } else {
            image::imageops::resize(plate, sw, sh, image::imageops::FilterType::Triangle)
        };
        let lut: Vec<f32> = (0..=255u8).map(linear).collect();
        Some(Self {
            plate: small
                .pixels()
                .map(|p| Vec3::new(lut[p[0] as usize], lut[p[1] as usize], lut[p[2] as usize]))
                .collect(),
            width: sw,
            height: sh,
            k: k.scaled(sw as f32 / w as f32, sh as f32 / h as f32),
            camera_from_world: frame.rotation.transpose() * world_from_view.transpose(),
        })
    }

    /// The pixel (continuous) that looks along world direction `d`, if the photo shows it, and
    /// how squarely (the direction's component along the optical axis).
    fn pixel(&self, d: Vec3) -> Option<(Vec2, f32)> {
        let c = self.camera_from_world * d;
        let p = self.k.project(c)?;
        let inside = |v: f32, n: u32| (-0.5..=n as f32 - 0.5).contains(&v);
        (inside(p.x, self.width) && inside(p.y, self.height)).then_some((p, c.z))
    }

    /// The pixel for `d` held to the photo: behind the camera mirrored to the front, then out
    /// past an edge the edge's pixel (the direction turned toward the view until it projects).
    fn nearest_pixel(&self, d: Vec3) -> Vec2 {
        let mut c = self.camera_from_world * d;
        // Behind (in the ground frame's forward, which the plane's tilt barely turns from the
        // optical axis): mirrored through the camera's side plane.
        let forward = self.camera_from_world * Vec3::NEG_Z;
        let along = c.dot(forward);
        if along < 0.0 {
            c -= 2.0 * along * forward;
        }
        let len = c.length().max(1e-6);
        c.z = c.z.max(0.2 * len);
        let p = self.k.project(c).unwrap_or(Vec2::new(self.k.cx, self.k.cy));
        Vec2::new(
            p.x.clamp(0.0, self.width as f32 - 1.0),
            p.y.clamp(0.0, self.height as f32 - 1.0),
        )
    }

    /// Bilinear colour at a pixel (clamped to the plate).
    fn colour(&self, p: Vec2) -> Vec3 {
        bilinear(&self.plate, self.width as usize, p, false)
    }
}

/// Bilinear sample of a row-major grid `width` texels wide at texel coordinates `p` (texel
/// centres at whole numbers): rows clamp at the ends, columns wrap round where `wrap` (an
/// azimuth) and clamp otherwise.
fn bilinear(texels: &[Vec3], width: usize, p: Vec2, wrap: bool) -> Vec3 {
    let (w, h) = (width as i64, (texels.len() / width) as i64);
    let (x0, y0) = (p.x.floor(), p.y.floor());
    let (fx, fy) = (p.x - x0, p.y - y0);
    let at = |x: i64, y: i64| {
        let x = if wrap {
            x.rem_euclid(w)
        } else {
            x.clamp(0, w - 1)
        };
        texels[(y.clamp(0, h - 1) * w + x) as usize]
    };
    let (x, y) = (x0 as i64, y0 as i64);
    let top = at(x, y).lerp(at(x + 1, y), fx);
    let bottom = at(x, y + 1).lerp(at(x + 1, y + 1), fx);
    top.lerp(bottom, fy)
}

impl Surroundings {
    /// From the clean plates of a rig's views (a photo, a panorama's faces) in the rig's world.
    pub fn from_rig(rig: &Rig) -> Option<Self> {
        Self::from_photos(rig.views.iter().map(|v| {
            (
                &v.scene.clean_plate,
                v.scene.meta.intrinsics,
                v.scene.frame(),
                v.world_from_view,
            )
        }))
    }

    /// From photos with their cameras: each direction takes the photo that sees it most
    /// squarely; one no photo sees takes the first photo's nearest pixel (mirrored from
    /// behind, held at its edges). `None` without a photo.
    pub fn from_photos<'a>(photos: impl IntoIterator<Item = WorldPhoto<'a>>) -> Option<Self> {
        let (height, width) = (ROWS, 2 * ROWS);
        let texel = PI / height as f32;
        let views: Vec<Lookup> = photos
            .into_iter()
            .filter_map(|p| Lookup::new(p, texel))
            .collect();
        let first = views.first()?;
        let mut texels = Vec::with_capacity(width * height);
        for row in 0..height {
            let e = FRAC_PI_2 - (row as f32 + 0.5) * texel;
            for col in 0..width {
                let d = direction(e, (col as f32 + 0.5) * texel);
                let seen = views
                    .iter()
                    .filter_map(|v| v.pixel(d).map(|(p, square)| (v, p, square)))
                    .max_by(|a, b| a.2.total_cmp(&b.2));
                texels.push(match seen {
                    Some((v, p, _)) => v.colour(p),
                    None => first.colour(first.nearest_pixel(d)),
                });
            }
        }
        Some(Self {
            width,
            height,
            texels,
        })
    }

    /// Radiance toward world direction `d`, bilinear (azimuth wraps round).
    pub fn at(&self, d: Vec3) -> Vec3 {
        let d = d.normalize_or(Vec3::Y);
        let e = d.y.clamp(-1.0, 1.0).asin();
        let a = d.x.atan2(-d.z).rem_euclid(TAU);
        let (w, h) = (self.width as f32, self.height as f32);
        let x = a / TAU * w - 0.5;
        let y = ((FRAC_PI_2 - e) / PI * h - 0.5).clamp(0.0, h - 1.0);
        bilinear(&self.texels, self.width, Vec2::new(x, y), true)
    }

    /// Halved in each direction (each texel the mean of four).
    fn halved(&self) -> Self {
        let (width, height) = ((self.width / 2).max(1), (self.height / 2).max(1));
        let mut texels = Vec::with_capacity(width * height);
        for y in 0..height {
            for x in 0..width {
                let at = |dx: usize, dy: usize| {
                    let (sx, sy) = (
                        (2 * x + dx).min(self.width - 1),
                        (2 * y + dy).min(self.height - 1),
                    );
                    self.texels[sy * self.width + sx]
                };
                texels.push(0.25 * (at(0, 0) + at(1, 0) + at(0, 1) + at(1, 1)));
            }
        }
        Self {
            width,
            height,
            texels,
        }
    }

    /// Blurred by a Gaussian of `sigma` radians on the sphere, the reflection a surface of that
    /// roughness sees: first halved while a texel stays under a third of `sigma`, then blurred
    /// down the columns and along the rows (wider toward the poles, where a row is shorter).
    pub fn blurred(&self, sigma: f32) -> Self {
        let mut s = self.clone();
        while s.height > 4 && 2.0 * PI / s.height as f32 <= sigma / 3.0 {
            s = s.halved();
        }
        let texel = PI / s.height as f32;
        let sigma_t = sigma / texel;
        if sigma_t < 0.5 {
            return s;
        }
        let (w, h) = (s.width, s.height);
        let kernel = |sig: f32| -> Vec<f32> {
            let r = (3.0 * sig).ceil() as i64;
            (-r..=r)
                .map(|i| (-0.5 * (i as f32 / sig).powi(2)).exp())
                .collect()
        };
        // Down the columns, held at the poles.
        let k = kernel(sigma_t);
        let r = (k.len() / 2) as i64;
        let mut columns = vec![Vec3::ZERO; w * h];
        for y in 0..h {
            for x in 0..w {
                let (mut sum, mut n) = (Vec3::ZERO, 0.0);
                for (i, wt) in k.iter().enumerate() {
                    let yy = (y as i64 + i as i64 - r).clamp(0, h as i64 - 1) as usize;
                    sum += s.texels[yy * w + x] * *wt;
                    n += wt;
                }
                columns[y * w + x] = sum / n;
            }
        }
        // Along the rows, round the azimuth.
        let mut texels = vec![Vec3::ZERO; w * h];
        for y in 0..h {
            let e = FRAC_PI_2 - (y as f32 + 0.5) * texel;
            let sig = sigma_t / e.cos().max(1e-3);
            if 3.0 * sig >= 0.5 * w as f32 {
                // Near a pole the lobe spans the whole row: its mean.
                let row = &columns[y * w..(y + 1) * w];
                let mean = row.iter().copied().sum::<Vec3>() / w as f32;
                texels[y * w..(y + 1) * w].fill(mean);
                continue;
            }
            let k = kernel(sig);
            let norm: f32 = k.iter().sum();
            let r = k.len() / 2;
            // The row wrapped round by the kernel's reach on both sides (r < w / 2 here).
            let row = &columns[y * w..(y + 1) * w];
            let padded: Vec<Vec3> = row[w - r..]
                .iter()
                .chain(row)
                .chain(&row[..r])
                .copied()
                .collect();
            for (x, out) in texels[y * w..(y + 1) * w].iter_mut().enumerate() {
                let sum: Vec3 = padded[x..x + k.len()]
                    .iter()
                    .zip(&k)
                    .map(|(t, wt)| *t * *wt)
                    .sum();
                *out = sum / norm;
            }
        }
        Self {
            width: w,
            height: h,
            texels,
        }
    }
}

/// Reflection-lobe width for a perceptual roughness, radians: GGX's alpha (roughness squared),
/// roughly the spread of the reflected directions about the mirror one.
pub fn lobe_width(perceptual_roughness: f32) -> f32 {
    let a = perceptual_roughness * perceptual_roughness;
    1.2 * a
}

/// The unit direction through texel (u, v) in 0..1 of cube face `face` (+X, -X, +Y, -Y, +Z, -Z).
fn face_direction(face: usize, u: f32, v: f32) -> Vec3 {
    let (s, t) = (2.0 * u - 1.0, 2.0 * v - 1.0);
    match face {
        0 => Vec3::new(1.0, -t, -s),
        1 => Vec3::new(-1.0, -t, s),
        2 => Vec3::new(s, 1.0, t),
        3 => Vec3::new(s, -1.0, -t),
        4 => Vec3::new(s, -t, 1.0),
        _ => Vec3::new(-s, -t, -1.0),
    }
    .normalize()
}

/// The specular cube map: [`FACE`]-texel faces with every mip down to 1, mip `m` of `M` the
/// surroundings blurred for roughness `m / (M - 1)`. The faces are the world's axes (Z flipped,
/// as Bevy samples them).
pub fn specular_cubemap(surroundings: &Surroundings) -> Image {
    let levels = FACE.ilog2() + 1;
    let blurred: Vec<Surroundings> = (0..levels)
        .map(|m| surroundings.blurred(lobe_width(m as f32 / (levels - 1) as f32)))
        .collect();
    let mut data = Vec::new();
    // Layer-major: each face's mips in turn (wgpu's default order).
    for face in 0..6 {
        for (m, p) in blurred.iter().enumerate() {
            let side = FACE >> m;
            for y in 0..side {
                for x in 0..side {
                    let (u, v) = (
                        (x as f32 + 0.5) / side as f32,
                        (y as f32 + 0.5) / side as f32,
                    );
                    // Bevy looks a world direction up at (x, y, -z): cube maps are left-handed.
                    let c = p.at(face_direction(face, u, v) * Vec3::new(1.0, 1.0, -1.0));
                    for value in [c.x, c.y, c.z, 1.0] {
                        data.extend(half::f16::from_f32(value).to_le_bytes());
                    }
                }
            }
        }
    }
    let mut image = cube(
        FACE,
        vec![0; (FACE * FACE * 6 * 8) as usize],
        RenderAssetUsages::RENDER_WORLD,
    );
    image.data = Some(data);
    image.texture_descriptor.mip_level_count = levels;
    image
}

/// The map's diffuse part: the sky's ambient light `A` in its colour, from every direction (one
/// texel a face), so that a diffuse surface of albedo `a` gets `a * A` as it did from the
/// ambient light. Bevy gives `albedo * (1 - specular energy)` per unit of it: exactly the
/// albedo where nothing is reflected (F0 = 0; measured on lavapipe by
/// `a_grey_slab_is_as_bright_as_the_ground_in_sun_and_in_shadow`), a few percent less for
/// glossier surfaces, which send that light into their reflections instead.
pub fn diffuse_cubemap(sun: &Sun) -> Image {
    let c = sun.colour.ambient * sun.ambient;
    cube(
        1,
        [c.x, c.y, c.z, 1.0]
            .repeat(6)
            .into_iter()
            .flat_map(|v| half::f16::from_f32(v).to_le_bytes())
            .collect(),
        // Kept in the main world too: the editor rewrites it when the sun changes.
        RenderAssetUsages::default(),
    )
}

/// While the photo's reflections are on: the map's diffuse image, which follows the sun.
#[derive(Resource, Clone)]
pub struct Reflections {
    pub diffuse: Handle<Image>,
}

/// The ambient light to use with the map on: none (the map carries the sky's light).
pub fn no_ambient() -> GlobalAmbientLight {
    GlobalAmbientLight {
        brightness: 0.0,
        ..GlobalAmbientLight::NONE
    }
}

fn cube(side: u32, data: Vec<u8>, usage: RenderAssetUsages) -> Image {
    Image {
        texture_view_descriptor: Some(TextureViewDescriptor {
            dimension: Some(TextureViewDimension::Cube),
            ..Default::default()
        }),
        ..Image::new(
            Extent3d {
                width: side,
                height: side,
                depth_or_array_layers: 6,
            },
            TextureDimension::D2,
            data,
            TextureFormat::Rgba16Float,
            usage,
        )
    }
}

/// The photo cameras' environment light (the map's texels are the photo's linear values, so
/// its intensity undoes the camera's exposure) and the handle to its diffuse part.
pub fn environment_light(
    surroundings: &Surroundings,
    sun: &Sun,
    images: &mut Assets<Image>,
) -> (EnvironmentMapLight, Reflections) {
    let diffuse = images.add(diffuse_cubemap(sun));
    let light = EnvironmentMapLight {
        diffuse_map: diffuse.clone(),
        specular_map: images.add(specular_cubemap(surroundings)),
        intensity: super::lighting::photo_units(),
        ..Default::default()
    };
    (light, Reflections { diffuse })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::GroundPlane;

    /// A level camera 1.6 m up, 60 degrees across, whose photo is `sky` above the horizon row,
    /// and below it `left` on its left half and `right` on its right.
    fn street(sky: [u8; 3], left: [u8; 3], right: [u8; 3]) -> (RgbImage, Intrinsics, GroundFrame) {
        let (w, h) = (160, 120);
        let k = Intrinsics::from_hfov(w, h, 60.0);
        let frame = GroundFrame::new(&GroundPlane::from_pose(1.6, 0.0, 0.0));
        let plate = RgbImage::from_fn(w, h, |x, y| {
            image::Rgb(if (y as f32) < k.cy {
                sky
            } else if (x as f32) < k.cx {
                left
            } else {
                right
            })
        });
        (plate, k, frame)
    }

    fn surroundings(sky: [u8; 3], left: [u8; 3], right: [u8; 3]) -> Surroundings {
        let (plate, k, frame) = street(sky, left, right);
        Surroundings::from_photos([(&plate, k, frame, Mat3::IDENTITY)]).unwrap()
    }

    /// Two views of one camera, turned 180 degrees apart about up: one all green (ahead), one
    /// all grey (behind).
    fn green_ahead_grey_behind() -> Surroundings {
        let (mut a, k, frame) = street([0, 0, 0], [0, 0, 0], [0, 0, 0]);
        a.pixels_mut().for_each(|p| *p = image::Rgb([40, 160, 40]));
        let b = RgbImage::from_pixel(a.width(), a.height(), image::Rgb([128, 128, 128]));
        let turned = Mat3::from_rotation_y(PI);
        Surroundings::from_photos([(&a, k, frame, Mat3::IDENTITY), (&b, k, frame, turned)]).unwrap()
    }

    fn lin(c: [u8; 3]) -> Vec3 {
        Vec3::new(linear(c[0]), linear(c[1]), linear(c[2]))
    }

    fn close(a: Vec3, b: Vec3) -> bool {
        (a - b).abs().max_element() < 0.01
    }

    #[test]
    fn the_photo_is_seen_where_it_looks_and_continued_past_its_edges_and_behind() {
        let (sky, red, blue) = ([200, 220, 250], [150, 30, 20], [20, 40, 160]);
        let s = surroundings(sky, red, blue);
        let at = |e: f32, a: f32| s.at(direction(e.to_radians(), a.to_radians()));
        // In view: below the horizon, left red and right blue; above it the sky.
        assert!(close(at(-10.0, -15.0), lin(red)), "{}", at(-10.0, -15.0));
        assert!(close(at(-10.0, 15.0), lin(blue)));
        assert!(close(at(10.0, 0.0), lin(sky)));
        // Out to the sides, past the photo's edges, the edge goes on.
        assert!(close(at(-10.0, -80.0), lin(red)));
        assert!(close(at(-10.0, 80.0), lin(blue)));
        // Behind the camera the photo mirrored: the left still red, the right blue.
        assert!(close(at(-10.0, -165.0), lin(red)), "{}", at(-10.0, -165.0));
        assert!(close(at(-10.0, 165.0), lin(blue)));
        // Overhead the sky, underfoot the ground.
        assert!(close(at(89.0, 40.0), lin(sky)));
        let down = at(-89.0, 40.0);
        assert!(close(down, lin(red)) || close(down, lin(blue)), "{down}");
    }

    #[test]
    fn each_direction_takes_the_photo_that_sees_it() {
        // Ahead is the first view's green, behind the second's grey (not the first mirrored).
        let s = green_ahead_grey_behind();
        assert!(close(s.at(Vec3::NEG_Z), lin([40, 160, 40])));
        assert!(
            close(s.at(Vec3::Z), lin([128, 128, 128])),
            "{}",
            s.at(Vec3::Z)
        );
    }

    #[test]
    fn a_rough_surface_sees_the_surroundings_blurred_and_as_bright() {
        let (sky, red, blue) = ([230, 230, 230], [200, 20, 20], [20, 20, 200]);
        let s = surroundings(sky, red, blue);
        let rough = s.blurred(lobe_width(0.8));
        assert!(rough.height < s.height, "a blurred map needs fewer texels");
        let (up, level, down) = (
            rough.at(direction(0.6, 0.0)),
            rough.at(direction(0.0, 0.0)),
            rough.at(direction(-0.6, 0.0)),
        );
        // The horizon blurred between sky and ground, and left and right blurred into each
        // other straight ahead.
        assert!(up.y > level.y && level.y > down.y, "{up} {level} {down}");
        let ahead_low = rough.at(direction(-0.3, 0.0));
        assert!(ahead_low.x > 0.1 && ahead_low.z > 0.1, "{ahead_low}");
        // Blurring moves light, it does not make it: the mean over the sphere (by solid angle)
        // stays.
        let mean = |m: &Surroundings| {
            let (mut sum, mut n) = (Vec3::ZERO, 0.0);
            for (i, t) in m.texels.iter().enumerate() {
                let e = FRAC_PI_2 - ((i / m.width) as f32 + 0.5) * PI / m.height as f32;
                sum += *t * e.cos();
                n += e.cos();
            }
            sum / n
        };
        assert!((mean(&rough) - mean(&s)).abs().max_element() < 0.02);
    }

    #[test]
    fn the_cube_map_faces_look_the_way_bevy_samples_them_at_every_level() {
        let (sky, red, blue) = ([230, 230, 230], [150, 30, 20], [20, 40, 160]);
        let img = specular_cubemap(&surroundings(sky, red, blue));
        let levels = FACE.ilog2() + 1;
        assert_eq!(img.texture_descriptor.mip_level_count, levels);
        let per_face: usize = (0..levels)
            .map(|m| ((FACE >> m) * (FACE >> m)) as usize)
            .sum();
        let data = img.data.as_ref().unwrap();
        assert_eq!(data.len(), per_face * 6 * 8);
        // The colour of face `f`'s texel (x, y) at mip 0.
        let texel = |face: usize, x: u32, y: u32| {
            let at = (face * per_face + (y * FACE + x) as usize) * 8;
            let c = |o: usize| half::f16::from_le_bytes([data[at + o], data[at + o + 1]]).to_f32();
            Vec3::new(c(0), c(2), c(4))
        };
        let mid = FACE / 2;
        assert!(
            close(texel(2, mid, mid), lin(sky)),
            "up {}",
            texel(2, mid, mid)
        );
        // Bevy samples the world's -Z (ahead) at the cube's +Z face: its lower half is the
        // photo's ground, red to the left and blue to the right.
        let (left, right) = (
            texel(4, FACE / 4, 3 * FACE / 4),
            texel(4, 3 * FACE / 4, 3 * FACE / 4),
        );
        assert!(
            close(left, lin(red)) && close(right, lin(blue)),
            "{left} {right}"
        );
        // Ahead at the +Z face, behind at the -Z face: a green photo ahead and a grey one behind.
        let two = specular_cubemap(&green_ahead_grey_behind());
        let two = two.data.as_ref().unwrap();
        let green = |face: usize| {
            let at = (face * per_face + (mid * FACE + mid) as usize) * 8;
            half::f16::from_le_bytes([two[at + 2], two[at + 3]]).to_f32()
        };
        assert!(
            (green(4) - linear(160)).abs() < 0.01,
            "+Z face {}",
            green(4)
        );
        assert!(
            (green(5) - linear(128)).abs() < 0.01,
            "-Z face {}",
            green(5)
        );
        // Even the roughest level keeps more light overhead than underfoot.
        let last = |face: usize| {
            let at = (face * per_face + per_face - 1) * 8;
            half::f16::from_le_bytes([data[at + 2], data[at + 3]]).to_f32()
        };
        assert!(last(2) > last(3));
    }

    #[test]
    fn no_photo_gives_no_surroundings() {
        assert!(Surroundings::from_photos(std::iter::empty()).is_none());
    }
}
