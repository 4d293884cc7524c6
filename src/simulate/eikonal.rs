//! The eikonal equation |grad phi| = C on a regular grid, solved by fast marching (Sethian 1996).
//!
//! First-order upwind scheme on the 4-neighbourhood: a cell's value comes from the quadratic
//! `(T - a)^2 + (T - b)^2 = (C h)^2` over its smallest known neighbours along each axis `a`, `b`,
//! which is what rounds the fronts (Dijkstra on the same grid gives diamonds). Cells are accepted
//! in increasing order of value from a binary heap. Blocked cells have infinite cost and stay
//! infinite, and so does every cell they cut off.

use glam::{UVec2, Vec2};

/// A regular grid on the ground: cell (i, j) covers `origin + [i, i+1) x [j, j+1) * cell`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Grid {
    pub origin: Vec2,
    /// Cell side, metres.
    pub cell: f32,
    pub size: UVec2,
}

impl Grid {
    pub fn len(&self) -> usize {
        (self.size.x * self.size.y) as usize
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    pub fn index(&self, i: u32, j: u32) -> usize {
        (j * self.size.x + i) as usize
    }

    pub fn center(&self, i: u32, j: u32) -> Vec2 {
        self.origin + (Vec2::new(i as f32, j as f32) + 0.5) * self.cell
    }

    pub fn center_of(&self, index: usize) -> Vec2 {
        let n = self.size.x as usize;
        self.center((index % n) as u32, (index / n) as u32)
    }

    /// The cell containing `p`, if inside the grid.
    pub fn cell_of(&self, p: Vec2) -> Option<UVec2> {
        let q = (p - self.origin) / self.cell;
        (q.x >= 0.0 && q.y >= 0.0 && q.x < self.size.x as f32 && q.y < self.size.y as f32)
            .then(|| UVec2::new(q.x as u32, q.y as u32))
    }

    pub fn index_of(&self, p: Vec2) -> Option<usize> {
        self.cell_of(p).map(|c| self.index(c.x, c.y))
    }

    /// The (up to four) cells around `p` with their bilinear weights (cell centres as nodes).
    pub fn bilinear(&self, p: Vec2) -> impl Iterator<Item = (usize, f32)> + '_ {
        let q = (p - self.origin) / self.cell - 0.5;
        let (i0, j0) = (q.x.floor(), q.y.floor());
        let (fx, fy) = (q.x - i0, q.y - j0);
        let (i0, j0) = (i0 as i64, j0 as i64);
        [
            (0, 0, (1.0 - fx) * (1.0 - fy)),
            (1, 0, fx * (1.0 - fy)),
            (0, 1, (1.0 - fx) * fy),
            (1, 1, fx * fy),
        ]
        .into_iter()
        .filter_map(move |(di, dj, w)| {
            let (i, j) = (i0 + di, j0 + dj);
            (i >= 0 && j >= 0 && i < self.size.x as i64 && j < self.size.y as i64)
                .then(|| (self.index(i as u32, j as u32), w))
        })
    }
}

/// Where the front starts: cells with a known value.
#[derive(Clone, Debug, PartialEq)]
pub enum Source {
    /// A point: cells within two cells of it start at the exact distance times their cost,
    /// so the front is round from the start (a single seeded cell costs accuracy everywhere).
    Point(Vec2),
    /// A circle of this centre and radius: cells within a cell and a half of it start at their
    /// exact distance to it.
    Circle(Vec2, f32),
    /// Given cells and values.
    Cells(Vec<(usize, f32)>),
}

/// The seeds of a front that starts on the zero level of `phi` (one value per cell, its sign
/// telling the two sides apart), as scikit-fmm starts its `distance` and `travel_time`: each
/// cell next to a sign change gets its distance to the crossing, linearly interpolated along
/// each axis where the sign changes (the nearer of its two neighbours), combined over the axes
/// as 1/d^2 = sum 1/d_i^2, times its cost. Cells where `phi` is exactly 0 start at 0.
pub fn level_set_seeds(grid: &Grid, phi: &[f32], cost: &[f32]) -> Vec<(usize, f32)> {
    assert_eq!(phi.len(), grid.len(), "one phi per cell");
    let (nx, ny) = (grid.size.x as usize, grid.size.y as usize);
    let mut seeds = Vec::new();
    for k in 0..grid.len() {
        let (i, j) = (k % nx, k / nx);
        if phi[k] == 0.0 {
            seeds.push((k, 0.0));
            continue;
        }
        let crossing =
            |m: usize| (phi[k] * phi[m] < 0.0).then(|| grid.cell * phi[k] / (phi[k] - phi[m]));
        let nearer = |a: Option<f32>, b: Option<f32>| match (a, b) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        };
        let dx = nearer(
            (i > 0).then(|| crossing(k - 1)).flatten(),
            (i + 1 < nx).then(|| crossing(k + 1)).flatten(),
        );
        let dy = nearer(
            (j > 0).then(|| crossing(k - nx)).flatten(),
            (j + 1 < ny).then(|| crossing(k + nx)).flatten(),
        );
        let inv: f32 = [dx, dy].into_iter().flatten().map(|d| 1.0 / (d * d)).sum();
        if inv > 0.0 {
            seeds.push((k, cost[k] / inv.sqrt()));
        }
    }
    seeds
}

/// Travel time from the zero level of `phi` at slowness `cost`, on both sides (unsigned;
/// `phi`'s sign says the side): scikit-fmm's `travel_time(phi, 1 / cost)`, and with unit cost
/// its `distance(phi)`. Infinite where the level set is absent or the cell cut off.
pub fn travel_time_from_level_set(grid: &Grid, phi: &[f32], cost: &[f32]) -> Vec<f32> {
    let seeds = level_set_seeds(grid, phi, cost);
    if seeds.is_empty() {
        return vec![f32::INFINITY; grid.len()];
    }
    fast_marching(grid, cost, &Source::Cells(seeds))
}

/// Solve |grad T| = cost on `grid` from `source`. `cost` holds one value per cell (slowness,
/// > 0; infinite for blocked cells). Unreached cells are infinite.
pub fn fast_marching(grid: &Grid, cost: &[f32], source: &Source) -> Vec<f32> {
    fast_marching_until(grid, cost, source, &[])
}

/// [`fast_marching`] that stops once every cell of `needed` (if any) is final: the front
/// need not sweep the whole grid when only a few places ask for their value. Cells the front
/// has not finished are left infinite.
pub fn fast_marching_until(
    grid: &Grid,
    cost: &[f32],
    source: &Source,
    needed: &[usize],
) -> Vec<f32> {
    assert_eq!(cost.len(), grid.len(), "one cost per cell");
    // March on arrays padded with two blocked cells all round: no bounds to check. Blocked
    // cells count as accepted at infinity, so they never change and never help.
    let (nx, ny) = (grid.size.x as usize, grid.size.y as usize);
    let w = nx + 4;
    let pad = |k: usize| (k / nx + 2) * w + k % nx + 2;
    let mut pt = vec![f32::INFINITY; w * (ny + 4)];
    let mut done = vec![true; w * (ny + 4)];
    let mut f = vec![f32::INFINITY; w * (ny + 4)];
    for (k, &c) in cost.iter().enumerate() {
        if c.is_finite() {
            done[pad(k)] = false;
            f[pad(k)] = c * grid.cell;
        }
    }
    let mut wait = vec![false; if needed.is_empty() { 0 } else { w * (ny + 4) }];
    let mut left = 0usize;
    for &k in needed {
        if k < grid.len() && cost[k].is_finite() && !wait[pad(k)] {
            wait[pad(k)] = true;
            left += 1;
        }
    }
    let mut heap = Queue::default();
    let mut seed = |index: usize, value: f32| {
        let pk = pad(index);
        if cost[index].is_finite() && value < pt[pk] {
            pt[pk] = value;
            heap.push(value, pk as u32);
        }
    };
    let near = |p: Vec2, radius: f32, f: &mut dyn FnMut(usize, Vec2)| {
        let r = (radius / grid.cell).ceil() as i64 + 1;
        let q = ((p - grid.origin) / grid.cell).floor();
        for j in q.y as i64 - r..=q.y as i64 + r {
            for i in q.x as i64 - r..=q.x as i64 + r {
                if i >= 0 && j >= 0 && i < grid.size.x as i64 && j < grid.size.y as i64 {
                    let (i, j) = (i as u32, j as u32);
                    f(grid.index(i, j), grid.center(i, j));
                }
            }
        }
    };
    match source {
        Source::Point(p) => near(*p, 2.0 * grid.cell, &mut |k, c| {
            if c.distance(*p) <= 2.0 * grid.cell {
                seed(k, c.distance(*p) * cost[k]);
            }
        }),
        Source::Circle(centre, radius) => near(*centre, radius + 1.5 * grid.cell, &mut |k, c| {
            let d = (c.distance(*centre) - radius).abs();
            if d <= 1.5 * grid.cell {
                seed(k, d * cost[k]);
            }
        }),
        Source::Cells(cells) => {
            for &(k, v) in cells {
                seed(k, v);
            }
        }
    }
    if needed.is_empty() || left > 0 {
        while let Some((value, k)) = heap.pop() {
            let k = k as usize;
            if done[k] || value > pt[k] {
                continue; // a stale entry: the cell was improved or accepted since
            }
            done[k] = true;
            if !wait.is_empty() && wait[k] {
                left -= 1;
                if left == 0 {
                    break;
                }
            }
            for n in [k - 1, k + 1, k - w, k + w] {
                if done[n] {
                    continue;
                }
                let value = update(&pt, &done, n, w, f[n]);
                if value < pt[n] {
                    pt[n] = value;
                    heap.push(value, n as u32);
                }
            }
        }
    }
    let early = !needed.is_empty();
    (0..grid.len())
        .map(|k| {
            let pk = pad(k);
            if early && !done[pk] {
                f32::INFINITY
            } else {
                pt[pk]
            }
        })
        .collect()
}

/// The upwind update of cell `n` from its accepted neighbours, `f` = cost x cell side.
///
/// Along each axis the lower accepted neighbour T1 gives the one-sided difference T - T1 (in
/// units of the cell side), or the second-order (3T - 4 T1 + T2)/2 where the next cell out is
/// accepted too and strictly lower, i.e. upwind (Sethian's second-order scheme: the error at a
/// cell no longer grows with the log of its distance to the source). Two cells of equal value,
/// as the two seeds either side of a source's edge are, do not make a second-order stencil:
/// it would extrapolate a flat front (scikit-fmm's rule). Then sum over axes of
/// (a_i T - b_i)^2 = f^2 is solved for the larger root. An axis whose neighbour is not below
/// the result is dropped (causality).
#[inline]
fn update(t: &[f32], done: &[bool], n: usize, w: usize, f: f32) -> f32 {
    let known = |m: usize| if done[m] { t[m] } else { f32::INFINITY };
    // Per axis: the term (a T - b) as (a, b), and T1 for the causality check.
    let axis = |lo1: f32, lo2: f32, hi1: f32, hi2: f32| -> Option<(f32, f32, f32)> {
        let (t1, t2) = if lo1 <= hi1 { (lo1, lo2) } else { (hi1, hi2) };
        if !t1.is_finite() {
            None
        } else if t2 < t1 {
            Some((1.5, 2.0 * t1 - 0.5 * t2, t1))
        } else {
            Some((1.0, t1, t1))
        }
    };
    let x = axis(known(n - 1), known(n - 2), known(n + 1), known(n + 2));
    let y = axis(
        known(n - w),
        known(n - 2 * w),
        known(n + w),
        known(n + 2 * w),
    );
    let inf = f32::INFINITY;
    let one = |(a, b, _): (f32, f32, f32)| {
        if a == 1.0 {
            b + f
        } else {
            (b + f) * (2.0 / 3.0)
        }
    };
    match (x, y) {
        (Some(p), Some(q)) => {
            let aa = p.0 * p.0 + q.0 * q.0;
            let ab = p.0 * p.1 + q.0 * q.1;
            let bb = p.1 * p.1 + q.1 * q.1;
            let disc = ab * ab - aa * (bb - f * f);
            if disc >= 0.0 {
                let v = (ab + disc.sqrt()) / aa;
                if p.2 <= v && q.2 <= v {
                    return v;
                }
            }
            one(p).min(one(q))
        }
        (Some(p), None) | (None, Some(p)) => one(p),
        (None, None) => inf,
    }
}

/// The direction of steepest descent of `t` at `p` (unit, or zero where `t` is flat or
/// unreached): per-cell upwind differences toward the lower neighbour, blended bilinearly.
pub fn descent_direction(grid: &Grid, t: &[f32], p: Vec2) -> Vec2 {
    let (nx, ny) = (grid.size.x as usize, grid.size.y as usize);
    let mut g = Vec2::ZERO;
    for (k, w) in grid.bilinear(p) {
        if !t[k].is_finite() {
            continue;
        }
        let (i, j) = (k % nx, k / nx);
        let at = |m: Option<usize>| m.map_or(f32::INFINITY, |m| t[m]);
        let axis = |lower: f32, upper: f32| {
            // Slope toward the lower side; zero when both neighbours are higher.
            if lower < upper && lower < t[k] {
                t[k] - lower
            } else if upper < t[k] {
                upper - t[k]
            } else {
                0.0
            }
        };
        let gx = axis(at((i > 0).then(|| k - 1)), at((i + 1 < nx).then(|| k + 1)));
        let gy = axis(
            at((j > 0).then(|| k - nx)),
            at((j + 1 < ny).then(|| k + nx)),
        );
        g += w * Vec2::new(gx, gy);
    }
    (-g).normalize_or_zero()
}

/// The marching queue: a binary heap of (value bits, cell) packed into one u64, so that
/// ordering is a single integer comparison (non-negative floats order like their bits).
#[derive(Default)]
struct Queue(std::collections::BinaryHeap<std::cmp::Reverse<u64>>);

impl Queue {
    fn push(&mut self, key: f32, item: u32) {
        self.0.push(std::cmp::Reverse(
            ((key.to_bits() as u64) << 32) | item as u64,
        ));
    }

    fn pop(&mut self) -> Option<(f32, u32)> {
        self.0
            .pop()
            .map(|std::cmp::Reverse(e)| (f32::from_bits((e >> 32) as u32), e as u32))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(n: u32, side: f32) -> Grid {
        Grid {
            origin: Vec2::splat(-0.5 * side),
            cell: side / n as f32,
            size: UVec2::splat(n),
        }
    }

    /// Largest |T - exact| over all cells.
    fn max_error(grid: &Grid, t: &[f32], exact: impl Fn(Vec2) -> f32) -> f32 {
        (0..grid.len())
            .map(|k| (t[k] - exact(grid.center_of(k))).abs())
            .fold(0.0, f32::max)
    }

    #[test]
    fn distance_from_a_point_is_within_a_cell_and_converges() {
        let p = Vec2::new(0.3, -1.1);
        let mut errors = Vec::new();
        for n in [50, 100, 200] {
            let g = square(n, 20.0);
            let t = fast_marching(&g, &vec![1.0; g.len()], &Source::Point(p));
            let e = max_error(&g, &t, |c| c.distance(p));
            assert!(e <= g.cell, "n {n}: error {e} over a cell {}", g.cell);
            errors.push(e);
        }
        assert!(errors[1] < errors[0] && errors[2] < errors[1], "{errors:?}");
    }

    #[test]
    fn fronts_are_round_not_diamonds() {
        // Dijkstra on the 4-grid would give |dx| + |dy| = 1.41 x the distance on the diagonal.
        let g = square(100, 20.0);
        let t = fast_marching(&g, &vec![1.0; g.len()], &Source::Point(Vec2::ZERO));
        let diag = g.index_of(Vec2::new(7.0, 7.0)).unwrap();
        let d = g.center_of(diag).length();
        assert!((t[diag] - d).abs() < 0.05 * d, "{} vs {d}", t[diag]);
    }

    #[test]
    fn distance_from_a_circle_is_within_a_cell_and_converges() {
        let (c, r) = (Vec2::new(-0.7, 0.4), 4.0);
        let mut errors = Vec::new();
        for n in [50, 100, 200] {
            let g = square(n, 20.0);
            let t = fast_marching(&g, &vec![1.0; g.len()], &Source::Circle(c, r));
            let e = max_error(&g, &t, |p| (p.distance(c) - r).abs());
            assert!(e <= g.cell, "n {n}: error {e} over a cell {}", g.cell);
            errors.push(e);
        }
        assert!(errors[1] < errors[0] && errors[2] < errors[1], "{errors:?}");
    }

    #[test]
    fn travel_time_at_constant_speed() {
        // Slowness 1/v: T is the time to reach each cell at v = 2.5 m/s.
        let g = square(120, 30.0);
        let t = fast_marching(&g, &vec![1.0 / 2.5; g.len()], &Source::Point(Vec2::ZERO));
        let e = max_error(&g, &t, |p| p.length() / 2.5);
        assert!(e <= g.cell / 2.5, "error {e} s");
    }

    fn wall_with_gap(n: u32) -> (Grid, Vec<f32>) {
        // A wall along x = 0 from y = -10 to 10, open for 2 m around y = 6.
        let g = square(n, 20.0);
        let cost = (0..g.len())
            .map(|k| {
                let c = g.center_of(k);
                if c.x.abs() < 0.5 && !(5.0..7.0).contains(&c.y) {
                    f32::INFINITY
                } else {
                    1.0
                }
            })
            .collect();
        (g, cost)
    }

    #[test]
    fn a_wall_with_a_gap_is_passed_through_the_gap() {
        let (g, cost) = wall_with_gap(100);
        let (source, target) = (Vec2::new(-5.0, -4.0), Vec2::new(5.0, -4.0));
        let t = fast_marching(&g, &cost, &Source::Point(source));
        // The shortest way round the wall touches the near corners of the gap (blocked cell
        // centres span |x| < 0.5, so its faces are at x = +-0.4; its lower edge is y = 5).
        let (c1, c2) = (Vec2::new(-0.4, 5.0), Vec2::new(0.4, 5.0));
        let via_gap = source.distance(c1) + c1.distance(c2) + c2.distance(target);
        let k = g.index_of(target).unwrap();
        assert!(
            (t[k] - via_gap).abs() < 0.02 * via_gap,
            "{} vs {via_gap}",
            t[k]
        );
        // Walking down the gradient from the target crosses the wall inside the gap.
        let mut p = target;
        let mut crossed_at = None;
        for _ in 0..2000 {
            let d = descent_direction(&g, &t, p);
            let next = p + d * 0.05;
            if p.x > 0.0 && next.x <= 0.0 {
                crossed_at = Some(next.y);
            }
            p = next;
            if p.distance(source) < 0.2 {
                break;
            }
        }
        assert!(p.distance(source) < 0.2, "stuck at {p}");
        let y = crossed_at.expect("crossed the wall");
        assert!((5.0..7.0).contains(&y), "crossed at y = {y}");
    }

    #[test]
    fn blocked_and_cut_off_cells_stay_infinite() {
        let g = square(20, 10.0);
        let mut cost = vec![1.0; g.len()];
        // A closed ring of blocked cells around the corner cell (0, 0)'s neighbourhood.
        for k in [
            g.index(2, 0),
            g.index(2, 1),
            g.index(2, 2),
            g.index(1, 2),
            g.index(0, 2),
        ] {
            cost[k] = f32::INFINITY;
        }
        let t = fast_marching(&g, &cost, &Source::Point(Vec2::new(3.0, 3.0)));
        assert!(t[g.index(0, 0)].is_infinite() && t[g.index(2, 1)].is_infinite());
        assert!(t[g.index(3, 0)].is_finite());
    }

    #[test]
    fn stopping_early_gives_the_same_values_where_they_were_needed() {
        let g = square(100, 20.0);
        let cost = vec![1.0; g.len()];
        let src = Source::Point(Vec2::new(-6.0, 0.0));
        let full = fast_marching(&g, &cost, &src);
        let needed = [g.index(40, 50), g.index(41, 50)];
        let part = fast_marching_until(&g, &cost, &src, &needed);
        for k in needed {
            assert_eq!(part[k], full[k]);
        }
        let finished = part.iter().filter(|v| v.is_finite()).count();
        assert!(finished < g.len() / 4, "{finished} cells finished");
    }

    fn grid(nx: u32, ny: u32) -> Grid {
        Grid {
            origin: Vec2::ZERO,
            cell: 1.0,
            size: UVec2::new(nx, ny),
        }
    }

    fn close(got: &[f32], want: &[f32]) {
        for (g, w) in got.iter().zip(want) {
            assert!((g - w).abs() < 1e-5, "{got:?} vs {want:?}");
        }
    }

    #[test]
    fn matches_scikit_fmm_distance_and_travel_time_in_one_dimension() {
        // skfmm.distance([-1, -1, -1, 1, 1, 1]) = [-2.5, -1.5, -0.5, 0.5, 1.5, 2.5] (unsigned
        // here), and travel_time at speed 2 is half of it.
        let g = grid(6, 1);
        let phi = [-1.0, -1.0, -1.0, 1.0, 1.0, 1.0];
        let d = travel_time_from_level_set(&g, &phi, &[1.0; 6]);
        close(&d, &[2.5, 1.5, 0.5, 0.5, 1.5, 2.5]);
        let t = travel_time_from_level_set(&g, &phi, &[0.5; 6]);
        close(&t, &[1.25, 0.75, 0.25, 0.25, 0.75, 1.25]);
    }

    #[test]
    fn matches_scikit_fmm_on_a_three_by_three_grid() {
        // skfmm's doctest: ones((3, 3)) with the centre -1: edges 0.5, corners 1.20710678;
        // travel_time at speed 3: edges 0.16666667, corners 0.40236893.
        let g = grid(3, 3);
        let mut phi = [1.0f32; 9];
        phi[4] = -1.0;
        let d = travel_time_from_level_set(&g, &phi, &[1.0; 9]);
        for k in [1, 3, 5, 7] {
            assert!((d[k] - 0.5).abs() < 1e-6, "edge {k}: {}", d[k]);
        }
        for k in [0, 2, 6, 8] {
            assert!((d[k] - 1.207_106_8).abs() < 1e-5, "corner {k}: {}", d[k]);
        }
        let t = travel_time_from_level_set(&g, &phi, &[1.0 / 3.0; 9]);
        for k in [1, 3, 5, 7] {
            assert!((t[k] - 0.166_666_67).abs() < 1e-6, "edge {k}: {}", t[k]);
        }
        for k in [0, 2, 6, 8] {
            assert!((t[k] - 0.402_368_93).abs() < 1e-5, "corner {k}: {}", t[k]);
        }
    }

    #[test]
    fn two_equal_seeds_do_not_make_a_second_order_stencil() {
        // Seeds 0.5 either side of an edge: the next cell is 1.5 away, not 1.17 (the
        // second-order term across two equal values extrapolates a flat front).
        let g = grid(5, 1);
        let t = fast_marching(&g, &[1.0; 5], &Source::Cells(vec![(1, 0.5), (2, 0.5)]));
        close(&t[2..], &[0.5, 1.5, 2.5]);
    }

    #[test]
    fn distance_from_a_wall_is_to_its_face() {
        // A blocked half-plane x < 10: a free cell centre at x = 10.5 + i is that far from
        // the wall's face at x = 10 (the old marching gave 0.67 for the first cell).
        let g = grid(30, 8);
        let phi: Vec<f32> = (0..g.len())
            .map(|k| if k % 30 < 10 { -1.0 } else { 1.0 })
            .collect();
        let d = travel_time_from_level_set(&g, &phi, &vec![1.0; g.len()]);
        for i in 10..30 {
            let want = i as f32 + 0.5 - 10.0;
            assert!(
                (d[g.index(i, 4)] - want).abs() < 1e-4,
                "{i}: {}",
                d[g.index(i, 4)]
            );
        }
    }

    #[test]
    fn descent_points_at_the_source_in_the_open() {
        let g = square(80, 20.0);
        let t = fast_marching(&g, &vec![1.0; g.len()], &Source::Point(Vec2::ZERO));
        for p in [
            Vec2::new(5.0, 0.3),
            Vec2::new(-3.0, 4.0),
            Vec2::new(6.0, -6.5),
        ] {
            let d = descent_direction(&g, &t, p);
            assert!(d.dot(-p.normalize()) > 0.99, "{p}: {d}");
        }
    }
}
