//! Where the agents can change the backdrop: a coarse grid of screen tiles that the agents'
//! shadows and contact shadows may reach. The backdrop is drawn in two parts that tile the
//! screen: the tiles no agent reaches get the clean plate as it is (no shadow-map lookups, no
//! contact loop: the photo's pixels need no per-frame work where no agent can darken them), the
//! others the whole shader (`shaders/backdrop.wgsl`).
//!
//! Each agent's region is conservative: its box, the ground its contact shadow reaches, and the
//! box swept along the sun's rays down to [`FLOOR`] below the ground, which holds every
//! surface its shadow can fall on (a wall in the way meets the ray before the ground does). The
//! region's corners are clipped to the camera's near plane, projected, and the tiles their
//! convex hull touches are marked.

use bevy::asset::RenderAssetUsages;
use bevy::mesh::PrimitiveTopology;
use bevy::prelude::*;

use super::backdrop::Backdrop;
use super::plugin::{PhotoCamera, ViewIndex};
use super::projection::{NEAR, PhotoProjection};

/// The grid's size limit: at most this many tiles a side (coarse enough that marking and the
/// parts' meshes cost nothing next to a frame, fine enough to follow a person's shadow).
pub const MAX_TILES: u32 = 128;
/// Words of tile bits (32 tiles each).
pub const TILE_WORDS: usize = (MAX_TILES * MAX_TILES / 32) as usize;

/// How far below the ground plane a shadow is followed, metres (ground that dips under the
/// plane, kerbs and depth noise).
pub const FLOOR: f32 = -0.5;
/// Added round each agent's box, metres: swinging limbs and the shadow map's filter.
pub const MARGIN: f32 = 0.3;
/// Below this sine of the sun's elevation the sweep is as long as at this elevation (the
/// backdrop's shader clamps the same way).
pub const MIN_SIN_ELEVATION: f32 = 0.05;

/// A shadow caster's box in its own frame (x across, y up from the ground, z along its heading),
/// and the ground its contact shadow reaches.
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct CasterBox {
    /// Half width and half length on the ground (x, z), and height (y), metres.
    pub half: Vec3,
    /// Half width and half length of the ground its contact shadow darkens, metres.
    pub contact: Vec2,
}

/// How high above the ground the backdrop draws contact shadows, metres (`backdrop.wgsl`).
pub const CONTACT_TOP: f32 = 0.4;

/// The tiles of one output image, as the backdrop's shader reads them.
#[derive(Clone, Debug, PartialEq)]
pub struct TileMask {
    /// The output's size, pixels.
    pub size: UVec2,
    /// Tile side, output pixels.
    pub tile: u32,
    pub columns: u32,
    pub rows: u32,
    pub bits: [u32; TILE_WORDS],
}

impl TileMask {
    /// An empty mask for an output of `size` pixels: square tiles, no more than
    /// [`MAX_TILES`] a side, at least 8 pixels.
    pub fn new(size: UVec2) -> Self {
        let side = size.x.max(size.y).max(1);
        let tile = side.div_ceil(MAX_TILES).max(8);
        Self {
            size,
            tile,
            columns: size.x.div_ceil(tile).max(1),
            rows: size.y.div_ceil(tile).max(1),
            bits: [0; TILE_WORDS],
        }
    }

    pub fn get(&self, col: u32, row: u32) -> bool {
        let i = (row * self.columns + col) as usize;
        self.bits[i / 32] & (1 << (i % 32)) != 0
    }

    fn set(&mut self, col: u32, row: u32) {
        let i = (row * self.columns + col) as usize;
        self.bits[i / 32] |= 1 << (i % 32);
    }

    /// Whether the tile holding output pixel `px` is marked.
    pub fn at_pixel(&self, px: Vec2) -> bool {
        let c = (px.x / self.tile as f32).floor();
        let r = (px.y / self.tile as f32).floor();
        c >= 0.0
            && r >= 0.0
            && (c as u32) < self.columns
            && (r as u32) < self.rows
            && self.get(c as u32, r as u32)
    }

    /// Share of the tiles marked (0..1).
    pub fn coverage(&self) -> f32 {
        let n: u32 = self.bits.iter().map(|w| w.count_ones()).sum();
        n as f32 / (self.columns * self.rows) as f32
    }

    /// The tiles whose mark is `marked` as triangles in clip coordinates: two per run of such
    /// tiles in a row (the backdrop's and the edge pass's vertex shaders pass them through).
    pub fn tile_quads(&self, marked: bool) -> Vec<[f32; 2]> {
        let size = self.size.as_vec2().max(Vec2::ONE);
        let clip = |x: u32, y: u32| {
            [
                (x.min(self.size.x) as f32 / size.x) * 2.0 - 1.0,
                1.0 - (y.min(self.size.y) as f32 / size.y) * 2.0,
            ]
        };
        let mut out = Vec::new();
        for r in 0..self.rows {
            let mut c = 0;
            while c < self.columns {
                if self.get(c, r) != marked {
                    c += 1;
                    continue;
                }
                let start = c;
                while c < self.columns && self.get(c, r) == marked {
                    c += 1;
                }
                let (x0, x1) = (start * self.tile, c * self.tile);
                let (y0, y1) = (r * self.tile, (r + 1) * self.tile);
                let (a, b, cc, d) = (clip(x0, y0), clip(x1, y0), clip(x1, y1), clip(x0, y1));
                out.extend([a, b, cc, a, cc, d]);
            }
        }
        out
    }

    /// The mask a tile wider all round.
    pub fn dilated(&self) -> TileMask {
        let mut out = self.clone();
        for r in 0..self.rows {
            for c in 0..self.columns {
                if self.get(c, r) {
                    for rr in r.saturating_sub(1)..(r + 2).min(self.rows) {
                        for cc in c.saturating_sub(1)..(c + 2).min(self.columns) {
                            out.set(cc, rr);
                        }
                    }
                }
            }
        }
        out
    }

    /// The tiles marked in either mask (of the same output).
    pub fn union(&self, other: &TileMask) -> TileMask {
        debug_assert_eq!((self.columns, self.rows), (other.columns, other.rows));
        let mut out = self.clone();
        for (a, b) in out.bits.iter_mut().zip(&other.bits) {
            *a |= b;
        }
        out
    }

    /// Mark every tile.
    pub fn mark_all(&mut self) {
        for r in 0..self.rows {
            for c in 0..self.columns {
                self.set(c, r);
            }
        }
    }

    /// Mark the tiles a convex polygon (output pixels) touches: row by row, the polygon's extent
    /// over the row's band (the regions are conservative already: no tile more is needed).
    pub fn mark_polygon(&mut self, hull: &[Vec2]) {
        let Some(first) = hull.first() else {
            return;
        };
        let t = self.tile as f32;
        let n = hull.len();
        for r in 0..self.rows {
            let (y0, y1) = (r as f32 * t, (r as f32 + 1.0) * t);
            let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
            let mut take = |x: f32| {
                lo = lo.min(x);
                hi = hi.max(x);
            };
            for i in 0..n {
                let (a, b) = (hull[i], hull[(i + 1) % n]);
                if (y0..=y1).contains(&a.y) {
                    take(a.x);
                }
                for y in [y0, y1] {
                    if (a.y - y) * (b.y - y) < 0.0 {
                        take(a.x + (b.x - a.x) * (y - a.y) / (b.y - a.y));
                    }
                }
            }
            if n == 1 && (y0..=y1).contains(&first.y) {
                take(first.x);
            }
            if lo > hi {
                continue;
            }
            let c0 = (lo / t).floor().max(0.0);
            let c1 = (hi / t).floor().min(self.columns as f32 - 1.0);
            if c1 < c0 {
                continue;
            }
            for c in c0 as u32..=c1 as u32 {
                self.set(c, r);
            }
        }
    }
}

/// The corners of the region where a caster at `pose` with box `half` can change the
/// backdrop: its box from [`FLOOR`] up, and with `to_sun` (the unit direction to a
/// sun that casts sharp shadows) the box swept down the sun's rays to [`FLOOR`].
pub fn region_corners(pose: &Transform, half: Vec3, to_sun: Option<Vec3>) -> Vec<Vec3> {
    let mut corners = Vec::with_capacity(16);
    for &x in &[-half.x, half.x] {
        for &z in &[-half.z, half.z] {
            for &y in &[FLOOR, half.y] {
                let mut p = pose.transform_point(Vec3::new(x, 0.0, z));
                p.y = y;
                corners.push(p);
            }
        }
    }
    if let Some(s) = to_sun {
        let sin_el = s.y.max(MIN_SIN_ELEVATION);
        let horizontal = Vec3::new(s.x, 0.0, s.z);
        let swept: Vec<Vec3> = corners
            .iter()
            .map(|&p| p - horizontal * ((p.y - FLOOR) / sin_el) + Vec3::Y * (FLOOR - p.y))
            .collect();
        corners.extend(swept);
    }
    corners
}

/// Mark the tiles that the region with these corners covers in a camera's output: `view_from_world`
/// and `clip_from_view` its matrices, `size` its output in pixels, `near` its near plane. Points
/// behind the near plane are replaced by where the region's edges cross it.
pub fn mark_region(
    mask: &mut TileMask,
    corners: &[Vec3],
    view_from_world: &Mat4,
    clip_from_view: &Mat4,
    size: Vec2,
    near: f32,
) {
    let view: Vec<Vec3> = corners
        .iter()
        .map(|&p| view_from_world.transform_point3(p))
        .collect();
    let in_front = |v: &Vec3| v.z <= -near;
    let mut points: Vec<Vec3> = view.iter().copied().filter(in_front).collect();
    // The region is convex: its part in front of the plane is the hull of the corners in front
    // and the crossings of the edges between them (every pair, which holds every edge).
    for (i, a) in view.iter().enumerate() {
        for b in &view[i + 1..] {
            if in_front(a) != in_front(b) {
                let t = (-near - a.z) / (b.z - a.z);
                points.push(a.lerp(*b, t));
            }
        }
    }
    let projected: Vec<Vec2> = points
        .into_iter()
        .map(|v| {
            let clip = *clip_from_view * v.extend(1.0);
            let ndc = clip.truncate().truncate() / clip.w.max(1e-6);
            Vec2::new((ndc.x + 1.0) * 0.5 * size.x, (1.0 - ndc.y) * 0.5 * size.y)
        })
        .collect();
    mask.mark_polygon(&convex_hull(projected));
}

/// The convex hull of `points`, counter-clockwise in a y-down image (Andrew's monotone chain).
pub fn convex_hull(mut points: Vec<Vec2>) -> Vec<Vec2> {
    points.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    points.dedup();
    if points.len() < 3 {
        return points;
    }
    let cross = |o: Vec2, a: Vec2, b: Vec2| (a - o).perp_dot(b - o);
    // The lower chain left to right, then the upper one right to left.
    let mut hull: Vec<Vec2> = Vec::with_capacity(2 * points.len());
    let chain = |hull: &mut Vec<Vec2>, p: Vec2, start: usize| {
        while hull.len() >= start + 2 && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0
        {
            hull.pop();
        }
        hull.push(p);
    };
    for &p in &points {
        chain(&mut hull, p, 0);
    }
    hull.pop();
    let start = hull.len();
    for &p in points.iter().rev() {
        chain(&mut hull, p, start);
    }
    hull.pop();
    hull
}

/// The screen-space mesh of the tiles whose mark is `marked` ([`TileMask::tile_quads`]); with no
/// such tile, one triangle of no area.
pub fn tile_mesh(mask: &TileMask, marked: bool) -> Mesh {
    let mut positions: Vec<[f32; 3]> = mask
        .tile_quads(marked)
        .into_iter()
        .map(|[x, y]| [x, y, 0.0])
        .collect();
    if positions.is_empty() {
        positions = vec![[0.0; 3]; 3];
    }
    Mesh::new(
        PrimitiveTopology::TriangleList,
        RenderAssetUsages::RENDER_WORLD,
    )
    .with_inserted_attribute(Mesh::ATTRIBUTE_POSITION, positions)
}

/// On each view's full backdrop part: the tiles its mesh covers now, and how near the camera
/// the photo's nearest surface is (no shadow can fall nearer: the regions are cut there, so a
/// person right behind the camera, whose shadow's volume holds the lens, does not mark the
/// whole screen).
#[derive(Component, Clone, Debug)]
pub struct AgentTiles {
    pub mask: TileMask,
    /// Metres along the view axis.
    pub nearest: f32,
}

impl AgentTiles {
    pub fn new(mask: TileMask, depth: &crate::scene::DepthMap) -> Self {
        Self {
            mask,
            nearest: nearest_surface(depth),
        }
    }
}

/// The photo's nearest surface, metres along the view axis, less a tenth (the depth map is
/// sampled at pixel centres; the backdrop pushes it back besides), and at least the near plane.
pub fn nearest_surface(depth: &crate::scene::DepthMap) -> f32 {
    let d = depth
        .as_raw()
        .iter()
        .copied()
        .filter(|&d| d > 0.0)
        .fold(f32::INFINITY, f32::min);
    if d.is_finite() {
        (0.9 * d).max(NEAR)
    } else {
        NEAR
    }
}

/// Each view's tiles from the agents' boxes and the sun, and the two backdrop parts' meshes
/// when the tiles change.
#[allow(clippy::type_complexity)]
pub fn sync_agent_tiles(
    agents: Query<(&Transform, &CasterBox)>,
    mut cameras: Query<
        (
            &Transform,
            &Projection,
            &ViewIndex,
            Option<&mut super::edge_aa::AgentEdges>,
        ),
        With<PhotoCamera>,
    >,
    sun: Query<&Transform, With<DirectionalLight>>,
    mut parts: Query<(
        &Backdrop,
        &ViewIndex,
        &Mesh3d,
        &MeshMaterial3d<super::backdrop::BackdropMaterial>,
        Option<&mut AgentTiles>,
    )>,
    materials: Res<Assets<super::backdrop::BackdropMaterial>>,
    mut meshes: ResMut<Assets<Mesh>>,
    options: Option<Res<super::plugin::RenderOptions>>,
) {
    let everywhere = options.is_some_and(|o| !o.agent_tiles);
    let to_sun = sun.iter().next().map(|t| *t.back());
    for (camera, projection, view, mut edges) in &mut cameras {
        let Some(projection) = PhotoProjection::of(projection) else {
            continue;
        };
        // Sharp shadows only where the backdrop draws them (not under a soft sky).
        let sharp = parts.iter().any(|(part, v, _, m, _)| {
            v == view
                && !part.plate_only
                && materials
                    .get(&m.0)
                    .is_some_and(|m| m.params.flags & super::backdrop::FLAG_SHADOWS != 0)
        });
        let size = projection.output_size;
        let mut mask = TileMask::new(size.as_uvec2());
        let view_from_world = camera.to_matrix().inverse();
        let clip_from_view = bevy::camera::CameraProjection::get_clip_from_view(projection);
        let Some(mut held) = parts
            .iter_mut()
            .find(|p| p.1 == view && !p.0.plate_only)
            .and_then(|p| p.4)
        else {
            continue;
        };
        if everywhere {
            mask.mark_all();
        }
        // The agents themselves (their edges are smoothed there), and where their shadows go.
        let mut bodies = TileMask::new(size.as_uvec2());
        let near = held.nearest;
        for (t, caster) in &agents {
            let mark = |mask: &mut TileMask, half: Vec3, sun: Option<Vec3>| {
                let corners = region_corners(t, half, sun);
                mark_region(
                    mask,
                    &corners,
                    &view_from_world,
                    &clip_from_view,
                    size,
                    near,
                );
            };
            mark(&mut mask, caster.half, to_sun.filter(|_| sharp));
            // The contact shadow: a low, wider box on the ground.
            let low = Vec3::new(caster.contact.x, CONTACT_TOP, caster.contact.y);
            mark(&mut mask, low, None);
            if edges.is_some() {
                mark(&mut bodies, caster.half, None);
            }
        }
        if let Some(edges) = edges.as_mut() {
            // A tile more of the full backdrop round the agents' own tiles, so that the edge
            // pass sees only agents and the full backdrop (alpha 0) by an agent's tile. Round
            // those alone: widening the shadows' tiles too cost a tenth of a frame.
            mask = mask.union(&bodies.dilated());
            if edges.agents != bodies || edges.full != mask {
                edges.agents = bodies;
                edges.full = mask.clone();
            }
        }
        if held.mask == mask {
            continue;
        }
        held.mask = mask.clone();
        debug!(view = view.0, coverage = mask.coverage(), "agents' tiles");
        for (part, v, mesh, ..) in &parts {
            if v == view
                && let Some(mut m) = meshes.get_mut(&mesh.0)
            {
                *m = tile_mesh(&mask, !part.plate_only);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::projection::{NEAR, clip_from_view};
    use crate::scene::Intrinsics;

    const SIZE: Vec2 = Vec2::new(640.0, 480.0);

    /// A level camera 1.6 m up looking along -z (Bevy's forward), 60 degrees wide.
    fn camera() -> (Mat4, Mat4, Intrinsics) {
        let k = Intrinsics {
            fx: 554.0,
            fy: 554.0,
            cx: 319.5,
            cy: 239.5,
        };
        let world_from_view = Mat4::from_translation(Vec3::new(0.0, 1.6, 0.0));
        (world_from_view.inverse(), clip_from_view(&k, SIZE, NEAR), k)
    }

    /// The output pixel of a world point for the camera above (OpenCV pixel centres).
    fn pixel(k: &Intrinsics, p: Vec3) -> Vec2 {
        let (x, y, d) = (p.x, p.y - 1.6, -p.z);
        Vec2::new(k.fx * x / d + k.cx, -k.fy * y / d + k.cy)
    }

    fn person() -> Vec3 {
        Vec3::new(0.35, 1.9, 0.35)
    }

    fn mask_for(pose: Transform, to_sun: Option<Vec3>) -> TileMask {
        mask_cut_at(pose, to_sun, NEAR)
    }

    /// The mask with the regions cut where the photo's nearest surface is.
    fn mask_cut_at(pose: Transform, to_sun: Option<Vec3>, near: f32) -> TileMask {
        let (view, clip, _) = camera();
        let mut mask = TileMask::new(SIZE.as_uvec2());
        mark_region(
            &mut mask,
            &region_corners(&pose, person(), to_sun),
            &view,
            &clip,
            SIZE,
            near,
        );
        mask
    }

    #[test]
    fn the_grid_is_at_most_128_tiles_a_side_and_covers_the_output() {
        for size in [
            UVec2::new(640, 480),
            UVec2::new(3840, 2160),
            UVec2::new(7, 5000),
        ] {
            let m = TileMask::new(size);
            assert!(
                m.columns <= MAX_TILES && m.rows <= MAX_TILES,
                "{size}: {m:?}"
            );
            assert!(m.columns * m.tile >= size.x && m.rows * m.tile >= size.y);
        }
        assert_eq!(TileMask::new(UVec2::new(1280, 720)).tile, 10);
    }

    #[test]
    fn a_person_marks_their_feet_and_head_and_little_else() {
        let pose = Transform::from_xyz(1.0, 0.0, -8.0);
        let (.., k) = camera();
        let m = mask_for(pose, None);
        for p in [Vec3::new(1.0, 0.0, -8.0), Vec3::new(1.0, 1.8, -8.0)] {
            assert!(m.at_pixel(pixel(&k, p)), "{p} unmarked");
        }
        assert!(!m.at_pixel(pixel(&k, Vec3::new(-3.0, 0.0, -8.0))));
        assert!(m.coverage() < 0.1, "{}", m.coverage());
    }

    #[test]
    fn the_shadow_down_the_sun_is_marked_and_the_side_away_from_it_is_not() {
        // Sun low in the -x sky at 20 degrees: the shadow falls towards +x, ~5 m long.
        let el = 20f32.to_radians();
        let to_sun = Vec3::new(-el.cos(), el.sin(), 0.0);
        let pose = Transform::from_xyz(0.0, 0.0, -10.0);
        let (.., k) = camera();
        let m = mask_for(pose, Some(to_sun));
        let tip = 1.9 / el.tan();
        assert!(
            m.at_pixel(pixel(&k, Vec3::new(tip, 0.0, -10.0))),
            "shadow's tip"
        );
        assert!(m.at_pixel(pixel(&k, Vec3::new(0.5 * tip, 0.0, -10.0))));
        // A wall 2 m to the shadow's side catches it as high as the ray is there.
        let wall_y = 1.9 - 2.0 * el.tan();
        assert!(m.at_pixel(pixel(&k, Vec3::new(2.0, wall_y, -10.0))));
        assert!(
            !m.at_pixel(pixel(&k, Vec3::new(-3.0, 0.0, -10.0))),
            "sunward side"
        );
        let no_sun = mask_for(pose, None);
        assert!(!no_sun.at_pixel(pixel(&k, Vec3::new(tip, 0.0, -10.0))));
    }

    #[test]
    fn a_person_behind_the_camera_marks_the_shadow_they_cast_in_front() {
        // Sun low behind the person, who stands 1 m behind the camera: the shadow reaches ~6 m
        // in front of it. The shadow's volume holds the lens, so only the cut at the photo's
        // nearest surface (here 2 m) keeps the region from filling the screen.
        let el = 15f32.to_radians();
        let to_sun = Vec3::new(0.0, el.sin(), el.cos());
        let pose = Transform::from_xyz(0.0, 0.0, 1.0);
        let (.., k) = camera();
        let tip = 1.0 - 1.9 / el.tan();
        let near_tip = pixel(&k, Vec3::new(0.0, 0.0, tip + 0.3));
        assert!(tip < -5.0 && near_tip.y < SIZE.y);
        assert_eq!(mask_for(pose, Some(to_sun)).coverage(), 1.0);
        let m = mask_cut_at(pose, Some(to_sun), 2.0);
        assert!(m.at_pixel(near_tip));
        assert!(m.coverage() < 0.5, "{}", m.coverage());
        assert!(!m.at_pixel(pixel(&k, Vec3::new(3.0, 0.0, -5.0))));
        assert!(!mask_cut_at(pose, None, 2.0).at_pixel(near_tip));
    }

    #[test]
    fn a_long_diagonal_shadow_marks_a_band_not_its_bounding_box() {
        let mut m = TileMask::new(UVec2::new(640, 480));
        m.mark_polygon(&convex_hull(vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(20.0, 0.0),
            Vec2::new(640.0, 460.0),
            Vec2::new(640.0, 480.0),
        ]));
        assert!(m.at_pixel(Vec2::new(320.0, 235.0)) && m.at_pixel(Vec2::new(5.0, 5.0)));
        assert!(!m.at_pixel(Vec2::new(600.0, 20.0)) && !m.at_pixel(Vec2::new(20.0, 460.0)));
        assert!(m.coverage() < 0.25, "{}", m.coverage());
        let hull = convex_hull(vec![
            Vec2::ZERO,
            Vec2::X,
            Vec2::ONE,
            Vec2::Y,
            Vec2::splat(0.5),
        ]);
        assert_eq!(hull.len(), 4, "{hull:?}");
    }

    #[test]
    fn a_region_wholly_off_screen_marks_nothing() {
        let m = mask_for(Transform::from_xyz(40.0, 0.0, -5.0), None);
        assert_eq!(m.coverage(), 0.0);
        let behind = mask_for(Transform::from_xyz(0.0, 0.0, 6.0), None);
        assert_eq!(behind.coverage(), 0.0);
    }

    #[test]
    fn the_union_holds_both_masks_and_dilation_one_ring_more() {
        let mut a = TileMask::new(UVec2::new(640, 480));
        let mut b = a.clone();
        a.set(3, 4);
        b.set(40, 20);
        let both = a.union(&b);
        assert!(both.get(3, 4) && both.get(40, 20));
        assert_eq!(both.bits.iter().map(|w| w.count_ones()).sum::<u32>(), 2);
        let wide = b.dilated();
        assert!(wide.get(39, 19) && wide.get(41, 21) && !wide.get(42, 20));
        assert_eq!(wide.bits.iter().map(|w| w.count_ones()).sum::<u32>(), 9);
    }
}
