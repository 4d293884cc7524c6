//! Reading the input photo: format and size checks, EXIF orientation, working resolution.

use std::io::BufReader;
use std::path::Path;

use anyhow::{Context, bail};
use image::{DynamicImage, ImageReader, RgbImage};

use crate::scene::io::MAX_SIDE;

/// A decoded photo upright, with what its EXIF said.
pub struct Photo {
    pub image: RgbImage,
    pub exif: Option<exif::Exif>,
    /// Size before any resize to the working resolution.
    pub original_size: (u32, u32),
    /// The linear radiance of an HDR input (its `image` is an 8-bit exposure of it).
    pub radiance: Option<super::hdr::HdrImage>,
}

/// Open a photo, check it, turn it upright from its EXIF orientation.
pub fn load(path: &Path) -> anyhow::Result<Photo> {
    if !path.exists() {
        bail!(
            "{}: no such file: give the path of a JPEG or PNG photo",
            path.display()
        );
    }
    if super::hdr::is_hdr(path) {
        let hdr = super::hdr::load(path)?;
        return Ok(Photo {
            image: super::hdr::expose(&hdr),
            exif: None,
            original_size: (hdr.width, hdr.height),
            radiance: Some(hdr),
        });
    }
    let reader = ImageReader::open(path)
        .with_context(|| format!("{}: cannot be opened", path.display()))?
        .with_guessed_format()
        .with_context(|| format!("{}: cannot be read", path.display()))?;
    if reader.format().is_none() {
        bail!(
            "{}: is not an image (no known image format): give a JPEG or PNG photo",
            path.display()
        );
    }
    let (w, h) = reader.into_dimensions().map_err(|e| {
        anyhow::anyhow!(
            "{}: is not an image streetlife can read ({e}): give a JPEG, PNG or Radiance HDR photo",
            path.display()
        )
    })?;
    check_size(path, w, h)?;
    let img = ImageReader::open(path)?
        .with_guessed_format()?
        .decode()
        .with_context(|| {
            format!(
                "{}: cannot be decoded (truncated or corrupt?): re-export the photo",
                path.display()
            )
        })?;
    let exif = read_exif(path);
    let orientation = exif
        .as_ref()
        .and_then(|e| e.get_field(exif::Tag::Orientation, exif::In::PRIMARY))
        .and_then(|f| f.value.get_uint(0))
        .unwrap_or(1);
    let img = apply_orientation(img, orientation);
    Ok(Photo {
        original_size: (img.width(), img.height()),
        image: img.to_rgb8(),
        exif,
        radiance: None,
    })
}

/// The size rules every input image follows.
pub fn check_size(path: &Path, w: u32, h: u32) -> anyhow::Result<()> {
    if w == 0 || h == 0 {
        bail!(
            "{}: is {w}x{h}, an empty image: give a real photo",
            path.display()
        );
    }
    if w > MAX_SIDE || h > MAX_SIDE {
        bail!(
            "{}: is {w}x{h}, larger than {MAX_SIDE} px a side: downscale it first (e.g. `convert in.jpg -resize 4000x4000 out.jpg`)",
            path.display()
        );
    }
    if w < 16 || h < 16 {
        bail!(
            "{}: is {w}x{h}, too small to reconstruct (16 px a side at least)",
            path.display()
        );
    }
    Ok(())
}

fn read_exif(path: &Path) -> Option<exif::Exif> {
    let file = std::fs::File::open(path).ok()?;
    exif::Reader::new()
        .read_from_container(&mut BufReader::new(file))
        .ok()
}

/// EXIF orientation 1..=8 to an upright image.
pub fn apply_orientation(img: DynamicImage, orientation: u32) -> DynamicImage {
    match orientation {
        2 => img.fliph(),
        3 => img.rotate180(),
        4 => img.flipv(),
        5 => img.rotate90().fliph(),
        6 => img.rotate90(),
        7 => img.rotate270().fliph(),
        8 => img.rotate270(),
        _ => img,
    }
}

/// Resize so that the longer side is at most `max_side`; returns the scale applied.
pub fn to_working_resolution(img: RgbImage, max_side: u32) -> (RgbImage, f32) {
    let (w, h) = img.dimensions();
    let longest = w.max(h);
    if longest <= max_side {
        return (img, 1.0);
    }
    let s = max_side as f32 / longest as f32;
    let (nw, nh) = (
        ((w as f32 * s).round() as u32).max(1),
        ((h as f32 * s).round() as u32).max(1),
    );
    let resized = image::imageops::resize(&img, nw, nh, image::imageops::FilterType::Triangle);
    (resized, nw as f32 / w as f32)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn orientation_six_turns_portrait_data_upright() {
        let img = DynamicImage::ImageRgb8(RgbImage::new(4, 2));
        let out = apply_orientation(img, 6);
        assert_eq!((out.width(), out.height()), (2, 4));
    }

    #[test]
    fn sizes_outside_the_rules_are_refused_with_the_file_name() {
        let p = Path::new("x.jpg");
        assert!(
            check_size(p, 0, 0)
                .unwrap_err()
                .to_string()
                .contains("x.jpg")
        );
        assert!(
            check_size(p, 12_001, 10)
                .unwrap_err()
                .to_string()
                .contains("12000")
        );
        assert!(check_size(p, 640, 480).is_ok());
    }

    #[test]
    fn working_resolution_caps_the_longer_side() {
        let (img, s) = to_working_resolution(RgbImage::new(4000, 3000), 2000);
        assert_eq!(img.dimensions(), (2000, 1500));
        assert!((s - 0.5).abs() < 1e-6);
    }
}
