//! Regions and depth.
//!
//! - Geometric estimate ([`ground_below_horizon`]): everything below the horizon is walkable
//!   ground at the plane's depth; the rest is unknown (and never hides an agent).
//! - From a label map ([`from_semantics`]): road is drivable, sidewalk walkable, buildings,
//!   walls and fences are walls, poles, signs, lights, trees and street furniture obstacles;
//!   the pixels of people and vehicles take the ground found under them (when they are
//!   removed) or become obstacles (when they stay).
//! - Depth refinement ([`stand_on_ground`]): every column of a standing thing takes the depth
//!   of its ground contact, a vertical plane there (walls, poles, trunks); things that do not
//!   touch visible ground keep the depth model's value, else none. Walls are then fitted as
//!   whole vertical planes ([`crate::reconstruct::walls`]).

use glam::Vec2;
use image::{GrayImage, Luma};

use crate::scene::{DepthMap, GroundPlane, Intrinsics, Label};

/// Label map and depth map of a photo whose only known structure is the ground plane.
pub fn ground_below_horizon(
    w: u32,
    h: u32,
    k: &Intrinsics,
    plane: &GroundPlane,
    max_depth: f32,
) -> (GrayImage, DepthMap) {
    let mut labels = GrayImage::new(w, h);
    let mut depth = DepthMap::new(w, h);
    for y in 0..h {
        for x in 0..w {
            if let Some(z) = plane
                .depth_at(k, Vec2::new(x as f32, y as f32))
                .filter(|&z| z <= max_depth)
            {
                labels.put_pixel(x, y, Luma([Label::Walkable.id()]));
                depth.put_pixel(x, y, Luma([z]));
            }
        }
    }
    (labels, depth)
}

/// Detected objects (boxes, min and max pixels) as upright obstacles: every pixel of a box whose
/// foot (the middle of its bottom edge) is on the ground takes that foot's depth and the
/// obstacle label (a box is a billboard at its contact: the paper's depth for grounded objects).
pub fn stand_up(
    labels: &mut GrayImage,
    depth: &mut DepthMap,
    k: &Intrinsics,
    plane: &GroundPlane,
    boxes: &[(Vec2, Vec2)],
) {
    let (w, h) = labels.dimensions();
    // Far boxes first, so that a nearer object in front wins where boxes overlap.
    let mut standing: Vec<(f32, Vec2, Vec2)> = boxes
        .iter()
        .filter_map(|&(lo, hi)| {
            let foot = Vec2::new(0.5 * (lo.x + hi.x), hi.y.min(h as f32 - 1.0));
            plane.depth_at(k, foot).map(|z| (z, lo, hi))
        })
        .collect();
    standing.sort_by(|a, b| b.0.total_cmp(&a.0));
    for (z, lo, hi) in standing {
        let (x0, y0) = (lo.x.max(0.0) as u32, lo.y.max(0.0) as u32);
        let (x1, y1) = ((hi.x.ceil() as u32).min(w), (hi.y.ceil() as u32).min(h));
        for y in y0..y1 {
            for x in x0..x1 {
                labels.put_pixel(x, y, Luma([Label::Obstacle.id()]));
                depth.put_pixel(x, y, Luma([z]));
            }
        }
    }
}

/// Labels and depth from a semantic map (see the module docs). `keep_objects`: people and
/// vehicles stay in the photo (obstacles) rather than being cut out (ground under them).
pub fn from_semantics(
    seg: &crate::infer::segmentation::Segmentation,
    k: &Intrinsics,
    plane: &GroundPlane,
    max_depth: f32,
    keep_objects: bool,
) -> (GrayImage, DepthMap) {
    let (w, h) = (seg.width, seg.height);
    let mut labels = GrayImage::new(w, h);
    let mut depth = DepthMap::new(w, h);
    for x in 0..w {
        // The ground label last seen below, carried up under people and vehicles.
        let mut under = Label::Unknown;
        for y in (0..h).rev() {
            let sem = seg.at(x, y);
            let ground_z = plane
                .depth_at(k, Vec2::new(x as f32, y as f32))
                .filter(|&z| z <= max_depth);
            let mut label = sem.scene_label();
            if sem.is_removable() {
                label = if keep_objects { Label::Obstacle } else { under };
            }
            if label.is_ground() {
                match ground_z {
                    Some(z) => depth.put_pixel(x, y, Luma([z])),
                    None => label = Label::Unknown,
                }
                under = label;
            } else if !sem.is_removable() {
                under = Label::Unknown;
            }
            labels.put_pixel(x, y, Luma([label.id()]));
        }
    }
    (labels, depth)
}

/// Depth refinement for standing things (obstacles and walls): each column's run takes the
/// ground depth at its foot when the pixel under it is ground (or the image's bottom edge);
/// otherwise the `model` depth there, if any, else none. Returns the grounded runs' count.
pub fn stand_on_ground(
    labels: &GrayImage,
    depth: &mut DepthMap,
    k: &Intrinsics,
    plane: &GroundPlane,
    model: Option<&DepthMap>,
) -> usize {
    let (w, h) = labels.dimensions();
    let standing = |l: u8| l == Label::Obstacle.id() || l == Label::Building.id();
    let mut grounded = 0;
    for x in 0..w {
        let mut y = h as i64 - 1;
        while y >= 0 {
            if !standing(labels.get_pixel(x, y as u32)[0]) {
                y -= 1;
                continue;
            }
            let foot = y as u32;
            let mut top = y;
            while top >= 0 && standing(labels.get_pixel(x, top as u32)[0]) {
                top -= 1;
            }
            let below_is_ground = foot + 1 >= h
                || Label::from_id(labels.get_pixel(x, foot + 1)[0]).is_some_and(|l| l.is_ground());
            let z = below_is_ground
                .then(|| plane.depth_at(k, Vec2::new(x as f32, foot as f32 + 0.5)))
                .flatten();
            if z.is_some() {
                grounded += 1;
            }
            for yy in (top + 1) as u32..=foot {
                let v = z
                    .or_else(|| model.map(|m| m.get_pixel(x, yy)[0]))
                    .unwrap_or(0.0);
                depth.put_pixel(x, yy, Luma([v]));
            }
            y = top;
        }
    }
    grounded
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ground_pixels_carry_the_plane_depth() {
        let k = Intrinsics::centred(64, 48, 50.0);
        let plane = GroundPlane::from_pose(1.6, 0.0, 0.0);
        let (labels, depth) = ground_below_horizon(64, 48, &k, &plane, 200.0);
        // Level camera: the horizon is the middle row; the bottom row is at Z = 1.6 * fy / dy.
        assert_eq!(labels.get_pixel(10, 10)[0], Label::Unknown.id());
        assert_eq!(labels.get_pixel(10, 47)[0], Label::Walkable.id());
        let expect = 1.6 * 50.0 / (47.0 - k.cy);
        assert!((depth.get_pixel(10, 47)[0] - expect).abs() < 1e-3);
    }

    #[test]
    fn a_box_stands_at_its_foot_and_the_nearer_box_wins() {
        let k = Intrinsics::centred(64, 48, 50.0);
        let plane = GroundPlane::from_pose(1.6, 0.0, 0.0);
        let (mut labels, mut depth) = ground_below_horizon(64, 48, &k, &plane, 200.0);
        let far = (Vec2::new(10.0, 20.0), Vec2::new(30.0, 30.0));
        let near = (Vec2::new(20.0, 22.0), Vec2::new(40.0, 40.0));
        stand_up(&mut labels, &mut depth, &k, &plane, &[near, far]);
        let z = |y: f32| plane.depth_at(&k, Vec2::new(20.0, y)).unwrap();
        assert_eq!(labels.get_pixel(12, 21)[0], Label::Obstacle.id());
        assert!(
            (depth.get_pixel(12, 21)[0] - z(30.0)).abs() < 1e-4,
            "the far box at its foot"
        );
        assert!(
            (depth.get_pixel(25, 25)[0] - z(40.0)).abs() < 1e-4,
            "the near box in front"
        );
        assert_eq!(labels.get_pixel(50, 45)[0], Label::Walkable.id());
    }

    #[test]
    fn a_pole_stands_at_its_foot_and_a_floating_sign_takes_the_model_depth() {
        use crate::infer::segmentation::{Segmentation, Semantic};
        let (w, h) = (40u32, 60u32);
        let k = Intrinsics::centred(w, h, 40.0);
        let plane = GroundPlane::from_pose(1.6, 0.0, 0.0);
        // Sky on top, a road below the horizon, a pole at x = 10 from y = 10 to 44, a sign at
        // x = 30 from 5 to 15 (over sky), a car at x = 20, rows 35..50, on the road.
        let classes = (0..w * h)
            .map(|i| {
                let (x, y) = (i % w, i / w);
                match (x, y) {
                    (10, 10..=44) => Semantic::Pole,
                    (30, 5..=15) => Semantic::TrafficSign,
                    (20, 35..=49) => Semantic::Car,
                    (_, y) if y > 30 => Semantic::Road,
                    _ => Semantic::Sky,
                }
            })
            .collect();
        let seg = Segmentation {
            width: w,
            height: h,
            classes,
            seconds: 0.0,
        };
        let (labels, mut depth) = from_semantics(&seg, &k, &plane, 200.0, false);
        assert_eq!(labels.get_pixel(5, 50)[0], Label::Drivable.id());
        assert_eq!(labels.get_pixel(10, 20)[0], Label::Obstacle.id());
        assert_eq!(
            labels.get_pixel(20, 40)[0],
            Label::Drivable.id(),
            "under the removed car"
        );
        assert_eq!(labels.get_pixel(5, 5)[0], Label::Sky.id());
        let model = DepthMap::from_pixel(w, h, Luma([33.0]));
        let grounded = stand_on_ground(&labels, &mut depth, &k, &plane, Some(&model));
        assert_eq!(grounded, 1);
        let foot = plane.depth_at(&k, Vec2::new(10.0, 44.5)).unwrap();
        assert!((depth.get_pixel(10, 12)[0] - foot).abs() < 1e-4);
        assert_eq!(depth.get_pixel(30, 10)[0], 33.0);
        // Kept, the car is an obstacle standing on the road.
        let (labels, _) = from_semantics(&seg, &k, &plane, 200.0, true);
        assert_eq!(labels.get_pixel(20, 40)[0], Label::Obstacle.id());
    }
}
