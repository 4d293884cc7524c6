//! The ground plane from the horizon (or world up) and the camera height.

use crate::scene::{GroundPlane, Intrinsics};

/// Pitch (radians, positive looks down) of a camera whose horizon crosses the principal column
/// at image row `horizon_y`.
pub fn pitch_from_horizon(k: &Intrinsics, horizon_y: f32) -> f32 {
    ((k.cy - horizon_y) / k.fy).atan()
}

/// The plane of a camera `height` metres above level ground with its horizon at `horizon_y`.
pub fn plane_from_horizon(k: &Intrinsics, horizon_y: f32, height: f32) -> GroundPlane {
    GroundPlane::from_pose(height, pitch_from_horizon(k, horizon_y), 0.0)
}

/// The plane of a camera `height` metres above the ground whose world up, in camera
/// coordinates, is `up` (unit).
pub fn plane_from_up(up: glam::Vec3, height: f32) -> GroundPlane {
    let n = -up.normalize() / height;
    GroundPlane {
        a: n.x,
        b: n.y,
        c: n.z,
    }
}

/// The same plane for a camera `height` metres above it.
pub fn with_height(plane: &GroundPlane, height: f32) -> GroundPlane {
    plane_from_up(plane.up(), height)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_plane_reproduces_its_horizon() {
        let k = Intrinsics::centred(1200, 800, 1000.0);
        for hy in [150.0, 399.5, 620.0] {
            let p = plane_from_horizon(&k, hy, 1.6);
            assert!((p.horizon_row(&k, 600.0).unwrap() - hy).abs() < 0.05);
            assert!((p.camera_height() - 1.6).abs() < 1e-5);
        }
    }
}
