//! The photo as what the agents reflect: an environment map whose radiance depends on elevation
//! only, each elevation the mean colour of the photo's pixels that look that way (the road below
//! the horizon, the facades about it, the sky above). Glossy paint and glass then show the
//! photo's own horizon, bright above the belt line and dark below it, where they showed a
//! uniform grey before.
//!
//! The map's diffuse part is the sky's light, uniform as the ambient light it replaces (the
//! agents' model stays `albedo * (I cos + A)`, [`super::lighting`]), and Bevy's ambient light is
//! switched off while the map is on: its specular term is a uniform grey scaled by the diffuse
//! calibration, which lit rough black trim and tyres a hazy grey.
//!
//! Steps: [`ElevationProfile::from_rig`] (mean linear colour by elevation, gaps filled from
//! their neighbours), [`ElevationProfile::blurred`] once per mip level (wider for rougher
//! surfaces, as Bevy reads mip `roughness * (levels - 1)`), [`specular_cubemap`];
//! [`diffuse_cubemap`] from the sun's ambient term (rewritten when the sun is edited).

use bevy::asset::RenderAssetUsages;
use bevy::light::EnvironmentMapLight;
use bevy::prelude::*;
use bevy::render::render_resource::{
    Extent3d, TextureDimension, TextureFormat, TextureViewDescriptor, TextureViewDimension,
};
use image::RgbImage;

use crate::reconstruct::shadows::linear;
use crate::scene::{GroundFrame, Intrinsics, Rig, Sun};

/// Elevation bins from straight down to straight up.
pub const BINS: usize = 90;
/// Side of the cube map's largest faces, texels (its mips go down to 1).
pub const FACE: u32 = 32;
/// Pixels sampled per photo, about (a regular grid).
const SAMPLES: u32 = 40_000;

/// Linear RGB radiance (the photo's units) by elevation, [`BINS`] bins from -90 to +90 degrees.
#[derive(Clone, Debug, PartialEq)]
pub struct ElevationProfile(pub Vec<Vec3>);

fn bin_width() -> f32 {
    std::f32::consts::PI / BINS as f32
}

/// Centre elevation of bin `i`, radians.
fn bin_centre(i: usize) -> f32 {
    -std::f32::consts::FRAC_PI_2 + (i as f32 + 0.5) * bin_width()
}

impl ElevationProfile {
    /// From the clean plates of a rig's views (a photo, a panorama's faces), which share one up.
    pub fn from_rig(rig: &Rig) -> Option<Self> {
        Self::from_photos(rig.views.iter().map(|v| {
            (
                &v.scene.clean_plate,
                v.scene.meta.intrinsics,
                v.scene.frame(),
            )
        }))
    }

    /// From photos with their cameras: each pixel's ray in its ground frame gives its
    /// elevation. `None` when no pixel gives one.
    pub fn from_photos<'a>(
        photos: impl IntoIterator<Item = (&'a RgbImage, Intrinsics, GroundFrame)>,
    ) -> Option<Self> {
        let lut: Vec<f32> = (0..=255u8).map(linear).collect();
        let mut sum = vec![Vec3::ZERO; BINS];
        let mut count = vec![0u32; BINS];
        for (plate, k, frame) in photos {
            let (w, h) = (plate.width(), plate.height());
            if w == 0 || h == 0 {
                continue;
            }
            let step = ((w as f32 * h as f32 / SAMPLES as f32).sqrt() as u32).max(1);
            for y in (step / 2..h).step_by(step as usize) {
                for x in (step / 2..w).step_by(step as usize) {
                    let d = frame
                        .dir_to_world(k.ray(glam::Vec2::new(x as f32, y as f32)))
                        .normalize();
                    if !d.is_finite() {
                        continue;
                    }
                    let e = d.y.clamp(-1.0, 1.0).asin();
                    let b =
                        (((e + std::f32::consts::FRAC_PI_2) / bin_width()) as usize).min(BINS - 1);
                    let p = plate.get_pixel(x, y).0;
                    sum[b] += Vec3::new(lut[p[0] as usize], lut[p[1] as usize], lut[p[2] as usize]);
                    count[b] += 1;
                }
            }
        }
        let filled: Vec<usize> = (0..BINS).filter(|&i| count[i] > 0).collect();
        let (&lo, &hi) = (filled.first()?, filled.last()?);
        let mean = |i: usize| sum[i] / count[i] as f32;
        // Beyond the photo's view, the nearest row it has (its sky up to the zenith, its near
        // ground down to the nadir); between seen bins, linear.
        let values = (0..BINS)
            .map(|i| {
                if i <= lo {
                    return mean(lo);
                }
                if i >= hi {
                    return mean(hi);
                }
                if count[i] > 0 {
                    return mean(i);
                }
                let below = *filled.iter().rev().find(|&&j| j < i).expect("lo < i");
                let above = *filled.iter().find(|&&j| j > i).expect("i < hi");
                let t = (i - below) as f32 / (above - below) as f32;
                mean(below).lerp(mean(above), t)
            })
            .collect();
        Some(Self(values))
    }

    /// Radiance toward elevation `e` (radians), linear between bin centres.
    pub fn at(&self, e: f32) -> Vec3 {
        let f =
            ((e + std::f32::consts::FRAC_PI_2) / bin_width() - 0.5).clamp(0.0, BINS as f32 - 1.0);
        let i = (f as usize).min(BINS - 2);
        self.0[i].lerp(self.0[i + 1], f - i as f32)
    }

    /// Blurred along elevation by a Gaussian of `sigma` radians (each bin weighted by the solid
    /// angle it covers, cos elevation), the reflection a surface of that roughness sees.
    pub fn blurred(&self, sigma: f32) -> Self {
        if sigma < 0.5 * bin_width() {
            return self.clone();
        }
        let values = (0..BINS)
            .map(|i| {
                let (mut s, mut n) = (Vec3::ZERO, 0.0);
                for j in 0..BINS {
                    let d = (bin_centre(j) - bin_centre(i)) / sigma;
                    let w = (-0.5 * d * d).exp() * bin_centre(j).cos().max(1e-3);
                    s += self.0[j] * w;
                    n += w;
                }
                s / n
            })
            .collect();
        Self(values)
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
/// profile blurred for roughness `m / (M - 1)`. Elevation is world up, so the faces need no
/// turn (only their up matters).
pub fn specular_cubemap(profile: &ElevationProfile) -> Image {
    let levels = FACE.ilog2() + 1;
    let blurred: Vec<ElevationProfile> = (0..levels)
        .map(|m| profile.blurred(lobe_width(m as f32 / (levels - 1) as f32)))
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
                    let d = face_direction(face, u, v);
                    let c = p.at(d.y.clamp(-1.0, 1.0).asin());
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
    profile: &ElevationProfile,
    sun: &Sun,
    images: &mut Assets<Image>,
) -> (EnvironmentMapLight, Reflections) {
    let diffuse = images.add(diffuse_cubemap(sun));
    let light = EnvironmentMapLight {
        diffuse_map: diffuse.clone(),
        specular_map: images.add(specular_cubemap(profile)),
        intensity: super::lighting::photo_units(),
        ..Default::default()
    };
    (light, Reflections { diffuse })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A level camera 1.6 m up whose photo is `sky` above the horizon row and `ground` below.
    fn horizon_profile(sky: [u8; 3], ground: [u8; 3]) -> ElevationProfile {
        use crate::scene::GroundPlane;
        let (w, h) = (160, 120);
        let k = Intrinsics::from_hfov(w, h, 60.0);
        let frame = GroundFrame::new(&GroundPlane::from_pose(1.6, 0.0, 0.0));
        let plate = RgbImage::from_fn(w, h, |_, y| {
            image::Rgb(if (y as f32) < k.cy { sky } else { ground })
        });
        ElevationProfile::from_photos([(&plate, k, frame)]).unwrap()
    }

    #[test]
    fn the_sky_is_above_the_horizon_and_the_road_below() {
        let p = horizon_profile([200, 220, 250], [60, 60, 60]);
        let sky = Vec3::new(200.0, 220.0, 250.0).map(|c| linear(c as u8));
        let road = Vec3::splat(linear(60));
        // Within the photo, and beyond it up to the zenith and down to the nadir.
        for e in [5.0f32, 20.0, 60.0, 89.0] {
            assert!(
                (p.at(e.to_radians()) - sky).abs().max_element() < 1e-3,
                "{e}"
            );
            assert!(
                (p.at(-e.to_radians()) - road).abs().max_element() < 1e-3,
                "{e}"
            );
        }
        // A rough surface sees the horizon blurred: between the two, ordered.
        let rough = p.blurred(lobe_width(0.8));
        let (up, level, down) = (rough.at(0.6), rough.at(0.0), rough.at(-0.6));
        assert!(up.y > level.y && level.y > down.y, "{up} {level} {down}");
        assert!(level.y < sky.y - 0.05 && level.y > road.y + 0.05);
    }

    #[test]
    fn the_cube_map_shows_the_sky_overhead_and_the_road_underfoot_at_every_level() {
        let img = specular_cubemap(&horizon_profile([230, 230, 230], [40, 40, 40]));
        let levels = FACE.ilog2() + 1;
        assert_eq!(img.texture_descriptor.mip_level_count, levels);
        let per_face: usize = (0..levels)
            .map(|m| ((FACE >> m) * (FACE >> m)) as usize)
            .sum();
        let data = img.data.as_ref().unwrap();
        assert_eq!(data.len(), per_face * 6 * 8);
        // The red channel of face `f`'s first texel at mip 0 and its last mip.
        let red = |face: usize, last: bool| {
            let at = (face * per_face + if last { per_face - 1 } else { 0 }) * 8;
            half::f16::from_le_bytes([data[at], data[at + 1]]).to_f32()
        };
        let (sky, road) = (linear(230), linear(40));
        assert!(
            (red(2, false) - sky).abs() < 0.01,
            "up face {}",
            red(2, false)
        );
        assert!(
            (red(3, false) - road).abs() < 0.01,
            "down face {}",
            red(3, false)
        );
        // A side face's top row looks up of the horizon, its bottom row down.
        let side_top = red(4, false);
        let side_bottom = {
            let at = (4 * per_face + (FACE * FACE - 1) as usize) * 8;
            half::f16::from_le_bytes([data[at], data[at + 1]]).to_f32()
        };
        assert!(
            side_top > 0.5 * sky && side_bottom < 2.0 * road,
            "{side_top} {side_bottom}"
        );
        // Even the roughest level keeps more light overhead than underfoot.
        assert!(red(2, true) > red(3, true));
    }

    #[test]
    fn a_photo_with_no_pixels_gives_no_profile() {
        assert!(ElevationProfile::from_photos(std::iter::empty()).is_none());
    }
}
