//! Learned inpainting (LaMa exports): the holes left by people and vehicles filled.
//!
//! Each hole (a connected group of masked pixels, by bounding box) is cut out with as much
//! context again around it, as a square, resized to the model's input, filled, resized back and
//! pasted into the hole only; the outer 3 pixels of the hole blend toward the photo so that no
//! seam shows.

use std::path::Path;

use anyhow::bail;
use glam::UVec2;
use image::{GrayImage, Luma, RgbImage};
use ort::value::Tensor;

use super::manifest::ModelEntry;
use super::session::{Runner, nchw, static_size};

pub struct LamaInpainter {
    runner: Runner,
    entry: ModelEntry,
    mask_name: String,
}

const HINT: &str = "expected a LaMa export (image, mask -> output 0..255), see models/models.toml; --no-inpainting-model uses PatchMatch";

/// Pixels of blending at the hole's border.
const FEATHER: f32 = 3.0;

impl LamaInpainter {
    pub fn load(path: &Path, entry: &ModelEntry) -> anyhow::Result<Self> {
        let Some(mask_name) = entry.input.mask.clone() else {
            bail!("{}: the manifest names no mask input", entry.name);
        };
        let runner = Runner::open(
            path,
            "inpainting model",
            &[&entry.input.name, &mask_name],
            &[&entry.output.name],
            HINT,
        )?;
        Ok(Self {
            runner,
            entry: entry.clone(),
            mask_name,
        })
    }

    /// `photo` with the pixels where `hole` > 127 filled; the inference time (s).
    pub fn inpaint(
        &mut self,
        photo: &RgbImage,
        hole: &GrayImage,
    ) -> anyhow::Result<(RgbImage, f64)> {
        let (w, h) = photo.dimensions();
        if hole.dimensions() != (w, h) {
            bail!(
                "the hole mask is {:?}, the photo {w}x{h}",
                hole.dimensions()
            );
        }
        let n = self
            .runner
            .input_shape(&self.entry.input.name)
            .and_then(|s| static_size(&s))
            .map(|(a, _)| a)
            .or(self.entry.input.width)
            .unwrap_or(512);
        let mut out = photo.clone();
        let mut seconds = 0.0;
        for (lo, hi) in hole_boxes(hole) {
            // A square with the hole in its middle and as much context again.
            let side = ((hi - lo).max_element() * 2).max(n / 4).min(w.max(h));
            let (cw, ch) = (side.min(w), side.min(h));
            let centre = (lo + hi) / 2;
            let x0 = centre.x.saturating_sub(cw / 2).min(w - cw);
            let y0 = centre.y.saturating_sub(ch / 2).min(h - ch);
            let crop = image::imageops::crop_imm(photo, x0, y0, cw, ch).to_image();
            let mcrop = image::imageops::crop_imm(hole, x0, y0, cw, ch).to_image();
            let input = image::imageops::resize(&crop, n, n, image::imageops::FilterType::Triangle);
            let minput =
                image::imageops::resize(&mcrop, n, n, image::imageops::FilterType::Nearest);
            let image_t = nchw(&input, &self.entry.input.normalisation())?;
            let mask_t = Tensor::<f32>::from_array((
                vec![1i64, 1, n as i64, n as i64],
                minput
                    .pixels()
                    .map(|p| if p[0] > 127 { 1.0 } else { 0.0 })
                    .collect::<Vec<f32>>()
                    .into_boxed_slice(),
            ))?;
            let (iname, oname, scale) = (
                self.entry.input.name.clone(),
                self.entry.output.name.clone(),
                self.entry.output.scale,
            );
            let mname = self.mask_name.clone();
            let model_path = self.runner.path.display().to_string();
            let outputs = self
                .runner
                .run(vec![(iname.as_str(), image_t), (mname.as_str(), mask_t)])?;
            let (shape, v) = outputs[oname.as_str()].try_extract_tensor::<f32>()?;
            if shape[..] != [1, 3, n as i64, n as i64] {
                bail!(
                    "inpainting model {}: output of shape {:?}, expected [1, 3, {n}, {n}]",
                    model_path,
                    &shape[..]
                );
            }
            let plane = (n * n) as usize;
            let filled = RgbImage::from_fn(n, n, |x, y| {
                let i = (y * n + x) as usize;
                image::Rgb(std::array::from_fn(|c| {
                    (v[c * plane + i] * scale).round().clamp(0.0, 255.0) as u8
                }))
            });
            drop(outputs);
            seconds += self.runner.last_seconds;
            let back =
                image::imageops::resize(&filled, cw, ch, image::imageops::FilterType::Triangle);
            let inside = inside_distance(&mcrop);
            for y in 0..ch {
                for x in 0..cw {
                    let d = inside[(y * cw + x) as usize];
                    if d == 0 {
                        continue;
                    }
                    let a = (d as f32 / FEATHER).min(1.0);
                    let (p, q) = (photo.get_pixel(x0 + x, y0 + y), back.get_pixel(x, y));
                    out.put_pixel(
                        x0 + x,
                        y0 + y,
                        image::Rgb(std::array::from_fn(|c| {
                            (p[c] as f32 * (1.0 - a) + q[c] as f32 * a).round() as u8
                        })),
                    );
                }
            }
        }
        Ok((out, seconds))
    }
}

/// Bounding boxes (min inclusive, max exclusive) of the mask's connected parts (8-connected).
pub fn hole_boxes(mask: &GrayImage) -> Vec<(UVec2, UVec2)> {
    let (w, h) = mask.dimensions();
    connected_boxes(w, h, |k| mask.as_raw()[k] > 127)
}

/// Bounding boxes (min inclusive, max exclusive) of the 8-connected parts of the pixels of a
/// `w` x `h` image (row-major index) for which `is_hole` holds.
pub fn connected_boxes(w: u32, h: u32, is_hole: impl Fn(usize) -> bool) -> Vec<(UVec2, UVec2)> {
    let mut boxes = Vec::new();
    crate::scene::parts::for_each_part(w, h, is_hole, |part| {
        let (mut lo, mut hi) = (UVec2::splat(u32::MAX), UVec2::ZERO);
        for &i in part {
            let p = UVec2::new(i % w, i / w);
            lo = lo.min(p);
            hi = hi.max(p + 1);
        }
        boxes.push((lo, hi));
    });
    boxes
}

/// For each pixel, 0 outside the mask, else its chessboard distance to the nearest unmasked
/// pixel (or the crop's edge), capped at 255.
fn inside_distance(mask: &GrayImage) -> Vec<u8> {
    let (w, h) = mask.dimensions();
    let (w, h) = (w as usize, h as usize);
    let mut d: Vec<u8> = mask
        .pixels()
        .map(|p: &Luma<u8>| if p[0] > 127 { 255 } else { 0 })
        .collect();
    // Two raster passes (forward, then backward), each looking at the neighbours already
    // visited.
    for pass in 0..2 {
        for step in 0..w * h {
            let i = if pass == 0 { step } else { w * h - 1 - step };
            if d[i] == 0 {
                continue;
            }
            let (x, y) = (i % w, i / w);
            let mut best = d[i];
            for (dx, dy) in [(-1i32, 0i32), (0, -1), (-1, -1), (1, -1)] {
                let (dx, dy) = if pass == 0 { (dx, dy) } else { (-dx, -dy) };
                let (nx, ny) = (x as i32 + dx, y as i32 + dy);
                let n = if nx < 0 || ny < 0 || nx >= w as i32 || ny >= h as i32 {
                    0
                } else {
                    d[ny as usize * w + nx as usize]
                };
                best = best.min(n.saturating_add(1));
            }
            d[i] = best;
        }
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_holes_two_boxes() {
        let mut m = GrayImage::new(20, 10);
        for (x, y) in [(2, 2), (3, 3), (4, 3), (15, 8)] {
            m.put_pixel(x, y, Luma([255]));
        }
        let mut b = hole_boxes(&m);
        b.sort_by_key(|(lo, _)| lo.x);
        assert_eq!(
            b,
            vec![
                (UVec2::new(2, 2), UVec2::new(5, 4)),
                (UVec2::new(15, 8), UVec2::new(16, 9))
            ]
        );
    }

    #[test]
    fn distance_inside_a_square() {
        let mut m = GrayImage::new(9, 9);
        for y in 1..8 {
            for x in 1..8 {
                m.put_pixel(x, y, Luma([255]));
            }
        }
        let d = inside_distance(&m);
        assert_eq!(d[0], 0);
        assert_eq!(d[9 + 1], 1, "the hole's outer ring");
        assert_eq!(d[4 * 9 + 4], 4, "the centre");
    }
}
