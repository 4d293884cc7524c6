//! The sun's direction from the photo itself (SunCompass, Hadfield 2024: a ResNet-18 that says
//! where the sun is relative to the camera, as (forward, left) on the ground, from a 224 px
//! crop; `scripts/convert_suncompass.py` makes the ONNX file).
//!
//! As SunCompass runs it: the photo scaled to [`WORK_SIDE`] on its longer side (or, for a
//! photo so wide that its height would fall under a crop, to [`CROP`] on its shorter side:
//! KITTI's 1242x375 frames; Havana's 638x235 enlarged by 1.28 to 814x300, at most
//! [`MAX_ENLARGE`]), square crops of [`CROP`] px on a grid (at most [`STRIDE`] apart), each
//! crop's centre 7/8 resized to 224 and normalised with ImageNet's statistics, and the median
//! over crops of each component. How much the crops agree (the median's length against the mean
//! length) is its confidence.
//!
//! Each crop is also run mirrored, its answer mirrored back (left becomes right): the sun of
//! a mirrored photo is the mirror of its sun, and the network alone does not know it (it leans
//! to a sun behind on the right). On the sun set's 40 real-sky views this took the model's
//! mean azimuth error from 63 to 47 degrees, and on the three test photos whose EXIF gives
//! the sun from 65 to 44 (BENCHMARKS.md).

use std::path::Path;

use anyhow::bail;
use image::RgbImage;
use ort::value::Tensor;

use super::manifest::ModelEntry;
use super::session::{Normalisation, Runner};

/// Longer side of the photo the crops are taken from, pixels (SunCompass's frames: 640x480).
pub const WORK_SIDE: u32 = 640;
/// Side of a crop, and the grid's step, pixels.
pub const CROP: u32 = 300;
pub const STRIDE: u32 = 85;
/// A photo whose shorter side is under [`CROP`] at [`WORK_SIDE`] is enlarged to it, by at most
/// this much (Havana's 638x235 by 1.28); a smaller one is too small to say.
pub const MAX_ENLARGE: f32 = 2.0;
/// The network's input side.
const INPUT: u32 = 224;

const HINT: &str = "expected the SunCompass export (pixel_values [N, 3, 224, 224] -> sun [N, 2]), see models/README.md; --no-sun-model goes on without";

/// The sun as the network sees it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LearnedSun {
    /// Azimuth clockwise from the view direction, seen from above, degrees (0..360).
    pub azimuth_deg: f32,
    /// Agreement of the crops, 0..1: the median (forward, left)'s length over the crops' mean
    /// length (crops that point every way give a short median).
    pub agreement: f32,
    /// The photo's crops (each also run mirrored).
    pub crops: usize,
}

pub struct SunDirectionEstimator {
    runner: Runner,
    entry: ModelEntry,
}

impl SunDirectionEstimator {
    pub fn load(path: &Path, entry: &ModelEntry) -> anyhow::Result<Self> {
        let runner = Runner::open(
            path,
            "sun-direction model",
            &[&entry.input.name],
            &[&entry.output.name],
            HINT,
        )?;
        Ok(Self {
            runner,
            entry: entry.clone(),
        })
    }

    /// The sun's direction in `photo`, and the inference time (s).
    pub fn estimate(&mut self, photo: &RgbImage) -> anyhow::Result<(LearnedSun, f64)> {
        let mut crops = crops(photo);
        if crops.is_empty() {
            bail!(
                "sun-direction model: the photo ({}x{}) is too small for a {CROP} px crop at {WORK_SIDE} px",
                photo.width(),
                photo.height()
            );
        }
        let plain = crops.len();
        let mirrored: Vec<RgbImage> = crops.iter().map(image::imageops::flip_horizontal).collect();
        crops.extend(mirrored);
        let norm = Normalisation::IMAGENET;
        let plane = (INPUT * INPUT) as usize;
        let mut data = vec![0f32; crops.len() * 3 * plane];
        for (n, crop) in crops.iter().enumerate() {
            for (i, p) in crop.pixels().enumerate() {
                for c in 0..3 {
                    data[(n * 3 + c) * plane + i] = norm.apply(p[c], c);
                }
            }
        }
        let tensor = Tensor::<f32>::from_array((
            vec![crops.len() as i64, 3, INPUT as i64, INPUT as i64],
            data.into_boxed_slice(),
        ))?;
        let (name, out) = (
            self.entry.input.name.clone(),
            self.entry.output.name.clone(),
        );
        let outputs = self.runner.run(vec![(name.as_str(), tensor)])?;
        let (shape, values) = outputs[out.as_str()].try_extract_tensor::<f32>()?;
        if shape[..] != [crops.len() as i64, 2] {
            bail!(
                "sun-direction model: output of shape {:?}, expected [{}, 2]; {HINT}",
                &shape[..],
                crops.len()
            );
        }
        let pairs: Vec<(f32, f32)> = values
            .chunks(2)
            .enumerate()
            .map(|(n, v)| {
                if n < plain {
                    (v[0], v[1])
                } else {
                    (v[0], -v[1])
                }
            })
            .collect();
        drop(outputs);
        let sun = LearnedSun {
            crops: plain,
            ..combine(&pairs)
        };
        Ok((sun, self.runner.last_seconds))
    }
}

/// The network's inputs: [`CROP`] px squares on a grid over the photo at [`WORK_SIDE`], each
/// one's centre 7/8 (SunCompass's ImageNet preset: resize to 256, crop 224) at 224 px.
pub fn crops(photo: &RgbImage) -> Vec<RgbImage> {
    use image::imageops::{FilterType, crop_imm, resize};
    let (w, h) = photo.dimensions();
    let scale =
        (WORK_SIDE as f32 / w.max(h) as f32).max((CROP as f32 / w.min(h) as f32).min(MAX_ENLARGE));
    let (sw, sh) = (
        (w as f32 * scale).round() as u32,
        (h as f32 * scale).round() as u32,
    );
    if sw < CROP || sh < CROP {
        return Vec::new();
    }
    let small = resize(photo, sw, sh, FilterType::Triangle);
    // Evenly spaced, at most STRIDE apart, from edge to edge: the grid of a mirrored photo is
    // the mirror of its grid (within a pixel's rounding).
    let starts = |n: u32| -> Vec<u32> {
        let last = n - CROP;
        let steps = last.div_ceil(STRIDE);
        (0..=steps)
            .map(|i| (i * last + steps / 2).checked_div(steps).unwrap_or(0))
            .collect()
    };
    let inner = CROP * 7 / 8;
    let margin = (CROP - inner) / 2;
    let mut out = Vec::new();
    for &y in &starts(sh) {
        for &x in &starts(sw) {
            let c = crop_imm(&small, x + margin, y + margin, inner, inner).to_image();
            out.push(resize(&c, INPUT, INPUT, FilterType::Triangle));
        }
    }
    out
}

/// The median (forward, left) over crops as an azimuth clockwise from the view, and how much
/// the crops agree.
pub fn combine(pairs: &[(f32, f32)]) -> LearnedSun {
    let median = |mut v: Vec<f32>| {
        v.sort_by(f32::total_cmp);
        let n = v.len();
        if n % 2 == 1 {
            v[n / 2]
        } else {
            0.5 * (v[n / 2 - 1] + v[n / 2])
        }
    };
    let f = median(pairs.iter().map(|p| p.0).collect());
    let l = median(pairs.iter().map(|p| p.1).collect());
    let mean_len = pairs.iter().map(|p| p.0.hypot(p.1)).sum::<f32>() / pairs.len().max(1) as f32;
    LearnedSun {
        // Left is counter-clockwise seen from above: clockwise azimuth is minus atan2(left, forward).
        azimuth_deg: (-l.atan2(f).to_degrees()).rem_euclid(360.0),
        agreement: (f.hypot(l) / mean_len.max(1e-6)).min(1.0),
        crops: pairs.len(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn forward_and_left_become_a_clockwise_azimuth() {
        let ahead = combine(&[(1.0, 0.0), (0.9, 0.1), (0.95, -0.1)]);
        assert!(
            ahead.azimuth_deg < 5.0 || ahead.azimuth_deg > 355.0,
            "{ahead:?}"
        );
        assert!(ahead.agreement > 0.9);
        // The sun on the left is 270 degrees clockwise from the view.
        let left = combine(&[(0.0, 1.0), (0.1, 0.8), (-0.1, 0.9)]);
        assert!((left.azimuth_deg - 270.0).abs() < 8.0, "{left:?}");
        // Behind and to the right: 135.
        let behind_right = combine(&[(-0.7, -0.7)]);
        assert!(
            (behind_right.azimuth_deg - 135.0).abs() < 1e-3,
            "{behind_right:?}"
        );
        // Crops that point every way agree little.
        let scattered = combine(&[(1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0), (0.1, 0.0)]);
        assert!(scattered.agreement < 0.2, "{scattered:?}");
    }

    #[test]
    fn crops_cover_the_photo_at_the_networks_size() {
        let photo = RgbImage::new(1280, 960);
        let c = crops(&photo);
        // 640x480: 5 columns (0, 85, 170, 255, 340) by 3 rows (0, 85, 170, plus 180).
        assert_eq!(c.len(), 5 * 4);
        assert!(c.iter().all(|c| c.dimensions() == (INPUT, INPUT)));
        assert!(crops(&RgbImage::new(400, 100)).is_empty());
        // A wide frame keeps a crop's height: KITTI's 1242x375 at 994x300, one row of 10.
        let wide = crops(&RgbImage::new(1242, 375));
        assert_eq!(wide.len(), 10);
        // A frame too low for a crop is enlarged to one, by at most two: Havana's 638x235 at
        // 814x300 (starts 0, 85, ..., 510, plus 514); 400x100 would need four.
        assert_eq!(crops(&RgbImage::new(638, 235)).len(), 8);
    }
}
