//! Metric monocular depth (Depth Anything V2 metric, ZoeDepth exports): the ground plane is fit
//! to it (see `reconstruct::plane::fit_plane`) and standing things take their depth from it.
//!
//! Pre-processing: the photo resized to the model's input (static, else the manifest's size
//! rounded to its multiple), normalised; the output (metres times the manifest's scale, shape
//! [1, H, W] or [1, 1, H, W]) is resized bilinearly back to the photo.

use std::path::Path;

use anyhow::bail;
use image::{ImageBuffer, Luma, RgbImage};

use super::manifest::ModelEntry;
use super::session::{Runner, nchw, static_size};
use crate::scene::DepthMap;

pub struct DepthEstimator {
    runner: Runner,
    entry: ModelEntry,
}

const HINT: &str = "expected a metric depth export (pixel_values -> predicted_depth in metres), see models/models.toml; --no-depth-model goes on without";

impl DepthEstimator {
    pub fn load(path: &Path, entry: &ModelEntry) -> anyhow::Result<Self> {
        let runner = Runner::open(
            path,
            "depth model",
            &[&entry.input.name],
            &[&entry.output.name],
            HINT,
        )?;
        Ok(Self {
            runner,
            entry: entry.clone(),
        })
    }

    /// Depth along the optical axis in metres at every photo pixel, and the inference time (s).
    pub fn estimate(&mut self, photo: &RgbImage) -> anyhow::Result<(DepthMap, f64)> {
        let (w, h) = photo.dimensions();
        let spec = &self.entry.input;
        let (iw, ih) = self
            .runner
            .input_shape(&spec.name)
            .and_then(|s| static_size(&s))
            .unwrap_or_else(|| {
                let m = spec.multiple.max(1);
                let round = |v: u32| v.div_ceil(m) * m;
                (
                    round(spec.width.unwrap_or(w)),
                    round(spec.height.unwrap_or(h)),
                )
            });
        let input = image::imageops::resize(photo, iw, ih, image::imageops::FilterType::Triangle);
        let tensor = nchw(&input, &spec.normalisation())?;
        let (name, out_name, scale) = (
            spec.name.clone(),
            self.entry.output.name.clone(),
            self.entry.output.scale,
        );
        let model_path = self.runner.path.display().to_string();
        let outputs = self.runner.run(vec![(name.as_str(), tensor)])?;
        let (shape, values) = outputs[out_name.as_str()].try_extract_tensor::<f32>()?;
        let (ow, oh) = match shape[..] {
            [_, oh, ow] | [_, 1, oh, ow] => (ow as u32, oh as u32),
            _ => bail!(
                "depth model {}: output of shape {:?}, expected [1, H, W] or [1, 1, H, W]",
                model_path,
                &shape[..]
            ),
        };
        let raw: ImageBuffer<Luma<f32>, Vec<f32>> = ImageBuffer::from_raw(
            ow,
            oh,
            values.iter().map(|&v| (v * scale).max(0.0)).collect(),
        )
        .expect("the shape was checked");
        drop(outputs);
        let depth = resize_bilinear(&raw, w, h);
        Ok((depth, self.runner.last_seconds))
    }
}

/// Bilinear resize of a float map, pixel centres aligned (`image`'s resize clamps f32 to 0..1).
pub fn resize_bilinear(src: &ImageBuffer<Luma<f32>, Vec<f32>>, w: u32, h: u32) -> DepthMap {
    let (sw, sh) = src.dimensions();
    let (fx, fy) = (sw as f32 / w as f32, sh as f32 / h as f32);
    DepthMap::from_fn(w, h, |x, y| {
        let sx = ((x as f32 + 0.5) * fx - 0.5).clamp(0.0, sw as f32 - 1.0);
        let sy = ((y as f32 + 0.5) * fy - 0.5).clamp(0.0, sh as f32 - 1.0);
        let (x0, y0) = (sx.floor() as u32, sy.floor() as u32);
        let (x1, y1) = ((x0 + 1).min(sw - 1), (y0 + 1).min(sh - 1));
        let (tx, ty) = (sx - x0 as f32, sy - y0 as f32);
        let v = |xx: u32, yy: u32| src.get_pixel(xx, yy)[0];
        let top = v(x0, y0) * (1.0 - tx) + v(x1, y0) * tx;
        let bottom = v(x0, y1) * (1.0 - tx) + v(x1, y1) * tx;
        Luma([top * (1.0 - ty) + bottom * ty])
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bilinear_keeps_values_above_one_and_linear_ramps() {
        let src = DepthMap::from_fn(4, 2, |x, _| Luma([10.0 * x as f32]));
        let up = resize_bilinear(&src, 8, 4);
        // Output pixel 3 samples source x = 1.25.
        assert!((up.get_pixel(3, 1)[0] - 12.5).abs() < 1e-4);
        assert_eq!(up.get_pixel(0, 0)[0], 0.0);
        assert_eq!(up.get_pixel(7, 3)[0], 30.0);
    }
}
