//! Lanes from the drivable region of a BEV grid: the road's axis by principal components, its
//! width slice by slice across that axis, split into lanes about 3.5 m wide, each a polyline
//! with a driving direction (traffic keeps to the right by default).

use glam::Vec2;

use super::bev::{BevGrid, DRIVABLE, GROUND_SEEN, OBSTACLE, VISIBLE};

/// Which side of the road traffic keeps to.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum TrafficSide {
    #[default]
    Right,
    Left,
}

/// Lane-finding constants.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LaneParams {
    pub lane_width: f32,
    /// Length of the road slices whose widths are measured, metres.
    pub slice: f32,
    /// Only drivable cells this near the camera count, metres.
    pub reach: f32,
    /// Lanes shorter than this are dropped, metres.
    pub min_length: f32,
    /// The most lanes a road is split into.
    pub max_lanes: usize,
}

impl Default for LaneParams {
    fn default() -> Self {
        Self {
            lane_width: 3.5,
            slice: 2.0,
            reach: 60.0,
            min_length: 10.0,
            max_lanes: 6,
        }
    }
}

impl LaneParams {
    /// A shared street's: one lane down the middle of the paving, whatever its width, so that
    /// people have both edges (split in two, its lanes ran along the house fronts and people
    /// walked between them).
    pub fn shared() -> Self {
        Self {
            max_lanes: 1,
            ..Self::default()
        }
    }
}

/// The lanes of a street's drivable ground: a road's split by its width
/// ([`lanes_from_drivable`]), a shared street's one down the middle of its paving, driven either
/// way (one car at a time: the simulation's limit), a path's and a pedestrian place's none.
pub fn street_lanes(
    bev: &BevGrid,
    side: TrafficSide,
    street: super::street::StreetKind,
) -> Vec<Vec<Vec2>> {
    match street {
        super::street::StreetKind::Road => lanes_from_drivable(bev, side, &LaneParams::default()),
        super::street::StreetKind::Shared => {
            let one = lanes_from_drivable(bev, side, &LaneParams::shared());
            let back: Vec<Vec<Vec2>> = one
                .iter()
                .map(|l| l.iter().rev().copied().collect())
                .collect();
            one.into_iter().chain(back).collect()
        }
        super::street::StreetKind::Path | super::street::StreetKind::Pedestrian => Vec::new(),
    }
}

/// Lane centrelines in driving order, (x, z) of the ground frame.
pub fn lanes_from_drivable(bev: &BevGrid, side: TrafficSide, p: &LaneParams) -> Vec<Vec<Vec2>> {
    let cells: Vec<Vec2> = (0..bev.size.y)
        .flat_map(|j| (0..bev.size.x).map(move |i| (i, j)))
        .filter(|&(i, j)| bev.cells[(j * bev.size.x + i) as usize] & DRIVABLE != 0)
        .map(|(i, j)| bev.center(i, j))
        .filter(|c| c.length() <= p.reach)
        .collect();
    if cells.len() < 16 {
        return Vec::new();
    }
    let mean = cells.iter().copied().sum::<Vec2>() / cells.len() as f32;
    let (mut sxx, mut sxy, mut syy) = (0.0f32, 0.0f32, 0.0f32);
    for c in &cells {
        let d = *c - mean;
        sxx += d.x * d.x;
        sxy += d.x * d.y;
        syy += d.y * d.y;
    }
    // Major axis of the 2x2 covariance.
    let angle = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let mut axis = Vec2::from_angle(angle);
    // Forward is away from the camera for roads seen lengthwise, to +x for crossing roads.
    if axis.y.abs() >= axis.x.abs() {
        if axis.y > 0.0 {
            axis = -axis;
        }
    } else if axis.x < 0.0 {
        axis = -axis;
    }
    let right = Vec2::new(-axis.y, axis.x);
    let (u_min, u_max) = cells
        .iter()
        .map(|c| (*c - mean).dot(axis))
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), u| {
            (a.min(u), b.max(u))
        });
    let n_slices = ((u_max - u_min) / p.slice).ceil().max(1.0) as usize;
    let slice_of = |c: Vec2| {
        let u = (c - mean).dot(axis);
        (u >= u_min - p.slice && u <= u_max + p.slice)
            .then(|| (((u - u_min).max(0.0) / p.slice) as usize).min(n_slices - 1))
    };
    let mut across: Vec<Vec<f32>> = vec![Vec::new(); n_slices];
    for c in &cells {
        if let Some(s) = slice_of(*c) {
            across[s].push((*c - mean).dot(right));
        }
    }
    // What splits a slice's road: ground seen and not drivable (a sidewalk, a median, a
    // building's foot). Ground hidden behind a parked car, a person or a cyclist, or the
    // car itself, does not: the road goes on under it (Cityscapes' road, cut by the ground
    // behind the people crossing it, was found 4.1 m wide: one lane).
    let mut walls: Vec<Vec<f32>> = vec![Vec::new(); n_slices];
    for j in 0..bev.size.y {
        for i in 0..bev.size.x {
            let f = bev.cells[(j * bev.size.x + i) as usize];
            let c = bev.center(i, j);
            if f & GROUND_SEEN != 0
                && f & (DRIVABLE | OBSTACLE) == 0
                && c.length() <= p.reach
                && let Some(s) = slice_of(c)
            {
                walls[s].push((c - mean).dot(right));
            }
        }
    }
    // Each slice's runs of drivable cells (gaps over two cells with seen, undrivable ground
    // in them split runs), padded by half a cell each side.
    let runs: Vec<Vec<(f32, f32)>> = across
        .iter_mut()
        .zip(&walls)
        .map(|(w, blocks)| {
            w.sort_by(f32::total_cmp);
            let mut out = Vec::new();
            let Some(&first) = w.first() else {
                return out;
            };
            let mut start = first;
            for pair in w.windows(2) {
                let blocked = || blocks.iter().any(|&b| b > pair[0] && b < pair[1]);
                if pair[1] - pair[0] > 2.0 * bev.cell && blocked() {
                    out.push((start - 0.5 * bev.cell, pair[0] + 0.5 * bev.cell));
                    start = pair[1];
                }
            }
            out.push((start - 0.5 * bev.cell, w[w.len() - 1] + 0.5 * bev.cell));
            out
        })
        .collect();
    let span = |r: &(f32, f32)| r.1 - r.0;
    let widest = |s: usize| {
        runs[s]
            .iter()
            .copied()
            .max_by(|a, b| span(a).total_cmp(&span(b)))
    };
    let mut widths: Vec<f32> = (0..n_slices)
        .filter_map(widest)
        .map(|r| span(&r))
        .filter(|&w| w > 2.5)
        .collect();
    if widths.is_empty() {
        return Vec::new();
    }
    widths.sort_by(f32::total_cmp);
    let width = widths[widths.len() / 2];
    let n_lanes = ((width / p.lane_width).round() as usize).clamp(1, p.max_lanes.max(1));
    tracing::debug!(
        "road {width:.1} m wide (median of {} slices' widest runs): {n_lanes} lanes",
        widths.len()
    );
    // One road: from the full-width slice nearest the camera outwards, in each slice the
    // widest full run that overlaps the one kept in the last (at most two slices missing).
    // Patches of drivable label elsewhere (a far parking lot, a mislabelled pavement) start no
    // lanes of their own, and of a road split by a median the same side is followed (the
    // widest run alone could flip from side to side).
    let is_full = |r: &(f32, f32)| span(r) >= 0.6 * width;
    let centre_of = |s: usize| mean + axis * (u_min + (s as f32 + 0.5) * p.slice);
    let Some(seed) = (0..n_slices)
        .filter(|&s| widest(s).is_some_and(|r| is_full(&r)))
        .min_by(|&a, &b| centre_of(a).length().total_cmp(&centre_of(b).length()))
    else {
        return Vec::new();
    };
    // Overlapping by a third of the narrower run (an oblique road's runs drift).
    let overlap = |r: (f32, f32), l: (f32, f32)| {
        r.1.min(l.1) - r.0.max(l.0) >= (r.1 - r.0).min(l.1 - l.0) / 3.0
    };
    let mut chosen: Vec<Option<(f32, f32)>> = vec![None; n_slices];
    chosen[seed] = widest(seed);
    for step in [1isize, -1] {
        let (mut last, mut missing) = (seed, 0);
        let mut s = seed as isize + step;
        while s >= 0 && (s as usize) < n_slices && missing <= 2 {
            let here = s as usize;
            let prev = chosen[last].expect("a kept slice has its run");
            let next = runs[here]
                .iter()
                .copied()
                .filter(|r| is_full(r) && overlap(*r, prev))
                .max_by(|a, b| span(a).total_cmp(&span(b)));
            match next {
                Some(r) => {
                    chosen[here] = Some(r);
                    last = here;
                    missing = 0;
                }
                None => missing += 1,
            }
            s += step;
        }
    }
    // The road's two edges as smooth curves along the axis, fit to the slices' runs: a run's
    // edge moves with the label map's ragged border, a person or a parked car in the road,
    // and lanes through the runs' own centres weaved a metre or more from slice to slice.
    let kept_runs: Vec<(f32, (f32, f32))> = (0..n_slices)
        .filter_map(|s| chosen[s].map(|r| (u_min + (s as f32 + 0.5) * p.slice, r)))
        .collect();
    let us: Vec<f32> = kept_runs.iter().map(|k| k.0).collect();
    let lo_edge = robust_fit(&us, &kept_runs.iter().map(|k| k.1.0).collect::<Vec<_>>());
    let hi_edge = robust_fit(&us, &kept_runs.iter().map(|k| k.1.1).collect::<Vec<_>>());
    let mut lanes: Vec<Vec<Vec2>> = vec![Vec::new(); n_lanes];
    for &u in &us {
        let (lo, hi) = (lo_edge(u), hi_edge(u));
        for (i, lane) in lanes.iter_mut().enumerate() {
            let w = lo + (i as f32 + 0.5) * (hi - lo) / n_lanes as f32;
            lane.push(mean + axis * u + right * w);
        }
    }
    let mut out = Vec::new();
    for (i, lane) in lanes.into_iter().enumerate() {
        let pts = smooth(&lane);
        // Lanes on the right of the axis drive along it (right-hand traffic); a one-lane road
        // is one-way along the axis.
        let forward = n_lanes == 1
            || match side {
                TrafficSide::Right => i >= n_lanes / 2,
                TrafficSide::Left => i < n_lanes.div_ceil(2),
            };
        // The longest stretch whose points lie on the road (within a cell of a drivable one)
        // or out of sight (behind a parked car, beyond the view's edge).
        let on_road = |q: Vec2| {
            let f = bev.flags_at(q);
            f & VISIBLE == 0
                || f & OBSTACLE != 0
                || (-1..=1).any(|i| {
                    (-1..=1).any(|j| {
                        bev.flags_at(q + Vec2::new(i as f32, j as f32) * bev.cell) & DRIVABLE != 0
                    })
                })
        };
        // Checked every cell along each segment: a lane must not cut across a sidewalk.
        let segment_on_road = |a: Vec2, b: Vec2| {
            let n = (a.distance(b) / bev.cell).ceil().max(1.0) as usize;
            (0..=n).all(|t| on_road(a.lerp(b, t as f32 / n as f32)))
        };
        let (mut best, mut start) = ((0, 0), 0);
        for k in 0..pts.len() {
            let ends_here = k + 1 == pts.len() || !segment_on_road(pts[k], pts[k + 1]);
            if ends_here {
                if k + 1 - start > best.1 - best.0 {
                    best = (start, k + 1);
                }
                start = k + 1;
            }
        }
        let mut pts = pts[best.0..best.1].to_vec();
        if !forward {
            pts.reverse();
        }
        let length: f32 = pts.windows(2).map(|w| w[0].distance(w[1])).sum();
        if pts.len() >= 2 && length >= p.min_length {
            out.push(pts);
        }
    }
    out
}

/// The road's edge over this much of its length or more is fit by a parabola (a bend), else
/// by a line, metres.
const BEND_SPAN: f32 = 15.0;

/// `y(u)` fit to the points by least squares (a parabola over [`BEND_SPAN`] and six points or
/// more, else a line, a single point a constant), then again without the points more than
/// three median deviations (at least 0.3 m) off the first fit.
fn robust_fit(us: &[f32], ys: &[f32]) -> impl Fn(f32) -> f32 + use<> {
    let n = us.len();
    let span = us.iter().copied().fold(f32::NEG_INFINITY, f32::max)
        - us.iter().copied().fold(f32::INFINITY, f32::min);
    let degree = match n {
        0 | 1 => 0,
        _ if n >= 6 && span >= BEND_SPAN => 2,
        _ => 1,
    };
    let mid = if n == 0 {
        0.0
    } else {
        us.iter().sum::<f32>() / n as f32
    };
    let first = fit_polynomial(us, ys, mid, degree, &vec![true; n]);
    let residuals: Vec<f32> = us
        .iter()
        .zip(ys)
        .map(|(&u, &y)| (y - eval(&first, u - mid)).abs())
        .collect();
    let mut sorted = residuals.clone();
    sorted.sort_by(f32::total_cmp);
    let limit = (3.0 * sorted.get(n / 2).copied().unwrap_or(0.0)).max(0.3);
    let inliers: Vec<bool> = residuals.iter().map(|&r| r <= limit).collect();
    let coeffs = if inliers.iter().filter(|&&i| i).count() > degree {
        fit_polynomial(us, ys, mid, degree, &inliers)
    } else {
        first
    };
    move |u: f32| eval(&coeffs, u - mid)
}

fn eval(c: &[f32; 3], t: f32) -> f32 {
    c[0] + t * (c[1] + t * c[2])
}

/// Least squares for y = c0 + c1 t + c2 t^2 (t = u - mid) over the points `use_point` keeps,
/// up to `degree` (the normal equations, as [`crate::reconstruct::plane::least_squares`]).
fn fit_polynomial(us: &[f32], ys: &[f32], mid: f32, degree: usize, use_point: &[bool]) -> [f32; 3] {
    use glam::{DMat3, DVec3};
    let (mut ata, mut atb) = (DMat3::ZERO, DVec3::ZERO);
    for ((&u, &y), _) in us.iter().zip(ys).zip(use_point).filter(|(_, keep)| **keep) {
        let t = (u - mid) as f64;
        let p = DVec3::select(
            glam::BVec3::new(true, degree >= 1, degree >= 2),
            DVec3::new(1.0, t, t * t),
            DVec3::ZERO,
        );
        ata += DMat3::from_cols(p * p.x, p * p.y, p * p.z);
        atb += p * y as f64;
    }
    // The powers left out solve to zero.
    for d in degree + 1..3 {
        ata.col_mut(d)[d] = 1.0;
    }
    let scale = (ata.x_axis.x + ata.y_axis.y + ata.z_axis.z) / 3.0;
    if ata.determinant().abs() <= 1e-12 * scale.powi(3) {
        return [ys.first().copied().unwrap_or(0.0), 0.0, 0.0];
    }
    let c = ata.inverse() * atb;
    [c.x as f32, c.y as f32, c.z as f32]
}

/// A three-point moving average that keeps the ends.
fn smooth(pts: &[Vec2]) -> Vec<Vec2> {
    (0..pts.len())
        .map(|i| {
            if i == 0 || i + 1 == pts.len() {
                pts[i]
            } else {
                (pts[i - 1] + pts[i] + pts[i + 1]) / 3.0
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::UVec2;

    fn road(width: f32, along_z: bool) -> BevGrid {
        let mut g = BevGrid::empty(Vec2::new(-30.0, -50.0), 0.25, UVec2::new(240, 200));
        for j in 0..g.size.y {
            for i in 0..g.size.x {
                let c = g.center(i, j);
                let across = if along_z { c.x - 1.0 } else { c.y + 20.0 };
                let k = (j * g.size.x + i) as usize;
                g.cells[k] = VISIBLE
                    | GROUND_SEEN
                    | if across.abs() < 0.5 * width {
                        DRIVABLE
                    } else {
                        0
                    };
            }
        }
        g
    }

    #[test]
    fn a_two_lane_road_gets_one_lane_each_way_on_the_right() {
        let lanes =
            lanes_from_drivable(&road(7.0, true), TrafficSide::Right, &LaneParams::default());
        assert_eq!(lanes.len(), 2, "{lanes:?}");
        for lane in &lanes {
            let dir = (*lane.last().unwrap() - lane[0]).normalize();
            let x = lane.iter().map(|p| p.x).sum::<f32>() / lane.len() as f32;
            // Going away from the camera (-z) keeps to +x, the right; coming back, to -x.
            if dir.y < 0.0 {
                assert!((x - 2.75).abs() < 0.3, "{x}");
            } else {
                assert!((x - -0.75).abs() < 0.3, "{x}");
            }
            assert!(dir.x.abs() < 0.05);
        }
        let left = lanes_from_drivable(&road(7.0, true), TrafficSide::Left, &LaneParams::default());
        let away = left.iter().find(|l| l.last().unwrap().y < l[0].y).unwrap();
        assert!(away[0].x < 1.0, "left-hand traffic keeps away on the left");
    }

    #[test]
    fn a_shared_street_gets_one_lane_down_its_middle_either_way() {
        use crate::scene::street::StreetKind;
        // Paving 7 m wide (two lanes on a road): one lane, on the paving's centreline.
        let lanes =
            lanes_from_drivable(&road(7.0, true), TrafficSide::Right, &LaneParams::shared());
        assert_eq!(lanes.len(), 1, "{lanes:?}");
        let x = lanes[0].iter().map(|p| p.x).sum::<f32>() / lanes[0].len() as f32;
        assert!((x - 1.0).abs() < 0.3, "{x}");
        // The street's lanes: that one and its reverse; a road's, its two, off the middle.
        let both = street_lanes(&road(7.0, true), TrafficSide::Right, StreetKind::Shared);
        assert_eq!(both.len(), 2);
        assert_eq!(both[1].first(), lanes[0].last());
        assert_eq!(both[1].last(), lanes[0].first());
        let road_lanes = street_lanes(&road(7.0, true), TrafficSide::Right, StreetKind::Road);
        assert_eq!(road_lanes.len(), 2);
        assert!(road_lanes.iter().all(|l| (l[0].x - 1.0).abs() > 1.0));
    }

    #[test]
    fn the_fit_follows_a_bend_and_ignores_a_run_cut_short() {
        // A road edge bending as 0.01 u^2, one slice's run cut 2 m short (a parked car).
        let us: Vec<f32> = (0..15).map(|i| i as f32 * 2.0).collect();
        let mut ys: Vec<f32> = us.iter().map(|&u| 3.0 + 0.01 * u * u).collect();
        ys[6] -= 2.0;
        let fit = robust_fit(&us, &ys);
        for &u in &us {
            assert!(
                (fit(u) - (3.0 + 0.01 * u * u)).abs() < 0.05,
                "{u}: {}",
                fit(u)
            );
        }
        // Two points: a line through them; one: a constant.
        let line = robust_fit(&[0.0, 4.0], &[1.0, 3.0]);
        assert!((line(2.0) - 2.0).abs() < 1e-4);
        assert!((robust_fit(&[5.0], &[7.0])(9.0) - 7.0).abs() < 1e-4);
    }

    #[test]
    fn lanes_run_straight_along_a_road_with_a_ragged_edge() {
        // A 7 m road whose left edge the label map frays by up to a metre, slice by slice.
        let mut g = road(7.0, true);
        for j in 0..g.size.y {
            for i in 0..g.size.x {
                let c = g.center(i, j);
                // Slices frayed at irregular intervals (a moving average does not cancel it).
                let slice = (c.y / 2.0).floor() as i32;
                let fray = if (slice * 7).rem_euclid(5) < 2 {
                    1.0
                } else {
                    0.0
                };
                if c.x - 1.0 < -3.5 + fray {
                    g.cells[(j * g.size.x + i) as usize] &= !DRIVABLE;
                }
            }
        }
        let lanes = lanes_from_drivable(&g, TrafficSide::Right, &LaneParams::default());
        assert_eq!(lanes.len(), 2, "{lanes:?}");
        for lane in &lanes {
            let xs: Vec<f32> = lane.iter().map(|p| p.x).collect();
            let (lo, hi) = xs
                .iter()
                .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &x| {
                    (a.min(x), b.max(x))
                });
            assert!(hi - lo < 0.2, "a lane weaves {:.2} m: {xs:?}", hi - lo);
        }
    }

    /// Set the cells whose centres `at` picks to `flags`.
    fn mark(g: &mut BevGrid, flags: u8, at: impl Fn(Vec2) -> bool) {
        for j in 0..g.size.y {
            for i in 0..g.size.x {
                if at(g.center(i, j)) {
                    g.cells[(j * g.size.x + i) as usize] = flags;
                }
            }
        }
    }

    #[test]
    fn ground_hidden_behind_people_does_not_split_the_road_but_a_median_does() {
        // A 7 m road (x from -2.5 to 4.5) with people standing in it every 6 m: behind
        // each, a streak of ground 4.5 m long the photo does not show (in view, not seen).
        let mut g = road(7.0, true);
        mark(&mut g, VISIBLE, |c| {
            (c.x - 1.0).abs() < 0.6 && c.y.rem_euclid(6.0) < 4.5
        });
        let lanes = lanes_from_drivable(&g, TrafficSide::Right, &LaneParams::default());
        assert_eq!(lanes.len(), 2, "{lanes:?}");
        // A median strip, seen and not road: the road left of it, 4 m wide, is one lane.
        mark(&mut g, VISIBLE | GROUND_SEEN, |c| (c.x - 2.2).abs() < 0.6);
        let lanes = lanes_from_drivable(&g, TrafficSide::Right, &LaneParams::default());
        assert_eq!(lanes.len(), 1, "{lanes:?}");
        // A median in the middle: two halves alike to a few millimetres; one of them is
        // followed all along, not one slice's widest then the other's.
        let mut g = road(7.0, true);
        mark(&mut g, VISIBLE | GROUND_SEEN, |c| (c.x - 1.0).abs() < 0.6);
        let lanes = lanes_from_drivable(&g, TrafficSide::Right, &LaneParams::default());
        assert_eq!(lanes.len(), 1, "{lanes:?}");
        let length: f32 = lanes[0].windows(2).map(|w| w[0].distance(w[1])).sum();
        assert!(length > 40.0, "{length} m");
    }

    #[test]
    fn a_wide_crossing_road_gets_three_lanes() {
        let lanes = lanes_from_drivable(
            &road(10.5, false),
            TrafficSide::Right,
            &LaneParams::default(),
        );
        assert_eq!(lanes.len(), 3);
        for lane in &lanes {
            assert!(lane.iter().all(|p| (p.y + 20.0).abs() < 5.25));
        }
    }

    #[test]
    fn no_road_no_lanes() {
        let g = BevGrid::empty(Vec2::ZERO, 0.25, UVec2::new(10, 10));
        assert!(lanes_from_drivable(&g, TrafficSide::Right, &LaneParams::default()).is_empty());
    }
}
