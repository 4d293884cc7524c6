//! Radiance HDR input (`.hdr`, the usual format of 360-degree sky panoramas): decoded with
//! `radiant`, exposed to 8-bit sRGB for the estimators that work on photos, and its linear
//! radiance kept, because a panorama's HDR sky says where the sun is and how strong it is
//! ([`crate::reconstruct::panorama::sky`]).

use std::io::{BufReader, Read};
use std::path::Path;

use anyhow::{Context, bail};
use glam::Vec3;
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exposure_keeps_ratios_and_clips_only_the_brightest() {
        // A sky of radiance 1 over ground of 0.05, with a sun of 20 000 in one pixel.
        let (w, h) = (64, 32);
        let mut data: Vec<Vec3> = (0..w * h)
            .map(|i| Vec3::splat(if i / w < h / 2 { 1.0 } else { 0.05 }))
            .collect();
        data[5 * w as usize + 7] = Vec3::splat(20_000.0);
        let ldr = expose(&HdrImage {
            width: w,
            height: h,
            data,
        });
        let linear = |x: u32, y: u32| {
            let v = ldr.get_pixel(x, y)[0] as f32 / 255.0;
            if v <= 0.04045 {
                v / 12.92
            } else {
                ((v + 0.055) / 1.055).powf(2.4)
            }
        };
        let (sky_v, ground_v) = (linear(30, 3), linear(30, 28));
        // The ground is 0.05 of the sky in radiance and after exposure; the sun is clipped.
        assert!(sky_v < 0.99, "the sky is not clipped: {sky_v}");
        assert!(
            (ground_v / sky_v - 0.05).abs() < 0.004,
            "{ground_v} / {sky_v}"
        );
        assert_eq!(linear(7, 5), 1.0);
    }
}
