//! A square paved like a road: where a scene has road but no walkable ground (cobbles and setts
//! read as road to the label map, and a square that cars cross has no kerb), people walk on the
//! road's ground away from its lanes, as they do on such a square, instead of nobody being
//! there at all. A street whose road is all lanes gets nobody on it, as before.

use glam::Vec2;

use crate::scene::bev::{BevGrid, CROSSWALK, DRIVABLE, OBSTACLE, VISIBLE, WALKABLE};

/// Below this walkable area a scene with road has no sidewalk to speak of, square metres (the
/// test photos have 220-2700; within 25 m of the camera, 4-250).
pub const MIN_WALKABLE_AREA: f32 = 20.0;
/// People on such ground keep this far from a lane's centreline, metres: half a lane and a
/// car's clearance.
pub const LANE_CLEARANCE: f32 = 3.0;

/// The drivable ground `bev` shows, away from the lanes (`near_lane` says where a point is
/// within [`LANE_CLEARANCE`] of one), made walkable too; returns how many cells were opened.
pub fn open_plaza(bev: &mut BevGrid, near_lane: &dyn Fn(Vec2) -> bool) -> usize {
    let mut opened = 0;
    for j in 0..bev.size.y {
        for i in 0..bev.size.x {
            let k = (j * bev.size.x + i) as usize;
            let f = bev.cells[k];
            let ground = f & VISIBLE != 0 && f & DRIVABLE != 0;
            if !ground || f & (OBSTACLE | CROSSWALK | WALKABLE) != 0 {
                continue;
            }
            if !near_lane(bev.center(i, j)) {
                bev.cells[k] |= WALKABLE;
                opened += 1;
            }
        }
    }
    opened
}

#[cfg(test)]
mod tests {
    use glam::UVec2;

    use super::*;

    #[test]
    fn a_square_paved_like_road_is_walked_on_away_from_its_lanes() {
        // 40 x 40 m of road seen everywhere, a post in it, two lanes along z at x = -1.75 and
        // 1.75.
        let mut g = BevGrid::empty(Vec2::new(-20.0, -40.0), 0.25, UVec2::new(160, 160));
        for j in 0..160 {
            for i in 0..160 {
                let c = g.center(i, j);
                let post = c.distance(Vec2::new(10.0, -20.0)) < 0.5;
                g.cells[(j * 160 + i) as usize] =
                    VISIBLE | DRIVABLE | if post { OBSTACLE } else { 0 };
            }
        }
        let near_lane = |p: Vec2| (p.x.abs() - 1.75).abs() <= LANE_CLEARANCE;
        let opened = open_plaza(&mut g, &near_lane);
        assert!(opened as f32 * 0.0625 > MIN_WALKABLE_AREA);
        for x in [-4.5, -1.75, 0.0, 1.75, 4.5] {
            let p = Vec2::new(x, -20.0);
            assert!(!g.has(p, WALKABLE), "on or beside a lane: {p}");
        }
        for x in [-6.0, 6.0, -15.0, 15.0] {
            let p = Vec2::new(x, -20.0);
            assert!(g.has(p, WALKABLE), "the square beyond the lanes: {p}");
        }
        assert!(!g.has(Vec2::new(10.0, -20.0), WALKABLE), "not the post");
        // A road that is all lanes opens nothing.
        let mut street = BevGrid::empty(Vec2::new(-3.5, -40.0), 0.25, UVec2::new(28, 160));
        street.cells.fill(VISIBLE | DRIVABLE);
        assert_eq!(open_plaza(&mut street, &near_lane), 0);
    }
}
