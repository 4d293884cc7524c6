//! Where the ground ends: the free-space boundary of each image column (the ground from the
//! image's bottom up to it, upright things from it up to the horizon), as stixel methods find
//! it, here from one photo's colour and lines. The classical fallback for "ground grown from the
//! bottom of the image by colour and texture" without its leaks up facades.
//!
//! 1. Cells of `cell` x `cell` pixels carry their mean colour: brightness and two opponent
//!    chromas, weighted double.
//! 2. The ground's colours: k-means over the cells of the lowest quarter of the ground below the
//!    horizon (asphalt, paving, markings; detected people and cars left out); a cell's
//!    unlikeness is its distance to the nearest colour over the seeds' median distance.
//!    (Forgiving darker cells as ground in shade, or comparing chromaticity alone, let cream and
//!    grey facades pass for paving: the eval's drivable IoU fell from 0.65 to 0.46-0.59.)
//! 3. Vertical evidence: line segments pointing at world up's vanishing point (window and door
//!    edges, corners, poles) mark their cells as upright.
//! 4. Each column's boundary row minimises the cost of calling the cells below it ground and
//!    those above it (to the horizon) upright; a dynamic programme over the columns keeps the
//!    boundary smooth, with a capped cost for jumps (building corners, poles).
//!
//! Far paving of another stone, or in haze, is unlike the near seeds too and ends the ground
//! early (an open plaza loses its far part): `reconstruct --no-free-space` keeps all the ground
//! below the horizon. Two cures tried and not kept: requiring vertical lines in every upright
//! span (the demo's facades lack them between windows: drivable IoU 0.65 -> 0.19) and a colour
//! tolerance before a cell costs anything as ground (no change on the plaza).

use glam::{Vec2, Vec3};
use image::{GrayImage, Luma, RgbImage};

use crate::reconstruct::segments::Segment;
use crate::scene::{GroundPlane, Intrinsics, Label};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FreeSpaceParams {
    /// Cell side, pixels.
    pub cell: u32,
    /// Ground colour clusters.
    pub clusters: usize,
    /// The seeds: this lowest share of each column's rows below the horizon.
    pub seed_share: f32,
    /// Unlikeness (in the seeds' median unlikeness) at and beyond which a cell is surely not
    /// ground.
    pub far: f32,
    /// A vertical segment's direction within this angle of its vertical vanishing point's.
    pub vertical_within_deg: f32,
    /// Shortest vertical segment that counts, pixels.
    pub min_vertical: f32,
    /// Cost of the boundary moving one cell row between neighbouring columns, and the most a
    /// jump costs (in cell rows).
    pub smooth: f32,
    pub jump: f32,
    /// Upright things are labelled up to this height above their foot, metres (agents are
    /// shorter: they hide behind it).
    pub wall_height: f32,
}

impl Default for FreeSpaceParams {
    fn default() -> Self {
        Self {
            cell: 4,
            clusters: 4,
            seed_share: 0.25,
            far: 6.0,
            vertical_within_deg: 3.0,
            min_vertical: 12.0,
            smooth: 0.25,
            jump: 8.0,
            wall_height: 3.0,
        }
    }
}

/// The boundary found: per image column, the first ground row (pixels; the image's height
/// where the column has no ground).
#[derive(Clone, Debug, PartialEq)]
pub struct FreeSpace {
    pub boundary: Vec<u32>,
}

/// Brightness and two opponent chromas, the chromas weighted double.
fn feature(p: &image::Rgb<u8>) -> Vec3 {
    let [r, g, b] = p.0.map(|c| c as f32 / 255.0);
    Vec3::new((r + g + b) / 3.0, 2.0 * (r - g), r + g - 2.0 * b)
}

/// How unlike the ground colour `c` a cell of colour `f` is.
fn unlikeness(f: Vec3, c: Vec3) -> f32 {
    f.distance(c)
}

/// k-means with a deterministic farthest-point start.
fn kmeans(points: &[Vec3], k: usize, iterations: usize) -> Vec<Vec3> {
    if points.is_empty() {
        return Vec::new();
    }
    let mean = points.iter().copied().sum::<Vec3>() / points.len() as f32;
    let mut centres = vec![mean];
    while centres.len() < k.min(points.len()) {
        let far = points
            .iter()
            .copied()
            .max_by(|a, b| {
                let da = centres
                    .iter()
                    .map(|c| unlikeness(*a, *c))
                    .fold(f32::MAX, f32::min);
                let db = centres
                    .iter()
                    .map(|c| unlikeness(*b, *c))
                    .fold(f32::MAX, f32::min);
                da.total_cmp(&db)
            })
            .unwrap_or(mean);
        centres.push(far);
    }
    for _ in 0..iterations {
        let mut sums = vec![(Vec3::ZERO, 0usize); centres.len()];
        for p in points {
            let i = nearest(&centres, *p).0;
            sums[i].0 += *p;
            sums[i].1 += 1;
        }
        for (c, (s, n)) in centres.iter_mut().zip(sums) {
            if n > 0 {
                *c = s / n as f32;
            }
        }
    }
    centres
}

fn nearest(centres: &[Vec3], p: Vec3) -> (usize, f32) {
    centres
        .iter()
        .enumerate()
        .map(|(i, c)| (i, unlikeness(p, *c)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap_or((0, f32::MAX))
}

/// The image direction at `p` toward world up's vanishing point (`up` in camera coordinates).
fn vertical_at(k: &Intrinsics, up: Vec3, p: Vec2) -> Vec2 {
    if up.z.abs() < 1e-6 {
        return Vec2::new(up.x * k.fx, up.y * k.fy).normalize_or(Vec2::Y);
    }
    let vp = Vec2::new(k.fx * up.x / up.z + k.cx, k.fy * up.y / up.z + k.cy);
    (vp - p).normalize_or(Vec2::Y)
}

/// Find the boundary; `None` when no column sees ground below the horizon. Cells inside
/// `objects` (detected people and cars, min and max pixels) neither seed the ground's colours
/// nor count either way: they are no evidence of where the ground ends.
pub fn free_space(
    img: &RgbImage,
    k: &Intrinsics,
    plane: &GroundPlane,
    segments: &[Segment],
    objects: &[(Vec2, Vec2)],
    p: &FreeSpaceParams,
) -> Option<FreeSpace> {
    let (w, h) = img.dimensions();
    let c = p.cell;
    let (cw, ch) = (w.div_ceil(c) as usize, h.div_ceil(c) as usize);
    // 1. Cell colours.
    let mut feats = vec![Vec3::ZERO; cw * ch];
    let mut counts = vec![0u32; cw * ch];
    for (x, y, px) in img.enumerate_pixels() {
        let i = (y / c) as usize * cw + (x / c) as usize;
        feats[i] += feature(px);
        counts[i] += 1;
    }
    for (f, n) in feats.iter_mut().zip(&counts) {
        *f /= (*n).max(1) as f32;
    }
    // The first cell row wholly below the horizon, per cell column.
    let first_row: Vec<usize> = (0..cw)
        .map(|cx| {
            let x = ((cx as u32 * c + c / 2).min(w - 1)) as f32;
            match plane.horizon_row(k, x) {
                Some(v) if plane.depth_at(k, Vec2::new(x, v + 2.0)).is_some() => {
                    ((v.max(-1.0) + 1.0) / c as f32).ceil() as usize
                }
                Some(v) if v > 0.0 => ch,
                _ => 0,
            }
            .min(ch)
        })
        .collect();
    if first_row.iter().all(|&r| r >= ch) {
        return None;
    }
    let mut object = vec![false; cw * ch];
    for (lo, hi) in objects {
        let (x0, y0) = (
            (lo.x.max(0.0) as u32 / c) as usize,
            (lo.y.max(0.0) as u32 / c) as usize,
        );
        let (x1, y1) = (
            ((hi.x.max(0.0) as u32).div_ceil(c) as usize).min(cw),
            ((hi.y.max(0.0) as u32).div_ceil(c) as usize).min(ch),
        );
        for cy in y0..y1 {
            for cx in x0..x1 {
                object[cy * cw + cx] = true;
            }
        }
    }
    // 2. The ground's colours from the lowest rows.
    let seeds: Vec<Vec3> = (0..cw)
        .flat_map(|cx| {
            let r0 = first_row[cx];
            let from = ch - (((ch - r0) as f32 * p.seed_share).ceil() as usize).min(ch - r0);
            (from..ch).map(move |cy| (cx, cy))
        })
        .filter(|&(cx, cy)| !object[cy * cw + cx])
        .map(|(cx, cy)| feats[cy * cw + cx])
        .collect();
    let centres = kmeans(&seeds, p.clusters, 8);
    let mut spread: Vec<f32> = seeds.iter().map(|s| nearest(&centres, *s).1).collect();
    spread.sort_by(f32::total_cmp);
    let sigma = spread
        .get(spread.len() / 2)
        .copied()
        .unwrap_or(0.0)
        .max(0.015);
    // 3. Vertical evidence.
    let mut upright = vec![false; cw * ch];
    let up = plane.up();
    let cos_v = p.vertical_within_deg.to_radians().cos();
    for s in segments {
        if s.length() < p.min_vertical {
            continue;
        }
        let mid = 0.5 * (s.a + s.b);
        if s.direction().dot(vertical_at(k, up, mid)).abs() < cos_v {
            continue;
        }
        let steps = (s.length() / (0.5 * c as f32)).ceil() as usize;
        for i in 0..=steps {
            let q = s.a.lerp(s.b, i as f32 / steps.max(1) as f32);
            let (cx, cy) = ((q.x / c as f32) as usize, (q.y / c as f32) as usize);
            if cx < cw && cy < ch {
                upright[cy * cw + cx] = true;
            }
        }
    }
    // 4. Column costs: for boundary b, cells b.. are ground and first_row..b upright.
    let n_b = ch + 1;
    let mut cost = vec![f32::INFINITY; cw * n_b];
    for cx in 0..cw {
        let r0 = first_row[cx];
        let ground_cost = |cy: usize| {
            if object[cy * cw + cx] {
                return (0.5, 0.5);
            }
            let d = (nearest(&centres, feats[cy * cw + cx]).1 / sigma).min(p.far) / p.far;
            (d + if upright[cy * cw + cx] { 1.5 } else { 0.0 }, 1.0 - d)
        };
        // Cost of all-ground from r0, then move the boundary down one row at a time.
        let mut total: f32 = (r0..ch).map(|cy| ground_cost(cy).0).sum();
        cost[cx * n_b + r0] = total;
        for b in r0..ch {
            let (g, u) = ground_cost(b);
            total += u - g;
            cost[cx * n_b + b + 1] = total;
        }
    }
    // The dynamic programme over columns, truncated linear smoothness.
    let mut energy = cost[..n_b].to_vec();
    let mut from = vec![0u32; cw * n_b];
    for cx in 1..cw {
        // Best predecessor for each b: min over b' of E[b'] + smooth * min(|b - b'|, jump).
        let (mut best_e, mut best_b) = (vec![f32::INFINITY; n_b], vec![0u32; n_b]);
        let (mut run_e, mut run_b) = (f32::INFINITY, 0u32);
        for b in 0..n_b {
            run_e += p.smooth;
            if energy[b] < run_e {
                (run_e, run_b) = (energy[b], b as u32);
            }
            (best_e[b], best_b[b]) = (run_e, run_b);
        }
        (run_e, run_b) = (f32::INFINITY, 0);
        for b in (0..n_b).rev() {
            run_e += p.smooth;
            if energy[b] < run_e {
                (run_e, run_b) = (energy[b], b as u32);
            }
            if run_e < best_e[b] {
                (best_e[b], best_b[b]) = (run_e, run_b);
            }
        }
        let (min_b, min_e) = energy
            .iter()
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(b.1))
            .map(|(b, &e)| (b as u32, e))
            .unwrap_or((0, 0.0));
        let capped = min_e + p.smooth * p.jump;
        for b in 0..n_b {
            if capped < best_e[b] {
                (best_e[b], best_b[b]) = (capped, min_b);
            }
            from[cx * n_b + b] = best_b[b];
            best_e[b] += cost[cx * n_b + b];
        }
        energy = best_e;
    }
    let mut b = energy
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))
        .map_or(ch, |(b, _)| b);
    let mut cells = vec![ch; cw];
    for cx in (0..cw).rev() {
        cells[cx] = b;
        b = from[cx * n_b + b] as usize;
    }
    let boundary = (0..w)
        .map(|x| (cells[(x / c) as usize] as u32 * c).min(h))
        .collect();
    Some(FreeSpace { boundary })
}

/// Relabel the walkable pixels above each column's boundary as upright (walls), and the unknown
/// ones above them up to `wall_height` over their foot; returns the pixels relabelled.
pub fn apply(
    fs: &FreeSpace,
    labels: &mut GrayImage,
    k: &Intrinsics,
    plane: &GroundPlane,
    wall_height: f32,
) -> usize {
    let (w, h) = labels.dimensions();
    let wall = Luma([Label::Building.id()]);
    let mut n = 0;
    for x in 0..w {
        let foot = fs.boundary[x as usize];
        if foot == 0 {
            continue;
        }
        // The wall's top: `wall_height` above its foot, on the vertical through it.
        let foot_px = Vec2::new(x as f32, foot as f32 - 0.5);
        let top = plane.intersect(k, foot_px).and_then(|g| {
            let q = g + plane.up() * wall_height;
            k.project(q).map(|t| t.y.max(0.0) as u32)
        });
        // Walking up from the foot: the ground's pixels up to the horizon, then the unknown
        // ones up to the top; anything else (a detected object) is stepped over below the top.
        for y in (0..foot.min(h)).rev() {
            let l = labels.get_pixel(x, y)[0];
            let below_top = top.is_some_and(|t| y >= t);
            if l == Label::Walkable.id() || (below_top && l == Label::Unknown.id()) {
                labels.put_pixel(x, y, wall);
                n += 1;
            } else if !below_top {
                break;
            }
        }
    }
    n
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::Rgb;

    /// A level camera over grey paving; from column 200 on the right a cream facade 6 m to the
    /// right of the camera, its windows' dark edges vertical segments.
    fn street() -> (RgbImage, Intrinsics, GroundPlane, Vec<Segment>, Vec<u32>) {
        let (w, h) = (320u32, 240u32);
        let k = Intrinsics::centred(w, h, 250.0);
        let plane = GroundPlane::from_pose(1.6, 0.0, 0.0);
        // The facade's foot row in each column: the ground point at x = 6 m seen in column u.
        let foot = |u: u32| -> u32 {
            let dx = (u as f32 - k.cx) / k.fx; // x / z
            if dx <= 0.0 {
                return h;
            }
            let z = 6.0 / dx;
            let v = k.cy + k.fy * 1.6 / z;
            (v.round() as u32).min(h)
        };
        let feet: Vec<u32> = (0..w).map(|u| if u >= 200 { foot(u) } else { h }).collect();
        let horizon = k.cy as u32;
        let mut img = RgbImage::from_pixel(w, h, Rgb([90, 90, 110]));
        for (x, y, p) in img.enumerate_pixels_mut() {
            let noise = ((x * 7 + y * 13) % 11) as u8;
            if y > horizon && y >= feet[x as usize] {
                *p = Rgb([120 + noise, 120 + noise, 118 + noise]); // paving
            } else if x >= 200 {
                *p = if (x / 12) % 2 == 0 {
                    Rgb([200, 180, 130]) // facade
                } else {
                    Rgb([60, 64, 80]) // windows
                };
            }
        }
        let mut segs = Vec::new();
        for x in (204..320).step_by(12) {
            segs.push(Segment {
                a: Vec2::new(x as f32, 10.0),
                b: Vec2::new(x as f32, feet[x as usize] as f32 - 4.0),
            });
        }
        (img, k, plane, segs, feet)
    }

    #[test]
    fn the_ground_ends_at_the_facades_foot() {
        let (img, k, plane, segs, feet) = street();
        let fs = free_space(&img, &k, &plane, &segs, &[], &FreeSpaceParams::default()).unwrap();
        // Left of the facade the ground reaches the horizon; under it, the facade's foot
        // within two cells.
        for x in (0..190).step_by(10) {
            assert!(
                fs.boundary[x] <= k.cy as u32 + 8,
                "column {x}: {}",
                fs.boundary[x]
            );
        }
        for x in (210..320).step_by(10) {
            let d = fs.boundary[x] as i32 - feet[x] as i32;
            assert!(
                d.abs() <= 8,
                "column {x}: boundary {} vs foot {}",
                fs.boundary[x],
                feet[x]
            );
        }
        let mut labels = GrayImage::new(img.width(), img.height());
        for (x, y, l) in labels.enumerate_pixels_mut() {
            if y > k.cy as u32 {
                *l = Luma([Label::Walkable.id()]);
            }
            let _ = x;
        }
        let n = apply(&fs, &mut labels, &k, &plane, 3.0);
        assert!(n > 1000);
        // The facade is a wall from its foot to 3 m up (above the horizon, 1.6 m is the eye).
        assert_eq!(
            labels.get_pixel(300, k.cy as u32 + 10)[0],
            Label::Building.id()
        );
        assert_eq!(
            labels.get_pixel(300, k.cy as u32 - 5)[0],
            Label::Building.id()
        );
        assert_eq!(labels.get_pixel(300, 2)[0], Label::Unknown.id());
        assert_eq!(labels.get_pixel(100, 230)[0], Label::Walkable.id());
    }

    #[test]
    fn an_open_plaza_is_ground_to_the_horizon() {
        let (w, h) = (200u32, 150u32);
        let k = Intrinsics::centred(w, h, 160.0);
        let plane = GroundPlane::from_pose(1.6, 0.05, 0.0);
        let img = RgbImage::from_fn(w, h, |x, y| {
            let n = ((x * 5 + y * 3) % 9) as u8;
            Rgb([130 + n, 125 + n, 120 + n])
        });
        let fs = free_space(&img, &k, &plane, &[], &[], &FreeSpaceParams::default()).unwrap();
        let horizon = plane.horizon_row(&k, 100.0).unwrap();
        assert!(
            fs.boundary.iter().all(|&b| (b as f32) <= horizon + 8.0),
            "{:?}",
            &fs.boundary[..10]
        );
    }
}
