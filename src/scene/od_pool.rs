//! The origin/destination pool (the paper's OD points): where people come from and go to.
//!
//! People walk into the picture, across it and out, so most points lie where the walkable
//! ground leaves the view (the image's sides and bottom, its far end, the distance limit), a
//! few cells inside it so that they start in the picture; the rest spread over the ground
//! itself (a door, a bench, the middle of a plaza). Each connected piece of walkable ground
//! gets points in proportion to its area, at least two where it is large enough to walk on, so
//! that every sidewalk has trips of its own.

use glam::Vec2;

use super::bev::{BevGrid, OBSTACLE, VISIBLE, WALKABLE, farthest_point_sample_from};
use super::limits::{MAX_OD_DISTANCE, MAX_REACH};

/// Pieces of walkable ground smaller than this get no points, square metres.
pub const MIN_PIECE_AREA: f32 = 4.0;
/// Of a piece's points, this share goes to where the ground leaves the view.
const BORDER_SHARE: f32 = 0.7;

/// A scene's pool: a dozen points within [`MAX_OD_DISTANCE`], or out to [`MAX_REACH`] where
/// the near ground has fewer than two (KITTI's frames beside a tram's track bed: the only
/// footpath runs along a wall 40-50 m off).
pub fn scene_od_pool(bev: &BevGrid) -> Vec<Vec2> {
    let near = od_pool(bev, 12, MAX_OD_DISTANCE);
    if near.len() >= 2 {
        return near;
    }
    od_pool(bev, 12, MAX_REACH)
}

/// Up to about `max_points` origins and destinations on `bev`'s walkable ground within
/// `max_distance` of the camera (ground frame (x, z)); at least two on every piece of ground
/// of [`MIN_PIECE_AREA`] or more.
pub fn od_pool(bev: &BevGrid, max_points: usize, max_distance: f32) -> Vec<Vec2> {
    let (nx, nz) = (bev.size.x as i32, bev.size.y as i32);
    let flag = |i: i32, j: i32| {
        if i < 0 || j < 0 || i >= nx || j >= nz {
            0
        } else {
            bev.cells[(j * nx + i) as usize]
        }
    };
    let centre = |i: i32, j: i32| bev.origin + (Vec2::new(i as f32, j as f32) + 0.5) * bev.cell;
    let open = |i: i32, j: i32| {
        let f = flag(i, j);
        f & WALKABLE != 0 && f & OBSTACLE == 0 && centre(i, j).length() <= max_distance
    };
    // Connected pieces of open ground (4-neighbours).
    let mut piece = vec![u32::MAX; (nx * nz) as usize];
    let mut pieces: Vec<Vec<(i32, i32)>> = Vec::new();
    for j in 0..nz {
        for i in 0..nx {
            if !open(i, j) || piece[(j * nx + i) as usize] != u32::MAX {
                continue;
            }
            let id = pieces.len() as u32;
            let mut cells = Vec::new();
            let mut stack = vec![(i, j)];
            piece[(j * nx + i) as usize] = id;
            while let Some((a, b)) = stack.pop() {
                cells.push((a, b));
                for (da, db) in [(-1, 0), (1, 0), (0, -1), (0, 1)] {
                    let (c, d) = (a + da, b + db);
                    if open(c, d) && piece[(d * nx + c) as usize] == u32::MAX {
                        piece[(d * nx + c) as usize] = id;
                        stack.push((c, d));
                    }
                }
            }
            pieces.push(cells);
        }
    }
    let cell_area = bev.cell * bev.cell;
    let big: Vec<&Vec<(i32, i32)>> = pieces
        .iter()
        .filter(|p| p.len() as f32 * cell_area >= MIN_PIECE_AREA)
        .collect();
    let total: usize = big.iter().map(|p| p.len()).sum();
    let mut out = Vec::new();
    for cells in big {
        let n = ((max_points as f32 * cells.len() as f32 / total as f32).round() as usize).max(2);
        // Three cells in from where the view (or the distance limit) ends, with open ground
        // between: people start and end inside the picture.
        let leaves_view = |i: i32, j: i32| {
            [(-1, 0), (1, 0), (0, -1), (0, 1)].iter().any(|&(di, dj)| {
                let (a, b) = (i + 3 * di, j + 3 * dj);
                open(i + di, j + dj)
                    && open(i + 2 * di, j + 2 * dj)
                    && !open(a, b)
                    && (flag(a, b) & VISIBLE == 0 || centre(a, b).length() > max_distance)
            })
        };
        let border: Vec<Vec2> = cells
            .iter()
            .filter(|&&(i, j)| leaves_view(i, j))
            .map(|&(i, j)| centre(i, j))
            .collect();
        let inside: Vec<Vec2> = cells.iter().map(|&(i, j)| centre(i, j)).collect();
        let at_border = ((n as f32 * BORDER_SHARE).ceil() as usize).min(border.len());
        let mut picked = farthest_point_sample_from(&border, &[], at_border);
        let rest = farthest_point_sample_from(&inside, &picked, n - picked.len());
        picked.extend(rest);
        out.extend(picked);
    }
    out
}

#[cfg(test)]
mod tests {
    use glam::UVec2;

    use super::*;

    /// A grid 40 m across (x -20..20) and 40 m deep (z -40..0), 0.25 m cells, seen everywhere,
    /// walkable where `walk` says.
    fn grid(walk: impl Fn(Vec2) -> bool) -> BevGrid {
        let mut g = BevGrid::empty(Vec2::new(-20.0, -40.0), 0.25, UVec2::new(160, 160));
        for j in 0..160 {
            for i in 0..160 {
                let c = g.center(i, j);
                g.cells[(j * 160 + i) as usize] = VISIBLE | if walk(c) { WALKABLE } else { 0 };
            }
        }
        g
    }

    #[test]
    fn a_shallow_sidewalk_gets_points_at_both_sides_and_inside() {
        // 5 m of sidewalk in front of a wall, across the whole view: the old pool put two
        // points 1.7 m apart on it.
        let g = grid(|c| c.y > -5.0);
        let pts = od_pool(&g, 12, 35.0);
        assert!(pts.len() >= 8, "{pts:?}");
        let xs: Vec<f32> = pts.iter().map(|p| p.x).collect();
        let (lo, hi) = xs
            .iter()
            .fold((f32::MAX, f32::MIN), |a, &x| (a.0.min(x), a.1.max(x)));
        assert!(
            lo < -18.0 && hi > 18.0,
            "both ends of the sidewalk: {lo} {hi}"
        );
        assert!(pts.iter().all(|p| p.y > -5.0 && p.y < 0.0));
    }

    #[test]
    fn every_piece_of_ground_gets_two_points_and_specks_none() {
        // Two sidewalks either side of a road, and a 1 m2 speck.
        let g = grid(|c| {
            c.x.abs() > 6.0 && c.y > -30.0 || (c.x.abs() < 0.5 && (c.y + 35.0).abs() < 0.5)
        });
        let pts = od_pool(&g, 12, 35.0);
        let left = pts.iter().filter(|p| p.x < -6.0).count();
        let right = pts.iter().filter(|p| p.x > 6.0).count();
        assert!(left >= 2 && right >= 2, "{pts:?}");
        assert_eq!(
            left + right,
            pts.len(),
            "nothing on the road or the speck: {pts:?}"
        );
    }

    #[test]
    fn points_stay_within_reach() {
        let g = grid(|_| true);
        for p in od_pool(&g, 12, 20.0) {
            assert!(p.length() <= 20.0, "{p}");
        }
    }

    #[test]
    fn a_scene_with_only_far_ground_gets_its_points_there() {
        // A 40 m deep grid, the only sidewalk 37-40 m off (beyond the near limit).
        let far = grid(|c| c.y < -37.0 && c.x.abs() < 2.0);
        let pts = scene_od_pool(&far);
        assert!(pts.len() >= 2, "{pts:?}");
        assert!(pts.iter().all(|p| p.y < -37.0 && p.length() <= MAX_REACH));
        // With near ground too, only the near points.
        let both = grid(|c| (c.y < -37.0 || c.y > -10.0) && c.x.abs() < 2.0);
        assert!(
            scene_od_pool(&both)
                .iter()
                .all(|p| p.length() <= MAX_OD_DISTANCE)
        );
    }
}
