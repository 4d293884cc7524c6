//! Ground paved like a road that people walk on: cobbles and setts read as road to the label
//! map, and a square or lane that cars cross has no kerb.
//!
//! - A panorama whose camera stands on such a square ([`square_share`]): pedestrians only, on
//!   all of it, between goals across it ([`square_pool`]).
//! - A shared street (`scene::street`: no painted lines, no sidewalk): all of its paving is
//!   walked, with goals off its lanes ([`open_shared_street`]); its cars go at walking pace.
//!
//! A road with painted lines and no sidewalk gets nobody on it.

use glam::Vec2;

use crate::scene::bev::{BevGrid, CROSSWALK, DRIVABLE, OBSTACLE, VISIBLE, WALKABLE};

/// People walking out of a photo's frame keep this far from a lane's centreline, metres: half a
/// lane and a car's clearance.
pub const LANE_CLEARANCE: f32 = 3.0;

/// The disc about the camera that [`square_share`] looks at, metres: wider than any street
/// the camera could stand in (a four-lane road with parking is 15-20 m from kerb to kerb).
pub const SQUARE_RADIUS: f32 = 20.0;
/// The least share of that disc whose ground the scene shows: only a panorama sees all round
/// (a photo's view is a wedge of it, and a photo down a wide road sees mostly road).
pub const SQUARE_SEEN: f32 = 0.75;
/// The least share of the seen ground there that is road, for the camera to stand on a square:
/// a street's cross-section leaves sidewalks within the disc on two sides, and even a large
/// junction of two 15 m roads leaves its four corners (about a quarter of the disc).
pub const SQUARE_DRIVABLE: f32 = 0.85;

/// The share of the ground seen within [`SQUARE_RADIUS`] of the camera (at the origin) that
/// is road, where the scene shows at least [`SQUARE_SEEN`] of that disc's ground; else `None`.
/// A square paved with cobbles or setts reads as road to the label map all round (Dresden's
/// Theaterplatz: lanes were laid across it and its people kept to the patches at its edges,
/// 10-35 m away, most over 25); a street never does, so over [`SQUARE_DRIVABLE`] the scene
/// is a square.
pub fn square_share(bev: &BevGrid) -> Option<f32> {
    let (mut disc, mut seen, mut road) = (0usize, 0usize, 0usize);
    for j in 0..bev.size.y {
        for i in 0..bev.size.x {
            if bev.center(i, j).length() > SQUARE_RADIUS {
                continue;
            }
            disc += 1;
            let f = bev.cells[(j * bev.size.x + i) as usize];
            if f & VISIBLE == 0 || f & (WALKABLE | DRIVABLE | CROSSWALK) == 0 {
                continue;
            }
            seen += 1;
            road += usize::from(f & (DRIVABLE | CROSSWALK) != 0);
        }
    }
    (disc > 0 && seen as f32 >= SQUARE_SEEN * disc as f32).then(|| road as f32 / seen as f32)
}

/// People keep this far from the camera on a square, metres: its tripod, or whoever holds it.
pub const CAMERA_FOOT: f32 = 1.0;
/// No origin or destination nearer the camera than this, metres (someone waiting there would
/// fill half the view).
pub const NEAREST_GOAL: f32 = 5.0;

/// The origins and destinations of a square's crowd (`n` of them, once its road is walkable):
/// across its ground between [`NEAREST_GOAL`] and [`SQUARE_RADIUS`] from the camera (out to
/// the usual 35 m most of the crowd walked 20-35 m away, a dozen pixels tall in a 1024-wide
/// panorama); the camera's foot becomes an obstacle that people walk round.
pub fn square_pool(bev: &mut BevGrid, n: usize) -> Vec<Vec2> {
    let mut away = bev.clone();
    for j in 0..bev.size.y {
        for i in 0..bev.size.x {
            let (k, r) = ((j * bev.size.x + i) as usize, bev.center(i, j).length());
            if r <= CAMERA_FOOT {
                bev.cells[k] |= OBSTACLE;
            }
            if r < NEAREST_GOAL {
                away.cells[k] &= !WALKABLE;
            }
        }
    }
    crate::scene::od_pool::od_pool(&away, n, SQUARE_RADIUS)
}

/// A shared street's paving (see [`crate::scene::street`]): all of `bev`'s drivable ground
/// made walkable too, and `pool` replaced by origins and destinations away from the lanes
/// (`near_lane`: within the street's clearance of one), where people may stop without
/// standing in a car's way; where the paving has too little room off the lanes, the scene's
/// own are kept, and without those the paving's own (people then walk in the lanes, whose
/// cars give way to them).
/// Returns how many cells were opened.
pub fn open_shared_street(
    bev: &mut BevGrid,
    near_lane: &dyn Fn(Vec2) -> bool,
    pool: &mut Vec<Vec2>,
) -> usize {
    let mut opened = 0;
    let mut away = bev.clone();
    for j in 0..bev.size.y {
        for i in 0..bev.size.x {
            let k = (j * bev.size.x + i) as usize;
            let f = bev.cells[k];
            if f & VISIBLE != 0 && f & DRIVABLE != 0 && f & (OBSTACLE | CROSSWALK | WALKABLE) == 0 {
                bev.cells[k] |= WALKABLE;
                opened += 1;
            }
            let near = near_lane(bev.center(i, j));
            away.cells[k] = if near {
                bev.cells[k] & !WALKABLE
            } else {
                bev.cells[k]
            };
        }
    }
    let off_lanes = crate::scene::od_pool::scene_od_pool(&away);
    if off_lanes.len() >= 2 {
        *pool = off_lanes;
    } else if pool.len() < 2 {
        // A strip of paving no wider than the car's clearance (a sidewalk the model calls
        // road, a bus at its kerb): people walk the paving itself, and the cars give way.
        let anywhere = crate::scene::od_pool::scene_od_pool(bev);
        if anywhere.len() >= 2 {
            *pool = anywhere;
        }
    }
    opened
}

#[cfg(test)]
mod tests {
    use glam::UVec2;

    use super::*;

    /// 60 x 60 m about the camera, seen where `seen` says, each cell's ground as `flags` says.
    fn grid(seen: impl Fn(Vec2) -> bool, flags: impl Fn(Vec2) -> u8) -> BevGrid {
        let mut g = BevGrid::empty(Vec2::new(-30.0, -30.0), 0.5, UVec2::new(120, 120));
        for j in 0..120 {
            for i in 0..120 {
                let c = g.center(i, j);
                if seen(c) {
                    g.cells[(j * 120 + i) as usize] = VISIBLE | flags(c);
                }
            }
        }
        g
    }

    #[test]
    fn only_a_camera_seeing_road_all_round_stands_on_a_square() {
        let all_round = |_: Vec2| true;
        let road = |_: Vec2| DRIVABLE;
        // Cobbles all round, a few sidewalk patches at 15 m: a square.
        let patches = |c: Vec2| {
            if (c - Vec2::new(15.0, 3.0)).length() < 2.5 {
                WALKABLE
            } else {
                DRIVABLE
            }
        };
        let share = square_share(&grid(all_round, patches)).unwrap();
        assert!((SQUARE_DRIVABLE..1.0).contains(&share), "{share}");
        assert_eq!(square_share(&grid(all_round, road)), Some(1.0));
        // A panorama in the middle of a 20 m road (kerbs at x = -10 and 10): a street.
        let street = |c: Vec2| if c.x.abs() < 10.0 { DRIVABLE } else { WALKABLE };
        let share = square_share(&grid(all_round, street)).unwrap();
        assert!(share < SQUARE_DRIVABLE, "{share}");
        // The middle of a junction of two 16 m roads: its four corners are sidewalk.
        let junction = |c: Vec2| {
            if c.x.abs() < 8.0 || c.y.abs() < 8.0 {
                DRIVABLE
            } else {
                WALKABLE
            }
        };
        let share = square_share(&grid(all_round, junction)).unwrap();
        assert!(share < SQUARE_DRIVABLE, "{share}");
        // A photo sees a wedge ahead (60 degrees): however much of it is road, no verdict.
        let wedge = |c: Vec2| c.y < 0.0 && c.x.abs() < -c.y * 0.58;
        assert_eq!(square_share(&grid(wedge, road)), None);
    }

    #[test]
    fn a_shared_streets_paving_is_walked_and_its_goals_are_off_the_lanes() {
        // 40 x 40 m of paving seen everywhere, a post in it, two lanes along z at x = -1.75
        // and 1.75.
        let mut g = BevGrid::empty(Vec2::new(-20.0, -40.0), 0.25, UVec2::new(160, 160));
        for j in 0..160 {
            for i in 0..160 {
                let c = g.center(i, j);
                let post = c.distance(Vec2::new(10.0, -20.0)) < 0.5;
                g.cells[(j * 160 + i) as usize] =
                    VISIBLE | DRIVABLE | if post { OBSTACLE } else { 0 };
            }
        }
        let near_lane = |p: Vec2| (p.x.abs() - 1.75).abs() <= 1.5;
        let mut pool = Vec::new();
        let opened = open_shared_street(&mut g, &near_lane, &mut pool);
        assert!(opened as f32 * 0.0625 > 1500.0, "{opened} cells");
        for x in [-15.0, -1.75, 0.0, 1.75, 15.0] {
            let p = Vec2::new(x, -20.0);
            assert!(g.has(p, WALKABLE), "all of the paving, lanes too: {p}");
        }
        assert!(!g.has(Vec2::new(10.0, -20.0), WALKABLE), "not the post");
        assert!(pool.len() >= 2, "{pool:?}");
        assert!(
            pool.iter().all(|&p| !near_lane(p)),
            "a goal in a lane: {pool:?}"
        );
    }

    #[test]
    fn a_strip_of_paving_all_in_the_cars_clearance_is_walked_between_its_own_goals() {
        // 6 m of paving ahead of the camera, 8 m across, a lane along x at z = -5: every
        // cell is within the lane's clearance, and the scene had no goals of its own.
        let mut g = BevGrid::empty(Vec2::new(-20.0, -40.0), 0.25, UVec2::new(160, 160));
        for j in 0..160 {
            for i in 0..160 {
                let c = g.center(i, j);
                if c.x.abs() < 4.0 && (-7.0..-1.0).contains(&c.y) {
                    g.cells[(j * 160 + i) as usize] = VISIBLE | DRIVABLE;
                }
            }
        }
        let near_lane = |p: Vec2| (p.y + 5.0).abs() <= 4.0;
        let mut pool = Vec::new();
        open_shared_street(&mut g, &near_lane, &mut pool);
        assert!(pool.len() >= 2, "{pool:?}");
        assert!(
            pool.iter().all(|&p| g.has(p, WALKABLE)),
            "a goal off the paving: {pool:?}"
        );
    }
}
