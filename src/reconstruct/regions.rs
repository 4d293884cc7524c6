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
}
