//! Looking around a panorama in the window.
//!
//! The six cube faces render into images exactly as a 360-degree recording renders them (one
//! world, one simulation: agents walk on across the faces' seams), and the window's own camera
//! shows them through a perspective view a person turns by dragging and zooms with the wheel:
//! `shaders/look.wgsl` follows each window pixel's ray to the face it meets. The look camera
//! sees only its own render layer, so it draws no agents and no shadow maps of its own.
//!
//! Steps ([`LookAroundPlugin`]):
//! 1. `Startup`, [`setup`]: the look camera (the primary egui context's camera) and its
//!    full-screen material over the face images.
//! 2. `EguiPrimaryContextPass`, [`steer`]: drag (outside the panels), wheel and arrow keys turn
//!    and zoom the [`Look`]; the camera follows.
//! 3. `Update`, [`cull_faces`]: only the faces the view can see are rendered this frame.

use bevy::camera::visibility::{NoFrustumCulling, RenderLayers};
use bevy::core_pipeline::tonemapping::{DebandDither, Tonemapping};
use bevy::input::mouse::{AccumulatedMouseScroll, MouseScrollUnit};
use bevy::light::NotShadowCaster;
use bevy::pbr::MaterialPlugin;
use bevy::prelude::*;
use bevy::render::render_resource::{AsBindGroup, ShaderType};
use bevy::render::view::Msaa;
use bevy_egui::{EguiContexts, EguiPrimaryContextPass, PrimaryEguiContext};

use super::plugin::{OutputTarget, PhotoCamera, SceneRig, ViewIndex};

const SHADER_PATH: &str = "embedded://streetlife/look.wgsl";

/// The look camera's render layer: only the full-screen look material is on it.
pub const LOOK_LAYER: usize = 16;

/// Narrowest and widest vertical field of view, degrees.
pub const FOV_RANGE: (f32, f32) = (20.0, 110.0);

/// Where the window looks: yaw (degrees to the right of the panorama's front), pitch (degrees
/// up) and the vertical field of view.
#[derive(Resource, Clone, Copy, Debug, PartialEq)]
pub struct Look {
    pub yaw_deg: f32,
    pub pitch_deg: f32,
    pub fov_deg: f32,
}

impl Default for Look {
    fn default() -> Self {
        Self {
            yaw_deg: 0.0,
            pitch_deg: 0.0,
            fov_deg: 70.0,
        }
    }
}

impl Look {
    /// The same look with its angles in range: yaw in (-180, 180], pitch within 89 degrees,
    /// the field of view in [`FOV_RANGE`].
    pub fn clamped(self) -> Self {
        let mut yaw = (self.yaw_deg + 180.0).rem_euclid(360.0) - 180.0;
        if yaw <= -180.0 {
            yaw += 360.0;
        }
        Self {
            yaw_deg: yaw,
            pitch_deg: self.pitch_deg.clamp(-89.0, 89.0),
            fov_deg: self.fov_deg.clamp(FOV_RANGE.0, FOV_RANGE.1),
        }
    }

    /// The picture grabbed and moved by `delta` window pixels (right and down positive) in a
    /// window `height` pixels high: the point under the pointer stays under it (near the
    /// centre), so dragging right turns the view left.
    pub fn dragged(self, delta: Vec2, height: f32) -> Self {
        let per_px = self.fov_deg / height.max(1.0);
        Self {
            yaw_deg: self.yaw_deg - delta.x * per_px,
            pitch_deg: self.pitch_deg + delta.y * per_px,
            ..self
        }
        .clamped()
    }

    /// Zoomed by `steps` wheel notches (positive in: a narrower view), 10% each.
    pub fn zoomed(self, steps: f32) -> Self {
        Self {
            fov_deg: self.fov_deg * 0.9f32.powf(steps),
            ..self
        }
        .clamped()
    }

    /// The look camera's rotation in the rig's world (Bevy's camera axes: looks along -Z), given
    /// the front face's camera rotation: yaw about up from the front's heading, then pitch.
    pub fn rotation(&self, front: Quat) -> Quat {
        let f = front * Vec3::NEG_Z;
        let heading = Vec3::new(f.x, 0.0, f.z)
            .try_normalize()
            .unwrap_or(Vec3::NEG_Z);
        let level = Transform::default().looking_to(heading, Vec3::Y).rotation;
        Quat::from_rotation_y(-self.yaw_deg.to_radians())
            * level
            * Quat::from_rotation_x(self.pitch_deg.to_radians())
    }
}

/// The index of the face (of cameras rotated by `faces`) that a ray along `d` meets first.
pub fn face_of(d: Vec3, faces: &[Quat]) -> usize {
    faces
        .iter()
        .enumerate()
        .max_by(|a, b| {
            let fa = d.dot(*a.1 * Vec3::NEG_Z);
            let fb = d.dot(*b.1 * Vec3::NEG_Z);
            fa.total_cmp(&fb)
        })
        .map_or(0, |(i, _)| i)
}

/// Which faces a view (camera rotation `look`, vertical field of view, width over height)
/// shows: those that rays through a 17x17 grid over the view, its edges included, meet. The
/// grid's spacing (under 8 degrees at the widest view) is far finer than a face (90 degrees).
pub fn visible_faces(look: Quat, fov_deg: f32, aspect: f32, faces: &[Quat]) -> Vec<bool> {
    let t = (0.5 * fov_deg.to_radians()).tan();
    let mut seen = vec![false; faces.len()];
    const N: usize = 16;
    for j in 0..=N {
        for i in 0..=N {
            let x = (2.0 * i as f32 / N as f32 - 1.0) * t * aspect;
            let y = (1.0 - 2.0 * j as f32 / N as f32) * t;
            let d = look * Vec3::new(x, y, -1.0).normalize();
            seen[face_of(d, faces)] = true;
        }
    }
    seen
}

#[derive(Clone, Copy, Debug, ShaderType)]
pub struct LookParams {
    /// Each face camera's rotation from the world into its camera axes.
    pub face_from_world: [Mat4; 6],
    /// The faces' focal length and principal point (pixels) and size: f, cx, size, 1 / size.
    pub face: Vec4,
}

/// The six face images, sampled along each window pixel's ray.
#[derive(Asset, TypePath, AsBindGroup, Clone, Debug)]
pub struct LookMaterial {
    #[uniform(0)]
    pub params: LookParams,
    #[texture(1)]
    #[sampler(2)]
    pub face0: Handle<Image>,
    #[texture(3)]
    pub face1: Handle<Image>,
    #[texture(4)]
    pub face2: Handle<Image>,
    #[texture(5)]
    pub face3: Handle<Image>,
    #[texture(6)]
    pub face4: Handle<Image>,
    #[texture(7)]
    pub face5: Handle<Image>,
}

super::full_screen_material!(LookMaterial, SHADER_PATH);

/// Marker of the window's look camera.
#[derive(Component)]
pub struct LookCamera;

/// Needs [`SceneRig`] (a panorama), [`OutputTarget::Images`] with its six faces, and a
/// [`Look`] to start from. The primary egui context goes on the look camera (the face cameras
/// render into images), so `EguiGlobalSettings::auto_create_primary_context` must be off.
pub struct LookAroundPlugin;

impl Plugin for LookAroundPlugin {
    fn build(&self, app: &mut App) {
        super::embed_shader(app, "look.wgsl", include_bytes!("../../shaders/look.wgsl"));
        app.add_plugins(MaterialPlugin::<LookMaterial>::default())
            .init_resource::<Look>()
            .add_systems(Startup, setup)
            .add_systems(EguiPrimaryContextPass, steer)
            .add_systems(Update, (follow_look, cull_faces).chain());
    }
}

/// The front face's camera rotation (the rig's first view).
fn front_rotation(rig: &SceneRig) -> Quat {
    rig.0.views[0].bevy_camera_rotation()
}

fn setup(
    mut commands: Commands,
    rig: Res<SceneRig>,
    target: Res<OutputTarget>,
    look: Res<Look>,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<LookMaterial>>,
) {
    let OutputTarget::Images(faces) = &*target else {
        tracing::error!("looking around needs the faces rendered into images");
        return;
    };
    if faces.len() != 6 || rig.0.views.len() != 6 {
        tracing::error!("looking around needs a panorama's six faces");
        return;
    }
    let mut face_from_world = [Mat4::IDENTITY; 6];
    for (m, v) in face_from_world.iter_mut().zip(&rig.0.views) {
        *m = Mat4::from_quat(v.bevy_camera_rotation().inverse());
    }
    let size = faces[0].1.x as f32;
    // The faces render at their own size, so their intrinsics are the panorama's face model.
    let k = crate::reconstruct::panorama::face_intrinsics(faces[0].1.x);
    let material = LookMaterial {
        params: LookParams {
            face_from_world,
            face: Vec4::new(k.fx, k.cx, size, 1.0 / size),
        },
        face0: faces[0].0.clone(),
        face1: faces[1].0.clone(),
        face2: faces[2].0.clone(),
        face3: faces[3].0.clone(),
        face4: faces[4].0.clone(),
        face5: faces[5].0.clone(),
    };
    let height = rig.0.camera_height();
    commands.spawn((
        LookCamera,
        PrimaryEguiContext,
        Camera3d::default(),
        Camera {
            order: 100,
            ..default()
        },
        Projection::Perspective(PerspectiveProjection {
            fov: look.fov_deg.to_radians(),
            ..default()
        }),
        Transform::from_translation(Vec3::Y * height)
            .with_rotation(look.rotation(front_rotation(&rig))),
        Tonemapping::None,
        DebandDither::Disabled,
        Msaa::Off,
        RenderLayers::layer(LOOK_LAYER),
    ));
    commands.spawn((
        Mesh3d(meshes.add(super::backdrop::fullscreen_triangle())),
        MeshMaterial3d(materials.add(material)),
        Transform::default(),
        NoFrustumCulling,
        NotShadowCaster,
        RenderLayers::layer(LOOK_LAYER),
    ));
}

/// Turn and zoom the look: drag with the left button (a drag that starts over a panel is the
/// panel's), the wheel, the arrow keys (5 degrees), + and - (zoom).
pub fn steer(
    mut contexts: EguiContexts,
    mut look: ResMut<Look>,
    buttons: Res<ButtonInput<MouseButton>>,
    keys: Res<ButtonInput<KeyCode>>,
    scroll: Res<AccumulatedMouseScroll>,
    windows: Query<&Window>,
    mut grab: Local<Option<Vec2>>,
) -> Result {
    let ctx = contexts.ctx_mut()?;
    let over_panel = ctx.is_pointer_over_egui();
    let Some(window) = windows.iter().next() else {
        return Ok(());
    };
    let cursor = window.cursor_position();
    let mut next = *look;
    if buttons.just_pressed(MouseButton::Left) && !over_panel {
        *grab = cursor;
    }
    if !buttons.pressed(MouseButton::Left) {
        *grab = None;
    }
    if let (Some(from), Some(to)) = (*grab, cursor) {
        next = next.dragged(to - from, window.height());
        *grab = Some(to);
    }
    if !over_panel && scroll.delta.y != 0.0 {
        let steps = match scroll.unit {
            MouseScrollUnit::Line => scroll.delta.y,
            MouseScrollUnit::Pixel => scroll.delta.y / 50.0,
        };
        next = next.zoomed(steps);
    }
    if !ctx.egui_wants_keyboard_input() {
        let turn = |k: KeyCode| if keys.just_pressed(k) { 5.0 } else { 0.0 };
        next.yaw_deg += turn(KeyCode::ArrowRight) - turn(KeyCode::ArrowLeft);
        next.pitch_deg += turn(KeyCode::ArrowUp) - turn(KeyCode::ArrowDown);
        let zoom = |k: KeyCode| if keys.just_pressed(k) { 1.0 } else { 0.0 };
        next = next
            .zoomed(zoom(KeyCode::Equal) + zoom(KeyCode::NumpadAdd))
            .zoomed(-zoom(KeyCode::Minus) - zoom(KeyCode::NumpadSubtract));
    }
    let next = next.clamped();
    if next != *look {
        *look = next;
    }
    Ok(())
}

/// The look camera's rotation and field of view from the [`Look`].
fn follow_look(
    look: Res<Look>,
    rig: Res<SceneRig>,
    mut cameras: Query<(&mut Transform, &mut Projection), With<LookCamera>>,
) {
    if !look.is_changed() {
        return;
    }
    for (mut t, mut p) in &mut cameras {
        t.rotation = look.rotation(front_rotation(&rig));
        if let Projection::Perspective(pp) = &mut *p {
            pp.fov = look.fov_deg.to_radians();
        }
    }
}

/// Render only the faces the window's view shows.
fn cull_faces(
    look: Res<Look>,
    rig: Res<SceneRig>,
    windows: Query<Ref<Window>>,
    mut faces: Query<(&mut Camera, &ViewIndex), With<PhotoCamera>>,
) {
    // Only when the view turns, zooms or changes shape (and at start, when all are new).
    if !look.is_changed() && !windows.iter().any(|w| w.is_changed()) {
        return;
    }
    let aspect = windows
        .iter()
        .next()
        .map_or(16.0 / 9.0, |w| w.width() / w.height().max(1.0));
    let rotations: Vec<Quat> = rig
        .0
        .views
        .iter()
        .map(|v| v.bevy_camera_rotation())
        .collect();
    let seen = visible_faces(
        look.rotation(front_rotation(&rig)),
        look.fov_deg,
        aspect,
        &rotations,
    );
    for (mut camera, view) in &mut faces {
        let active = seen.get(view.0).copied().unwrap_or(true);
        if camera.is_active != active {
            camera.is_active = active;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reconstruct::panorama::FACES;

    /// Cube face cameras as a level panorama rig has them: the faces' axes in Bevy's camera
    /// convention (x right, y up, looking along -z) in a world whose front is -z.
    fn cube() -> Vec<Quat> {
        // The panorama frame (x right, y down, z forward) to Bevy's world (x right, y up, z back).
        let to_world = Mat3::from_diagonal(Vec3::new(1.0, -1.0, -1.0));
        FACES
            .iter()
            .map(|f| {
                let cam = Mat3::from_cols(
                    to_world * f.right,
                    to_world * -f.down,
                    to_world * -f.forward,
                );
                Quat::from_mat3(&cam).normalize()
            })
            .collect()
    }

    #[test]
    fn the_view_turns_right_with_yaw_and_up_with_pitch() {
        let faces = cube();
        let front = faces[0];
        let centre = |l: Look| l.rotation(front) * Vec3::NEG_Z;
        let ahead = centre(Look::default());
        assert!((ahead - Vec3::NEG_Z).length() < 1e-5, "{ahead}");
        let right = centre(Look {
            yaw_deg: 90.0,
            ..default()
        });
        assert!((right - Vec3::X).length() < 1e-5, "{right}");
        assert_eq!(face_of(right, &faces), 1, "the right face");
        let up = centre(Look {
            pitch_deg: 60.0,
            ..default()
        });
        assert!((up.y - 60f32.to_radians().sin()).abs() < 1e-5, "{up}");
        assert_eq!(face_of(Vec3::Y, &faces), 4, "the up face");
        assert_eq!(face_of(Vec3::NEG_Y, &faces), 5, "the down face");
        assert_eq!(face_of(Vec3::Z, &faces), 2, "the back face");
        assert_eq!(face_of(Vec3::NEG_X, &faces), 3, "the left face");
    }

    #[test]
    fn dragging_moves_the_picture_with_the_pointer_and_angles_stay_in_range() {
        let l = Look::default();
        // A drag across the window's height to the right turns the view a field of view left.
        let d = l.dragged(Vec2::new(720.0, 0.0), 720.0);
        assert!((d.yaw_deg + 70.0).abs() < 1e-4, "{d:?}");
        // Dragging down looks up.
        let d = l.dragged(Vec2::new(0.0, 72.0), 720.0);
        assert!((d.pitch_deg - 7.0).abs() < 1e-4, "{d:?}");
        // Round the back: yaw wraps, pitch stops short of straight up.
        let d = Look {
            yaw_deg: 170.0,
            pitch_deg: 80.0,
            ..l
        }
        .dragged(Vec2::new(-360.0, 720.0), 720.0);
        assert!((d.yaw_deg + 155.0).abs() < 1e-3, "{d:?}");
        assert_eq!(d.pitch_deg, 89.0);
        assert_eq!(l.zoomed(100.0).fov_deg, FOV_RANGE.0);
        assert_eq!(l.zoomed(-100.0).fov_deg, FOV_RANGE.1);
        assert!((l.zoomed(1.0).fov_deg - 63.0).abs() < 1e-4);
    }

    #[test]
    fn only_the_faces_in_view_are_rendered() {
        let faces = cube();
        let front = faces[0];
        let seen = |l: Look| -> Vec<usize> {
            let s = visible_faces(l.rotation(front), l.fov_deg, 16.0 / 9.0, &faces);
            (0..6).filter(|&i| s[i]).collect()
        };
        assert_eq!(
            seen(Look::default().zoomed(5.0)),
            vec![0],
            "narrow, straight ahead"
        );
        // 70 degrees high at 16:9 is about 102 degrees across: both side neighbours show.
        assert_eq!(seen(Look::default()), vec![0, 1, 3]);
        let corner = Look {
            yaw_deg: 45.0,
            fov_deg: 40.0,
            ..default()
        };
        assert_eq!(seen(corner), vec![0, 1], "across the front-right seam");
        let up = Look {
            pitch_deg: 50.0,
            fov_deg: 40.0,
            ..default()
        };
        assert_eq!(seen(up), vec![0, 4]);
    }
}
