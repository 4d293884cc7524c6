//! Reading the input photo: format and size checks, EXIF orientation, working resolution.

use std::io::BufReader;
use std::path::Path;

use anyhow::{Context, bail};
use image::{DynamicImage, ImageFormat, ImageReader, RgbImage};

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
        check_size(path, hdr.width, hdr.height)?;
        return Ok(Photo {
            image: super::hdr::expose(&hdr),
            exif: None,
            original_size: (hdr.width, hdr.height),
            radiance: Some(hdr),
        });
    }
    let bytes =
        std::fs::read(path).with_context(|| format!("{}: cannot be read", path.display()))?;
    let reader = ImageReader::new(std::io::Cursor::new(&bytes))
        .with_guessed_format()
        .with_context(|| format!("{}: cannot be read", path.display()))?;
    let Some(format) = reader.format() else {
        bail!(
            "{}: is not an image (no known image format): give a JPEG or PNG photo",
            path.display()
        );
    };
    let (w, h) = reader.into_dimensions().map_err(|e| {
        anyhow::anyhow!(
            "{}: is not an image streetlife can read ({e}): give a JPEG, PNG or Radiance HDR photo",
            path.display()
        )
    })?;
    check_size(path, w, h)?;
    // The JPEG decoder fills a cut-off file's missing rows with grey and says nothing.
    if format == ImageFormat::Jpeg
        && let Err(e) = jpeg_is_complete(&bytes)
    {
        bail!(
            "{}: is a truncated or corrupt JPEG ({e}): copy or export the photo again",
            path.display()
        );
    }
    let img = ImageReader::with_format(std::io::Cursor::new(&bytes), format)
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

/// The widest and tallest a perspective photo may be (a 4:1 strip is already a panorama's
/// crop; wider is no camera's frame): `--panorama` takes 2:1 360-degree images.
pub const MAX_ASPECT: f32 = 4.0;

/// The shorter side a photo must keep at the working resolution, pixels (below it the ground
/// is a few rows and nothing can be estimated).
pub const MIN_WORKING_SIDE: u32 = 32;

/// The rules a perspective photo follows beyond [`check_size`]: an aspect ratio a camera
/// makes, and enough pixels at the working resolution (`max_side`).
pub fn check_perspective(path: &Path, w: u32, h: u32, max_side: u32) -> anyhow::Result<()> {
    let aspect = w.max(h) as f32 / w.min(h).max(1) as f32;
    if aspect > MAX_ASPECT && w >= h {
        bail!(
            "{}: is {w}x{h}, {aspect:.1}:1, wider than any camera's frame (at most {MAX_ASPECT}:1): crop it to the street, or give a 2:1 equirectangular 360 image with --panorama",
            path.display()
        );
    } else if aspect > MAX_ASPECT {
        bail!(
            "{}: is {w}x{h}, 1:{aspect:.1}, taller than any camera's frame (at most 1:{MAX_ASPECT}): crop it to the street (a stitched or scrolling screenshot is no photo)",
            path.display()
        );
    }
    let s = (max_side as f32 / w.max(h) as f32).min(1.0);
    let short = (w.min(h) as f32 * s).round() as u32;
    if short < MIN_WORKING_SIDE {
        bail!(
            "{}: is {w}x{h}, {short} px on its shorter side at the working size (--max-side {max_side}): at least {MIN_WORKING_SIDE} px are needed; give a larger photo or a larger --max-side",
            path.display()
        );
    }
    Ok(())
}

/// Whether a JPEG's entropy-coded data runs to its end-of-image marker: walks the marker
/// segments (each with its length) and, after each start of scan, the scan data up to the
/// next marker (0xFF 0x00 is a stuffed byte, 0xFF 0xD0-D7 a restart). A file cut anywhere
/// before its EOI is an error.
pub fn jpeg_is_complete(bytes: &[u8]) -> Result<(), String> {
    if bytes.len() < 4 || bytes[0] != 0xFF || bytes[1] != 0xD8 {
        return Err("no start-of-image marker".into());
    }
    let mut i = 2;
    loop {
        // Fill bytes (0xFF runs) may precede a marker.
        while i < bytes.len() && bytes[i] == 0xFF && bytes.get(i + 1) == Some(&0xFF) {
            i += 1;
        }
        if i + 1 >= bytes.len() {
            return Err(format!(
                "it ends after {} bytes, before its end-of-image marker",
                bytes.len()
            ));
        }
        if bytes[i] != 0xFF {
            return Err(format!("no marker at byte {i}"));
        }
        let marker = bytes[i + 1];
        i += 2;
        match marker {
            0xD9 => return Ok(()),
            0x01 | 0xD0..=0xD7 => continue,
            _ => {}
        }
        let Some(len) = bytes
            .get(i..i + 2)
            .map(|b| u16::from_be_bytes([b[0], b[1]]) as usize)
        else {
            return Err(format!("it ends inside a marker segment at byte {i}"));
        };
        if len < 2 || i + len > bytes.len() {
            return Err(format!("it ends inside a marker segment at byte {i}"));
        }
        i += len;
        if marker == 0xDA {
            // Scan data: up to the next marker that is not a stuffed byte or a restart.
            loop {
                match bytes.get(i..i + 2) {
                    None => {
                        return Err(format!(
                            "it ends after {} bytes, inside its image data",
                            bytes.len()
                        ));
                    }
                    Some([0xFF, m]) if *m != 0x00 && !(0xD0..=0xD7).contains(m) && *m != 0xFF => {
                        break;
                    }
                    _ => i += 1,
                }
            }
        }
    }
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

    fn jpeg_bytes(w: u32, h: u32) -> Vec<u8> {
        let img = RgbImage::from_fn(w, h, |x, y| image::Rgb([(x * 7) as u8, (y * 5) as u8, 90]));
        let mut out = Vec::new();
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, 90)
            .encode_image(&img)
            .unwrap();
        out
    }

    #[test]
    fn a_whole_jpeg_is_complete_and_a_cut_one_is_not() {
        let bytes = jpeg_bytes(64, 48);
        assert_eq!(jpeg_is_complete(&bytes), Ok(()));
        for keep in [bytes.len() / 3, bytes.len() / 2, bytes.len() - 2, 300, 3] {
            let e = jpeg_is_complete(&bytes[..keep]).unwrap_err();
            assert!(e.contains("ends") || e.contains("marker"), "{keep}: {e}");
        }
        // Trailing bytes after the end-of-image marker (some cameras write them) are fine.
        let mut padded = bytes.clone();
        padded.extend_from_slice(&[0, 0, 0]);
        assert_eq!(jpeg_is_complete(&padded), Ok(()));
    }

    #[test]
    fn strips_and_slivers_are_not_photos() {
        let p = Path::new("strip.png");
        let e = check_perspective(p, 12_000, 40, 2048)
            .unwrap_err()
            .to_string();
        assert!(e.contains("strip.png") && e.contains("--panorama"), "{e}");
        // A sliver on its end is too tall, not too wide, and no panorama.
        let e = check_perspective(p, 300, 4000, 2048)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("1:13.3, taller") && !e.contains("--panorama"),
            "{e}"
        );
        let e = check_perspective(p, 1600, 480, 100)
            .unwrap_err()
            .to_string();
        assert!(e.contains("--max-side"), "{e}");
        assert!(
            check_perspective(p, 1242, 375, 2048).is_ok(),
            "KITTI's 3.3:1"
        );
        assert!(check_perspective(p, 3264, 2448, 2048).is_ok());
    }

    #[test]
    fn working_resolution_caps_the_longer_side() {
        let (img, s) = to_working_resolution(RgbImage::new(4000, 3000), 2000);
        assert_eq!(img.dimensions(), (2000, 1500));
        assert!((s - 0.5).abs() < 1e-6);
    }
}
