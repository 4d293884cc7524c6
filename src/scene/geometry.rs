//! Camera intrinsics, the ground plane and the ground frame: the projective math every stage shares.
//!
//! Conventions (the scene format's):
//! - **Camera coordinates** are OpenCV's: X right, Y down, Z forward (the optical axis), metres.
//! - **Pixel coordinates** are OpenCV's: the centre of pixel (0, 0) is at (0.0, 0.0), so pixel `i`
//!   covers `[i - 0.5, i + 0.5)`.
//! - The **ground plane** is `a X + b Y + c Z = 1` in camera coordinates; its normal `(a, b, c)`
//!   points from the camera down to the ground and its length is one over the camera height.
//! - The **ground frame** (the simulation's and Bevy's world) is right-handed, Y up, origin on the
//!   ground right below the camera, with the camera looking along -Z (Bevy's convention).

use glam::{Mat3, Quat, Vec2, Vec3};
use serde::{Deserialize, Serialize};

/// Pinhole intrinsics in pixels (OpenCV convention, see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Intrinsics {
    pub fx: f32,
    pub fy: f32,
    pub cx: f32,
    pub cy: f32,
}

impl Intrinsics {
    /// Square pixels, principal point at the image centre, from a horizontal field of view.
    pub fn from_hfov(width: u32, height: u32, hfov_deg: f32) -> Self {
        let fx = 0.5 * width as f32 / (0.5 * hfov_deg.to_radians()).tan();
        Self::centred(width, height, fx)
    }

    /// Square pixels with focal length `f_px`, principal point at the image centre.
    pub fn centred(width: u32, height: u32, f_px: f32) -> Self {
        Self {
            fx: f_px,
            fy: f_px,
            cx: (width as f32 - 1.0) * 0.5,
            cy: (height as f32 - 1.0) * 0.5,
        }
    }

    /// Pixel of a point in camera coordinates; `None` behind the camera.
    pub fn project(&self, p: Vec3) -> Option<Vec2> {
        (p.z > 1e-6)
            .then(|| Vec2::new(self.fx * p.x / p.z + self.cx, self.fy * p.y / p.z + self.cy))
    }

    /// Ray through a pixel, scaled so that its Z is 1.
    pub fn ray(&self, px: Vec2) -> Vec3 {
        Vec3::new((px.x - self.cx) / self.fx, (px.y - self.cy) / self.fy, 1.0)
    }

    /// The same camera at another resolution (a uniform or anisotropic resize of the image).
    pub fn scaled(&self, sx: f32, sy: f32) -> Self {
        // Pixel centres move as (p + 0.5) * s - 0.5.
        Self {
            fx: self.fx * sx,
            fy: self.fy * sy,
            cx: (self.cx + 0.5) * sx - 0.5,
            cy: (self.cy + 0.5) * sy - 0.5,
        }
    }

    /// Horizontal field of view in degrees for an image `width` pixels wide.
    pub fn hfov_deg(&self, width: u32) -> f32 {
        let left = (self.cx + 0.5) / self.fx;
        let right = (width as f32 - 0.5 - self.cx) / self.fx;
        (left.atan() + right.atan()).to_degrees()
    }
}

/// The ground plane `a X + b Y + c Z = 1` in camera coordinates.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GroundPlane {
    pub a: f32,
    pub b: f32,
    pub c: f32,
}

impl GroundPlane {
    pub fn normal(&self) -> Vec3 {
        Vec3::new(self.a, self.b, self.c)
    }

    /// The plane of a camera `height` metres above level ground, pitched down by `pitch` radians
    /// (negative looks up) and rolled by `roll` radians (positive tilts world up toward the
    /// image's right).
    pub fn from_pose(height: f32, pitch: f32, roll: f32) -> Self {
        // World up in camera coordinates: level it is (0, -1, 0); looking down by `pitch` tips it
        // toward the camera (-Z), then roll turns it about the optical axis.
        let up = Mat3::from_rotation_z(roll) * Mat3::from_rotation_x(pitch) * Vec3::NEG_Y;
        let n = -up / height;
        Self {
            a: n.x,
            b: n.y,
            c: n.z,
        }
    }

    /// Distance from the camera to the plane, metres.
    pub fn camera_height(&self) -> f32 {
        1.0 / self.normal().length()
    }

    /// World up (away from the ground) in camera coordinates, unit length.
    pub fn up(&self) -> Vec3 {
        -self.normal().normalize()
    }

    /// Whether the camera is above the ground: up must point to the top of the image (-Y).
    /// A plane whose up points below the image's horizontal midline is one the camera is under.
    pub fn camera_is_above(&self) -> bool {
        self.up().y < -0.2
    }

    /// Signed distance above the plane of a point in camera coordinates (metres).
    pub fn height_of(&self, p: Vec3) -> f32 {
        (1.0 - self.normal().dot(p)) * self.camera_height()
    }

    /// Depth (camera Z) of the ground under a pixel, `None` at or above the horizon.
    pub fn depth_at(&self, k: &Intrinsics, px: Vec2) -> Option<f32> {
        let d = self.normal().dot(k.ray(px));
        (d > 1e-7).then(|| 1.0 / d)
    }

    /// The ground point under a pixel in camera coordinates.
    pub fn intersect(&self, k: &Intrinsics, px: Vec2) -> Option<Vec3> {
        self.depth_at(k, px).map(|z| k.ray(px) * z)
    }

    /// Image row of the horizon at column `u` (where rays are parallel to the plane).
    pub fn horizon_row(&self, k: &Intrinsics, u: f32) -> Option<f32> {
        // n . ((u - cx)/fx, (v - cy)/fy, 1) = 0
        let n = self.normal();
        (n.y.abs() > 1e-9).then(|| k.cy - k.fy * (n.x * (u - k.cx) / k.fx + n.z) / n.y)
    }
}

/// The rigid map between camera coordinates and the ground frame (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GroundFrame {
    /// Rotation from camera to ground-frame axes.
    pub rotation: Mat3,
    /// Camera height above the ground, metres.
    pub height: f32,
}

impl GroundFrame {
    pub fn new(plane: &GroundPlane) -> Self {
        let up = plane.up();
        // Forward: the optical axis projected onto the ground; for a camera looking straight
        // down (no horizon) fall back to the image's up direction.
        let mut forward = Vec3::Z - up * up.z;
        if forward.length_squared() < 1e-8 {
            forward = Vec3::NEG_Y - up * (-up.y);
        }
        let z_world = -forward.normalize();
        let x_world = up.cross(z_world).normalize();
        let rotation = Mat3::from_cols(x_world, up, z_world).transpose();
        Self {
            rotation,
            height: plane.camera_height(),
        }
    }

    /// Camera position in the ground frame.
    pub fn camera_position(&self) -> Vec3 {
        Vec3::new(0.0, self.height, 0.0)
    }

    pub fn to_world(&self, p_cam: Vec3) -> Vec3 {
        self.rotation * p_cam + self.camera_position()
    }

    pub fn to_camera(&self, p_world: Vec3) -> Vec3 {
        self.rotation.transpose() * (p_world - self.camera_position())
    }

    /// A direction (not a point) from camera to ground frame.
    pub fn dir_to_world(&self, d_cam: Vec3) -> Vec3 {
        self.rotation * d_cam
    }

    /// A ground-frame point on the ground from simulation coordinates (x, z).
    pub fn on_ground(xz: Vec2) -> Vec3 {
        Vec3::new(xz.x, 0.0, xz.y)
    }

    /// Rotation of a Bevy camera (looks along its local -Z, local +Y up) in the ground frame.
    pub fn bevy_camera_rotation(&self) -> Quat {
        // Bevy's camera-local axes are OpenCV's with Y and Z flipped.
        let flip = Mat3::from_diagonal(Vec3::new(1.0, -1.0, -1.0));
        Quat::from_mat3(&(self.rotation * flip)).normalize()
    }
}

/// The ground point of a pixel in the ground frame, as simulation coordinates (x, z).
pub fn pixel_to_ground(
    k: &Intrinsics,
    plane: &GroundPlane,
    frame: &GroundFrame,
    px: Vec2,
) -> Option<Vec2> {
    plane.intersect(k, px).map(|p| {
        let w = frame.to_world(p);
        Vec2::new(w.x, w.z)
    })
}

/// The pixel of a ground-frame point.
pub fn world_to_pixel(k: &Intrinsics, frame: &GroundFrame, p_world: Vec3) -> Option<Vec2> {
    k.project(frame.to_camera(p_world))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f32, b: f32, tol: f32) -> bool {
        (a - b).abs() <= tol
    }

    #[test]
    fn level_camera_plane_is_y_equals_height() {
        let p = GroundPlane::from_pose(1.6, 0.0, 0.0);
        assert!(close(p.a, 0.0, 1e-6) && close(p.b, 1.0 / 1.6, 1e-6) && close(p.c, 0.0, 1e-6));
        assert!(close(p.camera_height(), 1.6, 1e-5));
        assert!(p.camera_is_above());
    }

    #[test]
    fn horizon_of_pitched_camera_is_above_centre() {
        let k = Intrinsics::centred(1000, 800, 800.0);
        let pitch = 5f32.to_radians();
        let p = GroundPlane::from_pose(1.6, pitch, 0.0);
        let v = p.horizon_row(&k, k.cx).unwrap();
        assert!(close(v, k.cy - 800.0 * pitch.tan(), 1e-2), "horizon at {v}");
        // Rows below the horizon see the ground, rows above do not.
        assert!(p.depth_at(&k, Vec2::new(k.cx, v + 5.0)).is_some());
        assert!(p.depth_at(&k, Vec2::new(k.cx, v - 5.0)).is_none());
    }

    #[test]
    fn ground_point_round_trips_through_the_frame_and_pixels() {
        let k = Intrinsics::centred(1280, 720, 900.0);
        let p = GroundPlane::from_pose(1.7, 0.08, 0.03);
        let f = GroundFrame::new(&p);
        for px in [
            Vec2::new(100.0, 600.0),
            Vec2::new(640.0, 500.0),
            Vec2::new(1200.0, 700.0),
        ] {
            let g = pixel_to_ground(&k, &p, &f, px).unwrap();
            let w = GroundFrame::on_ground(g);
            let back = world_to_pixel(&k, &f, w).unwrap();
            assert!(back.distance(px) < 1e-2, "{px} -> {g} -> {back}");
            // Ground points are in front of the camera: -Z in the ground frame.
            assert!(g.y < 0.0);
        }
    }

    #[test]
    fn frame_puts_camera_at_height_and_ground_at_zero() {
        let p = GroundPlane::from_pose(2.0, 0.1, -0.05);
        let f = GroundFrame::new(&p);
        assert!(close(f.to_world(Vec3::ZERO).y, 2.0, 1e-5));
        let k = Intrinsics::centred(640, 480, 500.0);
        let g = p.intersect(&k, Vec2::new(300.0, 400.0)).unwrap();
        assert!(close(f.to_world(g).y, 0.0, 1e-4));
        assert!(close(p.height_of(g), 0.0, 1e-4));
    }

    #[test]
    fn bevy_rotation_maps_optical_axis_to_local_neg_z() {
        let p = GroundPlane::from_pose(1.6, 0.1, 0.05);
        let f = GroundFrame::new(&p);
        let q = f.bevy_camera_rotation();
        let axis_world = f.dir_to_world(Vec3::Z);
        assert!((q * Vec3::NEG_Z).distance(axis_world) < 1e-5);
        assert!((q * Vec3::Y).distance(f.dir_to_world(Vec3::NEG_Y)) < 1e-5);
    }

    #[test]
    fn scaling_intrinsics_keeps_pixel_centres_consistent() {
        let k = Intrinsics::centred(100, 50, 80.0);
        let k2 = k.scaled(2.0, 2.0);
        assert!(close(k2.cx, 99.5, 1e-5) && close(k2.cy, 49.5, 1e-5) && close(k2.fx, 160.0, 1e-5));
        assert!(close(
            Intrinsics::from_hfov(100, 50, 90.0).hfov_deg(100),
            90.0,
            1e-3
        ));
    }
}
