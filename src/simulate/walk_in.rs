//! People walk into the photo and out of it: the walkable ground carried on a few metres past
//! the frame's side edges, and the origins and destinations near those edges moved out onto
//! it, where a person is wholly out of view. Without this a person appears from nothing (and
//! vanishes) a step inside the photo's edge, where the BEV grid's walkable ground ends.
//!
//! Only ground outside the frame is added: ground the photo does not show because something
//! stands in front of it (a wall, a parked car) stays as it is, or people would walk into the
//! wall and out of sight. The frame's bottom edge gains ground too, but a person standing
//! below it still shows (the head of anyone ahead of the camera is in view), so origins there
//! stay where they are.

use std::collections::VecDeque;

use glam::{Vec2, Vec3};

use crate::scene::bev::{BevGrid, OBSTACLE, VISIBLE, WALKABLE};

/// How far past the frame's edge the walkable ground is carried on, metres: enough for a
/// person to stand wholly out of view beside a sidewalk leaving the photo.
pub const WALK_OUT_OF_FRAME: f32 = 3.0;
/// Half a person's footprint and the tallest person's height (the built-in people scaled up),
/// metres: a person is out of view when this box is.
const PERSON_HALF_WIDTH: f32 = 0.35;
const PERSON_TOP: f32 = 2.15;

/// Whether any part of a person standing at `at` shows (`visible`: whether a point of the
/// rig's world, y up, shows in the photo).
pub fn person_in_view(at: Vec2, visible: &dyn Fn(Vec3) -> bool) -> bool {
    near_view(at, visible, 0.0)
}

/// Whether any part of a person standing within `margin` of `at` shows.
fn near_view(at: Vec2, visible: &dyn Fn(Vec3) -> bool, margin: f32) -> bool {
    let r = PERSON_HALF_WIDTH + margin;
    [(-r, -r), (r, -r), (-r, r), (r, r), (0.0, 0.0)]
        .iter()
        .any(|&(dx, dz)| {
            [0.0, 0.5 * PERSON_TOP, PERSON_TOP]
                .iter()
                .any(|&y| visible(Vec3::new(at.x + dx, y, at.y + dz)))
        })
}

/// `bev`'s walkable ground carried on out of the photo's frame: every cell outside the frame
/// (`visible` false for its ground point) within `distance` of walkable ground the photo shows,
/// along cells outside the frame and not `blocked` (a lane carried on out of view), becomes
/// walkable. Returns how many cells were added.
pub fn walk_out_of_frame(
    bev: &mut BevGrid,
    visible: &dyn Fn(Vec3) -> bool,
    blocked: &dyn Fn(Vec2) -> bool,
    distance: f32,
) -> usize {
    let (nx, nz) = (bev.size.x as usize, bev.size.y as usize);
    let steps = (distance / bev.cell).floor() as u16;
    let mut depth = vec![u16::MAX; bev.cells.len()];
    let mut queue = VecDeque::new();
    for (k, &f) in bev.cells.iter().enumerate() {
        if f & VISIBLE != 0 && f & WALKABLE != 0 && f & OBSTACLE == 0 {
            depth[k] = 0;
            queue.push_back(k);
        }
    }
    let mut added = 0;
    while let Some(k) = queue.pop_front() {
        if depth[k] >= steps {
            continue;
        }
        let (i, j) = (k % nx, k / nx);
        let neighbours = [
            (i > 0).then(|| k - 1),
            (i + 1 < nx).then_some(k + 1),
            (j > 0).then(|| k - nx),
            (j + 1 < nz).then_some(k + nx),
        ];
        for n in neighbours.into_iter().flatten() {
            if depth[n] != u16::MAX || bev.cells[n] & VISIBLE != 0 {
                continue;
            }
            let c = bev.center((n % nx) as u32, (n / nx) as u32);
            if visible(Vec3::new(c.x, 0.0, c.y)) || blocked(c) {
                // In the frame but not seen (hidden behind something), or a lane.
                continue;
            }
            depth[n] = depth[k] + 1;
            bev.cells[n] |= WALKABLE;
            added += 1;
            queue.push_back(n);
        }
    }
    added
}

/// `point` (an origin or destination) moved to the nearest walkable cell of `bev` within
/// `distance` where a person is wholly out of view, and stays so anywhere within `margin` of
/// it (a goal is snapped to the crowd's cells, and reached from `goal_radius` away), if it
/// shows a person now and there is one; else `point` as it is.
pub fn out_of_view(
    point: Vec2,
    bev: &BevGrid,
    visible: &dyn Fn(Vec3) -> bool,
    distance: f32,
    margin: f32,
) -> Vec2 {
    if !person_in_view(point, visible) {
        return point;
    }
    let r = (distance / bev.cell).ceil() as i64;
    let Some(c) = bev.cell_of(point) else {
        return point;
    };
    let mut best: Option<(f32, Vec2)> = None;
    for j in c.y as i64 - r..=c.y as i64 + r {
        for i in c.x as i64 - r..=c.x as i64 + r {
            if i < 0 || j < 0 || i >= bev.size.x as i64 || j >= bev.size.y as i64 {
                continue;
            }
            let q = bev.center(i as u32, j as u32);
            let d = q.distance(point);
            if d <= distance
                && best.is_none_or(|b| d < b.0)
                && bev.has(q, WALKABLE)
                && !near_view(q, visible, margin)
            {
                best = Some((d, q));
            }
        }
    }
    best.map_or(point, |b| b.1)
}

#[cfg(test)]
mod tests {
    use glam::UVec2;

    use super::*;

    /// A camera at the origin, 1.6 m up, looking along -z with a 60-degree cone: a point shows
    /// when it is ahead and within the cone.
    fn cone(p: Vec3) -> bool {
        let d = Vec3::new(p.x, p.y - 1.6, p.z);
        -d.z > 0.5 && d.x.abs() < -d.z * 0.6 && d.y.abs() < -d.z * 0.45
    }

    /// A grid 40 m across and 40 m deep ahead of the camera, 0.25 m cells: what the cone sees
    /// of the ground is VISIBLE, walkable where `walk` says (and seen).
    fn seen(walk: impl Fn(Vec2) -> bool, hidden: impl Fn(Vec2) -> bool) -> BevGrid {
        let mut g = BevGrid::empty(Vec2::new(-20.0, -40.0), 0.25, UVec2::new(160, 160));
        for j in 0..160 {
            for i in 0..160 {
                let c = g.center(i, j);
                if cone(Vec3::new(c.x, 0.0, c.y)) && !hidden(c) {
                    g.cells[(j * 160 + i) as usize] = VISIBLE | if walk(c) { WALKABLE } else { 0 };
                }
            }
        }
        g
    }

    #[test]
    fn a_sidewalk_leaving_the_frame_is_carried_on_out_of_it_and_its_origin_moved_there() {
        // A sidewalk along the right, x 4..8: the cone's right edge cuts it from 6.7 m to
        // 13.3 m ahead.
        let mut g = seen(|c| (4.0..8.0).contains(&c.x), |_| false);
        // A lane carried on out of view beside it, at x = 1.
        let lane = |c: Vec2| (c.x - 1.0).abs() < 2.5;
        let added = walk_out_of_frame(&mut g, &cone, &lane, WALK_OUT_OF_FRAME);
        assert!(added > 0);
        // Outside the cone, beside the sidewalk's seen part: walkable now.
        let beyond = Vec2::new(6.0, -8.0);
        assert!(!cone(Vec3::new(beyond.x, 0.0, beyond.y)));
        assert!(g.has(beyond, WALKABLE), "carried on");
        // Not farther than WALK_OUT_OF_FRAME from the seen ground, nor onto the road's side.
        assert!(!g.has(Vec2::new(6.0, -1.0), WALKABLE), "too far out");
        assert!(!g.has(Vec2::new(-6.0, -8.0), WALKABLE), "not from the road");
        // Out of the frame and near enough, but on the lane; and beside it.
        assert!(
            !g.has(Vec2::new(3.375, -5.0), WALKABLE),
            "not onto the lane"
        );
        assert!(g.has(Vec2::new(4.5, -5.5), WALKABLE), "beside the lane");
        // An origin a step inside the edge, where a person shows, goes out of view; one in
        // the middle of the picture stays.
        let at_edge = Vec2::new(6.0, -11.0);
        assert!(person_in_view(at_edge, &cone));
        let moved = out_of_view(at_edge, &g, &cone, WALK_OUT_OF_FRAME, 0.5);
        for d in [Vec2::X, Vec2::Y, Vec2::NEG_X, Vec2::NEG_Y] {
            assert!(!person_in_view(moved + 0.5 * d, &cone), "{moved}");
        }
        assert!(moved.distance(at_edge) <= WALK_OUT_OF_FRAME);
        let middle = Vec2::new(6.0, -30.0);
        assert_eq!(
            out_of_view(middle, &g, &cone, WALK_OUT_OF_FRAME, 0.5),
            middle
        );
    }

    #[test]
    fn ground_hidden_behind_something_in_the_frame_stays_unwalkable() {
        // A wall's shadow zone in the middle of the view: not seen, but inside the frame.
        let hidden = |c: Vec2| (-2.0..2.0).contains(&c.x) && (-20.0..-15.0).contains(&c.y);
        let mut g = seen(|_| true, hidden);
        walk_out_of_frame(&mut g, &cone, &|_| false, WALK_OUT_OF_FRAME);
        assert!(!g.has(Vec2::new(0.0, -17.0), WALKABLE));
    }
}
