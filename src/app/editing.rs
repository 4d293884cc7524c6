//! The scene editor in the live window (`view`, photos and scene folders): a panel over the
//! [`crate::editor::Editor`] model and a brush on the photo.
//!
//! Systems: [`editor_panel`] (egui: tools, camera, sun, undo, redo, save, the label overlay),
//! [`shortcuts`] (P paint on/off, L labels shown, G ground grid shown, 1-5 the label, Ctrl+Z
//! undo, Ctrl+Y redo, Ctrl+S save),
//! [`brush`] (paints where the left button is held on the photo, outside the panels) and
//! [`rebuild_ground`] (after an edit: the BEV grid, fields, lanes and lights anew, and the
//! crowd and traffic placed again on them).
//!
//! Camera and horizon edits move the ground plane in the model (saved, and drawn live as a
//! metric grid on the new plane, 1 m cells); the running simulation takes them when the saved
//! scene is opened again.

use std::path::PathBuf;

use bevy::prelude::*;
use bevy_egui::{EguiContexts, egui};

use crate::editor::{Edit, Editor};
use crate::render::plugin::PhotoCamera;
use crate::render::projection::PhotoProjection;
use crate::scene::{Label, LightKind};
use crate::simulate::ground::ground_from_scene;
use crate::simulate::{Car, CrowdFields, Pedestrian, SimSettings};

/// Labels a person paints, with their overlay colours.
const PAINTABLE: [(Label, &str, [u8; 3]); 5] = [
    (Label::Walkable, "walkable", [60, 200, 90]),
    (Label::Drivable, "drivable", [80, 110, 230]),
    (Label::Crosswalk, "crosswalk", [240, 220, 60]),
    (Label::Obstacle, "obstacle", [230, 80, 60]),
    (Label::Building, "building", [170, 90, 200]),
];

#[derive(Resource)]
pub struct EditorState {
    pub editor: Editor,
    pub save_to: PathBuf,
    pub painting: bool,
    pub label: Label,
    pub radius: f32,
    pub overlay: bool,
    /// The 1 m grid on the ground plane (turned on by a camera edit).
    pub grid: bool,
    pub message: String,
    /// An edit was taken: the ground is rebuilt.
    pub dirty: bool,
    overlay_texture: Option<egui::TextureHandle>,
    overlay_stale: bool,
    last_paint: Option<Vec2>,
}

impl EditorState {
    pub fn new(editor: Editor, save_to: PathBuf) -> Self {
        Self {
            editor,
            save_to,
            painting: false,
            label: Label::Walkable,
            radius: 8.0,
            overlay: false,
            grid: false,
            message: String::new(),
            dirty: false,
            overlay_texture: None,
            overlay_stale: true,
            last_paint: None,
        }
    }

    /// Save the scene folder (atomically), saying where or why not.
    pub fn save(&mut self) {
        self.message = match self.editor.save(&self.save_to) {
            Ok(()) => format!("saved {}", self.save_to.display()),
            Err(e) => format!("not saved: {e:#}"),
        };
        tracing::info!("scene editor: {}", self.message);
    }

    pub fn undo(&mut self) {
        if self.editor.undo() {
            self.dirty = true;
            self.overlay_stale = true;
        }
    }

    pub fn redo(&mut self) {
        if self.editor.redo() {
            self.dirty = true;
            self.overlay_stale = true;
        }
    }

    /// Take an edit or say why not.
    pub fn apply(&mut self, edit: Edit) {
        match self.editor.apply(edit) {
            Ok(()) => {
                self.dirty = true;
                self.overlay_stale = true;
                self.message.clear();
            }
            Err(e) => self.message = format!("refused: {e}"),
        }
    }
}

/// The camera's pitch (down positive) and roll, degrees, from a ground plane.
fn pose_of(plane: &crate::scene::GroundPlane) -> (f32, f32) {
    let up = plane.up();
    ((-up.z).asin().to_degrees(), up.x.atan2(-up.y).to_degrees())
}

fn overlay_image(labels: &image::GrayImage) -> egui::ColorImage {
    let (w, h) = labels.dimensions();
    let mut rgba = Vec::with_capacity((w * h * 4) as usize);
    for p in labels.pixels() {
        match PAINTABLE.iter().find(|(l, _, _)| l.id() == p[0]) {
            Some((_, _, c)) => rgba.extend_from_slice(&[c[0], c[1], c[2], 110]),
            None => rgba.extend_from_slice(&[0, 0, 0, 0]),
        }
    }
    egui::ColorImage::from_rgba_unmultiplied([w as usize, h as usize], &rgba)
}

pub fn editor_panel(
    mut contexts: EguiContexts,
    mut state: ResMut<EditorState>,
    cameras: Query<&Projection, With<PhotoCamera>>,
) -> Result {
    let ctx = contexts.ctx_mut()?;
    let st = &mut *state;
    egui::Window::new("scene editor")
        .anchor(egui::Align2::RIGHT_TOP, [-10.0, 10.0])
        .resizable(false)
        .show(ctx, |ui| {
            ui.checkbox(
                &mut st.painting,
                "paint labels: left button on the photo (P)",
            );
            ui.horizontal_wrapped(|ui| {
                for (l, name, _) in PAINTABLE {
                    ui.selectable_value(&mut st.label, l, name);
                }
            });
            ui.add(egui::Slider::new(&mut st.radius, 1.0..=80.0).text("brush px"));
            ui.checkbox(&mut st.overlay, "show the labels (L)");
            ui.checkbox(&mut st.grid, "show the 1 m ground grid (G)");
            ui.separator();
            let meta = &st.editor.scene.meta;
            let mut height = meta.ground_plane.camera_height();
            let (mut pitch, mut roll) = pose_of(&meta.ground_plane);
            let h0 = height;
            let (p0, r0) = (pitch, roll);
            ui.add(egui::Slider::new(&mut height, 0.3..=20.0).text("camera height m"));
            ui.add(egui::Slider::new(&mut pitch, -30.0..=60.0).text("pitch deg"));
            ui.add(egui::Slider::new(&mut roll, -20.0..=20.0).text("roll deg"));
            let sun = meta.sun;
            let mut overcast = sun.kind == LightKind::Diffuse;
            let was_overcast = overcast;
            let (mut az, mut el) = sun_angles(&st.editor);
            let (az0, el0) = (az, el);
            ui.checkbox(&mut overcast, "overcast (soft light, no cast shadows)");
            ui.add_enabled(
                !overcast,
                egui::Slider::new(&mut az, -180.0..=180.0).text("sun azimuth deg"),
            );
            ui.add_enabled(
                !overcast,
                egui::Slider::new(&mut el, 1.0..=90.0).text("sun elevation deg"),
            );
            if (height - h0).abs() > 1e-3 {
                st.grid = true;
                st.apply(Edit::CameraHeight(height));
            } else if (pitch - p0).abs() > 1e-3 || (roll - r0).abs() > 1e-3 {
                st.grid = true;
                st.apply(Edit::Horizon {
                    pitch_deg: pitch,
                    roll_deg: roll,
                });
            }
            if overcast != was_overcast || (az - az0).abs() > 1e-3 || (el - el0).abs() > 1e-3 {
                st.apply(Edit::Sun {
                    azimuth_deg: az,
                    elevation_deg: el,
                    overcast,
                });
            }
            ui.separator();
            let m = &st.editor.scene.meta;
            ui.label(format!(
                "{} lanes, {} crosswalks, {} origins",
                m.lanes.len(),
                m.crosswalks.len(),
                m.od_pool.len()
            ));
            ui.horizontal(|ui| {
                if ui
                    .add_enabled(st.editor.can_undo(), egui::Button::new("undo"))
                    .clicked()
                {
                    st.undo();
                }
                if ui
                    .add_enabled(st.editor.can_redo(), egui::Button::new("redo"))
                    .clicked()
                {
                    st.redo();
                }
                if ui.button("save").clicked() {
                    st.save();
                }
            });
            if !st.message.is_empty() {
                ui.label(&st.message);
            }
        });
    // The label map over the photo, where the camera draws it.
    if st.overlay {
        if st.overlay_stale || st.overlay_texture.is_none() {
            let img = overlay_image(&st.editor.scene.labels);
            match &mut st.overlay_texture {
                Some(t) => t.set(img, egui::TextureOptions::NEAREST),
                None => {
                    st.overlay_texture =
                        Some(ctx.load_texture("labels", img, egui::TextureOptions::NEAREST))
                }
            }
            st.overlay_stale = false;
        }
        if let (Some(tex), Some(rect)) = (&st.overlay_texture, photo_rect(&cameras, ctx)) {
            egui::Area::new(egui::Id::new("label overlay"))
                .order(egui::Order::Background)
                .fixed_pos(rect.min)
                .interactable(false)
                .show(ctx, |ui| {
                    ui.add(egui::Image::new((tex.id(), rect.size())));
                });
        }
    }
    // The metric grid on the (edited) ground plane.
    if let (true, Some(rect)) = (st.grid, photo_rect(&cameras, ctx)) {
        let scene = &st.editor.scene;
        let sx = rect.width() / scene.width() as f32;
        let to_screen =
            |p: Vec2| egui::pos2(rect.min.x + (p.x + 0.5) * sx, rect.min.y + (p.y + 0.5) * sx);
        let painter = ctx.layer_painter(egui::LayerId::background());
        let stroke = egui::Stroke::new(1.0, egui::Color32::from_white_alpha(90));
        for [a, b] in grid_lines(scene) {
            painter.line_segment([to_screen(a), to_screen(b)], stroke);
        }
    }
    Ok(())
}

/// The sun's azimuth and elevation (degrees) in the ground frame.
fn sun_angles(editor: &Editor) -> (f32, f32) {
    let frame = editor.scene.frame();
    let d = frame
        .dir_to_world(editor.scene.meta.sun.direction)
        .normalize();
    let el = d.y.asin().to_degrees();
    let az = d.x.atan2(-d.z).to_degrees();
    (az, el.max(1.0))
}

/// Where the photo lies in the window, in egui points.
fn photo_rect(
    cameras: &Query<&Projection, With<PhotoCamera>>,
    ctx: &egui::Context,
) -> Option<egui::Rect> {
    let Projection::Custom(c) = cameras.iter().next()? else {
        return None;
    };
    let p = c.get::<PhotoProjection>()?;
    let m = p.mapping();
    let ppp = ctx.pixels_per_point();
    let size = p.photo_size.as_vec2() * m.scale / ppp;
    let min = m.offset / ppp;
    Some(egui::Rect::from_min_size(
        egui::pos2(min.x, min.y),
        egui::vec2(size.x, size.y),
    ))
}

/// Keyboard shortcuts (unless a text field has the keyboard).
pub fn shortcuts(
    mut contexts: EguiContexts,
    mut state: ResMut<EditorState>,
    keys: Res<ButtonInput<KeyCode>>,
) -> Result {
    if contexts.ctx_mut()?.egui_wants_keyboard_input() {
        return Ok(());
    }
    // Held, or pressed and let go within this frame (a slow frame sees both).
    let ctrl_keys = [KeyCode::ControlLeft, KeyCode::ControlRight];
    let ctrl = keys.any_pressed(ctrl_keys)
        || keys.any_just_pressed(ctrl_keys)
        || keys.any_just_released(ctrl_keys);
    if ctrl && keys.just_pressed(KeyCode::KeyS) {
        state.save();
    } else if ctrl && keys.just_pressed(KeyCode::KeyZ) {
        state.undo();
    } else if ctrl && keys.just_pressed(KeyCode::KeyY) {
        state.redo();
    }
    if !ctrl && keys.just_pressed(KeyCode::KeyP) {
        state.painting = !state.painting;
        // Painting blind is no use: the labels show while the brush is on.
        state.overlay |= state.painting;
    }
    if !ctrl && keys.just_pressed(KeyCode::KeyL) {
        state.overlay = !state.overlay;
    }
    if !ctrl && keys.just_pressed(KeyCode::KeyG) {
        state.grid = !state.grid;
    }
    let digits = [
        KeyCode::Digit1,
        KeyCode::Digit2,
        KeyCode::Digit3,
        KeyCode::Digit4,
        KeyCode::Digit5,
    ];
    for (key, (label, _, _)) in digits.iter().zip(PAINTABLE) {
        if !ctrl && keys.just_pressed(*key) {
            state.label = label;
        }
    }
    Ok(())
}

/// Paint where the left button is held on the photo (not over a panel).
pub fn brush(
    mut contexts: EguiContexts,
    mut state: ResMut<EditorState>,
    buttons: Res<ButtonInput<MouseButton>>,
    windows: Query<&Window>,
    cameras: Query<&Projection, With<PhotoCamera>>,
) -> Result {
    if !state.painting || !buttons.pressed(MouseButton::Left) {
        if state.last_paint.take().is_some() {
            state.editor.end_stroke();
        }
        return Ok(());
    }
    let over_panel = contexts.ctx_mut()?.is_pointer_over_egui();
    let Some(cursor) = windows
        .iter()
        .next()
        .and_then(|w| w.physical_cursor_position())
    else {
        return Ok(());
    };
    let Some(Projection::Custom(c)) = cameras.iter().next() else {
        return Ok(());
    };
    let Some(p) = c.get::<PhotoProjection>() else {
        return Ok(());
    };
    if over_panel {
        return Ok(());
    }
    let m = p.mapping();
    let photo_px = (cursor - Vec2::splat(0.5) - m.offset) / m.scale;
    // The stroke goes on from where the pointer was last frame.
    let from = state.last_paint.unwrap_or(photo_px);
    if state.last_paint.is_some() && from.distance(photo_px) < 0.25 * state.radius {
        return Ok(());
    }
    state.last_paint = Some(photo_px);
    let (label, radius) = (state.label, state.radius);
    match state.editor.stroke(label, from, photo_px, radius) {
        Ok(()) => {
            state.dirty = true;
            state.overlay_stale = true;
            state.message.clear();
        }
        Err(e) => state.message = format!("refused: {e}"),
    }
    Ok(())
}

/// After an edit: the simulation's ground from the edited scene, and agents placed anew.
pub fn rebuild_ground(
    mut commands: Commands,
    mut state: ResMut<EditorState>,
    settings: Res<SimSettings>,
    agents: Query<Entity, Or<(With<Pedestrian>, With<Car>)>>,
    mut last: Local<Option<f64>>,
    time: Res<Time<Real>>,
) {
    // At most a few rebuilds a second while a brush moves (each is well under a second).
    let now = time.elapsed_secs_f64();
    if !state.dirty || last.is_some_and(|t| now - t < 0.25) {
        return;
    }
    *last = Some(now);
    state.dirty = false;
    let ground = ground_from_scene(&state.editor.scene, &settings);
    for e in &agents {
        commands.entity(e).despawn();
    }
    commands.insert_resource(ground);
    commands.insert_resource(CrowdFields::default());
    commands.run_system_cached(crate::simulate::spawn::init_lights);
    commands.run_system_cached(crate::simulate::spawn::populate);
}

/// A metric grid on the edited ground plane (1 m cells, to 20 m ahead), in photo pixels: the
/// lines a person checks against the street's own lines.
fn grid_lines(scene: &crate::scene::Scene) -> Vec<[Vec2; 2]> {
    let plane = scene.meta.ground_plane;
    let k = scene.meta.intrinsics;
    let frame = crate::scene::GroundFrame::new(&plane);
    let project = |x: f32, z: f32| -> Option<Vec2> {
        let c = frame.to_camera(Vec3::new(x, 0.0, z));
        (c.z > 0.3).then(|| Vec2::new(k.fx * c.x / c.z + k.cx, k.fy * c.y / c.z + k.cy))
    };
    let mut lines = Vec::new();
    let mut segment = |a: (f32, f32), b: (f32, f32)| {
        // In short pieces, so that a line partly behind the camera is still drawn.
        for t in 0..20 {
            let (t0, t1) = (t as f32 / 20.0, (t + 1) as f32 / 20.0);
            let p = |t: f32| (a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t);
            if let (Some(p0), Some(p1)) = (project(p(t0).0, p(t0).1), project(p(t1).0, p(t1).1)) {
                lines.push([p0, p1]);
            }
        }
    };
    for i in -10..=10 {
        segment((i as f32, 0.0), (i as f32, -20.0));
    }
    for j in 1..=20 {
        segment((-10.0, -(j as f32)), (10.0, -(j as f32)));
    }
    lines
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_grid_lies_on_the_ground_below_the_horizon() {
        let scene = crate::demo::render(&crate::demo::DemoParams {
            width: 160,
            height: 90,
            ..Default::default()
        });
        let lines = grid_lines(&scene);
        assert!(lines.len() > 100);
        let k = scene.meta.intrinsics;
        for [a, _] in &lines {
            // Each point is on the plane: its ground point is where the grid says.
            let horizon = scene.meta.ground_plane.horizon_row(&k, a.x).unwrap();
            assert!(a.y > horizon, "{a} above the horizon {horizon}");
        }
        let (pitch, roll) = pose_of(&scene.meta.ground_plane);
        let back = crate::scene::GroundPlane::from_pose(
            scene.meta.ground_plane.camera_height(),
            pitch.to_radians(),
            roll.to_radians(),
        );
        assert!((back.normal() - scene.meta.ground_plane.normal()).length() < 1e-4);
    }
}
