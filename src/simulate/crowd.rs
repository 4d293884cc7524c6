//! Simplified Continuum Crowds (Treuille, Cooper and Popovic 2006), as "Animating Street View"
//! uses it: pure functions over a [`CrowdMap`], called by the crowd systems each step.
//!
//! 1. Density: every pedestrian splats a cone of radius `kernel` (integral one person) onto the
//!    grid ([`splat_density`]).
//! 2. Speed map V: the free speed scaled by [`speed_factor`], which falls from 1 at `rho_min`
//!    to `f_min` at `rho_max` persons/m^2 (inversely with crowding).
//! 3. Discomfort G: the walkable region's edge (static, [`CrowdMap::edge`]) plus the density
//!    beyond one person's own (so that nobody's field is bent by themselves).
//! 4. Unit cost C = (alpha f + beta + gamma g) / f, infinite off the walkable region
//!    ([`unit_cost`]).
//! 5. Potential phi per goal: |grad phi| = C, phi = 0 at the goal, by fast marching
//!    ([`potentials`]; pedestrians sharing a goal share its field).
//! 6. Steering: down the gradient at the local speed ([`steer`]), with a keep-right bias
//!    toward oncoming people that breaks the symmetry of head-on encounters, and waiting at the
//!    curb of a crosswalk whose light is red.
//! 7. Minimum distance: overlapping pairs are pushed apart ([`separate`]), as in Treuille et
//!    al.; no push or step leaves the walkable region ([`CrowdMap::may_step`]).

use glam::{UVec2, Vec2};

use super::eikonal::{
    Grid, Source, descent_direction, fast_marching_until, travel_time_from_level_set,
};
use crate::scene::bev::{BevGrid, DRIVABLE, OBSTACLE, WALKABLE};

/// The crowd model's constants.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CrowdParams {
    /// Least distance between two people's centres, metres (shoulder width plus a little).
    pub min_distance: f32,
    /// Radius of each person's density cone, metres.
    pub kernel: f32,
    /// Density (persons/m^2) up to which people walk freely, and at which they are slowest.
    pub rho_min: f32,
    pub rho_max: f32,
    /// Speed factor at `rho_max`.
    pub f_min: f32,
    /// Weights of path length, time and discomfort in the unit cost.
    pub alpha: f32,
    pub beta: f32,
    pub gamma: f32,
    /// Discomfort per person/m^2 of density.
    pub crowd_discomfort: f32,
    /// Distance from the walkable edge inside which it is uncomfortable, metres.
    pub edge_distance: f32,
    /// How far ahead a person looks for the density that sets their speed, metres.
    pub lookahead: f32,
    /// How near oncoming people start to make way, metres.
    pub avoid_distance: f32,
    /// A person within this distance of their goal has arrived, metres.
    pub goal_radius: f32,
}

impl Default for CrowdParams {
    fn default() -> Self {
        Self {
            min_distance: 0.5,
            kernel: 1.0,
            rho_min: 0.5,
            rho_max: 3.0,
            f_min: 0.1,
            alpha: 1.0,
            beta: 0.3,
            gamma: 2.0,
            crowd_discomfort: 0.6,
            edge_distance: 1.0,
            lookahead: 0.6,
            avoid_distance: 2.5,
            goal_radius: 0.5,
        }
    }
}

/// The walkable ground as the crowd sees it: a grid with walkable cells, crosswalk ids and the
/// static edge discomfort.
#[derive(Clone, Debug, PartialEq)]
pub struct CrowdMap {
    pub grid: Grid,
    pub walkable: Vec<bool>,
    /// Index of the crosswalk a cell belongs to.
    pub crossing: Vec<Option<u16>>,
    /// Discomfort near the edge of the walkable region, 0..1.
    pub edge: Vec<f32>,
}

impl CrowdMap {
    pub fn new(
        grid: Grid,
        walkable: Vec<bool>,
        crossing: Vec<Option<u16>>,
        params: &CrowdParams,
    ) -> Self {
        assert_eq!(walkable.len(), grid.len());
        assert_eq!(crossing.len(), grid.len());
        // Distance of every cell centre to the nearest blocked cell's face (the zero level
        // between walkable and blocked cells) and to the grid's outside.
        let phi: Vec<f32> = walkable
            .iter()
            .map(|&w| if w { 1.0 } else { -1.0 })
            .collect();
        let distance = travel_time_from_level_set(&grid, &phi, &vec![1.0; grid.len()]);
        let (nx, ny) = (grid.size.x, grid.size.y);
        let edge = (0..grid.len())
            .map(|k| {
                let (i, j) = (k as u32 % nx, k as u32 / nx);
                let to_border = (i.min(nx - 1 - i).min(j).min(ny - 1 - j) as f32 + 0.5) * grid.cell;
                let d = distance[k].min(to_border);
                ((params.edge_distance - d) / params.edge_distance)
                    .max(0.0)
                    .powi(2)
            })
            .collect();
        Self {
            grid,
            walkable,
            crossing,
            edge,
        }
    }

    /// The crowd's map from the BEV grid, at `cell` metres, over the walkable cells within
    /// `reach` metres of the camera. A crowd cell is walkable where all four of its quarter
    /// points are (so people keep off the edges), and belongs to the crosswalk `crosswalks[i]`
    /// (polygons in (x, z)) that contains its centre.
    pub fn from_bev(
        bev: &BevGrid,
        cell: f32,
        reach: f32,
        crosswalks: &[Vec<Vec2>],
        params: &CrowdParams,
    ) -> Self {
        let mut lo = Vec2::splat(f32::INFINITY);
        let mut hi = Vec2::splat(f32::NEG_INFINITY);
        for j in 0..bev.size.y {
            for i in 0..bev.size.x {
                let c = bev.center(i, j);
                if bev.cells[(j * bev.size.x + i) as usize] & WALKABLE != 0 && c.length() <= reach {
                    lo = lo.min(c);
                    hi = hi.max(c);
                }
            }
        }
        if !lo.is_finite() {
            let grid = Grid {
                origin: Vec2::ZERO,
                cell,
                size: UVec2::ONE,
            };
            return Self::new(grid, vec![false], vec![None], params);
        }
        // Two blocked cells of margin all round.
        let origin = lo - Vec2::splat(2.0 * cell);
        let size = ((hi - lo) / cell).ceil().as_uvec2() + UVec2::splat(5);
        let grid = Grid { origin, cell, size };
        let q = 0.25 * cell;
        let offsets = [
            Vec2::new(-q, -q),
            Vec2::new(q, -q),
            Vec2::new(-q, q),
            Vec2::new(q, q),
        ];
        // A cell is walkable where three of its quarter points are; a quarter point on an
        // obstacle's contact blocks it.
        let quarters = |k: usize| offsets.map(|o| bev.flags_at(grid.center_of(k) + o));
        let blocked: Vec<bool> = (0..grid.len())
            .map(|k| quarters(k).iter().any(|f| f & OBSTACLE != 0))
            .collect();
        let walkable: Vec<bool> = (0..grid.len())
            .map(|k| {
                grid.center_of(k).length() <= reach
                    && quarters(k).iter().filter(|&&f| f & WALKABLE != 0).count() >= 3
            })
            .collect();
        // Close one-cell gaps: the ground hidden behind a pole or a sign (its label, not the
        // ground's, is what the photo shows there) is ground all the same. Road is not: a
        // closed gap with road in it would let people across the road off the crosswalks.
        let on_road = |k: usize| {
            quarters(k)
                .iter()
                .any(|&f| f & DRIVABLE != 0 && f & WALKABLE == 0)
        };
        let walkable: Vec<bool> = erode(&grid, &dilate(&grid, &walkable))
            .into_iter()
            .zip(&walkable)
            .zip(&blocked)
            .enumerate()
            .map(|(k, ((closed, &open), &obstacle))| (open || closed && !on_road(k)) && !obstacle)
            .collect();
        Self::new(grid, walkable, crossings(&grid, crosswalks), params)
    }

    pub fn is_walkable(&self, p: Vec2) -> bool {
        self.grid.index_of(p).is_some_and(|k| self.walkable[k])
    }

    pub fn crossing_at(&self, p: Vec2) -> Option<u16> {
        self.grid.index_of(p).and_then(|k| self.crossing[k])
    }

    /// Whether a person may go from `from` to `to`: onto walkable ground, and not onto a
    /// crosswalk from its curb while `walk(crossing)` says no (once on it, they finish it).
    pub fn may_step(&self, from: Vec2, to: Vec2, walk: &impl Fn(u16) -> bool) -> bool {
        if !self.is_walkable(to) {
            return false;
        }
        match (self.crossing_at(from), self.crossing_at(to)) {
            (None, Some(c)) => walk(c),
            _ => true,
        }
    }

    /// The centre of the walkable cell nearest `p` within `radius` metres, off the crosswalks
    /// (a goal there would have people stand or vanish on the road).
    pub fn snap(&self, p: Vec2, radius: f32) -> Option<Vec2> {
        let r = (radius / self.grid.cell).ceil() as i64;
        let c = ((p - self.grid.origin) / self.grid.cell).floor();
        let mut best: Option<(f32, Vec2)> = None;
        for j in c.y as i64 - r..=c.y as i64 + r {
            for i in c.x as i64 - r..=c.x as i64 + r {
                if i < 0 || j < 0 || i >= self.grid.size.x as i64 || j >= self.grid.size.y as i64 {
                    continue;
                }
                let k = self.grid.index(i as u32, j as u32);
                let q = self.grid.center_of(k);
                let d = q.distance(p);
                if self.walkable[k]
                    && self.crossing[k].is_none()
                    && d <= radius
                    && best.is_none_or(|b| d < b.0)
                {
                    best = Some((d, q));
                }
            }
        }
        best.map(|b| b.1)
    }

    /// The fields of `goals` on the static cost alone (no crowd), for reachability.
    pub fn static_potentials(&self, goals: &[Vec2], params: &CrowdParams) -> Vec<Vec<f32>> {
        let cost = unit_cost(self, &vec![0.0; self.grid.len()], params);
        potentials(&self.grid, &cost, goals, &[])
    }
}

/// 3x3 dilation of a mask.
fn dilate(grid: &Grid, mask: &[bool]) -> Vec<bool> {
    morph(grid, mask, true)
}

/// 3x3 erosion of a mask (outside the grid counts as unset).
fn erode(grid: &Grid, mask: &[bool]) -> Vec<bool> {
    morph(grid, mask, false)
}

fn morph(grid: &Grid, mask: &[bool], any: bool) -> Vec<bool> {
    let (nx, ny) = (grid.size.x as i64, grid.size.y as i64);
    (0..grid.len())
        .map(|k| {
            let (i, j) = ((k as i64) % nx, (k as i64) / nx);
            let mut hits = (-1..=1)
                .flat_map(|dj| (-1..=1).map(move |di| (i + di, j + dj)))
                .map(|(a, b)| a >= 0 && b >= 0 && a < nx && b < ny && mask[(b * nx + a) as usize]);
            if any {
                hits.any(|h| h)
            } else {
                hits.all(|h| h)
            }
        })
        .collect()
}

/// The crosswalk (index into `crosswalks`, polygons in (x, z)) each cell's centre lies in.
pub fn crossings(grid: &Grid, crosswalks: &[Vec<Vec2>]) -> Vec<Option<u16>> {
    (0..grid.len())
        .map(|k| {
            let c = grid.center_of(k);
            crosswalks
                .iter()
                .position(|poly| point_in_polygon(c, poly))
                .map(|i| i as u16)
        })
        .collect()
}

/// Even-odd rule.
pub fn point_in_polygon(p: Vec2, poly: &[Vec2]) -> bool {
    let mut inside = false;
    for (i, &a) in poly.iter().enumerate() {
        let b = poly[(i + 1) % poly.len()];
        if (a.y > p.y) != (b.y > p.y) && p.x < a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x) {
            inside = !inside;
        }
    }
    inside
}

/// One person's density (persons/m^2) at distance `d` from them: a cone of radius `r` holding
/// one person.
pub fn kernel(d: f32, r: f32) -> f32 {
    (1.0 - d / r).max(0.0) * 3.0 / (std::f32::consts::PI * r * r)
}

/// Crowd density at every cell centre.
pub fn splat_density(grid: &Grid, positions: &[Vec2], r: f32) -> Vec<f32> {
    let mut rho = vec![0.0; grid.len()];
    let reach = (r / grid.cell).ceil() as i64;
    for &p in positions {
        let c = ((p - grid.origin) / grid.cell).floor();
        for j in c.y as i64 - reach..=c.y as i64 + reach {
            for i in c.x as i64 - reach..=c.x as i64 + reach {
                if i < 0 || j < 0 || i >= grid.size.x as i64 || j >= grid.size.y as i64 {
                    continue;
                }
                let (i, j) = (i as u32, j as u32);
                rho[grid.index(i, j)] += kernel(grid.center(i, j).distance(p), r);
            }
        }
    }
    rho
}

/// Density at `p`, bilinear between cell centres.
pub fn density_at(grid: &Grid, rho: &[f32], p: Vec2) -> f32 {
    grid.bilinear(p).map(|(k, w)| w * rho[k]).sum()
}

/// The speed map's factor at density `rho`: 1 up to `rho_min`, falling linearly to `f_min` at
/// `rho_max` and beyond.
pub fn speed_factor(rho: f32, p: &CrowdParams) -> f32 {
    let t = ((rho - p.rho_min) / (p.rho_max - p.rho_min)).clamp(0.0, 1.0);
    1.0 - t * (1.0 - p.f_min)
}

/// Unit cost C = (alpha f + beta + gamma g) / f per cell; infinite where not walkable. Speed
/// and discomfort see the density beyond one person's peak, so only crowding changes them.
pub fn unit_cost(map: &CrowdMap, rho: &[f32], p: &CrowdParams) -> Vec<f32> {
    (0..map.grid.len())
        .map(|k| {
            if !map.walkable[k] {
                return f32::INFINITY;
            }
            // Only crowding beyond one person's own density counts: a lone walker's field has
            // no hill of their own making (it would push them about).
            let crowd = (rho[k] - kernel(0.0, p.kernel)).max(0.0);
            let f = speed_factor(crowd, p);
            let g = map.edge[k] + p.crowd_discomfort * crowd;
            (p.alpha * f + p.beta + p.gamma * g) / f
        })
        .collect()
}

/// One potential field per goal, solved in parallel over the machine's cores. Each field is
/// solved until the cells around its walkers (`walkers[i]`: positions heading for goal i) are
/// final, which is all steering reads; an empty list solves the whole grid.
pub fn potentials(
    grid: &Grid,
    cost: &[f32],
    goals: &[Vec2],
    walkers: &[Vec<Vec2>],
) -> Vec<Vec<f32>> {
    let needed: Vec<Vec<usize>> = (0..goals.len())
        .map(|g| {
            let mut cells = Vec::new();
            for &p in walkers.get(g).map_or(&[][..], |w| &w[..]) {
                // The 4x4 block the gradient at p reads (bilinear cells and their neighbours).
                let q = ((p - grid.origin) / grid.cell - 0.5).floor();
                for j in q.y as i64 - 1..=q.y as i64 + 2 {
                    for i in q.x as i64 - 1..=q.x as i64 + 2 {
                        if i >= 0 && j >= 0 && i < grid.size.x as i64 && j < grid.size.y as i64 {
                            cells.push(grid.index(i as u32, j as u32));
                        }
                    }
                }
            }
            cells
        })
        .collect();
    let solve = |g: usize| fast_marching_until(grid, cost, &Source::Point(goals[g]), &needed[g]);
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    // Threads pay off only for real work (a thread costs tens of microseconds).
    if threads < 2 || goals.len() < 2 || grid.len() * goals.len() < 40_000 {
        return (0..goals.len()).map(solve).collect();
    }
    let chunk = goals.len().div_ceil(threads);
    let indices: Vec<usize> = (0..goals.len()).collect();
    std::thread::scope(|s| {
        let handles: Vec<_> = indices
            .chunks(chunk)
            .map(|part| s.spawn(move || part.iter().map(|&g| solve(g)).collect::<Vec<_>>()))
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().expect("a potential field solve panicked"))
            .collect()
    })
}

/// Someone near a person, for steering.
#[derive(Clone, Copy, Debug)]
pub struct Neighbour {
    pub position: Vec2,
    pub velocity: Vec2,
}

/// The velocity of a person at `pos` with free speed `speed` heading for `goal` down `phi`.
///
/// `rho` is the crowd density including this person, whose own share is taken out before the
/// speed is read ahead of them. Returns zero while they wait at the curb of a red crosswalk.
pub fn steer(
    map: &CrowdMap,
    rho: &[f32],
    phi: &[f32],
    pos: Vec2,
    goal: Vec2,
    speed: f32,
    neighbours: impl Iterator<Item = Neighbour>,
    walk: &impl Fn(u16) -> bool,
    dt: f32,
    p: &CrowdParams,
) -> Vec2 {
    let to_goal = goal - pos;
    let mut dir = if to_goal.length() < 1.5 * map.grid.cell {
        to_goal.normalize_or_zero()
    } else {
        descent_direction(&map.grid, phi, pos)
    };
    if dir == Vec2::ZERO {
        dir = to_goal.normalize_or_zero();
    }
    // Make way for people coming the other way, more the nearer they are: to the right, or
    // to the left where they are already clearly on the right (both people see the same
    // offset, so both turn the same way and they part).
    let right = Vec2::new(-dir.y, dir.x);
    let mut avoid = Vec2::ZERO;
    for n in neighbours {
        let rel = n.position - pos;
        let ahead = rel.dot(dir);
        let d = rel.length();
        if ahead > 0.0 && d < p.avoid_distance && n.velocity.dot(dir) < -0.2 {
            let lateral = rel.dot(right);
            if lateral.abs() < p.min_distance * 1.6 {
                let side = if lateral > 0.1 { -1.0 } else { 1.0 };
                avoid += right * side * (1.0 - d / p.avoid_distance);
            }
        }
    }
    let dir = (dir + avoid).normalize_or(dir);
    let ahead = pos + dir * p.lookahead;
    let own = kernel(p.lookahead, p.kernel);
    let crowd = (density_at(&map.grid, rho, ahead) - own).max(0.0);
    let v = dir * speed * speed_factor(crowd, p);
    // Wait at the curb while the light is red for people.
    let next = pos + dir * (0.5 * p.min_distance + v.length() * dt + 0.05);
    if map.crossing_at(pos).is_none() && map.crossing_at(next).is_some_and(|c| !walk(c)) {
        return Vec2::ZERO;
    }
    v
}

/// Move `pos` by `step`, sliding along an edge it would cross; stays put if neither axis can
/// move. The result always satisfies [`CrowdMap::may_step`] from `pos`.
pub fn step_within(map: &CrowdMap, pos: Vec2, step: Vec2, walk: &impl Fn(u16) -> bool) -> Vec2 {
    for candidate in [
        pos + step,
        pos + Vec2::new(step.x, 0.0),
        pos + Vec2::new(0.0, step.y),
    ] {
        if map.may_step(pos, candidate, walk) {
            return candidate;
        }
    }
    pos
}

/// Points bucketed by square cells for neighbour queries (a counting sort; deterministic).
pub struct Buckets {
    origin: Vec2,
    side: f32,
    size: UVec2,
    start: Vec<u32>,
    items: Vec<u32>,
}

impl Buckets {
    pub fn new(points: &[Vec2], side: f32) -> Self {
        let lo = points
            .iter()
            .copied()
            .fold(Vec2::splat(f32::INFINITY), Vec2::min);
        let hi = points
            .iter()
            .copied()
            .fold(Vec2::splat(f32::NEG_INFINITY), Vec2::max);
        let origin = if points.is_empty() { Vec2::ZERO } else { lo };
        let size = if points.is_empty() {
            UVec2::ONE
        } else {
            ((hi - lo) / side).floor().as_uvec2() + 1
        };
        let key = |p: Vec2| {
            let q = ((p - origin) / side).floor().as_uvec2().min(size - 1);
            (q.y * size.x + q.x) as usize
        };
        let mut start = vec![0u32; (size.x * size.y) as usize + 1];
        for &p in points {
            start[key(p) + 1] += 1;
        }
        for i in 1..start.len() {
            start[i] += start[i - 1];
        }
        let mut fill = start.clone();
        let mut items = vec![0u32; points.len()];
        for (i, &p) in points.iter().enumerate() {
            let k = key(p);
            items[fill[k] as usize] = i as u32;
            fill[k] += 1;
        }
        Self {
            origin,
            side,
            size,
            start,
            items,
        }
    }

    /// Indices of points in the buckets that touch the disc of radius `side` around `p`.
    pub fn near(&self, p: Vec2) -> impl Iterator<Item = usize> + '_ {
        let q = ((p - self.origin) / self.side).floor();
        let (ci, cj) = (q.x as i64, q.y as i64);
        (cj - 1..=cj + 1)
            .flat_map(move |j| (ci - 1..=ci + 1).map(move |i| (i, j)))
            .filter(|&(i, j)| i >= 0 && j >= 0 && i < self.size.x as i64 && j < self.size.y as i64)
            .flat_map(move |(i, j)| {
                let k = (j as u32 * self.size.x + i as u32) as usize;
                self.items[self.start[k] as usize..self.start[k + 1] as usize]
                    .iter()
                    .map(|&i| i as usize)
            })
    }
}

/// Push apart every pair closer than `min_distance` (each by half the overlap, or one by all of
/// it where the other cannot move), a few sweeps; no push leaves the walkable region.
pub fn separate(
    map: &CrowdMap,
    positions: &mut [Vec2],
    min_distance: f32,
    walk: &impl Fn(u16) -> bool,
) {
    for _ in 0..3 {
        let buckets = Buckets::new(positions, min_distance);
        let mut moved = false;
        for i in 0..positions.len() {
            let near: Vec<usize> = buckets.near(positions[i]).filter(|&j| j > i).collect();
            for j in near {
                let (a, b) = (positions[i], positions[j]);
                let d = a.distance(b);
                if d >= min_distance {
                    continue;
                }
                // Coincident people part along a direction fixed by their indices.
                let n = if d > 1e-5 {
                    (b - a) / d
                } else {
                    Vec2::from_angle(i as f32 * 2.399 + j as f32)
                };
                let overlap = min_distance - d;
                let (a_half, b_half) = (a - n * 0.5 * overlap, b + n * 0.5 * overlap);
                let (a_ok, b_ok) = (map.may_step(a, a_half, walk), map.may_step(b, b_half, walk));
                match (a_ok, b_ok) {
                    (true, true) => {
                        positions[i] = a_half;
                        positions[j] = b_half;
                    }
                    (true, false) if map.may_step(a, a - n * overlap, walk) => {
                        positions[i] = a - n * overlap
                    }
                    (false, true) if map.may_step(b, b + n * overlap, walk) => {
                        positions[j] = b + n * overlap
                    }
                    _ => continue,
                }
                moved = true;
            }
        }
        if !moved {
            break;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn open_map(n: u32, cell: f32) -> CrowdMap {
        let grid = Grid {
            origin: Vec2::ZERO,
            cell,
            size: UVec2::splat(n),
        };
        CrowdMap::new(
            grid,
            vec![true; grid.len()],
            vec![None; grid.len()],
            &CrowdParams::default(),
        )
    }

    #[test]
    fn one_person_is_one_person_of_density() {
        let map = open_map(40, 0.25);
        let rho = splat_density(&map.grid, &[Vec2::new(5.1, 4.9)], 1.0);
        let total: f32 = rho.iter().sum::<f32>() * 0.25 * 0.25;
        assert!((total - 1.0).abs() < 0.05, "{total}");
    }

    #[test]
    fn speed_falls_with_density() {
        let p = CrowdParams::default();
        assert_eq!(speed_factor(0.2, &p), 1.0);
        assert!((speed_factor(p.rho_max, &p) - p.f_min).abs() < 1e-6);
        let mid = speed_factor(0.5 * (p.rho_min + p.rho_max), &p);
        assert!(mid < 1.0 && mid > p.f_min);
    }

    #[test]
    fn cost_is_higher_near_edges_and_crowds() {
        let mut map = open_map(20, 0.5);
        for j in 0..20 {
            map.walkable[map.grid.index(0, j)] = false;
        }
        let map = CrowdMap::new(
            map.grid,
            map.walkable,
            map.crossing,
            &CrowdParams::default(),
        );
        let p = CrowdParams::default();
        // Three people close together: crowding beyond any one person's own density.
        let c = map.grid.center(15, 10);
        let group = [c, c + Vec2::new(0.4, 0.0), c + Vec2::new(0.0, 0.4)];
        let rho = splat_density(&map.grid, &group, 1.0);
        let alone = splat_density(&map.grid, &[map.grid.center(5, 15)], 1.0);
        let a = unit_cost(&map, &alone, &p);
        assert_eq!(
            a[map.grid.index(5, 15)],
            a[map.grid.index(8, 3)],
            "one person alone"
        );
        let c = unit_cost(&map, &rho, &p);
        let free = c[map.grid.index(8, 3)];
        assert!(c[map.grid.index(1, 3)] > free, "edge");
        assert!(c[map.grid.index(15, 10)] > free, "crowd");
        assert!(c[map.grid.index(0, 3)].is_infinite());
    }

    #[test]
    fn separation_removes_overlaps_and_respects_walls() {
        let mut map = open_map(20, 0.5);
        for j in 0..20 {
            for i in 0..4 {
                map.walkable[map.grid.index(i, j)] = false;
            }
        }
        let go = |_: u16| true;
        let mut pts = vec![
            Vec2::new(2.1, 5.0),
            Vec2::new(2.3, 5.0),
            Vec2::new(5.0, 5.0),
            Vec2::new(5.0, 5.0),
        ];
        separate(&map, &mut pts, 0.5, &go);
        for i in 0..pts.len() {
            assert!(map.is_walkable(pts[i]), "{} left the ground", pts[i]);
            for j in i + 1..pts.len() {
                assert!(pts[i].distance(pts[j]) > 0.45, "{i} {j}: {pts:?}");
            }
        }
    }

    #[test]
    fn nobody_steps_onto_a_red_crosswalk_but_people_on_it_go_on() {
        let mut map = open_map(20, 0.5);
        for j in 0..20 {
            for i in 10..14 {
                map.crossing[map.grid.index(i, j)] = Some(0);
            }
        }
        let red = |_: u16| false;
        let curb = Vec2::new(4.9, 5.0);
        assert_eq!(step_within(&map, curb, Vec2::new(0.3, 0.0), &red), curb);
        let on = Vec2::new(5.5, 5.0);
        assert_eq!(
            step_within(&map, on, Vec2::new(0.3, 0.0), &red),
            Vec2::new(5.8, 5.0)
        );
        let rho = vec![0.0; map.grid.len()];
        let goal = Vec2::new(9.0, 5.0);
        let p = CrowdParams::default();
        let phi = map.static_potentials(&[goal], &p).remove(0);
        let at_curb = |walk: &dyn Fn(u16) -> bool| {
            let walk = |c: u16| walk(c);
            steer(
                &map,
                &rho,
                &phi,
                curb,
                goal,
                1.3,
                std::iter::empty(),
                &walk,
                0.1,
                &p,
            )
        };
        assert_eq!(at_curb(&red), Vec2::ZERO);
        let v = at_curb(&|_| true);
        assert!((v.length() - 1.3).abs() < 1e-4 && v.x > 0.99 * 1.3, "{v}");
    }

    #[test]
    fn oncoming_people_make_way_to_their_right() {
        let map = open_map(40, 0.5);
        let p = CrowdParams::default();
        let goal = Vec2::new(18.0, 10.0);
        let phi = map.static_potentials(&[goal], &p).remove(0);
        let rho = vec![0.0; map.grid.len()];
        let me = Vec2::new(8.0, 10.0);
        let other = Neighbour {
            position: Vec2::new(9.5, 10.0),
            velocity: Vec2::new(-1.3, 0.0),
        };
        let go = |_: u16| true;
        let v = steer(
            &map,
            &rho,
            &phi,
            me,
            goal,
            1.3,
            [other].into_iter(),
            &go,
            0.1,
            &p,
        );
        // Walking +x, the right-hand side is +y (x-z ground, viewed from above).
        assert!(v.y > 0.3, "{v}");
    }

    #[test]
    fn buckets_find_all_near_points() {
        let pts: Vec<Vec2> = (0..200)
            .map(|i| Vec2::new((i * 37 % 101) as f32 * 0.1, (i * 53 % 89) as f32 * 0.1))
            .collect();
        let b = Buckets::new(&pts, 0.5);
        for (i, &p) in pts.iter().enumerate() {
            let mut found: Vec<usize> = b.near(p).collect();
            found.sort();
            for (j, &q) in pts.iter().enumerate() {
                if p.distance(q) < 0.5 {
                    assert!(found.binary_search(&j).is_ok(), "{i} misses {j}");
                }
            }
        }
    }

    #[test]
    fn crosswalk_polygons_contain_their_inside() {
        let sq = [
            Vec2::ZERO,
            Vec2::new(2.0, 0.0),
            Vec2::new(2.0, 1.0),
            Vec2::new(0.0, 1.0),
        ];
        assert!(point_in_polygon(Vec2::new(1.0, 0.5), &sq));
        assert!(!point_in_polygon(Vec2::new(2.5, 0.5), &sq));
    }
}
