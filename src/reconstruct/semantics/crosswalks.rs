//! Crosswalks found as periodic bright stripes on the road (the classical fallback for a
//! "crosswalk" label).
//!
//! The road band (see [`crate::reconstruct::road`]) is cut into 0.5 m slices along the street; in each, the
//! brightness across the road is binned at 0.1 m. A zebra slice is periodic (autocorrelation
//! above 0.4 at a lag between 0.6 and 1.8 m, the stripe period) and contrasted (bright stripes
//! at least twice the asphalt) with three bright stripes or more, each as wide as a zebra's
//! (a lane line is one, and narrower; tram rails are narrower too). Runs of
//! zebra slices 1.5 to 8 m long (three in four of their slices zebra) whose stripes stay put
//! from slice to slice (they run along the street) are crosswalks: the road's width by the
//! run's length.

use glam::{Vec2, Vec3};
use image::{GrayImage, Luma, RgbImage};

use crate::reconstruct::road::{RoadSplit, ground_points, luminance, street_to_camera};
use crate::scene::{GroundFrame, GroundPlane, Intrinsics, Label};

const SLICE: f32 = 0.5;
const LATERAL_BIN: f32 = 0.1;
const FAR: f32 = 25.0;
/// A zebra has several stripes: one or two bright bands across a slice are lane lines or a
/// stop line.
const MIN_STRIPES: usize = 3;
/// A zebra's stripe is 0.3-0.6 m wide (0.5 m in most of Europe), seen as 0.3-1.2 m under a
/// camera height off by a third: narrower bright runs are lane lines and tram rails (a pair
/// of tracks is four rails about 1.5 m apart, as periodic as a zebra: KITTI's frames), wider
/// ones paving or gravel.
const STRIPE_BINS: std::ops::RangeInclusive<usize> = 3..=12;
/// The bright tenth of a zebra slice over its dark tenth (of the photo's encoded values, in
/// which paint is about 2.5 times asphalt).
const MIN_CONTRAST: f32 = 2.0;
/// How much of a zebra slice's bright bins the next slice shares, on average over a run
/// (stripes 0.5 m wide, the street's axis 10 degrees off: about 0.7).
const MIN_STAY: f32 = 0.5;

/// The bright runs of a brightness profile (above `threshold`) as wide as a zebra's stripes.
fn stripes(row: &[f32], threshold: f32) -> usize {
    row.split(|&v| v <= threshold)
        .filter(|run| STRIPE_BINS.contains(&run.len()))
        .count()
}

/// A zebra's stripes run along the street: from one slice to the next its bright bins stay
/// where they were (their overlap over their union, [`MIN_STAY`] on average). Lane lines
/// crossing the street frame at an angle, and the dappled shade of trees, move or change.
fn stripes_stay_put(run: &[&Vec<bool>]) -> bool {
    if run.len() < 2 {
        return false;
    }
    let overlap = |a: &[bool], b: &[bool]| {
        let both = a.iter().zip(b).filter(|(x, y)| **x && **y).count();
        let either = a.iter().zip(b).filter(|(x, y)| **x || **y).count();
        both as f32 / either.max(1) as f32
    };
    let mean = run.windows(2).map(|w| overlap(w[0], w[1])).sum::<f32>() / (run.len() - 1) as f32;
    mean >= MIN_STAY
}

/// A crosswalk in the street frame: (u0, u1) across and (v0, v1) along, metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Zebra {
    pub u: (f32, f32),
    pub v: (f32, f32),
}

/// Periodicity of a profile: the best normalised autocorrelation over lags `lags`.
pub fn periodicity(profile: &[f32], lags: std::ops::RangeInclusive<usize>) -> f32 {
    let n = profile.len();
    if n < 4 {
        return 0.0;
    }
    let mean = profile.iter().sum::<f32>() / n as f32;
    let d: Vec<f32> = profile.iter().map(|v| v - mean).collect();
    let r0: f32 = d.iter().map(|v| v * v).sum();
    if r0 < 1e-9 {
        return 0.0;
    }
    lags.filter(|&l| l < n / 2 + 1)
        .map(|l| {
            let r: f32 = (0..n - l).map(|i| d[i] * d[i + l]).sum();
            r / r0
        })
        .fold(0.0, f32::max)
}

/// Find the zebra crossings on the road of `split`.
pub fn find_crosswalks(
    img: &RgbImage,
    labels: &GrayImage,
    k: &Intrinsics,
    plane: &GroundPlane,
    split: &RoadSplit,
) -> Vec<Zebra> {
    let Some((u0, u1)) = split.road else {
        return Vec::new();
    };
    let slices = (FAR / SLICE) as usize;
    let across = ((u1 - u0) / LATERAL_BIN).ceil() as usize;
    let mut sum = vec![0.0f32; slices * across];
    let mut count = vec![0u32; slices * across];
    for (x, y, xz) in ground_points(labels, k, plane, 1, Label::is_drivable) {
        let uv = split.frame.uv(xz);
        if uv.y < 0.0 || uv.y >= FAR || uv.x < u0 || uv.x >= u1 {
            continue;
        }
        let (s, a) = (
            (uv.y / SLICE) as usize,
            ((uv.x - u0) / LATERAL_BIN) as usize,
        );
        sum[s * across + a] += luminance(img.get_pixel(x, y));
        count[s * across + a] += 1;
    }
    let lags = (0.6 / LATERAL_BIN) as usize..=(1.8 / LATERAL_BIN) as usize;
    // Each zebra slice's bright bins (None: not a zebra slice).
    let zebra_slice: Vec<Option<Vec<bool>>> = (0..slices)
        .map(|s| {
            let seen: Vec<usize> = (0..across).filter(|&a| count[s * across + a] > 0).collect();
            let row: Vec<f32> = seen
                .iter()
                .map(|&a| sum[s * across + a] / count[s * across + a] as f32)
                .collect();
            // Most of the road's width seen in this slice.
            if row.len() < across * 2 / 3 {
                return None;
            }
            let mut sorted = row.clone();
            sorted.sort_by(f32::total_cmp);
            let (dark, bright) = (sorted[sorted.len() / 10], sorted[sorted.len() * 9 / 10]);
            let threshold = 0.5 * (dark + bright);
            let zebra = bright > MIN_CONTRAST * dark.max(0.02)
                && periodicity(&row, lags.clone()) > 0.4
                && stripes(&row, threshold) >= MIN_STRIPES;
            zebra.then(|| {
                // The bins of stripes as wide as a zebra's (not of a sunlit patch).
                let mut lit = vec![false; across];
                let mut i = 0;
                while i < row.len() {
                    let run = row[i..].iter().take_while(|&&v| v > threshold).count();
                    if STRIPE_BINS.contains(&run) {
                        for &a in &seen[i..i + run] {
                            lit[a] = true;
                        }
                    }
                    i += run.max(1);
                }
                lit
            })
        })
        .collect();
    // Runs of zebra slices (one odd slice inside a run is forgiven).
    let mut found = Vec::new();
    let mut s = 0;
    while s < slices {
        if zebra_slice[s].is_none() {
            s += 1;
            continue;
        }
        let start = s;
        let mut end = s;
        while end + 1 < slices
            && (zebra_slice[end + 1].is_some()
                || (end + 2 < slices && zebra_slice[end + 2].is_some()))
        {
            end += 1;
        }
        let (v0, v1) = (start as f32 * SLICE, (end + 1) as f32 * SLICE);
        // Most of a run's slices are zebra: two stray slices one apart (stripes of shade
        // across the road, KITTI 0000000100) are not a crossing.
        let run: Vec<&Vec<bool>> = zebra_slice[start..=end].iter().flatten().collect();
        if (1.5..=8.0).contains(&(v1 - v0))
            && 4 * run.len() >= 3 * (end + 1 - start)
            && stripes_stay_put(&run)
        {
            found.push(Zebra {
                u: (u0, u1),
                v: (v0, v1),
            });
        }
        s = end + 1;
    }
    found
}

/// A crosswalk's polygon on the ground, camera coordinates (the scene format's).
pub fn polygon(z: &Zebra, plane: &GroundPlane, split: &RoadSplit) -> Vec<Vec3> {
    let frame = GroundFrame::new(plane);
    [
        (z.u.0, z.v.0),
        (z.u.1, z.v.0),
        (z.u.1, z.v.1),
        (z.u.0, z.v.1),
    ]
    .into_iter()
    .map(|(u, v)| street_to_camera(&frame, split.frame, Vec2::new(u, v)))
    .collect()
}

/// Label the drivable pixels on a crosswalk as crosswalk.
pub fn apply(
    zebras: &[Zebra],
    labels: &mut GrayImage,
    k: &Intrinsics,
    plane: &GroundPlane,
    split: &RoadSplit,
) {
    if zebras.is_empty() {
        return;
    }
    let on_zebra: Vec<(u32, u32)> = ground_points(labels, k, plane, 1, |l| l == Label::Drivable)
        .into_iter()
        .filter(|&(_, _, xz)| {
            let uv = split.frame.uv(xz);
            zebras
                .iter()
                .any(|z| uv.x >= z.u.0 && uv.x < z.u.1 && uv.y >= z.v.0 && uv.y < z.v.1)
        })
        .map(|(x, y, _)| (x, y))
        .collect();
    for (x, y) in on_zebra {
        labels.put_pixel(x, y, Luma([Label::Crosswalk.id()]));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_lane_line_is_one_stripe_and_a_zebra_many() {
        let zebra: Vec<f32> = (0..60)
            .map(|i| if (i / 5) % 2 == 0 { 0.7 } else { 0.1 })
            .collect();
        assert_eq!(stripes(&zebra, 0.4), 6);
        let line: Vec<f32> = (0..60)
            .map(|i| if (20..23).contains(&i) { 0.8 } else { 0.1 })
            .collect();
        assert_eq!(stripes(&line, 0.45), 1);
        // Rails: narrow lines as periodic as a zebra's stripes are not stripes.
        let rails: Vec<f32> = (0..60)
            .map(|i| if i % 15 < 2 { 0.8 } else { 0.1 })
            .collect();
        assert_eq!(stripes(&rails, 0.45), 0);
        // Nor is a wide bright band (gravel, paving).
        let band: Vec<f32> = (0..60)
            .map(|i| if (10..40).contains(&i) { 0.8 } else { 0.1 })
            .collect();
        assert_eq!(stripes(&band, 0.45), 0);
    }

    #[test]
    fn stripes_are_periodic_and_asphalt_is_not() {
        let stripes: Vec<f32> = (0..60)
            .map(|i| if (i / 5) % 2 == 0 { 0.7 } else { 0.1 })
            .collect();
        assert!(periodicity(&stripes, 6..=18) > 0.8);
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        let asphalt: Vec<f32> = (0..60).map(|_| rng.random_range(0.08..0.12)).collect();
        assert!(periodicity(&asphalt, 6..=18) < 0.4);
        // One bright line is not a crosswalk.
        let mut line = vec![0.1f32; 60];
        line[30] = 0.7;
        line[31] = 0.7;
        assert!(periodicity(&line, 6..=18) < 0.4);
    }

    #[test]
    fn a_zebras_stripes_stay_put_and_a_diagonal_lines_move() {
        let slice = |shift: usize| -> Vec<bool> {
            (0..60)
                .map(|i| ((i + shift) / 5).is_multiple_of(2))
                .collect()
        };
        let zebra: Vec<Vec<bool>> = (0..6).map(|_| slice(0)).collect();
        assert!(stripes_stay_put(&zebra.iter().collect::<Vec<_>>()));
        // Stripes 0.5 m wide drifting 0.1 m a slice (the frame 11 degrees off) still stay.
        let drifting: Vec<Vec<bool>> = (0..6).map(slice).collect();
        assert!(stripes_stay_put(&drifting.iter().collect::<Vec<_>>()));
        // Lines crossing the frame at 45 degrees move half a metre a slice.
        let moving: Vec<Vec<bool>> = (0..6).map(|s| slice(5 * s)).collect();
        assert!(!stripes_stay_put(&moving.iter().collect::<Vec<_>>()));
    }
}
