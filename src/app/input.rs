//! What the user points `view`, `record` and `simulate` at: a scene folder, a panorama folder,
//! a photo, a panorama image (2:1), or nothing (the demo).

use std::path::Path;
use std::sync::Arc;

use anyhow::Context;

use crate::demo::{self, DemoParams};
use crate::reconstruct::{self, ReconstructOptions};
use crate::scene::{Rig, io};

/// Load a scene folder or a panorama folder (all six faces, one world), reconstruct a photo
/// or a panorama image, or render the built-in demo when `input` is None.
pub fn resolve(input: Option<&Path>, reconstruct_opts: &ReconstructOptions) -> anyhow::Result<Rig> {
    let single = |s| Ok(Rig::single(Arc::new(s)));
    match input {
        None => {
            tracing::info!("no input: rendering the built-in demo street");
            single(demo::render(&DemoParams::default()))
        }
        Some(p) if p.join("panorama.json").is_file() => {
            let rig = reconstruct::panorama::rig::load(p)
                .with_context(|| format!("cannot load the panorama {}", p.display()))?;
            tracing::info!(
                "{} is a panorama: one world seen by its six faces (give a face folder, e.g. {}, for one perspective view)",
                p.display(),
                p.join("front").display()
            );
            Ok(rig)
        }
        Some(p) if p.is_dir() => single(io::load(p)?),
        Some(p) if p.is_file() && is_panorama(p) => {
            tracing::info!(
                "reconstructing {} as a 360-degree panorama (an .hdr, or 2:1 with its left and right edges meeting; for a flat photo, reconstruct it into a folder without --panorama and give that)",
                p.display()
            );
            let pano = reconstruct::panorama::reconstruct_panorama(p, reconstruct_opts)
                .with_context(|| format!("cannot reconstruct the panorama {}", p.display()))?;
            reconstruct::panorama::rig::from_panorama(pano)
        }
        Some(p) if p.exists() => {
            tracing::info!("reconstructing {}", p.display());
            single(
                reconstruct::reconstruct(p, reconstruct_opts)
                    .with_context(|| format!("cannot reconstruct {}", p.display()))?,
            )
        }
        Some(p) => anyhow::bail!("{}: no such scene folder or photo", p.display()),
    }
}

/// Whether an image is a 360-degree panorama: an .hdr, or twice as wide as high with its left
/// and right edges meeting (street photos are often 2:1 too: Cityscapes' are).
pub fn is_panorama(p: &Path) -> bool {
    if p.extension().is_some_and(|e| e.eq_ignore_ascii_case("hdr")) {
        return true;
    }
    if !image::image_dimensions(p).is_ok_and(|(w, h)| w == 2 * h) {
        return false;
    }
    image::open(p).is_ok_and(|img| wraps_around(&img.to_rgb8()))
}

/// The seam between the last and the first column is no worse than neighbouring columns
/// usually differ: an equirectangular image goes on across it.
pub fn wraps_around(img: &image::RgbImage) -> bool {
    let (w, h) = img.dimensions();
    if w < 4 {
        return false;
    }
    let diff = |a: u32, b: u32| -> f32 {
        (0..h)
            .map(|y| {
                let (p, q) = (img.get_pixel(a, y), img.get_pixel(b, y));
                (0..3)
                    .map(|c| (p[c] as f32 - q[c] as f32).abs())
                    .sum::<f32>()
            })
            .sum::<f32>()
            / h as f32
    };
    let neighbours = (diff(0, 1) + diff(w - 2, w - 1) + diff(w / 2, w / 2 + 1)) / 3.0;
    diff(w - 1, 0) <= 2.0 * neighbours + 3.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_panorama_wraps_around_and_a_street_photo_does_not() {
        // A smooth horizontal ramp that comes back to its start (cosine), and one that does not.
        let pano = image::RgbImage::from_fn(64, 32, |x, _| {
            let v = 128.0 + 100.0 * (std::f32::consts::TAU * x as f32 / 64.0).cos();
            image::Rgb([v as u8; 3])
        });
        let street = image::RgbImage::from_fn(64, 32, |x, _| image::Rgb([(x * 4) as u8; 3]));
        assert!(wraps_around(&pano));
        assert!(!wraps_around(&street));
    }
}
