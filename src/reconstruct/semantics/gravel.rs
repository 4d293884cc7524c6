//! Gravel that the label map calls road: a tram's track bed beside the street (KITTI's), a
//! railway's ballast. The street model never predicts rail track (its sets barely label it)
//! and calls ballast road, so lanes were laid over it and cars drove on the stones beside the
//! kerb. Gravel is busy everywhere where asphalt is smooth, and an edge (a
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
//!    cross, a manhole's rim). A patch whose edges run one way ([`coherence`] over
//!    [`MAX_COHERENCE`] at its median pixel) is [`Patch::painted`]: a bundle of painted lines
//!    (UK double yellows beside a kerb, a lane's hatching) or tram rails in the asphalt;
//!    stones' edges run every way. A patch whose median luminance is under [`SHADE_RATIO`] of
//!    the rest of the road's is [`Patch::shaded`]: a tree's dappled shade over the road's edge
//!    (sun flecks through leaves are as busy as stones), where a bed of stones is about as
//!    bright as the asphalt beside it.
//! 5. [`apply`]: what is left is unknown (neither walked on nor driven; its depth stays on the
//!    ground plane), so that the zebra, lane-line and setts readers skip its grain.
//! 6. [`sort`], after the rails pass: a patch where the road ends (a track bed, a gravel verge)
//!    stays so; a painted or shaded one, or one with road on both hands in most of its rows
//!    ([`lies_within_road`]: worn asphalt, leaf shade, a patched lane), is rough road, given
//!    back as drivable once the readers are done ([`restore`]). Measured: the pass had cost
//!    0.013-0.017 of road IoU on every labelled set, most of it such road.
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
/// The median [`coherence`] of a patch above which its edges run one way: painted lines, not
/// stones. Measured: CamVid's double yellow lines and gutter 0.93 (a tenth of their pixels
/// under 0.73), KITTI 50's and 100's track beds, their rails in them, 0.38 and 0.23.
pub const MAX_COHERENCE: f32 = 0.8;
/// A patch's median luminance under this share of the rest of the road's is the road in
/// shade, not gravel. Measured: IDD Lite val's leaf shade at the road's edge 0.14-0.59 (val
/// 180, 170, 51, 194, 97: 30% of the true road its scenes made unknown), KITTI 50's and
/// 100's track beds 0.75 and 1.22.
pub const SHADE_RATIO: f32 = 0.65;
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

/// Each pixel's luminance, row-major.
fn luminance_of(img: &RgbImage) -> Vec<f32> {
    img.pixels()
        .map(crate::reconstruct::road::luminance)
        .collect()
}

/// A reader of `v` (w x h, row-major) at any pixel, clamped to the image's edges.
fn clamped(v: &[f32], w: usize, h: usize) -> impl Fn(isize, isize) -> f32 + '_ {
    move |x, y| {
        let (x, y) = (x.clamp(0, w as isize - 1), y.clamp(0, h as isize - 1));
        v[y as usize * w + x as usize]
    }
}

/// Each pixel's detail (step 1), row-major.
pub fn detail(img: &RgbImage) -> Vec<f32> {
    let (w, h) = (img.width() as usize, img.height() as usize);
    detail_of(&luminance_of(img), w, h)
}

/// [`detail`] from the luminance `lum` (w x h).
fn detail_of(lum: &[f32], w: usize, h: usize) -> Vec<f32> {
    let at = clamped(lum, w, h);
    let mean = box_mean(lum, w, h, scaled(MEAN_RADIUS, w, 1));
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

/// How much the luminance's edges about each pixel run one way (step 4), row-major: the
/// coherence (l1 - l2) / (l1 + l2) of the structure tensor (the Sobel gradient's outer
/// product, averaged over the busy share's square): 1 for parallel edges, 0 for edges every
/// way. `lum`: the luminance (w x h).
pub fn coherence(lum: &[f32], w: usize, h: usize) -> Vec<f32> {
    let read = clamped(lum, w, h);
    let at = |x: usize, y: usize, dx: isize, dy: isize| read(x as isize + dx, y as isize + dy);
    let (mut jxx, mut jyy, mut jxy) = (vec![0.0; w * h], vec![0.0; w * h], vec![0.0; w * h]);
    for y in 0..h {
        for x in 0..w {
            let gx = at(x, y, 1, -1) + 2.0 * at(x, y, 1, 0) + at(x, y, 1, 1)
                - at(x, y, -1, -1)
                - 2.0 * at(x, y, -1, 0)
                - at(x, y, -1, 1);
            let gy = at(x, y, -1, 1) + 2.0 * at(x, y, 0, 1) + at(x, y, 1, 1)
                - at(x, y, -1, -1)
                - 2.0 * at(x, y, 0, -1)
                - at(x, y, 1, -1);
            let i = y * w + x;
            (jxx[i], jyy[i], jxy[i]) = (gx * gx, gy * gy, gx * gy);
        }
    }
    let r = scaled(SURFACE_RADIUS, w, 2);
    let (jxx, jyy, jxy) = (
        box_mean(&jxx, w, h, r),
        box_mean(&jyy, w, h, r),
        box_mean(&jxy, w, h, r),
    );
    (0..w * h)
        .map(|i| {
            let trace = jxx[i] + jyy[i];
            if trace <= 1e-12 {
                return 0.0;
            }
            ((jxx[i] - jyy[i]).powi(2) + 4.0 * jxy[i].powi(2)).sqrt() / trace
        })
        .collect()
}

/// The median of `v` over a patch's pixels.
fn median_over(v: &[f32], patch: &[u32]) -> f32 {
    let mut s: Vec<f32> = patch.iter().map(|&i| v[i as usize]).collect();
    let mid = s.len() / 2;
    *s.select_nth_unstable_by(mid, f32::total_cmp).1
}

/// The share of busy pixels about each pixel (step 3), row-major.
pub fn busy_share(busy: &[bool], w: usize, h: usize) -> Vec<f32> {
    let v: Vec<f32> = busy.iter().map(|&b| f32::from(u8::from(b))).collect();
    box_mean(&v, w, h, scaled(SURFACE_RADIUS, w, 2))
}

/// A patch of rough drivable pixels (steps 2 to 4).
#[derive(Clone, Debug)]
pub struct Patch {
    /// Its pixels' indices, row-major.
    pub pixels: Vec<u32>,
    /// Whether its edges run one way: painted lines or rails in the road, not stones.
    pub painted: bool,
    /// Whether it is much darker than the rest of the road: the road in a tree's shade.
    pub shaded: bool,
}

/// The patches of gravel among the drivable pixels (steps 2 to 4); `labels` at `img`'s size.
///
/// Only the rows from the first drivable one (less the windows' reach: a pixel's detail reads
/// its mean's square, its busy share the squares about it) to the bottom are worked on, which
/// gives the same patches: on a photo whose road is a strip at the bottom (Berlin's square: 34
/// of 1536 rows) that is most of the work saved.
pub fn gravel_patches(
    img: &RgbImage,
    labels: &GrayImage,
    k: &Intrinsics,
    plane: &GroundPlane,
) -> Vec<Patch> {
    let (w, h) = (img.width() as usize, img.height() as usize);
    if labels.dimensions() != img.dimensions() {
        return Vec::new();
    }
    let drivable = Label::Drivable.id();
    let Some(first) = labels
        .rows()
        .position(|row| row.into_iter().any(|p| p[0] == drivable))
    else {
        return Vec::new();
    };
    let reach = scaled(SURFACE_RADIUS, w, 2) + scaled(MEAN_RADIUS, w, 1) + 2;
    let y0 = first.saturating_sub(reach) as u32;
    if y0 == 0 {
        return gravel_patches_whole(img, labels, k, plane);
    }
    let rows = h as u32 - y0;
    let img = image::imageops::crop_imm(img, 0, y0, w as u32, rows).to_image();
    let labels = image::imageops::crop_imm(labels, 0, y0, w as u32, rows).to_image();
    let k = Intrinsics {
        cy: k.cy - y0 as f32,
        ..*k
    };
    let offset = y0 * w as u32;
    let mut patches = gravel_patches_whole(&img, &labels, &k, plane);
    for i in patches.iter_mut().flat_map(|p| &mut p.pixels) {
        *i += offset;
    }
    patches
}

/// Step 2: whether each pixel (row-major, `detail` from [`detail`]) is busy against the
/// drivable pixels at its distance on the ground (over `ratio` times their median); `None`
/// where no distance bin of the road has enough pixels to say (above the horizon, or beyond
/// the road seen).
pub fn against_the_road(
    detail: &[f32],
    labels: &GrayImage,
    k: &Intrinsics,
    plane: &GroundPlane,
    ratio: f32,
) -> Vec<Option<bool>> {
    let w = labels.width() as usize;
    let n = detail.len();
    // Each pixel's distance bin on the ground plane (none at or above the horizon).
    let bin: Vec<Option<i32>> = (0..n)
        .map(|i| {
            let z = plane.depth_at(k, Vec2::new((i % w) as f32, (i / w) as f32))?;
            (z > 0.0).then(|| (z.ln() / BIN_RATIO.ln()).floor() as i32)
        })
        .collect();
    let drivable = Label::Drivable.id();
    let mut bins: HashMap<i32, Vec<f32>> = HashMap::new();
    for (i, &l) in labels.as_raw().iter().enumerate() {
        if l == drivable
            && let Some(b) = bin[i]
        {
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
    (0..n)
        .map(|i| {
            let median = bin[i].and_then(|b| medians.get(&b))?;
            Some(detail[i] > (ratio * median).max(BUSY_FLOOR))
        })
        .collect()
}

/// [`gravel_patches`] over the whole image.
fn gravel_patches_whole(
    img: &RgbImage,
    labels: &GrayImage,
    k: &Intrinsics,
    plane: &GroundPlane,
) -> Vec<Patch> {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let drivable: Vec<bool> = labels
        .as_raw()
        .iter()
        .map(|&l| l == Label::Drivable.id())
        .collect();
    let lum = luminance_of(img);
    let busy: Vec<bool> = against_the_road(&detail_of(&lum, w, h), labels, k, plane, BUSY_RATIO)
        .into_iter()
        .map(|b| b == Some(true))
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
    let mut patches: Vec<Vec<u32>> = Vec::new();
    crate::scene::parts::for_each_part(w as u32, h as u32, opened, |patch| {
        if patch.len() >= least {
            patches.push(patch.to_vec());
        }
    });
    if patches.is_empty() {
        return Vec::new();
    }
    let coherence = coherence(&lum, w, h);
    // The rest of the road's luminance, against which a patch is in shade.
    let mut road = drivable.clone();
    for &i in patches.iter().flatten() {
        road[i as usize] = false;
    }
    let road: Vec<u32> = (0..(w * h) as u32).filter(|&i| road[i as usize]).collect();
    // (No road left: nothing is darker than it.)
    let road_lum = if road.is_empty() {
        0.0
    } else {
        median_over(&lum, &road)
    };
    patches
        .into_iter()
        .map(|pixels| Patch {
            painted: median_over(&coherence, &pixels) > MAX_COHERENCE,
            shaded: median_over(&lum, &pixels) < SHADE_RATIO * road_lum,
            pixels,
        })
        .collect()
}

/// Road a patch has on a side of it, in its row, for it to lie within the road: a lane's width
/// less a car's (a patch with road on one side only lies beside the road, as a track bed or a
/// verge does).
pub const ROAD_BESIDE_M: f32 = 1.0;

/// Whether a patch lies within the road rather than beside it: in at least half its pixels'
/// rows the road goes on past it on both hands, for [`ROAD_BESIDE_M`] of drivable pixels or
/// until a vehicle or person on it (`on_road`: the road goes on under them; the photo's side
/// says nothing, and a bed beside the road often runs out of the frame). Rough asphalt, a
/// lane's hatching or leaf shade are rough against the road like gravel, but the road runs on
/// past them on either hand; a track bed or a gravel verge is where the road ends.
pub fn lies_within_road(
    patch: &[u32],
    labels: &GrayImage,
    k: &Intrinsics,
    plane: &GroundPlane,
    on_road: &dyn Fn(u32, u32) -> bool,
) -> bool {
    let w = labels.width();
    let mut rows: HashMap<u32, (u32, u32, usize)> = HashMap::new();
    for &i in patch {
        let (x, y) = (i % w, i / w);
        let e = rows.entry(y).or_insert((x, x, 0));
        e.0 = e.0.min(x);
        e.1 = e.1.max(x);
        e.2 += 1;
    }
    // Whether the road goes on from column `from` for `need` pixels in `step`'s direction.
    let goes_on = |from: u32, y: u32, step: i64, need: u32| {
        for d in 1..=need as i64 {
            let x = from as i64 + step * d;
            if x < 0 || x >= w as i64 {
                return false;
            }
            if on_road(x as u32, y) {
                return true;
            }
            if labels.get_pixel(x as u32, y)[0] != Label::Drivable.id() {
                return false;
            }
        }
        true
    };
    let mut within = 0;
    for (&y, &(x0, x1, n)) in &rows {
        let Some(z) = plane.depth_at(k, Vec2::new(0.5 * (x0 + x1) as f32, y as f32)) else {
            continue;
        };
        let need = (ROAD_BESIDE_M * k.fx / z.max(0.1)).ceil() as u32;
        if goes_on(x0, y, -1, need) && goes_on(x1, y, 1, need) {
            within += n;
        }
    }
    2 * within >= patch.len()
}

/// Gravel stops being drivable (step 5): every patch is relabelled unknown (so that the zebra,
/// lane-line and setts readers after it skip their grain) and returned, for [`sort`] to tell
/// those beside the road from those within it. (Sidewalk-labelled gravel, tested the same way
/// against the road, was left: its patches came out as blocks, and paving beside bicycles and
/// a promenade's edge went with them.)
pub fn apply(
    img: &RgbImage,
    labels: &mut GrayImage,
    k: &Intrinsics,
    plane: &GroundPlane,
) -> Vec<Patch> {
    let patches = gravel_patches(img, labels, k, plane);
    let w = img.width();
    for &i in patches.iter().flat_map(|p| &p.pixels) {
        labels.put_pixel(i % w, i / w, image::Luma([Label::Unknown.id()]));
    }
    patches
}

/// The patches of [`apply`], sorted.
#[derive(Debug, Default)]
pub struct Gravel {
    /// Pixels of patches beside the road: no longer drivable.
    pub beside: usize,
    /// Pixels of patches within the road ([`lies_within_road`]), painted or shaded: drivable
    /// again once the readers of the road's paint and paving are done ([`restore`]).
    pub within: Vec<u32>,
    /// How many of `within` are painted patches'.
    pub painted: usize,
    /// How many of `within` are shaded patches'.
    pub shaded: usize,
}

/// Which patches lie within the road, on the label map as the passes after [`apply`] left it
/// (a track bed the rails pass took is not road beyond a strip of ballast); `on_road`: the
/// vehicles and people the road goes on under. Painted and shaded patches are road, whatever
/// lies beside them (double yellows run along the kerb, a tree's shade over its edge).
pub fn sort(
    patches: Vec<Patch>,
    labels: &GrayImage,
    k: &Intrinsics,
    plane: &GroundPlane,
    on_road: &dyn Fn(u32, u32) -> bool,
) -> Gravel {
    let mut sorted = Gravel::default();
    for patch in patches {
        if patch.painted {
            sorted.painted += patch.pixels.len();
            sorted.within.extend(patch.pixels);
        } else if patch.shaded {
            sorted.shaded += patch.pixels.len();
            sorted.within.extend(patch.pixels);
        } else if lies_within_road(&patch.pixels, labels, k, plane, on_road) {
            sorted.within.extend(patch.pixels);
        } else {
            sorted.beside += patch.pixels.len();
        }
    }
    sorted
}

/// The patches within the road made drivable again where nothing after [`apply`] labelled them
/// otherwise; the pixels given back.
pub fn restore(within: &[u32], labels: &mut GrayImage) -> usize {
    let w = labels.width();
    let mut n = 0;
    for &i in within {
        let p = labels.get_pixel_mut(i % w, i / w);
        if p[0] == Label::Unknown.id() {
            p[0] = Label::Drivable.id();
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
        let patches = apply(&img, &mut labels, &k, &plane);
        assert!(
            sort(patches, &labels, &k, &plane, &|_, _| false).beside > 0,
            "no gravel found"
        );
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
    fn a_bundle_of_painted_lines_is_rough_but_stays_road() {
        // Six yellow lines 2 px wide, 2 px apart, along the asphalt (UK double yellows and a
        // gutter's edges, a lane's hatching): busy all across, as stones are, but every edge
        // runs one way.
        let (w, h) = (480, 240);
        let (mut img, mut labels) = street(w, h);
        let band = 60..84;
        for y in h / 2 + 5..h {
            for x in band.clone() {
                if (x - band.start) % 4 < 2 {
                    img.put_pixel(x, y, image::Rgb([220, 190, 40]));
                }
            }
            // The sidewalk beyond the kerb: the road ends at the lines.
            for x in 0..band.start {
                labels.put_pixel(x, y, image::Luma([Label::Walkable.id()]));
            }
        }
        let (k, plane) = view(w, h);
        let (wu, hu) = (w as usize, h as usize);
        let busy: Vec<bool> = against_the_road(&detail(&img), &labels, &k, &plane, BUSY_RATIO)
            .into_iter()
            .map(|b| b == Some(true))
            .collect();
        let share = busy_share(&busy, wu, hu);
        let coherence = coherence(&luminance_of(&img), wu, hu);
        let inside: Vec<usize> = (h / 2 + 20..h)
            .flat_map(|y| (band.start + 4..band.end - 4).map(move |x| (y * w + x) as usize))
            .collect();
        let rough = inside.iter().filter(|&&i| share[i] > ROUGH_SHARE).count();
        assert!(
            rough * 10 > inside.len() * 9,
            "the bundle is not rough: {rough} of {}",
            inside.len()
        );
        let idx: Vec<u32> = inside.iter().map(|&i| i as u32).collect();
        assert!(median_over(&coherence, &idx) > MAX_COHERENCE);
        // Found as a painted patch, unknown while the readers run (hatching is no zebra),
        // given back after them though the sidewalk's kerb were beside it; the stones, their
        // edges every way, stay gravel.
        let patches = apply(&img, &mut labels, &k, &plane);
        let painted: Vec<&Patch> = patches.iter().filter(|p| p.painted).collect();
        assert_eq!(painted.len(), 1, "{} painted patches", painted.len());
        let bundle: std::collections::HashSet<u32> = painted[0].pixels.iter().copied().collect();
        assert!(idx.iter().all(|i| bundle.contains(i)));
        assert!(
            inside
                .iter()
                .all(|&i| labels.as_raw()[i] == Label::Unknown.id())
        );
        let stones = patches.iter().filter(|p| !p.painted).count();
        assert_eq!(stones, 1, "{stones} patches of stones");
        let sorted = sort(patches, &labels, &k, &plane, &|_, _| false);
        assert!(sorted.beside > 0 && sorted.painted == bundle.len());
        restore(&sorted.within, &mut labels);
        assert!(
            inside
                .iter()
                .all(|&i| labels.as_raw()[i] == Label::Drivable.id())
        );
    }

    #[test]
    fn a_trees_dappled_shade_at_the_roads_edge_is_rough_but_stays_road() {
        // The left quarter of the asphalt in a tree's shade, a third as bright, with sun flecks
        // through the leaves (blobs of 3 px as bright as the lit asphalt): busy as stones are,
        // and the road ends on its left (the photo's edge), as a bed's does; but much darker
        // than the rest of the road, which stones are not.
        let (w, h) = (480, 240);
        let (mut img, mut labels) = street(w, h);
        let shade = 0..w / 4;
        for y in h / 2 + 5..h {
            for x in shade.clone() {
                let v = img.get_pixel(x, y)[0] as f32;
                let fleck = noise(x / 3 + 1000, y / 3) > 0.65;
                let v = if fleck { v } else { 0.33 * v };
                img.put_pixel(x, y, image::Rgb([v as u8; 3]));
            }
        }
        let (k, plane) = view(w, h);
        let patches = apply(&img, &mut labels, &k, &plane);
        let inside: Vec<u32> = (h / 2 + 20..h)
            .flat_map(|y| (24..w / 4 - 24).map(move |x| y * w + x))
            .collect();
        let shaded: Vec<&Patch> = patches.iter().filter(|p| p.shaded).collect();
        assert_eq!(shaded.len(), 1, "{} shaded patches", shaded.len());
        let found: std::collections::HashSet<u32> = shaded[0].pixels.iter().copied().collect();
        let covered = inside.iter().filter(|i| found.contains(i)).count();
        assert!(
            covered * 10 > inside.len() * 9,
            "the shade is not rough: {covered} of {}",
            inside.len()
        );
        // The stones beside the asphalt are as bright as it: gravel still.
        assert_eq!(patches.iter().filter(|p| !p.shaded).count(), 1);
        let sorted = sort(patches, &labels, &k, &plane, &|_, _| false);
        assert!(sorted.beside > 0 && sorted.shaded == found.len());
        restore(&sorted.within, &mut labels);
        assert!(
            inside
                .iter()
                .all(|&i| labels.as_raw()[i as usize] == Label::Drivable.id())
        );
    }

    #[test]
    fn the_mask_worked_on_the_road_rows_alone_is_the_whole_images() {
        let (w, h) = (480, 240);
        let (img, labels) = street(w, h);
        let (k, plane) = view(w, h);
        let as_mask = |patches: Vec<Patch>| {
            let mut mask = vec![false; (w * h) as usize];
            for &i in patches.iter().flat_map(|p| &p.pixels) {
                mask[i as usize] = true;
            }
            mask
        };
        let mask = as_mask(gravel_patches(&img, &labels, &k, &plane));
        assert!(mask.iter().any(|&g| g));
        assert_eq!(
            mask,
            as_mask(gravel_patches_whole(&img, &labels, &k, &plane))
        );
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
    fn a_rough_patch_with_road_on_both_hands_is_given_back_after_the_readers() {
        // The stones moved into the middle of the street, asphalt on either side of them: worn
        // asphalt or leaf shade, not a verge.
        let (w, h) = (480, 240);
        let (mut img, mut labels) = street(w, h);
        let (beside, _) = street(w, h);
        for y in h / 2 + 5..h {
            for x in 0..w {
                let v = if (w * 9 / 20..w * 7 / 10).contains(&x) {
                    beside.get_pixel(x + w * 3 / 10, y).0
                } else if x > w * 2 / 3 {
                    [(85.0 + 12.0 * noise(x, y)) as u8; 3]
                } else {
                    img.get_pixel(x, y).0
                };
                img.put_pixel(x, y, image::Rgb(v));
            }
        }
        let (k, plane) = view(w, h);
        let patches = apply(&img, &mut labels, &k, &plane);
        assert!(!patches.is_empty(), "the patch is rough all the same");
        let middle = (h * 3 / 4 * w + w * 23 / 40) as usize;
        assert!(
            patches
                .iter()
                .flat_map(|p| &p.pixels)
                .any(|&i| i as usize == middle)
        );
        // Unknown while the readers run, drivable after.
        let at = |l: &GrayImage| l.get_pixel(w * 23 / 40, h * 3 / 4)[0];
        assert_eq!(at(&labels), Label::Unknown.id());
        let sorted = sort(patches, &labels, &k, &plane, &|_, _| false);
        assert_eq!(sorted.beside, 0);
        assert!(restore(&sorted.within, &mut labels) > 0);
        assert_eq!(at(&labels), Label::Drivable.id());
    }

    #[test]
    fn a_bed_with_road_on_one_hand_only_stays_gravel_unless_a_vehicle_stands_beyond_it() {
        // The stones beside the road, and beyond them a track (unknown, as the rails pass
        // leaves it): no road beyond the stones, so they are where the road ends.
        let (w, h) = (480, 240);
        let (img, mut labels) = street(w, h);
        for y in h / 2 + 5..h {
            for x in w * 9 / 10..w {
                labels.put_pixel(x, y, image::Luma([Label::Unknown.id()]));
            }
        }
        let (k, plane) = view(w, h);
        let patches = apply(&img, &mut labels, &k, &plane);
        let n: usize = patches.iter().map(|p| p.pixels.len()).sum();
        let sorted = sort(patches.clone(), &labels, &k, &plane, &|_, _| false);
        assert!(sorted.within.is_empty());
        assert_eq!(sorted.beside, n);
        assert!(n > 0);
        // Were it a bus standing beyond them, the road would go on under it: rough road.
        let bus = |x: u32, _: u32| x >= w * 9 / 10;
        let sorted = sort(patches, &labels, &k, &plane, &bus);
        assert_eq!((sorted.beside, sorted.within.len()), (0, n));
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
        assert!(apply(&img, &mut labels, &k, &plane).is_empty());
    }
}
