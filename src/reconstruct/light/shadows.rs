//! Photo shadows, classical: ground pixels markedly darker than the lit ground of the same kind
//! around them, with a similar chromaticity, are in shadow; the shadow ratio k is measured from
//! lit and shadowed pixels of the same ground in the same neighbourhood.
//!
//! Steps: linear luminance and chromaticity of every ground pixel; per block (about an eighth
//! of the image) and per ground label, the lit reference = the 80th percentile of luminance and
//! the median chromaticity; a pixel is shadow where its luminance is below `threshold` x the
//! reference (interpolated between blocks) and its chromaticity is within `max_chroma` of it;
//! a 3x3 majority vote removes speckle; k = the median over blocks of median(shadow) /
//! median(lit).

use glam::Vec3;
use image::{GrayImage, Luma, RgbImage};

use crate::scene::Label;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShadowParams {
    /// Shadow where luminance < threshold x the lit reference.
    pub threshold: f32,
    /// Largest chromaticity difference (in r/(r+g+b), g/(r+g+b)) from the lit reference.
    pub max_chroma: f32,
    /// Blocks across the longer side.
    pub blocks: u32,
}

impl Default for ShadowParams {
    fn default() -> Self {
        Self {
            threshold: 0.6,
            max_chroma: 0.06,
            blocks: 8,
        }
    }
}

/// The ground's shadow mask (255 = shadow) and the shadow ratio k, if both lit and shadowed
/// ground were found side by side.
pub struct PhotoShadows {
    pub mask: GrayImage,
    pub ratio: Option<f32>,
    /// Share of the ground in shadow.
    pub coverage: f32,
    /// Mean linear colour of the shadowed and of the lit ground where both lie side by side
    /// (the blocks `ratio` is measured in).
    pub shadowed_and_lit: Option<(Vec3, Vec3)>,
    /// Mean linear colour of all the ground.
    pub ground: Vec3,
}

/// A sunny photo's shadowed ground is at most this fraction of the lit ground beside it
/// (`PhotoShadows::ratio`, k = A / (A + I cos)); overcast light makes no such step. Weak
/// evidence, measured on few photos: sunny Berlin 0.57, Lund 0.66 and 0.70, KITTI 100 0.70
/// (but KITTI 50 0.79); overcast Cityscapes demo 0.73, Arezzo street 0.69, Dresden 0.57.
pub const SUNNY_MAX_K: f32 = 0.72;
/// Nor is a photo sunny whose shadows cover less of its ground than this.
pub const SUNNY_MIN_COVERAGE: f32 = 0.01;

/// Whether the photo is sunny: hard shadows lie beside lit ground of the same kind (a ratio
/// was measured, and it is a sun's, not the soft step of a cloudy day's shade).
pub fn is_sunny(found: &PhotoShadows) -> bool {
    found.coverage >= SUNNY_MIN_COVERAGE && found.ratio.is_some_and(|k| k < SUNNY_MAX_K)
}

/// An sRGB byte as linear light, 0..1.
pub fn linear(c: u8) -> f32 {
    let c = c as f32 / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// The middle value of `v` (the upper one of an even count), `None` when empty.
pub(crate) fn median(v: &mut [f32]) -> Option<f32> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f32::total_cmp);
    Some(v[v.len() / 2])
}

/// Shadows on the ground of `photo`, the ground being the pixels whose label `ground` accepts.
pub fn photo_shadows(photo: &RgbImage, labels: &GrayImage, p: &ShadowParams) -> PhotoShadows {
    let (w, h) = photo.dimensions();
    let side = (w.max(h) / p.blocks).max(8);
    let (bx, by) = (w.div_ceil(side), h.div_ceil(side));
    let kinds = [
        Label::Walkable.id(),
        Label::Drivable.id(),
        Label::Crosswalk.id(),
    ];
    let kind_of = |x: u32, y: u32| kinds.iter().position(|&k| k == labels.get_pixel(x, y)[0]);
    let lum_chroma = |x: u32, y: u32| {
        let c = photo.get_pixel(x, y).0.map(linear);
        let s = (c[0] + c[1] + c[2]).max(1e-4);
        (
            0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2],
            [c[0] / s, c[1] / s],
        )
    };
    // Lit reference per (block, kind): 80th percentile luminance, chromaticity of the brighter half.
    let nb = (bx * by) as usize;
    let mut samples: Vec<Vec<Vec<(f32, [f32; 2])>>> = vec![vec![Vec::new(); kinds.len()]; nb];
    for y in 0..h {
        for x in 0..w {
            if let Some(kind) = kind_of(x, y) {
                samples[((y / side) * bx + x / side) as usize][kind].push(lum_chroma(x, y));
            }
        }
    }
    let reference: Vec<Vec<Option<(f32, [f32; 2])>>> = samples
        .iter_mut()
        .map(|per_kind| {
            per_kind
                .iter_mut()
                .map(|s| {
                    if s.len() < 32 {
                        return None;
                    }
                    s.sort_by(|a, b| a.0.total_cmp(&b.0));
                    let lit = &s[s.len() / 2..];
                    let l = s[s.len() * 4 / 5].0;
                    let mut r: Vec<f32> = lit.iter().map(|e| e.1[0]).collect();
                    let mut g: Vec<f32> = lit.iter().map(|e| e.1[1]).collect();
                    Some((l, [median(&mut r)?, median(&mut g)?]))
                })
                .collect()
        })
        .collect();
    // The brightest reference among this block and its neighbours (a block wholly in shadow
    // takes its lit neighbour's), else the nearest one further out.
    let reference_at = |x: u32, y: u32, kind: usize| {
        let (cx, cy) = ((x / side) as i64, (y / side) as i64);
        for r in 1..4i64 {
            let mut best: Option<(f32, [f32; 2])> = None;
            for j in cy - r..=cy + r {
                for i in cx - r..=cx + r {
                    if i < 0 || j < 0 || i >= bx as i64 || j >= by as i64 {
                        continue;
                    }
                    if let Some(v) = reference[(j as u32 * bx + i as u32) as usize][kind]
                        && best.is_none_or(|b| v.0 > b.0)
                    {
                        best = Some(v);
                    }
                }
            }
            if best.is_some() {
                return best;
            }
        }
        None
    };
    let mut raw = GrayImage::new(w, h);
    for y in 0..h {
        for x in 0..w {
            let Some(kind) = kind_of(x, y) else { continue };
            let Some((lit, chroma)) = reference_at(x, y, kind) else {
                continue;
            };
            let (l, c) = lum_chroma(x, y);
            let similar = (c[0] - chroma[0]).abs().max((c[1] - chroma[1]).abs()) <= p.max_chroma;
            if l < p.threshold * lit && similar {
                raw.put_pixel(x, y, Luma([255]));
            }
        }
    }
    // 3x3 majority among ground pixels.
    let mut mask = GrayImage::new(w, h);
    let (mut shadow_px, mut ground_px) = (0usize, 0usize);
    for y in 0..h {
        for x in 0..w {
            if kind_of(x, y).is_none() {
                continue;
            }
            ground_px += 1;
            let (mut on, mut all) = (0, 0);
            for j in y.saturating_sub(1)..=(y + 1).min(h - 1) {
                for i in x.saturating_sub(1)..=(x + 1).min(w - 1) {
                    if kind_of(i, j).is_some() {
                        all += 1;
                        on += (raw.get_pixel(i, j)[0] > 0) as u32;
                    }
                }
            }
            if 2 * on > all {
                mask.put_pixel(x, y, Luma([255]));
                shadow_px += 1;
            }
        }
    }
    // k from blocks with enough of both, per kind of ground; their colours alongside.
    let mut ratios = Vec::new();
    type Side = (Vec<f32>, Vec3);
    let mut groups: Vec<Vec<(Side, Side)>> =
        vec![vec![((Vec::new(), Vec3::ZERO), (Vec::new(), Vec3::ZERO)); kinds.len()]; nb];
    let mut ground = (Vec3::ZERO, 0usize);
    for y in 0..h {
        for x in 0..w {
            if let Some(kind) = kind_of(x, y) {
                let b = &mut groups[((y / side) * bx + x / side) as usize][kind];
                let l = lum_chroma(x, y).0;
                let rgb = Vec3::from(photo.get_pixel(x, y).0.map(linear));
                ground = (ground.0 + rgb, ground.1 + 1);
                let side = if mask.get_pixel(x, y)[0] > 0 {
                    &mut b.0
                } else {
                    &mut b.1
                };
                side.0.push(l);
                side.1 += rgb;
            }
        }
    }
    let (mut shadowed_sum, mut lit_sum) = (Vec3::ZERO, Vec3::ZERO);
    for per_kind in &mut groups {
        for (shadow, lit) in per_kind.iter_mut() {
            let (ns, nl) = (shadow.0.len(), lit.0.len());
            if ns >= 64
                && nl >= 64
                && let (Some(s), Some(l)) = (median(&mut shadow.0), median(&mut lit.0))
                && l > 1e-4
            {
                ratios.push(s / l);
                shadowed_sum += shadow.1 / ns as f32;
                lit_sum += lit.1 / nl as f32;
            }
        }
    }
    let found_pairs = !ratios.is_empty();
    PhotoShadows {
        mask,
        ratio: median(&mut ratios),
        shadowed_and_lit: found_pairs.then_some((shadowed_sum, lit_sum)),
        ground: ground.0 / ground.1.max(1) as f32,
        coverage: if ground_px == 0 {
            0.0
        } else {
            shadow_px as f32 / ground_px as f32
        },
    }
}

/// Intersection over union of two masks (nonzero = set).
pub fn iou(a: &GrayImage, b: &GrayImage) -> f32 {
    let (mut inter, mut union) = (0usize, 0usize);
    for (p, q) in a.pixels().zip(b.pixels()) {
        let (x, y) = (p[0] > 0, q[0] > 0);
        inter += (x && y) as usize;
        union += (x || y) as usize;
    }
    if union == 0 {
        1.0
    } else {
        inter as f32 / union as f32
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A textured sidewalk (noise, tile joints) with a cast shadow of ratio 0.4 over part of it.
    fn shadowed_ground() -> (RgbImage, GrayImage, GrayImage) {
        let (w, h) = (320, 240);
        let in_shadow = |x: u32, y: u32| (x as i32 - 2 * (y as i32) + 160).abs() < 50 && y > 30;
        let mut truth = GrayImage::new(w, h);
        let photo = RgbImage::from_fn(w, h, |x, y| {
            let texture = ((x * 7919 + y * 104729) % 23) as f32 / 23.0 * 0.06;
            let joint = if x % 40 == 0 || y % 40 == 0 { 0.8 } else { 1.0 };
            let lit = [0.42, 0.40, 0.36].map(|c: f32| (c + texture) * joint);
            let shade = in_shadow(x, y);
            if shade {
                truth.put_pixel(x, y, Luma([255]));
            }
            let k = if shade { 0.4 } else { 1.0 };
            image::Rgb(lit.map(|c| {
                let v = c * k;
                let s = if v <= 0.0031308 {
                    v * 12.92
                } else {
                    1.055 * v.powf(1.0 / 2.4) - 0.055
                };
                (s * 255.0).round() as u8
            }))
        });
        let labels = GrayImage::from_pixel(w, h, Luma([Label::Walkable.id()]));
        (photo, labels, truth)
    }

    #[test]
    fn finds_a_cast_shadow_and_its_ratio() {
        let (photo, labels, truth) = shadowed_ground();
        let found = photo_shadows(&photo, &labels, &ShadowParams::default());
        let score = iou(&found.mask, &truth);
        assert!(score > 0.9, "shadow IoU {score}");
        let k = found.ratio.expect("a ratio");
        assert!((k - 0.4).abs() < 0.04, "k {k}");
    }

    #[test]
    fn an_evenly_lit_ground_has_no_shadow() {
        let photo = RgbImage::from_fn(64, 48, |x, y| {
            image::Rgb([120 + (x % 7) as u8, 118, 110 + (y % 5) as u8])
        });
        let labels = GrayImage::from_pixel(64, 48, Luma([Label::Walkable.id()]));
        let found = photo_shadows(&photo, &labels, &ShadowParams::default());
        assert_eq!(found.coverage, 0.0);
        assert_eq!(found.ratio, None);
    }
}
