//! Regions and depth of the geometric estimate: everything below the horizon is walkable ground
//! at the depth of the ground plane; the rest is unknown (and never hides an agent).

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
}
