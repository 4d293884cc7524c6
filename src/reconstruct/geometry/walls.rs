//! Walls as vertical planes: each facade's ground contacts fitted by a line on the ground, so
//! every pixel of the wall (also above a parked car that hides its foot) takes the depth of
//! one vertical plane instead of its column's own foot.
//!
//! Steps:
//! 1. Feet: in each column, the lowest run of wall pixels that stands on visible ground; its
//!    contact lifted onto the ground plane (ground-frame x, z).
//! 2. Walls: consecutive feet (by column) no more than 3 m apart on the ground and 48 columns
//!    apart in the image (a parked car may hide a stretch) form one wall; a wall of at least 12 feet gets a line fitted by RANSAC
//!    (within 0.2 m), refined by total least squares on the inliers.
//! 3. Depth: every wall pixel in the wall's columns takes the depth where its ray meets the
//!    vertical plane through that line, where that lies in front of the camera and within
//!    [0.5, 2] x the column's own value (a wall seen through a gap in another stays as it was).

use glam::{Vec2, Vec3};
use image::{GrayImage, Luma};
use rand::{Rng, SeedableRng};

use crate::scene::{DepthMap, GroundFrame, GroundPlane, Intrinsics, Label};

/// A wall's line on the ground (ground frame x, z): points p with n . p = d, |n| = 1.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallLine {
    pub normal: Vec2,
    pub offset: f32,
    /// The image columns it covers (inclusive).
    pub columns: (u32, u32),
    pub inliers: usize,
}

/// Total least squares line through points: (normal, offset).
fn fit_line(points: &[Vec2]) -> Option<(Vec2, f32)> {
    if points.len() < 2 {
        return None;
    }
    let mean = points.iter().sum::<Vec2>() / points.len() as f32;
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for p in points {
        let d = *p - mean;
        sxx += d.x * d.x;
        sxy += d.x * d.y;
        syy += d.y * d.y;
    }
    // The line's direction is the covariance's major axis; its normal the minor one.
    let angle = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let normal = Vec2::new(-angle.sin(), angle.cos());
    Some((normal, normal.dot(mean)))
}

/// Find the walls' ground lines from the label map.
pub fn wall_lines(labels: &GrayImage, k: &Intrinsics, plane: &GroundPlane) -> Vec<WallLine> {
    let (w, h) = labels.dimensions();
    let frame = GroundFrame::new(plane);
    let wall = Label::Building.id();
    // 1. Feet, one per column at most.
    let mut feet: Vec<(u32, Vec2)> = Vec::new();
    for x in 0..w {
        let Some(foot) = (0..h).rev().find(|&y| labels.get_pixel(x, y)[0] == wall) else {
            continue;
        };
        let on_ground = foot + 1 < h
            && Label::from_id(labels.get_pixel(x, foot + 1)[0]).is_some_and(|l| l.is_ground());
        if !on_ground {
            continue;
        }
        if let Some(p) = plane.intersect(k, Vec2::new(x as f32, foot as f32 + 0.5)) {
            let g = frame.to_world(p);
            feet.push((x, Vec2::new(g.x, g.z)));
        }
    }
    // 2. Runs of neighbouring feet, each a wall.
    let mut lines = Vec::new();
    let mut start = 0;
    for i in 1..=feet.len() {
        let breaks = i == feet.len()
            || feet[i].0 - feet[i - 1].0 > 48
            || feet[i].1.distance(feet[i - 1].1) > 3.0;
        if !breaks {
            continue;
        }
        let run = &feet[start..i];
        start = i;
        if run.len() < 12 {
            continue;
        }
        let pts: Vec<Vec2> = run.iter().map(|f| f.1).collect();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(run[0].0 as u64);
        let mut best: Vec<Vec2> = Vec::new();
        for _ in 0..64 {
            let (a, b) = (
                pts[rng.random_range(0..pts.len())],
                pts[rng.random_range(0..pts.len())],
            );
            if a.distance(b) < 0.5 {
                continue;
            }
            let n = (b - a).perp().normalize();
            let d = n.dot(a);
            let inliers: Vec<Vec2> = pts
                .iter()
                .copied()
                .filter(|p| (n.dot(*p) - d).abs() < 0.2)
                .collect();
            if inliers.len() > best.len() {
                best = inliers;
            }
        }
        if best.len() * 2 < pts.len() {
            continue;
        }
        if let Some((normal, offset)) = fit_line(&best) {
            lines.push(WallLine {
                normal,
                offset,
                columns: (run[0].0, run[run.len() - 1].0),
                inliers: best.len(),
            });
        }
    }
    lines
}

/// Give every wall pixel the depth of its wall's vertical plane; returns the pixels changed.
pub fn walls_as_planes(
    labels: &GrayImage,
    depth: &mut DepthMap,
    k: &Intrinsics,
    plane: &GroundPlane,
) -> usize {
    let lines = wall_lines(labels, k, plane);
    let frame = GroundFrame::new(plane);
    let camera = frame.camera_position();
    let h = labels.height();
    let mut changed = 0;
    for line in &lines {
        // The vertical plane n_w . P_w = d in the ground frame, in camera coordinates.
        let n_world = Vec3::new(line.normal.x, 0.0, line.normal.y);
        let n_cam = frame.rotation.transpose() * n_world;
        let rhs = line.offset - n_world.dot(camera);
        for x in line.columns.0..=line.columns.1 {
            for y in 0..h {
                if labels.get_pixel(x, y)[0] != Label::Building.id() {
                    continue;
                }
                let ray = k.ray(Vec2::new(x as f32, y as f32));
                let denom = n_cam.dot(ray);
                if denom.abs() < 1e-6 {
                    continue;
                }
                let z = rhs / denom;
                let old = depth.get_pixel(x, y)[0];
                let plausible = z > 0.0 && (old <= 0.0 || (0.5 * old..=2.0 * old).contains(&z));
                if plausible {
                    depth.put_pixel(x, y, Luma([z]));
                    changed += 1;
                }
            }
        }
    }
    changed
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A camera facing a facade 12 m ahead that runs slanted across the whole view (receding
    /// to the left), ground before it, and a parked car (obstacle) hiding its foot over some
    /// columns.
    fn facade() -> (GrayImage, DepthMap, Intrinsics, GroundPlane, Vec2, f32) {
        let (w, h) = (320, 240);
        let k = Intrinsics::from_hfov(w, h, 70.0);
        let plane = GroundPlane::from_pose(1.6, 5f32.to_radians(), 0.0);
        let frame = GroundFrame::new(&plane);
        let normal = Vec2::new(0.3, 1.0).normalize();
        let offset = normal.dot(Vec2::new(0.0, -12.0));
        // The wall: n . (x, z) = offset, seen for depths up to 40 m.
        let n_world = Vec3::new(normal.x, 0.0, normal.y);
        let n_cam = frame.rotation.transpose() * n_world;
        let rhs = offset - n_world.dot(frame.camera_position());
        let mut labels = GrayImage::new(w, h);
        let mut depth = DepthMap::new(w, h);
        for y in 0..h {
            for x in 0..w {
                let ray = k.ray(Vec2::new(x as f32, y as f32));
                let wall_z = (n_cam.dot(ray).abs() > 1e-6).then(|| rhs / n_cam.dot(ray));
                let ground_z = plane.depth_at(&k, Vec2::new(x as f32, y as f32));
                let wall_here = wall_z.filter(|&z| {
                    z > 0.0
                        && z < 40.0
                        && plane.height_of(ray * z) > 0.0
                        && ground_z.is_none_or(|g| z < g)
                });
                if let Some(z) = wall_here {
                    labels.put_pixel(x, y, Luma([Label::Building.id()]));
                    // What the per-column step would leave: a rougher value.
                    depth.put_pixel(x, y, Luma([z * 1.1]));
                } else if let Some(g) = ground_z {
                    labels.put_pixel(x, y, Luma([Label::Walkable.id()]));
                    depth.put_pixel(x, y, Luma([g]));
                }
            }
        }
        // A car in front of the wall's foot over columns 200-230, rows up to 20 px above it.
        for x in 200..230 {
            let foot = (0..h)
                .rev()
                .find(|&y| labels.get_pixel(x, y)[0] == Label::Building.id());
            if let Some(f) = foot {
                for y in f.saturating_sub(20)..(f + 6).min(h) {
                    labels.put_pixel(x, y, Luma([Label::Obstacle.id()]));
                }
            }
        }
        (labels, depth, k, plane, normal, offset)
    }

    #[test]
    fn a_facade_becomes_one_vertical_plane() {
        let (labels, mut depth, k, plane, normal, offset) = facade();
        let lines = wall_lines(&labels, &k, &plane);
        assert!(!lines.is_empty(), "a wall is found");
        let best = lines.iter().max_by_key(|l| l.inliers).unwrap();
        let n = if best.normal.dot(normal) < 0.0 {
            -best.normal
        } else {
            best.normal
        };
        let off = if best.normal.dot(normal) < 0.0 {
            -best.offset
        } else {
            best.offset
        };
        assert!(n.dot(normal) > 0.999, "normal {n} vs {normal}");
        assert!((off - offset).abs() < 0.1, "offset {off} vs {offset}");
        assert!(
            best.columns.0 < 200 && best.columns.1 >= 230,
            "one wall across the car: {:?}",
            best.columns
        );

        let changed = walls_as_planes(&labels, &mut depth, &k, &plane);
        assert!(changed > 1000, "{changed} pixels");
        // Every wall pixel, also those above the car, now has the plane's depth (within 1%),
        // where it had 10% too much.
        let frame = GroundFrame::new(&plane);
        let n_world = Vec3::new(normal.x, 0.0, normal.y);
        let n_cam = frame.rotation.transpose() * n_world;
        let rhs = offset - n_world.dot(frame.camera_position());
        let (mut good, mut total) = (0, 0);
        for (x, y, l) in labels.enumerate_pixels() {
            if l[0] != Label::Building.id() || x < best.columns.0 || x > best.columns.1 {
                continue;
            }
            let truth = rhs / n_cam.dot(k.ray(Vec2::new(x as f32, y as f32)));
            total += 1;
            if (depth.get_pixel(x, y)[0] / truth - 1.0).abs() < 0.01 {
                good += 1;
            }
        }
        assert!(
            total > 1000 && good * 100 >= total * 99,
            "{good} of {total}"
        );
    }

    #[test]
    fn no_walls_no_change() {
        let (mut labels, mut depth, k, plane, _, _) = facade();
        for p in labels.pixels_mut() {
            if p[0] == Label::Building.id() {
                p[0] = Label::Sky.id();
            }
        }
        let before = depth.clone();
        assert_eq!(walls_as_planes(&labels, &mut depth, &k, &plane), 0);
        assert_eq!(depth, before);
    }
}
