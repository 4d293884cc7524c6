//! Radiance HDR input (`.hdr`, the usual format of 360-degree sky panoramas): decoded with
//! `radiant`, exposed to 8-bit sRGB for the estimators that work on photos, and its linear
//! radiance kept, because a panorama's HDR sky says where the sun is and how strong it is
//! ([`sun_from_sky`]).

use std::io::{BufReader, Read};
use std::path::Path;

use anyhow::{Context, bail};
use glam::{Vec2, Vec3};
use image::{Rgb, RgbImage};

use crate::demo::to_srgb8;

/// Linear radiance, row-major.
#[derive(Clone, Debug)]
pub struct HdrImage {
    pub width: u32,
    pub height: u32,
    pub data: Vec<Vec3>,
}

/// Whether the file starts like a Radiance HDR file.
pub fn is_hdr(path: &Path) -> bool {
    let mut head = [0u8; 10];
    std::fs::File::open(path)
        .and_then(|mut f| f.read_exact(&mut head))
        .is_ok()
        && (head.starts_with(b"#?RADIANCE") || head.starts_with(b"#?RGBE"))
}

pub fn load(path: &Path) -> anyhow::Result<HdrImage> {
    let file = std::fs::File::open(path)
        .with_context(|| format!("{}: cannot be opened", path.display()))?;
    let img = radiant::load(BufReader::new(file)).map_err(|e| {
        anyhow::anyhow!(
            "{}: cannot be decoded as Radiance HDR ({e}): re-export it, or give a JPEG or PNG",
            path.display()
        )
    })?;
    let (width, height) = (img.width as u32, img.height as u32);
    super::photo::check_size(path, width, height)?;
    let data: Vec<Vec3> = img.data.iter().map(|p| Vec3::new(p.r, p.g, p.b)).collect();
    if data.iter().any(|p| !p.is_finite() || p.min_element() < 0.0) {
        bail!(
            "{}: holds negative or non-finite radiance: re-export it",
            path.display()
        );
    }
    Ok(HdrImage {
        width,
        height,
        data,
    })
}

pub fn luminance(c: Vec3) -> f32 {
    c.dot(Vec3::new(0.2126, 0.7152, 0.0722))
}

/// Reinhard's key: the scene's log-average luminance is exposed to this middle grey.
const KEY: f32 = 0.18;

/// 8-bit sRGB by one linear exposure (the log-average luminance to middle grey, brighter than
/// white clipped, as a camera would): a single scale keeps radiance ratios, such as a shadow's
/// to the lit ground's, as they are.
pub fn expose(img: &HdrImage) -> RgbImage {
    let n = img.data.len().max(1) as f32;
    let log_mean = img
        .data
        .iter()
        .map(|&c| (luminance(c) + 1e-6).ln())
        .sum::<f32>()
        / n;
    let scale = KEY / log_mean.exp();
    RgbImage::from_fn(img.width, img.height, |x, y| {
        let c = img.data[(y * img.width + x) as usize] * scale;
        Rgb([to_srgb8(c.x), to_srgb8(c.y), to_srgb8(c.z)])
    })
}

/// What an HDR panorama's sky says of the sun.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SkySun {
    /// Toward the sun, the panorama's frame.
    pub direction: Vec3,
    /// Share of the horizontal irradiance from the sun's disc (0 under an even overcast).
    pub share: f32,
    /// Irradiance on level ground from the sky alone over that from sky and sun: the shadow
    /// ratio k of level ground.
    pub shadow_ratio: f32,
}

/// How far from the brightest sky pixel the sun's disc (and the glare an HDR keeps around it)
/// is gathered, degrees.
const SUN_RADIUS_DEG: f32 = 6.0;
/// Below this share of the level ground's irradiance the sun casts no sharp shadows.
pub const MIN_SUN_SHARE: f32 = 0.25;

/// The sun of an equirectangular HDR panorama with world `up` (panorama frame): the brightest
/// sky pixel, the radiance within a few degrees of it as the sun, the rest of the upper
/// hemisphere as the sky. `None` when the sky is dark (no light above the horizon).
pub fn sun_from_sky(img: &HdrImage, up: Vec3) -> Option<SkySun> {
    let (w, h) = (img.width, img.height);
    let up = up.normalize();
    let d_omega = (std::f32::consts::TAU / w as f32) * (std::f32::consts::PI / h as f32);
    let direction =
        |x: u32, y: u32| super::panorama::pixel_direction(Vec2::new(x as f32, y as f32), w, h);
    let sky: Vec<(Vec3, f32, f32)> = (0..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .filter_map(|(x, y)| {
            let d = direction(x, y);
            let cos_up = d.dot(up);
            // Solid angle of an equirectangular pixel: cos(latitude) of its row.
            let lat_cos = (1.0 - d.y * d.y).max(0.0).sqrt();
            (cos_up > 0.0).then(|| {
                let l = luminance(img.data[(y * w + x) as usize]);
                (d, l, l * lat_cos * d_omega * cos_up)
            })
        })
        .collect();
    let peak = sky.iter().max_by(|a, b| a.1.total_cmp(&b.1))?;
    if peak.1 <= 0.0 {
        return None;
    }
    let cos_r = SUN_RADIUS_DEG.to_radians().cos();
    let (mut e_sun, mut e_sky, mut towards) = (0.0f32, 0.0f32, Vec3::ZERO);
    for &(d, l, e) in &sky {
        if d.dot(peak.0) >= cos_r {
            e_sun += e;
            towards += d * l;
        } else {
            e_sky += e;
        }
    }
    let total = e_sun + e_sky;
    if total <= 0.0 {
        return None;
    }
    Some(SkySun {
        direction: towards.normalize_or(peak.0),
        share: e_sun / total,
        shadow_ratio: e_sky / total,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reconstruct::panorama::direction_pixel;

    /// A sky of even radiance `sky` with a sun disc of radiance `sun` toward `to_sun`, ground
    /// of radiance 0.05 below the horizon.
    fn sky(w: u32, sky: f32, sun: f32, to_sun: Vec3) -> HdrImage {
        let h = w / 2;
        let data = (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .map(|(x, y)| {
                let d = crate::reconstruct::panorama::pixel_direction(
                    Vec2::new(x as f32, y as f32),
                    w,
                    h,
                );
                let l = if d.y >= 0.0 {
                    0.05
                } else if d.dot(to_sun) > 1.5f32.to_radians().cos() {
                    sun
                } else {
                    sky
                };
                Vec3::splat(l)
            })
            .collect();
        HdrImage {
            width: w,
            height: h,
            data,
        }
    }

    #[test]
    fn a_clear_sky_gives_its_sun_and_an_overcast_one_none() {
        // Panorama frame: up is -Y. The sun 40 degrees up, to the front-right.
        let to_sun = Vec3::new(0.5, -40f32.to_radians().tan(), 0.866).normalize();
        let clear = sun_from_sky(&sky(1024, 1.0, 20_000.0, to_sun), Vec3::NEG_Y).unwrap();
        assert!(
            clear.direction.dot(to_sun) > 0.9995,
            "{} vs {to_sun}",
            clear.direction
        );
        assert!(clear.share > 0.6, "share {}", clear.share);
        assert!((clear.shadow_ratio - (1.0 - clear.share)).abs() < 1e-4);
        // An even overcast with a slightly brighter patch where the sun is behind the clouds.
        let overcast = sun_from_sky(&sky(1024, 1.0, 3.0, to_sun), Vec3::NEG_Y).unwrap();
        assert!(overcast.share < 0.05, "share {}", overcast.share);
        assert!(overcast.share < MIN_SUN_SHARE);
        // No light above the horizon: nothing to say.
        assert!(sun_from_sky(&sky(256, 0.0, 0.0, to_sun), Vec3::NEG_Y).is_none());
    }

    #[test]
    fn exposure_keeps_ratios_and_clips_only_the_brightest() {
        let to_sun = Vec3::new(0.0, -0.5, 0.866).normalize();
        let img = sky(256, 1.0, 20_000.0, to_sun);
        let ldr = expose(&img);
        let linear = |d: Vec3| {
            let p = direction_pixel(d, 256, 128).round();
            let v = ldr.get_pixel(p.x as u32, p.y as u32)[0] as f32 / 255.0;
            if v <= 0.04045 {
                v / 12.92
            } else {
                ((v + 0.055) / 1.055).powf(2.4)
            }
        };
        let (sky_v, ground_v) = (
            linear(Vec3::new(0.3, -0.8, -0.5)),
            linear(Vec3::new(0.0, 0.7, 0.7)),
        );
        // The ground is 0.05 of the sky in radiance and after exposure; the sun is clipped.
        assert!(sky_v < 0.99, "the sky is not clipped: {sky_v}");
        assert!(
            (ground_v / sky_v - 0.05).abs() < 0.004,
            "{ground_v} / {sky_v}"
        );
        assert_eq!(linear(to_sun), 1.0);
    }
}
