//! Gravel that the label map calls road: a tram's track bed beside the street (KITTI's), a
//! railway's ballast. The street segmentation is trained on CamVid, which has no rail or
//! terrain class, so it labels the ballast road, lanes were laid over it and cars drove on the
//! stones beside the kerb. Gravel is busy everywhere where asphalt is smooth, and an edge (a
//! kerb, a painted line, a pole's shadow) is busy only along a line:
//!
//! 1. Detail: each pixel's luminance less its 3x3 blur, over the mean luminance about it (a
//!    texture's contrast, not its brightness).
//! 2. Against the road at the same distance: the drivable pixels binned by their distance on
//!    the ground plane (10% bins); a pixel is busy where its detail is over [`BUSY_RATIO`]
//!    times its bin's median, and over [`BUSY_FLOOR`] (asphalt's own grain and the way
//!    distance packs more of it into a pixel cancel out, and a road all of cobbles is not busy
//!    against itself).
//! 3. [`busy_share`]: the share of busy pixels about each pixel; rough where it is over
//!    [`ROUGH_SHARE`] (an edge's band keeps under it, as does a pole's thin shadow).
//! 4. Only wide patches: the rough pixels are opened (eroded, then dilated, by a square), and
//!    patches under [`MIN_PATCH`] of the drivable pixels dropped (slabs' joints where they
//!    cross, a manhole's rim).
//! 5. [`apply`]: what is left stops being drivable (unknown: neither walked on nor driven; its
//!    depth stays on the ground plane).
//!
//! Window sizes are for a photo 1242 pixels wide (KITTI's) and scale with the width.

use std::collections::HashMap;

use glam::Vec2;
use image::{GrayImage, RgbImage};

use crate::scene::{GroundPlane, Intrinsics, Label};

/// Detail over its distance's median on the road above which a pixel is busy.
pub const BUSY_RATIO: f32 = 3.0;
/// The least detail that is busy, whatever the road's: stones in a photo have 5% contrast and
/// more at the pixel's scale (KITTI's ballast: a median of 0.05, asphalt 0.01-0.04), while a
/// rendered street has almost none (the eval's: 0.001), and there faint asphalt noise against
/// flat slabs mislabelled road read as gravel.
pub const BUSY_FLOOR: f32 = 0.03;
/// The share of busy pixels about a pixel above which it is rough: a straight edge's band
/// holds about a seventh, a thin stripe's (two edges) under a third, ballast a half or more.
pub const ROUGH_SHARE: f32 = 0.35;
/// The least share of the drivable pixels a patch of gravel covers.
pub const MIN_PATCH: f32 = 0.02;
/// Window radii at 1242 pixels wide: the mean luminance's, the busy share's, the opening's.
const MEAN_RADIUS: f32 = 4.0;
const SURFACE_RADIUS: f32 = 10.0;
const OPENING_RADIUS: f32 = 8.0;
const REFERENCE_WIDTH: f32 = 1242.0;
/// Distance bins grow by this ratio; a bin with fewer drivable pixels decides nothing.
const BIN_RATIO: f32 = 1.1;
const MIN_BIN_PIXELS: usize = 50;

/// The mean of `v` (w x h, row-major) over the (2r+1)^2 square about each pixel, the square
/// cut at the image's edges.
fn box_mean(v: &[f32], w: usize, h: usize, r: usize) -> Vec<f32> {
    // Summed-area table with a zero row and column in front.
    let mut sat = vec![0.0f64; (w + 1) * (h + 1)];
    for y in 0..h {
        let mut row = 0.0f64;
        for x in 0..w {
            row += v[y * w + x] as f64;
            sat[(y + 1) * (w + 1) + x + 1] = sat[y * (w + 1) + x + 1] + row;
        }
    }
    let mut out = vec![0.0f32; w * h];
    for y in 0..h {
        let (y0, y1) = (y.saturating_sub(r), (y + r + 1).min(h));
        for x in 0..w {
            let (x0, x1) = (x.saturating_sub(r), (x + r + 1).min(w));
            let s = sat[y1 * (w + 1) + x1] - sat[y0 * (w + 1) + x1] - sat[y1 * (w + 1) + x0]
                + sat[y0 * (w + 1) + x0];
            out[y * w + x] = (s / ((y1 - y0) * (x1 - x0)) as f64) as f32;
        }
    }
    out
}

/// The radius `r` (at 1242 pixels wide) at an image `w` wide, at least `least`.
fn scaled(r: f32, w: usize, least: usize) -> usize {
    ((r * w as f32 / REFERENCE_WIDTH).round() as usize).max(least)
}

/// Each pixel's detail (step 1), row-major.
pub fn detail(img: &RgbImage) -> Vec<f32> {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let lum: Vec<f32> = img
        .pixels()
        .map(crate::reconstruct::road::luminance)
        .collect();
    let at = |x: isize, y: isize| {
        let (x, y) = (x.clamp(0, w as isize - 1), y.clamp(0, h as isize - 1));
        lum[y as usize * w + x as usize]
    };
    let mean = box_mean(&lum, w, h, scaled(MEAN_RADIUS, w, 1));
    let mut out = vec![0.0f32; w * h];
    for y in 0..h as isize {
        for x in 0..w as isize {
            // The binomial 3x3 blur: weights 1 2 1 in each direction, over 16.
            let mut blur = 0.0;
            for (dy, wy) in [(-1, 1.0), (0, 2.0), (1, 1.0)] {
                for (dx, wx) in [(-1, 1.0), (0, 2.0), (1, 1.0)] {
                    blur += wy * wx * at(x + dx, y + dy);
                }
            }
            let i = y as usize * w + x as usize;
            out[i] = (at(x, y) - blur / 16.0).abs() / mean[i].max(0.05);
        }
    }
    out
}

/// The share of busy pixels about each pixel (step 3), row-major.
pub fn busy_share(busy: &[bool], w: usize, h: usize) -> Vec<f32> {
    let v: Vec<f32> = busy.iter().map(|&b| f32::from(u8::from(b))).collect();
    box_mean(&v, w, h, scaled(SURFACE_RADIUS, w, 2))
}

/// Which drivable pixels are gravel (steps 2 to 4), row-major; `labels` at `img`'s size.
///
/// Only the rows from the first drivable one (less the windows' reach: a pixel's detail reads
/// its mean's square, its busy share the squares about it) to the bottom are worked on, which
/// gives the same mask: on a photo whose road is a strip at the bottom (Berlin's square: 34 of
/// 1536 rows) that is most of the work saved.
pub fn gravel_mask(
    img: &RgbImage,
    labels: &GrayImage,
    k: &Intrinsics,
    plane: &GroundPlane,
) -> Vec<bool> {
    let (w, h) = (img.width() as usize, img.height() as usize);
    if labels.dimensions() != img.dimensions() {
        return vec![false; w * h];
    }
    let drivable = Label::Drivable.id();
    let Some(first) = labels
        .rows()
        .position(|row| row.into_iter().any(|p| p[0] == drivable))
    else {
        return vec![false; w * h];
    };
    let reach = scaled(SURFACE_RADIUS, w, 2) + scaled(MEAN_RADIUS, w, 1) + 2;
    let y0 = first.saturating_sub(reach) as u32;
    if y0 == 0 {
        return gravel_mask_whole(img, labels, k, plane);
    }
    let rows = h as u32 - y0;
    let img = image::imageops::crop_imm(img, 0, y0, w as u32, rows).to_image();
    let labels = image::imageops::crop_imm(labels, 0, y0, w as u32, rows).to_image();
    let k = Intrinsics {
        cy: k.cy - y0 as f32,
        ..*k
    };
    let mut mask = vec![false; y0 as usize * w];
    mask.extend(gravel_mask_whole(&img, &labels, &k, plane));
    mask
}

/// [`gravel_mask`] over the whole image.
fn gravel_mask_whole(
    img: &RgbImage,
    labels: &GrayImage,
    k: &Intrinsics,
    plane: &GroundPlane,
) -> Vec<bool> {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let detail = detail(img);
    // Each pixel's distance bin on the ground plane (none at or above the horizon).
    let bin: Vec<Option<i32>> = (0..w * h)
        .map(|i| {
            let z = plane.depth_at(k, Vec2::new((i % w) as f32, (i / w) as f32))?;
            (z > 0.0).then(|| (z.ln() / BIN_RATIO.ln()).floor() as i32)
        })
        .collect();
    let drivable: Vec<bool> = labels
        .as_raw()
        .iter()
        .map(|&l| l == Label::Drivable.id())
        .collect();
    let mut bins: HashMap<i32, Vec<f32>> = HashMap::new();
    for i in (0..w * h).filter(|&i| drivable[i]) {
        if let Some(b) = bin[i] {
            bins.entry(b).or_default().push(detail[i]);
        }
    }
    let medians: HashMap<i32, f32> = bins
        .into_iter()
        .filter(|(_, v)| v.len() >= MIN_BIN_PIXELS)
        .map(|(b, mut v)| {
            let mid = v.len() / 2;
            let (_, m, _) = v.select_nth_unstable_by(mid, f32::total_cmp);
            (b, *m)
        })
        .collect();
    let busy: Vec<bool> = (0..w * h)
        .map(|i| {
            let median = bin[i].and_then(|b| medians.get(&b));
            median.is_some_and(|&m| detail[i] > (BUSY_RATIO * m).max(BUSY_FLOOR))
        })
        .collect();
    let share = busy_share(&busy, w, h);
    let mask: Vec<f32> = (0..w * h)
        .map(|i| f32::from(u8::from(drivable[i] && share[i] > ROUGH_SHARE)))
        .collect();
    // Opening: a pixel stays where a whole square about some pixel near it is rough.
    let r = scaled(OPENING_RADIUS, w, 2);
    let eroded: Vec<f32> = box_mean(&mask, w, h, r)
        .into_iter()
        .map(|m| if m > 0.999 { 1.0 } else { 0.0 })
        .collect();
    let dilated = box_mean(&eroded, w, h, r);
    let opened = |i: usize| mask[i] > 0.0 && dilated[i] > 0.0;
    // Patches, the small ones dropped.
    let count = drivable.iter().filter(|&&d| d).count();
    let least = (MIN_PATCH * count as f32).max(1.0) as usize;
    let mut keep = vec![false; w * h];
    crate::scene::parts::for_each_part(w as u32, h as u32, opened, |patch| {
        if patch.len() >= least {
            for &i in patch {
                keep[i as usize] = true;
            }
        }
    });
    keep
}

/// Gravel stops being drivable (step 5): the pixels relabelled. (Sidewalk-labelled gravel,
/// tested the same way against the road, was left: its patches came out as blocks, and
/// paving beside bicycles and a promenade's edge went with them.)
pub fn apply(img: &RgbImage, labels: &mut GrayImage, k: &Intrinsics, plane: &GroundPlane) -> usize {
    let mask = gravel_mask(img, labels, k, plane);
    let w = img.width() as usize;
    let mut n = 0;
    for (i, &gravel) in mask.iter().enumerate() {
        if gravel {
            labels.put_pixel(
                (i % w) as u32,
                (i / w) as u32,
                image::Luma([Label::Unknown.id()]),
            );
            n += 1;
        }
    }
    n
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A camera 1.6 m above a level ground looking along it (60 degree field of view).
    fn view(w: u32, h: u32) -> (Intrinsics, GroundPlane) {
        let f = 0.5 * w as f32 / (30f32.to_radians()).tan();
        let k = Intrinsics {
            fx: f,
            fy: f,
            cx: 0.5 * w as f32,
            cy: 0.5 * h as f32,
        };
        (k, GroundPlane::from_pose(1.6, 0.0, 0.0))
    }

    /// A hash in [0, 1) of a pixel, for a texture with no pattern.
    fn noise(x: u32, y: u32) -> f32 {
        let mut v = x.wrapping_mul(374_761_393) ^ y.wrapping_mul(668_265_263);
        v = (v ^ (v >> 13)).wrapping_mul(1_274_126_177);
        (v ^ (v >> 16)) as f32 / u32::MAX as f32
    }

    /// Below the horizon: asphalt with a painted line, and on the right a bed of stones (its
    /// grain coarser and stronger); all labelled drivable.
    fn street(w: u32, h: u32) -> (RgbImage, GrayImage) {
        let mut img = RgbImage::new(w, h);
        let mut labels = GrayImage::new(w, h);
        for y in 0..h {
            for x in 0..w {
                let ground = y > h / 2 + 4;
                let stones = x > w * 2 / 3;
                // A painted line 5 px wide with soft edges (as a lens draws it), on asphalt
                // with a fine grain.
                let paint = (3.5 - (x as f32 - (w / 3) as f32).abs()).clamp(0.0, 1.0);
                let asphalt = 85.0 + 12.0 * noise(x, y);
                let v = if !ground {
                    200.0
                } else if stones {
                    40.0 + 110.0 * noise(x / 2, y / 2) + 40.0 * noise(x, y)
                } else {
                    asphalt + paint * (200.0 - asphalt)
                };
                img.put_pixel(x, y, image::Rgb([v as u8; 3]));
                let label = if ground { Label::Drivable } else { Label::Sky };
                labels.put_pixel(x, y, image::Luma([label.id()]));
            }
        }
        (img, labels)
    }

    #[test]
    fn a_bed_of_stones_beside_the_asphalt_stops_being_road_and_a_painted_line_does_not() {
        let (w, h) = (480, 240);
        let (img, mut labels) = street(w, h);
        let (k, plane) = view(w, h);
        let n = apply(&img, &mut labels, &k, &plane);
        assert!(n > 0, "no gravel found");
        let share = |x0: u32, x1: u32, label: Label| {
            let (mut hit, mut all) = (0, 0);
            for y in h / 2 + 20..h {
                for x in x0..x1 {
                    all += 1;
                    hit += usize::from(labels.get_pixel(x, y)[0] == label.id());
                }
            }
            hit as f32 / all as f32
        };
        // Inside the stones (clear of the border the windows blur), on the line, on asphalt.
        assert!(share(w * 2 / 3 + 20, w, Label::Unknown) > 0.9);
        assert!(share(w / 3 - 3, w / 3 + 3, Label::Drivable) > 0.99);
        assert!(share(20, w / 3 - 20, Label::Drivable) > 0.99);
    }

    #[test]
    fn the_mask_worked_on_the_road_rows_alone_is_the_whole_images() {
        let (w, h) = (480, 240);
        let (img, labels) = street(w, h);
        let (k, plane) = view(w, h);
        let mask = gravel_mask(&img, &labels, &k, &plane);
        assert!(mask.iter().any(|&g| g));
        assert_eq!(mask, gravel_mask_whole(&img, &labels, &k, &plane));
        // (The crop is taken: the road starts below the top by more than the windows reach.)
        let reach = scaled(SURFACE_RADIUS, w as usize, 2) + scaled(MEAN_RADIUS, w as usize, 1) + 2;
        assert!((h / 2 + 5) as usize > reach);
    }

    #[test]
    fn a_poles_shadow_across_the_asphalt_stays_road() {
        // A dark stripe 5 px wide from the bottom up to the left, as a low sun casts a pole's
        // shadow: two hard edges close together, and what the sun is read from.
        let (w, h) = (480, 240);
        let (mut img, mut labels) = street(w, h);
        for y in h / 2 + 5..h {
            for x in 0..w / 3 - 10 {
                let along = (h - 1 - y) as f32 * 1.2;
                if (x as f32 - (20.0 + along)).abs() < 2.5 {
                    img.put_pixel(x, y, image::Rgb([35; 3]));
                }
            }
        }
        let (k, plane) = view(w, h);
        apply(&img, &mut labels, &k, &plane);
        for y in h / 2 + 5..h {
            for x in 0..w / 3 - 10 {
                assert_eq!(
                    labels.get_pixel(x, y)[0],
                    Label::Drivable.id(),
                    "({x}, {y})"
                );
            }
        }
    }

    #[test]
    fn a_road_all_of_one_rough_paving_stays_road() {
        // Cobbles everywhere: rough, but not against the road at the same distance.
        let (w, h) = (480, 240);
        let (mut img, mut labels) = street(w, h);
        for y in h / 2 + 5..h {
            for x in 0..w {
                let v = 60.0 + 120.0 * noise(x / 2, y / 2);
                img.put_pixel(x, y, image::Rgb([v as u8; 3]));
            }
        }
        let (k, plane) = view(w, h);
        assert_eq!(apply(&img, &mut labels, &k, &plane), 0);
    }
}
