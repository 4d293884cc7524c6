//! The rig: one or more cameras at one place looking into one world, each with its own photo.
//!
//! A photo is a rig of one view. A panorama is a rig of six: its cube faces, each a scene with
//! its own intrinsics, ground plane and images (see [`crate::reconstruct::panorama`]). Each view's
//! ground frame ([`GroundFrame`]) has the same origin and up as every other's and differs only by
//! a turn about up, `world_from_view`; the rig's world is the first view's ground frame, so a
//! photo's world is exactly its scene's frame.

use std::sync::Arc;

use glam::{Mat3, Quat, Vec2, Vec3};

use super::{GroundFrame, Scene};

/// What a rig's frames become.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RigOutput {
    /// The first view's image (a photo).
    Perspective,
    /// The six cube faces stitched into one equirectangular image (a panorama); views in
    /// [`crate::reconstruct::panorama::FACES`] order.
    Equirect,
}

/// One camera of the rig.
#[derive(Clone, Debug)]
pub struct RigView {
    pub name: String,
    pub scene: Arc<Scene>,
    /// Turns this view's ground frame into the rig's world (a rotation about up).
    pub world_from_view: Mat3,
    /// Whether its photo shows reconstructed ground (a side face) or only backdrop (sky, nadir).
    pub has_ground: bool,
}

impl RigView {
    /// The camera's rotation in the rig's world (Bevy's camera axes).
    pub fn bevy_camera_rotation(&self) -> Quat {
        Quat::from_mat3(&self.world_from_view).normalize()
            * self.scene.frame().bevy_camera_rotation()
    }

    /// A view's ground-frame point in the rig's world.
    pub fn to_world(&self, p: Vec3) -> Vec3 {
        self.world_from_view * p
    }

    /// Simulation coordinates (x, z) of the view's ground frame in the rig's world.
    pub fn xz_to_world(&self, xz: Vec2) -> Vec2 {
        let w = self.to_world(GroundFrame::on_ground(xz));
        Vec2::new(w.x, w.z)
    }

    /// A rig-world point in this view's ground frame.
    pub fn from_world(&self, p: Vec3) -> Vec3 {
        self.world_from_view.transpose() * p
    }
}

/// The cameras of one scene.
#[derive(Clone, Debug)]
pub struct Rig {
    pub views: Vec<RigView>,
    pub output: RigOutput,
}

impl Rig {
    /// A photo: one view whose ground frame is the world.
    pub fn single(scene: Arc<Scene>) -> Self {
        Self {
            views: vec![RigView {
                name: "photo".into(),
                scene,
                world_from_view: Mat3::IDENTITY,
                has_ground: true,
            }],
            output: RigOutput::Perspective,
        }
    }

    /// The view whose scene sets the world, the light and the window's picture.
    pub fn primary(&self) -> &Scene {
        &self.views[0].scene
    }

    /// The camera's height above the ground, metres (shared by every view).
    pub fn camera_height(&self) -> f32 {
        self.primary().meta.ground_plane.camera_height()
    }

    /// Whether the rig sees all around (a panorama).
    pub fn is_panorama(&self) -> bool {
        self.output == RigOutput::Equirect
    }
}

impl From<Scene> for Rig {
    fn from(scene: Scene) -> Self {
        Self::single(Arc::new(scene))
    }
}

/// The turn taking `view`'s ground frame into `world`'s, given each camera's rotation into a
/// common frame (for a panorama, the faces' axes in the panorama's frame). Both ground planes
/// must be the same plane seen from the two cameras; the result is then a rotation about up.
pub fn world_from_view(
    world: &GroundFrame,
    world_cam_to_common: &Mat3,
    view: &GroundFrame,
    view_cam_to_common: &Mat3,
) -> Mat3 {
    // view ground -> view camera -> common -> world camera -> world ground.
    world.rotation
        * world_cam_to_common.transpose()
        * *view_cam_to_common
        * view.rotation.transpose()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::GroundPlane;

    #[test]
    fn a_camera_turned_right_sees_the_world_turned_left() {
        // A level camera 1.6 m up; the second camera turned 90 degrees to the right about up.
        let plane = GroundPlane::from_pose(1.6, 0.0, 0.0);
        let world = GroundFrame::new(&plane);
        // Camera axes (right, down, forward) of the turned camera in the first's frame.
        let turn = Mat3::from_cols(Vec3::NEG_Z, Vec3::Y, Vec3::X);
        let view_plane = {
            let n = turn.transpose() * plane.normal();
            GroundPlane {
                a: n.x,
                b: n.y,
                c: n.z,
            }
        };
        let view = GroundFrame::new(&view_plane);
        let m = world_from_view(&world, &Mat3::IDENTITY, &view, &turn);
        // Straight ahead of the turned camera (-Z of its ground frame) is the world's +X.
        assert!(
            (m * Vec3::NEG_Z).abs_diff_eq(Vec3::X, 1e-5),
            "{}",
            m * Vec3::NEG_Z
        );
        assert!((m * Vec3::Y).abs_diff_eq(Vec3::Y, 1e-5));
        assert!((m.determinant() - 1.0).abs() < 1e-5);
    }
}
