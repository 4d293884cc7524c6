//! The shadow occluder (the paper's shadow mesh): a horizontal sheet above every agent's head
//! that casts the photo's own shadows onto the agents.
//!
//! A point Q on an agent, h metres up, is in the photo's shadow when the ray from Q toward the
//! sun is blocked. That ray is the upper part of the ray from a ground point g = Q - s h / s_y
//! (s: unit vector to the sun), so where the blocker is higher than Q (trees, facades, awnings),
//! Q is shadowed exactly when g is. The sheet at height H holds, for each of its cells, whether
//! the ground point whose sun ray passes through it is shadowed in the photo: rays from shadowed
//! ground toward the sun hit the sheet in the occluder's cells. Each cell is sampled backwards
//! (cell -> ground point -> pixel), so far ground leaves no gaps between sparse pixels.
//!
//! The occluder is derived from the scene (shadow mask, labels, depth, plane, sun) when a scene
//! is loaded, like the BEV grid, so a corrected sun or shadow mask never leaves a stale mesh.
//! Cells are merged into rectangles (greedy meshing) to keep the shadow pass cheap.

use std::fmt::Write as _;

use glam::{Vec2, Vec3};

use super::geometry::{GroundFrame, world_to_pixel};
use super::{LightKind, Scene};

/// How high, how fine and how far the occluder reaches.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OccluderParams {
    /// Height of the sheet above the ground, metres: above any agent (people 1.9 m, vans 2.5 m).
    pub height: f32,
    /// Cell side, metres.
    pub cell: f32,
    /// Half width across the view (X) and farthest distance (along -Z) of the ground sampled.
    pub half_width: f32,
    pub far: f32,
    /// Below this sun elevation, degrees, shadows are too long to place: no occluder.
    pub min_elevation_deg: f32,
    /// Pieces of the sheet smaller than this, square metres, are the photo mask's specks: dropped.
    pub min_piece: f32,
}

impl Default for OccluderParams {
    fn default() -> Self {
        Self {
            height: 3.0,
            cell: 0.25,
            half_width: 40.0,
            far: 90.0,
            min_elevation_deg: 5.0,
            min_piece: 0.5,
        }
    }
}

/// An axis-aligned rectangle of the sheet, ground-frame (x, z) corners `min` and `max`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OccluderRect {
    pub min: Vec2,
    pub max: Vec2,
}

/// The occluder: rectangles of a sheet `height` metres above the ground frame's ground.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Occluder {
    pub height: f32,
    pub rects: Vec<OccluderRect>,
}

impl Occluder {
    /// Build the occluder of a scene; empty under a diffuse sky or a sun too low.
    pub fn from_scene(scene: &Scene, params: &OccluderParams) -> Self {
        let empty = Self {
            height: params.height,
            rects: Vec::new(),
        };
        if scene.meta.sun.kind != LightKind::Directional {
            return empty;
        }
        let frame = scene.frame();
        let s = frame.dir_to_world(scene.meta.sun.direction).normalize();
        if s.y < params.min_elevation_deg.to_radians().sin() {
            return empty;
        }
        // From a ground point to where its sun ray meets the sheet.
        let offset = Vec2::new(s.x, s.z) * (params.height / s.y);
        let origin = Vec2::new(-params.half_width, -params.far) + offset;
        let nx = (2.0 * params.half_width / params.cell).ceil() as usize;
        let nz = (params.far / params.cell).ceil() as usize;
        let k = scene.meta.intrinsics;
        let (w, h) = (scene.width() as f32, scene.height() as f32);
        let shadowed = |i: usize, j: usize| {
            let centre = origin + (Vec2::new(i as f32, j as f32) + 0.5) * params.cell;
            let ground = GroundFrame::on_ground(centre - offset);
            let Some(px) = world_to_pixel(&k, &frame, ground) else {
                return false;
            };
            if px.x < -0.5 || px.y < -0.5 || px.x >= w - 0.5 || px.y >= h - 0.5 {
                return false;
            }
            let (u, v) = (px.x.round() as u32, px.y.round() as u32);
            if !scene.label_at(u, v).is_ground() || scene.shadow.get_pixel(u, v)[0] < 128 {
                return false;
            }
            // The pixel must see this ground point, not something standing in front of it.
            let photo = scene.depth.get_pixel(u, v)[0];
            let z = frame.to_camera(ground).z;
            photo <= 0.0 || (photo - z).abs() < 0.5 + 0.05 * z
        };
        let mut cells: Vec<bool> = (0..nz)
            .flat_map(|j| (0..nx).map(move |i| (i, j)))
            .map(|(i, j)| shadowed(i, j))
            .collect();
        // Specks of the photo's mask would cast blobs wider than themselves (the shadow map's
        // filtering spreads a cell), darkening ground that is lit in the photo.
        let min_cells = (params.min_piece / (params.cell * params.cell)).ceil() as usize;
        let mut specks = Vec::new();
        super::parts::for_each_part(
            nx as u32,
            nz as u32,
            |k| cells[k],
            |part| {
                if part.len() < min_cells {
                    specks.extend_from_slice(part);
                }
            },
        );
        for k in specks {
            cells[k as usize] = false;
        }
        let rects = greedy_rects(&cells, nx, nz)
            .into_iter()
            .map(|(i0, j0, i1, j1)| OccluderRect {
                min: origin + Vec2::new(i0 as f32, j0 as f32) * params.cell,
                max: origin + Vec2::new(i1 as f32, j1 as f32) * params.cell,
            })
            .collect();
        Self {
            height: params.height,
            rects,
        }
    }

    pub fn is_empty(&self) -> bool {
        self.rects.is_empty()
    }

    /// Area of the sheet, square metres.
    pub fn area(&self) -> f32 {
        self.rects
            .iter()
            .map(|r| (r.max - r.min).x * (r.max - r.min).y)
            .sum()
    }

    /// Whether the sheet covers ground-frame (x, z).
    pub fn covers(&self, xz: Vec2) -> bool {
        self.rects
            .iter()
            .any(|r| xz.cmpge(r.min).all() && xz.cmplt(r.max).all())
    }

    /// Whether a ground-frame point below the sheet is in the photo's shadow for a sun in
    /// direction `to_sun` (unit, ground frame): its ray toward the sun crosses the sheet in a cell.
    pub fn shadows(&self, p: Vec3, to_sun: Vec3) -> bool {
        if to_sun.y <= 0.0 || p.y >= self.height {
            return false;
        }
        let hit = p + to_sun * ((self.height - p.y) / to_sun.y);
        self.covers(Vec2::new(hit.x, hit.z))
    }

    /// Triangle mesh in the ground frame: four corners per rectangle, two triangles facing up.
    pub fn mesh(&self) -> (Vec<Vec3>, Vec<u32>) {
        let mut positions = Vec::with_capacity(self.rects.len() * 4);
        let mut indices = Vec::with_capacity(self.rects.len() * 6);
        for r in &self.rects {
            let base = positions.len() as u32;
            let y = self.height;
            positions.extend([
                Vec3::new(r.min.x, y, r.min.y),
                Vec3::new(r.min.x, y, r.max.y),
                Vec3::new(r.max.x, y, r.max.y),
                Vec3::new(r.max.x, y, r.min.y),
            ]);
            // Counter-clockwise seen from above (+Y).
            indices.extend([base, base + 1, base + 2, base, base + 2, base + 3]);
        }
        (positions, indices)
    }

    /// Wavefront OBJ of the mesh in the ground frame (Y up, metres), for inspection in any 3D tool.
    pub fn to_obj(&self) -> String {
        let (positions, indices) = self.mesh();
        let mut out = format!(
            "# streetlife shadow occluder: {} rectangles at {} m, ground frame (Y up, metres)\n",
            self.rects.len(),
            self.height
        );
        for p in &positions {
            let _ = writeln!(out, "v {} {} {}", p.x, p.y, p.z);
        }
        for t in indices.chunks(3) {
            let _ = writeln!(out, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1);
        }
        out
    }
}

/// Merge the set cells of an `nx` x `nz` grid (row-major) into rectangles: runs along each row,
/// extended downward while the next row has the same run. Returns (i0, j0, i1, j1), exclusive ends.
pub fn greedy_rects(cells: &[bool], nx: usize, nz: usize) -> Vec<(usize, usize, usize, usize)> {
    let runs = |j: usize| {
        let row = &cells[j * nx..(j + 1) * nx];
        let mut out = Vec::new();
        let mut i = 0;
        while i < nx {
            if row[i] {
                let start = i;
                while i < nx && row[i] {
                    i += 1;
                }
                out.push((start, i));
            } else {
                i += 1;
            }
        }
        out
    };
    let mut done = Vec::new();
    // Open rectangles: (i0, i1, j0), extended while the current row repeats their run.
    let mut open: Vec<(usize, usize, usize)> = Vec::new();
    for j in 0..nz {
        let row = runs(j);
        let mut next = Vec::with_capacity(row.len());
        for &(i0, i1) in &row {
            match open.iter().position(|&(a, b, _)| (a, b) == (i0, i1)) {
                Some(p) => next.push(open.swap_remove(p)),
                None => next.push((i0, i1, j)),
            }
        }
        done.extend(open.drain(..).map(|(i0, i1, j0)| (i0, j0, i1, j)));
        open = next;
    }
    done.extend(open.into_iter().map(|(i0, i1, j0)| (i0, j0, i1, nz)));
    done
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{
        DepthMap, FORMAT_NAME, FORMAT_VERSION, GroundPlane, ImageSize, Intrinsics, Label,
        Provenance, SceneFiles, SceneMeta, Sun,
    };
    use image::{GrayImage, Luma, RgbImage};

    /// A level camera 1.6 m up over flat ground whose photo shadow is the ground inside `blocker`
    /// (ground-frame x, z rectangle), with the sun `elevation` degrees up toward `to_sun_xz`.
    fn scene(blocker: OccluderRect, to_sun_xz: Vec2, elevation: f32, kind: LightKind) -> Scene {
        let (w, h) = (640, 480);
        let k = Intrinsics::from_hfov(w, h, 70.0);
        let plane = GroundPlane::from_pose(1.6, 10f32.to_radians(), 0.0);
        let frame = GroundFrame::new(&plane);
        let mut labels = GrayImage::new(w, h);
        let mut depth = DepthMap::new(w, h);
        let mut shadow = GrayImage::new(w, h);
        for y in 0..h {
            for x in 0..w {
                let px = Vec2::new(x as f32, y as f32);
                if let Some(p) = plane.intersect(&k, px) {
                    labels.put_pixel(x, y, Luma([Label::Walkable.id()]));
                    depth.put_pixel(x, y, Luma([p.z]));
                    let g = frame.to_world(p);
                    let g = Vec2::new(g.x, g.z);
                    if g.cmpge(blocker.min).all() && g.cmplt(blocker.max).all() {
                        shadow.put_pixel(x, y, Luma([255]));
                    }
                }
            }
        }
        let d = to_sun_xz.normalize() * elevation.to_radians().cos();
        let to_sun = Vec3::new(d.x, elevation.to_radians().sin(), d.y);
        Scene {
            meta: SceneMeta {
                format: FORMAT_NAME.into(),
                version: FORMAT_VERSION,
                image: ImageSize {
                    width: w,
                    height: h,
                },
                intrinsics: k,
                ground_plane: plane,
                sun: Sun {
                    colour: crate::scene::LightColour::default(),
                    direction: frame.rotation.transpose() * to_sun,
                    intensity: 1.0,
                    ambient: 0.4,
                    kind,
                    shadow_ratio: 0.4,
                    confidence: 1.0,
                },
                lanes: vec![],
                crosswalks: vec![],
                od_pool: vec![],
                street: Default::default(),
                traffic_on_road: false,
                removed: vec![],
                files: SceneFiles::default(),
                provenance: Provenance::default(),
            },
            clean_plate: RgbImage::new(w, h),
            labels,
            depth,
            shadow,
        }
    }

    fn rect(min: (f32, f32), max: (f32, f32)) -> OccluderRect {
        OccluderRect {
            min: Vec2::new(min.0, min.1),
            max: Vec2::new(max.0, max.1),
        }
    }

    #[test]
    fn agent_points_are_shadowed_exactly_where_their_ground_is() {
        // A shadow 6 x 8 m, 10-18 m ahead; sun from the front-left, 35 degrees up.
        let shade = rect((-2.0, -18.0), (4.0, -10.0));
        let to_sun_xz = Vec2::new(-0.6, -0.8);
        let s = scene(shade, to_sun_xz, 35.0, LightKind::Directional);
        let occ = Occluder::from_scene(&s, &OccluderParams::default());
        let to_sun = s.frame().dir_to_world(s.meta.sun.direction).normalize();
        assert!(!occ.is_empty());
        // The sheet is the shadow's area (cells along its border may go either way).
        assert!((occ.area() - 48.0).abs() < 6.0, "area {}", occ.area());
        let (mut agree, mut total) = (0, 0);
        for a in 0..40 {
            for b in 0..40 {
                for hgt in [0.1, 0.9, 1.8] {
                    let q = Vec3::new(-6.0 + 0.35 * a as f32, hgt, -22.0 + 0.4 * b as f32);
                    // The ground point on the same sun ray.
                    let g = q - to_sun * (hgt / to_sun.y);
                    let g = Vec2::new(g.x, g.z);
                    let margin = 0.4;
                    let inside =
                        g.cmpge(shade.min + margin).all() && g.cmplt(shade.max - margin).all();
                    let outside =
                        !(g.cmpge(shade.min - margin).all() && g.cmplt(shade.max + margin).all());
                    if !(inside || outside) {
                        continue;
                    }
                    total += 1;
                    if occ.shadows(q, to_sun) == inside {
                        agree += 1;
                    }
                }
            }
        }
        assert!(total > 3000);
        assert_eq!(agree, total, "{agree} of {total} agent points agree");
    }

    #[test]
    fn sheet_lies_toward_the_sun_from_the_shadow() {
        let shade = rect((-1.0, -12.0), (1.0, -10.0));
        let s = scene(shade, Vec2::new(1.0, 0.0), 45.0, LightKind::Directional);
        let occ = Occluder::from_scene(&s, &OccluderParams::default());
        // Sun due right at 45 degrees, sheet 3 m up: shifted 3 m to the right.
        assert!(occ.covers(Vec2::new(3.0, -11.0)));
        assert!(!occ.covers(Vec2::new(0.0, -11.0)));
        let (positions, indices) = occ.mesh();
        assert!(positions.iter().all(|p| p.y == 3.0));
        assert_eq!(indices.len(), occ.rects.len() * 6);
        let obj = occ.to_obj();
        assert_eq!(
            obj.lines().filter(|l| l.starts_with("v ")).count(),
            positions.len()
        );
    }

    #[test]
    fn no_occluder_under_diffuse_sky_or_low_sun() {
        let shade = rect((-2.0, -18.0), (4.0, -10.0));
        let diffuse = scene(shade, Vec2::new(0.0, -1.0), 40.0, LightKind::Diffuse);
        assert!(Occluder::from_scene(&diffuse, &OccluderParams::default()).is_empty());
        let low = scene(shade, Vec2::new(0.0, -1.0), 3.0, LightKind::Directional);
        assert!(Occluder::from_scene(&low, &OccluderParams::default()).is_empty());
        let none = scene(
            rect((0.0, 0.0), (0.0, 0.0)),
            Vec2::X,
            40.0,
            LightKind::Directional,
        );
        assert!(Occluder::from_scene(&none, &OccluderParams::default()).is_empty());
    }

    #[test]
    fn greedy_rects_cover_exactly_the_set_cells() {
        // An L shape and an isolated cell on a 6 x 5 grid.
        let art = ["##....", "##....", "####..", "......", ".....#"];
        let cells: Vec<bool> = art
            .iter()
            .flat_map(|r| r.chars().map(|c| c == '#'))
            .collect();
        let rects = greedy_rects(&cells, 6, 5);
        let mut covered = vec![0; cells.len()];
        for &(i0, j0, i1, j1) in &rects {
            for j in j0..j1 {
                for i in i0..i1 {
                    covered[j * 6 + i] += 1;
                }
            }
        }
        let want: Vec<i32> = cells.iter().map(|&c| c as i32).collect();
        assert_eq!(covered, want, "each set cell exactly once, no other cell");
        assert_eq!(rects.len(), 3, "{rects:?}");
    }
}
