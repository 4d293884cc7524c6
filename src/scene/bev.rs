//! The bird's-eye-view (BEV) grid: the label map projected onto the ground plane.
//!
//! Each cell of a regular grid on the ground frame's X-Z plane is projected into the photo; the
//! label it lands on (when the photo's depth there agrees that the ground is visible) says whether
//! people may walk and cars may drive there.

use glam::{UVec2, Vec2, Vec3};

use super::geometry::{GroundFrame, world_to_pixel};
use super::rig::Rig;
use super::{Label, Scene};

/// Cell flags.
pub const WALKABLE: u8 = 1;
pub const DRIVABLE: u8 = 2;
pub const CROSSWALK: u8 = 4;
pub const OBSTACLE: u8 = 8;
/// The cell projects inside the photo (it is in view; its ground may be hidden behind
/// something standing in front of it).
pub const VISIBLE: u8 = 16;
/// The photo shows the cell's ground itself, not something standing in front of it.
pub const GROUND_SEEN: u8 = 32;

/// Walkable ground narrower than this is not walked on, metres (see
/// [`BevGrid::remove_thin_walkways`]).
pub const MIN_WALKWAY_WIDTH: f32 = 1.0;

/// How far the grid reaches and how fine it is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BevConfig {
    /// Cell side, metres.
    pub cell: f32,
    /// Half width of the grid across the view (X), metres.
    pub half_width: f32,
    /// Nearest and farthest ground distance along -Z, metres.
    pub near: f32,
    pub far: f32,
}

impl Default for BevConfig {
    fn default() -> Self {
        Self {
            cell: 0.25,
            half_width: 40.0,
            near: 0.5,
            far: 90.0,
        }
    }
}

/// A grid of cell flags over the ground frame's X-Z plane.
#[derive(Clone, Debug, PartialEq)]
pub struct BevGrid {
    /// (x, z) of the corner of cell (0, 0).
    pub origin: Vec2,
    pub cell: f32,
    pub size: UVec2,
    pub cells: Vec<u8>,
}

impl BevGrid {
    pub fn empty(origin: Vec2, cell: f32, size: UVec2) -> Self {
        Self {
            origin,
            cell,
            size,
            cells: vec![0; (size.x * size.y) as usize],
        }
    }

    /// Project the scene's label map onto the ground.
    pub fn from_scene(scene: &Scene, config: BevConfig) -> Self {
        let frame = scene.frame();
        let origin = Vec2::new(-config.half_width, -config.far);
        let nx = (2.0 * config.half_width / config.cell).ceil() as u32;
        let nz = ((config.far - config.near) / config.cell).ceil() as u32;
        let mut grid = Self::empty(origin, config.cell, UVec2::new(nx, nz));
        for j in 0..nz {
            for i in 0..nx {
                let world = GroundFrame::on_ground(grid.center(i, j));
                if let Some(flags) = seen_flags(scene, &frame, world) {
                    grid.cells[(j * nx + i) as usize] = flags;
                }
            }
        }
        grid.remove_thin_walkways(MIN_WALKWAY_WIDTH);
        grid
    }

    /// Walkable ground narrower than `width` metres is not walked on: rails, kerb stones and
    /// painted lines that a label map calls pavement (a morphological opening of the walkable
    /// and crosswalk cells with a disc). Cells not seen count as walkable, so a pavement leaving
    /// the photo is not shaved at the photo's edge, and so do specks of other labels under a
    /// square metre (a bollard, label noise), so a plaza they dot keeps its ground between them.
    pub fn remove_thin_walkways(&mut self, width: f32) {
        let r = (0.5 * width / self.cell).ceil() as i32;
        let (w, h) = (self.size.x as i32, self.size.y as i32);
        let disc: Vec<(i32, i32)> = (-r..=r)
            .flat_map(|dy| (-r..=r).map(move |dx| (dx, dy)))
            .filter(|(dx, dy)| dx * dx + dy * dy <= r * r)
            .collect();
        let inside = |x: i32, y: i32| x >= 0 && y >= 0 && x < w && y < h;
        let open = |c: u8| c & (WALKABLE | CROSSWALK) != 0 || c & VISIBLE == 0;
        // Specks: components of other cells smaller than a square metre.
        let speck_cells = (1.0 / (self.cell * self.cell)).ceil() as usize;
        let mut speck = vec![false; self.cells.len()];
        let mut seen = vec![false; self.cells.len()];
        for start in 0..self.cells.len() {
            if seen[start] || open(self.cells[start]) {
                continue;
            }
            let mut component = vec![start];
            seen[start] = true;
            let mut i = 0;
            while i < component.len() && component.len() <= speck_cells {
                let k = component[i] as i32;
                i += 1;
                for (dx, dy) in [(1, 0), (-1, 0), (0, 1), (0, -1)] {
                    let (u, v) = (k % w + dx, k / w + dy);
                    let q = (v * w + u) as usize;
                    if inside(u, v) && !seen[q] && !open(self.cells[q]) {
                        seen[q] = true;
                        component.push(q);
                    }
                }
            }
            if component.len() <= speck_cells {
                component.iter().for_each(|&k| speck[k] = true);
            }
        }
        let walk = |k: usize| open(self.cells[k]) || speck[k];
        let eroded: Vec<bool> = (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .map(|(x, y)| {
                disc.iter().all(|(dx, dy)| {
                    let (u, v) = (x + dx, y + dy);
                    !inside(u, v) || walk((v * w + u) as usize)
                })
            })
            .collect();
        for y in 0..h {
            for x in 0..w {
                let k = (y * w + x) as usize;
                if self.cells[k] & WALKABLE == 0 {
                    continue;
                }
                let kept = disc.iter().any(|(dx, dy)| {
                    let (u, v) = (x + dx, y + dy);
                    inside(u, v) && eroded[(v * w + u) as usize]
                });
                if !kept {
                    self.cells[k] &= !WALKABLE;
                }
            }
        }
    }

    /// Project every view of a rig onto one square grid `half_width` metres each way around the
    /// camera. A single photo gets [`Self::from_scene`]'s grid. Ground that no view with ground
    /// sees within the camera's own footprint (under a panorama's camera, in its nadir face)
    /// continues the ground around it: each such cell takes the flags of the cell just outside
    /// the footprint on the same ray from the camera's foot.
    pub fn from_rig(rig: &Rig, config: BevConfig) -> Self {
        if rig.views.len() == 1 {
            return Self::from_scene(rig.primary(), config);
        }
        let half = config.half_width;
        let n = (2.0 * half / config.cell).ceil() as u32;
        let mut grid = Self::empty(Vec2::splat(-half), config.cell, UVec2::splat(n));
        let frames: Vec<GroundFrame> = rig.views.iter().map(|v| v.scene.frame()).collect();
        for j in 0..n {
            for i in 0..n {
                let world = GroundFrame::on_ground(grid.center(i, j));
                let flags = rig
                    .views
                    .iter()
                    .zip(&frames)
                    .filter(|(v, _)| v.has_ground)
                    .find_map(|(v, f)| seen_flags(&v.scene, f, v.from_world(world)));
                if let Some(flags) = flags {
                    grid.cells[(j * n + i) as usize] = flags;
                }
            }
        }
        // The footprint: the ground below 45 degrees under the camera, where no side face looks.
        let footprint = rig.camera_height() * 1.05;
        let continued: Vec<(usize, u8)> = (0..n)
            .flat_map(|j| (0..n).map(move |i| (i, j)))
            .filter_map(|(i, j)| {
                let k = (j * n + i) as usize;
                let c = grid.center(i, j);
                let r = c.abs().max_element();
                if grid.cells[k] != 0 || r > footprint {
                    return None;
                }
                let dir = if r > 1e-3 { c / r } else { Vec2::NEG_Y };
                let outside = grid.flags_at(dir * (footprint + grid.cell));
                Some((k, VISIBLE | (outside & (WALKABLE | DRIVABLE | CROSSWALK))))
            })
            .collect();
        for (k, flags) in continued {
            grid.cells[k] = flags;
        }
        grid
    }

    pub fn center(&self, i: u32, j: u32) -> Vec2 {
        self.origin + (Vec2::new(i as f32, j as f32) + 0.5) * self.cell
    }

    pub fn cell_of(&self, p: Vec2) -> Option<UVec2> {
        let q = (p - self.origin) / self.cell;
        (q.x >= 0.0 && q.y >= 0.0 && q.x < self.size.x as f32 && q.y < self.size.y as f32)
            .then(|| UVec2::new(q.x as u32, q.y as u32))
    }

    pub fn flags_at(&self, p: Vec2) -> u8 {
        self.cell_of(p)
            .map_or(0, |c| self.cells[(c.y * self.size.x + c.x) as usize])
    }

    pub fn has(&self, p: Vec2, flag: u8) -> bool {
        self.flags_at(p) & flag != 0 && self.flags_at(p) & OBSTACLE == 0
    }

    /// Whether every point of the segment a-b (sampled at half a cell) has `flag`.
    pub fn segment_has(&self, a: Vec2, b: Vec2, flag: u8) -> bool {
        let n = ((b - a).length() / (0.5 * self.cell)).ceil().max(1.0) as u32;
        (0..=n).all(|s| self.has(a.lerp(b, s as f32 / n as f32), flag))
    }

    pub fn count(&self, flag: u8) -> usize {
        self.cells.iter().filter(|&&c| c & flag != 0).count()
    }

    /// Area with `flag`, square metres.
    pub fn area(&self, flag: u8) -> f32 {
        self.count(flag) as f32 * self.cell * self.cell
    }
}

/// The flags of the ground point `world` (the view's ground frame) as `scene`'s photo sees it;
/// `None` outside the photo.
fn seen_flags(scene: &Scene, frame: &GroundFrame, world: Vec3) -> Option<u8> {
    let (w, h) = (scene.width() as f32, scene.height() as f32);
    let px = world_to_pixel(&scene.meta.intrinsics, frame, world)?;
    if px.x < -0.5 || px.y < -0.5 || px.x >= w - 0.5 || px.y >= h - 0.5 {
        return None;
    }
    let (u, v) = (px.x.round() as u32, px.y.round() as u32);
    let mut flags = VISIBLE;
    let label = scene.label_at(u, v);
    let photo_depth = scene.depth.get_pixel(u, v)[0];
    let cell_depth = frame.to_camera(world).z;
    // Ground is seen where the photo's depth reaches the cell (or is unknown).
    let seen = photo_depth <= 0.0 || photo_depth >= cell_depth - (0.5 + 0.03 * cell_depth);
    if seen {
        flags |= GROUND_SEEN;
    }
    if label.is_walkable() && seen {
        flags |= WALKABLE;
    }
    if label.is_drivable() && seen {
        flags |= DRIVABLE;
    }
    if label == Label::Crosswalk && seen {
        flags |= CROSSWALK;
    }
    if label == Label::Obstacle && (photo_depth - cell_depth).abs() < 0.5 + 0.03 * cell_depth {
        flags |= OBSTACLE;
    }
    Some(flags)
}

/// Pick up to `n` points, each the farthest from those already picked (deterministic).
pub fn farthest_point_sample(points: &[Vec2], n: usize) -> Vec<Vec2> {
    farthest_point_sample_from(points, &[], n)
}

/// Pick up to `n` more of `points`, each the farthest from `seeds` and those already picked
/// (the first point first when there are no seeds); none within a metre of another.
pub fn farthest_point_sample_from(points: &[Vec2], seeds: &[Vec2], n: usize) -> Vec<Vec2> {
    let mut picked: Vec<Vec2> = Vec::new();
    if points.is_empty() || n == 0 {
        return picked;
    }
    let mut dist: Vec<f32> = points
        .iter()
        .map(|p| {
            seeds
                .iter()
                .map(|s| p.distance_squared(*s))
                .fold(f32::INFINITY, f32::min)
        })
        .collect();
    if seeds.is_empty() {
        picked.push(points[0]);
        for (d, q) in dist.iter_mut().zip(points) {
            *d = q.distance_squared(points[0]);
        }
    }
    while picked.len() < n {
        let (best, &d) = dist
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .expect("non-empty");
        if d <= 1.0 {
            break;
        }
        let p = points[best];
        picked.push(p);
        for (di, q) in dist.iter_mut().zip(points) {
            *di = di.min(q.distance_squared(p));
        }
    }
    picked
}

/// A ground point (camera coordinates) to simulation coordinates (x, z) of the ground frame.
pub fn to_sim(frame: &GroundFrame, p_cam: Vec3) -> Vec2 {
    let w = frame.to_world(p_cam);
    Vec2::new(w.x, w.z)
}

/// Simulation coordinates back to a camera-coordinate ground point.
pub fn from_sim(frame: &GroundFrame, xz: Vec2) -> Vec3 {
    frame.to_camera(GroundFrame::on_ground(xz))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_and_segments() {
        let mut g = BevGrid::empty(Vec2::new(-5.0, -10.0), 1.0, UVec2::new(10, 10));
        for j in 0..10 {
            for i in 0..10 {
                g.cells[j * 10 + i] = VISIBLE | if i < 5 { WALKABLE } else { DRIVABLE };
            }
        }
        assert!(g.has(Vec2::new(-4.5, -9.5), WALKABLE));
        assert!(!g.has(Vec2::new(0.5, -9.5), WALKABLE));
        assert!(g.segment_has(Vec2::new(-4.0, -9.0), Vec2::new(-1.0, -1.0), WALKABLE));
        assert!(!g.segment_has(Vec2::new(-4.0, -9.0), Vec2::new(2.0, -1.0), WALKABLE));
        assert_eq!(g.cell_of(Vec2::new(5.5, 0.0)), None);
        assert_eq!(g.count(WALKABLE), 50);
    }

    #[test]
    fn farthest_point_sampling_spreads_points() {
        let pts: Vec<Vec2> = (0..100).map(|i| Vec2::new(i as f32, 0.0)).collect();
        let s = farthest_point_sample(&pts, 3);
        assert_eq!(
            s,
            vec![
                Vec2::new(0.0, 0.0),
                Vec2::new(99.0, 0.0),
                Vec2::new(50.0, 0.0)
            ]
        );
        // From a seed at the left end, the right end comes first.
        let more = farthest_point_sample_from(&pts, &[Vec2::ZERO], 2);
        assert_eq!(more, vec![Vec2::new(99.0, 0.0), Vec2::new(50.0, 0.0)]);
    }
}

#[cfg(test)]
mod walkway_tests {
    use super::*;

    #[test]
    fn thin_walkable_strips_go_and_pavements_stay() {
        // 0.25 m cells: a rail-like strip 0.5 m wide, a pavement 2 m wide, a diagonal 1.5 m
        // band, and a zebra crossing's walkable stripes between crosswalk cells.
        let mut g = BevGrid::empty(Vec2::ZERO, 0.25, UVec2::new(80, 80));
        for (i, c) in g.cells.iter_mut().enumerate() {
            let (x, y) = ((i % 80) as f32 * 0.25, (i / 80) as f32 * 0.25);
            let strip = (2.0..2.5).contains(&x) || (6.0..8.0).contains(&x);
            let band = (x - y - 4.0).abs() * std::f32::consts::FRAC_1_SQRT_2 < 0.75 && x > 10.0;
            let zebra = x > 16.0 && y < 5.0;
            *c = VISIBLE
                | if strip || band {
                    WALKABLE
                } else if zebra {
                    if ((y * 2.0) as i32) % 2 == 0 {
                        CROSSWALK
                    } else {
                        WALKABLE
                    }
                } else {
                    DRIVABLE
                };
        }
        g.remove_thin_walkways(MIN_WALKWAY_WIDTH);
        let walkable = |x: f32, y: f32| g.flags_at(Vec2::new(x, y)) & WALKABLE != 0;
        assert!(!walkable(2.1, 10.0), "the thin strip goes");
        assert!(
            walkable(6.1, 10.0) && walkable(7.9, 10.0),
            "the pavement stays, edges too"
        );
        assert!(walkable(14.0, 10.0), "a diagonal band 1.5 m wide stays");
        assert!(walkable(18.0, 2.7), "walkable stripes of a crossing stay");
        // A plaza dotted with bollards every metre keeps its ground between them.
        let mut p = BevGrid::empty(Vec2::ZERO, 0.25, UVec2::new(40, 40));
        for (i, c) in p.cells.iter_mut().enumerate() {
            let (x, y) = (i % 40, i / 40);
            *c = VISIBLE
                | if x % 4 == 0 && y % 4 == 0 {
                    OBSTACLE
                } else {
                    WALKABLE
                };
        }
        p.remove_thin_walkways(MIN_WALKWAY_WIDTH);
        let left = p.cells.iter().filter(|c| *c & WALKABLE != 0).count();
        assert_eq!(left, 40 * 40 - 100, "every cell but the bollards");
        assert!(
            g.flags_at(Vec2::new(2.1, 10.0)) & VISIBLE != 0,
            "other flags untouched"
        );
    }
}
