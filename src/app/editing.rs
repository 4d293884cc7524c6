//! The scene editor in the live window (`view`, photos and scene folders): a panel over the
//! [`crate::editor::Editor`] model and a brush on the photo.
//!
//! Systems: [`editor_panel`] (egui: the brush, the click tools (lane, crosswalk, origin,
//! erase), the drag tools (points, horizon, a shadow), camera, sun, the street's kind, undo,
//! redo, save, the label overlay, the shapes drawn over the photo), [`shortcuts`] (P paint
//! on/off, L labels shown, G ground grid shown, M move points, H drag the horizon, 1-5 the
//! label, Ctrl+Z undo, Ctrl+Y redo, Ctrl+S save), [`brush`] (the left button on the photo,
//! outside the panels: paints, clicks with a click tool, drags with a drag tool; a drag is one
//! undo step) and [`rebuild_ground`] (after an edit: the BEV grid, fields, lanes and lights
//! anew, and the crowd and traffic placed again on them).
//!
//! [`follow_edits`] takes camera, horizon and sun edits into the picture at once (the camera's
//! pose, the backdrop's depth, the sun and the shadow occluder); the 1 m grid shows the ground
//! plane while it is moved.

use std::path::PathBuf;

use bevy::prelude::*;
use bevy_egui::{EguiContexts, egui};

use crate::editor::{Edit, Editor, Point, horizon_through, shadow_azimuth};
use crate::render::plugin::PhotoCamera;
use crate::render::projection::PhotoProjection;
use crate::scene::street::StreetKind;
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

/// What a click on the photo does (besides the brush).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Tool {
    /// Clicks do nothing.
    Look,
    /// Clicks add a lane's points in driving order; Enter ends it.
    Lane,
    /// Clicks add a crosswalk's corners; Enter ends it.
    Crosswalk,
    /// A click adds an origin/destination.
    Origin,
    /// A click removes the lane, crosswalk or origin under it.
    Erase,
    /// A click picks the lane under it: its speed limit and direction can then be set.
    PickLane,
    /// Drag a lane's point, a crosswalk's corner or an origin.
    Move,
    /// Drag the horizon: its middle moves it up and down (pitch), an end turns it (roll).
    Horizon,
    /// Drag a shadow on the ground, from a thing's foot along its shadow: the sun's azimuth.
    Shadow,
}

/// What a drag with [`Tool::Move`], [`Tool::Horizon`] or [`Tool::Shadow`] holds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Grab {
    Point(Point),
    /// The horizon's ends (photo pixels at the left and right edges) when grabbed, where it
    /// was grabbed, and which ends follow the pointer (left, right).
    Horizon {
        left: Vec2,
        right: Vec2,
        from: Vec2,
        ends: (bool, bool),
    },
    /// The shadow's start (photo pixel) and where the pointer is.
    Shadow {
        from: Vec2,
        to: Vec2,
    },
}

#[derive(Resource)]
pub struct EditorState {
    pub tool: Tool,
    /// The points of a lane or crosswalk being drawn (photo pixels).
    pub pending: Vec<Vec2>,
    /// Speed limit of lanes drawn, m/s.
    pub lane_speed: f32,
    pub editor: Editor,
    pub save_to: PathBuf,
    pub painting: bool,
    pub label: Label,
    pub radius: f32,
    pub overlay: bool,
    /// The 1 m grid on the ground plane (turned on by a camera edit).
    pub grid: bool,
    pub message: String,
    /// Saves asked for so far (each said in the message; `view --events` logs them).
    pub saves: u32,
    /// An edit was taken: the ground is rebuilt.
    pub dirty: bool,
    /// A drag of a point, the horizon or a shadow in progress.
    pub grab: Option<Grab>,
    /// The lane picked with [`Tool::PickLane`].
    pub picked_lane: Option<usize>,
    overlay_texture: Option<egui::TextureHandle>,
    overlay_stale: bool,
    last_paint: Option<Vec2>,
}

impl EditorState {
    pub fn new(editor: Editor, save_to: PathBuf) -> Self {
        Self {
            tool: Tool::Look,
            pending: Vec::new(),
            lane_speed: 11.0,
            editor,
            save_to,
            painting: false,
            label: Label::Walkable,
            radius: 8.0,
            overlay: false,
            grid: false,
            message: String::new(),
            saves: 0,
            dirty: false,
            grab: None,
            picked_lane: None,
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
        self.saves += 1;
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

    /// End the lane or crosswalk being drawn.
    pub fn finish_shape(&mut self) {
        let points = std::mem::take(&mut self.pending);
        match self.tool {
            Tool::Lane => self.apply(Edit::AddLane {
                pixels: points,
                speed_limit: self.lane_speed,
            }),
            Tool::Crosswalk => self.apply(Edit::AddCrosswalk(points)),
            _ => {}
        }
    }

    /// A click on the photo with the current tool.
    pub fn click(&mut self, px: Vec2) {
        match self.tool {
            Tool::Look => {}
            Tool::Lane | Tool::Crosswalk => self.pending.push(px),
            Tool::Origin => self.apply(Edit::AddOrigin(px)),
            Tool::Erase => match nearest_shape(&self.editor.scene, px) {
                Some(edit) => self.apply(edit),
                None => self.message = "nothing to erase there".into(),
            },
            Tool::PickLane => {
                self.picked_lane = nearest_lane(&self.editor.scene, px);
                if self.picked_lane.is_none() {
                    self.message = "no lane there".into();
                }
            }
            Tool::Move => {
                self.grab = nearest_point(&self.editor.scene, px).map(Grab::Point);
                if self.grab.is_none() {
                    self.message = "no lane point, crosswalk corner or origin there".into();
                }
            }
            Tool::Horizon => {
                let scene = &self.editor.scene;
                let (k, plane) = (scene.meta.intrinsics, scene.meta.ground_plane);
                let w = scene.width() as f32 - 1.0;
                let end = |x: f32| plane.horizon_row(&k, x).map(|y| Vec2::new(x, y));
                if let (Some(left), Some(right)) = (end(0.0), end(w)) {
                    let t = px.x / w.max(1.0);
                    self.grab = Some(Grab::Horizon {
                        left,
                        right,
                        from: px,
                        ends: (t < 0.75, t > 0.25),
                    });
                }
            }
            Tool::Shadow => {
                let scene = &self.editor.scene;
                self.grab = scene
                    .meta
                    .ground_plane
                    .intersect(&scene.meta.intrinsics, px)
                    .map(|_| Grab::Shadow { from: px, to: px });
                if self.grab.is_none() {
                    self.message = "start the shadow on the ground, at a thing's foot".into();
                }
            }
        }
    }

    /// The pointer moved to `px` while a drag holds something.
    pub fn drag_to(&mut self, px: Vec2) {
        let Some(grab) = self.grab else {
            return;
        };
        let scene = &self.editor.scene;
        let edit = match grab {
            Grab::Point(point) => Edit::MovePoint { point, to: px },
            Grab::Horizon {
                left,
                right,
                from,
                ends,
            } => {
                let dy = Vec2::new(0.0, px.y - from.y);
                let l = if ends.0 { left + dy } else { left };
                let r = if ends.1 { right + dy } else { right };
                let Some((pitch_deg, roll_deg)) = horizon_through(&scene.meta.intrinsics, l, r)
                else {
                    return;
                };
                self.grid = true;
                Edit::Horizon {
                    pitch_deg,
                    roll_deg,
                }
            }
            Grab::Shadow { from, .. } => {
                self.grab = Some(Grab::Shadow { from, to: px });
                let Some(azimuth_deg) = shadow_azimuth(scene, from, px) else {
                    return;
                };
                let sun = scene.meta.sun;
                let elevation_deg = if sun.kind == LightKind::Directional {
                    crate::reconstruct::sun::angles(&sun, &scene.meta.ground_plane).1
                } else {
                    45.0
                };
                Edit::Sun {
                    azimuth_deg,
                    elevation_deg: elevation_deg.max(1.0),
                    overcast: false,
                }
            }
        };
        self.drag(edit);
    }

    /// The drag is over.
    pub fn release(&mut self) {
        self.grab = None;
        self.editor.end_gesture();
    }

    /// Take an edit or say why not.
    pub fn apply(&mut self, edit: Edit) {
        let r = self.editor.apply(edit);
        self.taken(r);
    }

    /// Take an edit made while dragging (one undo step per drag) or say why not.
    pub fn drag(&mut self, edit: Edit) {
        let r = self.editor.drag(edit);
        self.taken(r);
    }

    fn taken(&mut self, r: Result<(), crate::editor::Refused>) {
        match r {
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
    if st.grab.is_none() && !ctx.input(|i| i.pointer.any_down()) {
        st.editor.end_gesture();
    }
    egui::Window::new("scene editor")
        .anchor(egui::Align2::RIGHT_TOP, [-10.0, 10.0])
        .resizable(false)
        .show(ctx, |ui| {
            // Undo, redo and save first: always in the same place, whatever the tools show.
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
            let tool_before = st.tool;
            ui.horizontal_wrapped(|ui| {
                ui.label("click:");
                ui.selectable_value(&mut st.tool, Tool::Look, "look");
                ui.selectable_value(&mut st.tool, Tool::Lane, "lane");
                ui.selectable_value(&mut st.tool, Tool::Crosswalk, "crosswalk");
                ui.selectable_value(&mut st.tool, Tool::Origin, "origin");
                ui.selectable_value(&mut st.tool, Tool::Erase, "erase");
                ui.selectable_value(&mut st.tool, Tool::PickLane, "pick a lane");
            });
            ui.horizontal_wrapped(|ui| {
                ui.label("drag:");
                ui.selectable_value(&mut st.tool, Tool::Move, "points (M)");
                ui.selectable_value(&mut st.tool, Tool::Horizon, "horizon (H)");
                ui.selectable_value(&mut st.tool, Tool::Shadow, "a shadow");
            });
            if st.tool != tool_before {
                st.pending.clear();
                st.painting = false;
            }
            if st.tool == Tool::Lane {
                ui.add(egui::Slider::new(&mut st.lane_speed, 3.0..=25.0).text("lane m/s"));
            }
            let lanes = st.editor.scene.meta.lanes.len();
            if let Some(i) = st
                .picked_lane
                .filter(|&i| st.tool == Tool::PickLane && i < lanes)
            {
                let mut speed = st.editor.scene.meta.lanes[i].speed_limit;
                let before = speed;
                ui.horizontal(|ui| {
                    ui.label(format!("lane {i}:"));
                    ui.add(egui::Slider::new(&mut speed, 1.0..=40.0).text("m/s"));
                });
                if (speed - before).abs() > 1e-3 {
                    st.drag(Edit::LaneSpeed {
                        lane: i,
                        speed_limit: speed,
                    });
                }
                if ui.button("reverse its direction").clicked() {
                    st.apply(Edit::ReverseLane(i));
                }
            }
            if matches!(st.tool, Tool::Lane | Tool::Crosswalk) {
                ui.label(format!(
                    "{} points: Enter ends, Esc drops them",
                    st.pending.len()
                ));
            }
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
            let (mut az, mut el) = crate::reconstruct::sun::angles(&sun, &meta.ground_plane);
            el = el.max(1.0);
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
            // A slider dragged is one undo step (the gesture ends when the button is let go).
            if (height - h0).abs() > 1e-3 {
                st.grid = true;
                st.drag(Edit::CameraHeight(height));
            } else if (pitch - p0).abs() > 1e-3 || (roll - r0).abs() > 1e-3 {
                st.grid = true;
                st.drag(Edit::Horizon {
                    pitch_deg: pitch,
                    roll_deg: roll,
                });
            }
            if overcast != was_overcast || (az - az0).abs() > 1e-3 || (el - el0).abs() > 1e-3 {
                st.drag(Edit::Sun {
                    azimuth_deg: az,
                    elevation_deg: el,
                    overcast,
                });
            }
            ui.separator();
            // The street's kind, where the reconstruction's call was wrong.
            let street = st.editor.scene.meta.street;
            let mut kind = street;
            ui.horizontal(|ui| {
                ui.label("street:");
                for (k, name) in [
                    (StreetKind::Road, "road"),
                    (StreetKind::Shared, "shared"),
                    (StreetKind::Path, "path"),
                    (StreetKind::Pedestrian, "pedestrian"),
                ] {
                    ui.selectable_value(&mut kind, k, name);
                }
            });
            if kind != street {
                st.apply(Edit::Street(kind));
            }
            let m = &st.editor.scene.meta;
            ui.label(format!(
                "{} lanes, {} crosswalks, {} origins",
                m.lanes.len(),
                m.crosswalks.len(),
                m.od_pool.len()
            ));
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
    let Some(rect) = photo_rect(&cameras, ctx) else {
        return Ok(());
    };
    // Photo pixels (centres at integers) to points on the screen.
    let sx = rect.width() / st.editor.scene.width() as f32;
    let to_screen =
        |p: Vec2| egui::pos2(rect.min.x + (p.x + 0.5) * sx, rect.min.y + (p.y + 0.5) * sx);
    let painter = ctx.layer_painter(egui::LayerId::background());
    // The metric grid on the (edited) ground plane.
    if st.grid {
        let stroke = egui::Stroke::new(1.0, egui::Color32::from_white_alpha(90));
        for [a, b] in grid_lines(&st.editor.scene) {
            painter.line_segment([to_screen(a), to_screen(b)], stroke);
        }
    }
    // Lanes, crosswalks and origins while a drawing tool is chosen (or the labels shown).
    if st.tool != Tool::Look || st.overlay {
        draw_shapes(st, &painter, &to_screen);
    }
    let scene = &st.editor.scene;
    let (k, plane) = (scene.meta.intrinsics, scene.meta.ground_plane);
    match (st.tool, st.grab) {
        (Tool::Horizon, _) => {
            let w = scene.width() as f32 - 1.0;
            if let (Some(l), Some(r)) = (plane.horizon_row(&k, 0.0), plane.horizon_row(&k, w)) {
                let stroke = egui::Stroke::new(2.0, egui::Color32::from_rgb(255, 150, 40));
                let (a, b) = (to_screen(Vec2::new(0.0, l)), to_screen(Vec2::new(w, r)));
                painter.line_segment([a, b], stroke);
                // The handles: ends turn the horizon, the middle moves it.
                for p in [a, b, a + (b - a) * 0.5] {
                    painter.circle_stroke(p, 6.0, stroke);
                }
            }
        }
        (Tool::Move, _) => {
            let handle = egui::Stroke::new(1.5, egui::Color32::WHITE);
            for p in points(scene)
                .into_iter()
                .filter_map(|(_, p)| to_pixel(&k, p))
            {
                painter.circle_stroke(to_screen(p), 4.0, handle);
            }
        }
        (Tool::Shadow, Some(Grab::Shadow { from, to })) => {
            let stroke = egui::Stroke::new(3.0, egui::Color32::from_rgb(40, 40, 60));
            painter.line_segment([to_screen(from), to_screen(to)], stroke);
            painter.circle_filled(to_screen(from), 4.0, egui::Color32::WHITE);
        }
        _ => {}
    }
    Ok(())
}

/// Where the photo lies in the window, in egui points.
fn photo_rect(
    cameras: &Query<&Projection, With<PhotoCamera>>,
    ctx: &egui::Context,
) -> Option<egui::Rect> {
    let p = PhotoProjection::of(cameras.iter().next()?)?;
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
    if keys.just_pressed(KeyCode::Enter) {
        state.finish_shape();
    }
    if keys.just_pressed(KeyCode::Escape) {
        state.pending.clear();
    }
    if !ctrl && keys.just_pressed(KeyCode::KeyP) {
        state.painting = !state.painting;
        state.tool = Tool::Look;
        // Painting blind is no use: the labels show while the brush is on.
        state.overlay |= state.painting;
    }
    if !ctrl && keys.just_pressed(KeyCode::KeyL) {
        state.overlay = !state.overlay;
    }
    if !ctrl && keys.just_pressed(KeyCode::KeyG) {
        state.grid = !state.grid;
    }
    for (key, tool) in [(KeyCode::KeyM, Tool::Move), (KeyCode::KeyH, Tool::Horizon)] {
        if !ctrl && keys.just_pressed(key) {
            state.tool = if state.tool == tool { Tool::Look } else { tool };
            state.painting = false;
            state.pending.clear();
        }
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

/// A point in camera coordinates to photo pixels.
fn to_pixel(k: &crate::scene::Intrinsics, p: Vec3) -> Option<Vec2> {
    if p.z > 0.05 { k.project(p) } else { None }
}

/// A segment in camera coordinates cut to what lies in front of the camera, in photo pixels.
fn segment_pixels(k: &crate::scene::Intrinsics, a: Vec3, b: Vec3) -> Option<[Vec2; 2]> {
    const NEAR: f32 = 0.3;
    if a.z < NEAR && b.z < NEAR {
        return None;
    }
    let cut = |p: Vec3, q: Vec3| {
        if p.z >= NEAR {
            p
        } else {
            p + (q - p) * ((NEAR - p.z) / (q.z - p.z))
        }
    };
    Some([to_pixel(k, cut(a, b))?, to_pixel(k, cut(b, a))?])
}

/// Every movable point of the scene's shapes (camera coordinates).
fn points(scene: &crate::scene::Scene) -> Vec<(Point, Vec3)> {
    let m = &scene.meta;
    let lanes = m.lanes.iter().enumerate().flat_map(|(lane, l)| {
        l.points
            .iter()
            .enumerate()
            .map(move |(point, &p)| (Point::Lane { lane, point }, p))
    });
    let crosswalks = m.crosswalks.iter().enumerate().flat_map(|(crosswalk, c)| {
        c.polygon
            .iter()
            .enumerate()
            .map(move |(corner, &p)| (Point::Crosswalk { crosswalk, corner }, p))
    });
    let origins = m
        .od_pool
        .iter()
        .enumerate()
        .map(|(i, &p)| (Point::Origin(i), p));
    lanes.chain(crosswalks).chain(origins).collect()
}

/// The lane nearest a click, within 12 px.
fn nearest_lane(scene: &crate::scene::Scene, px: Vec2) -> Option<usize> {
    match nearest_shape_of(scene, px, true) {
        Some(Edit::RemoveLane(i)) => Some(i),
        _ => None,
    }
}

/// The movable point nearest a click, within 12 px.
fn nearest_point(scene: &crate::scene::Scene, px: Vec2) -> Option<Point> {
    let k = &scene.meta.intrinsics;
    points(scene)
        .into_iter()
        .filter_map(|(id, p)| Some((id, to_pixel(k, p)?.distance(px))))
        .filter(|&(_, d)| d <= 12.0)
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(id, _)| id)
}

/// Distance from `p` to the segment a-b.
fn to_segment(p: Vec2, a: Vec2, b: Vec2) -> f32 {
    let ab = b - a;
    let t = ((p - a).dot(ab) / ab.length_squared().max(1e-9)).clamp(0.0, 1.0);
    p.distance(a + ab * t)
}

/// The removal of the origin, lane or crosswalk under a click (within 12 px), nearest first.
fn nearest_shape(scene: &crate::scene::Scene, px: Vec2) -> Option<Edit> {
    nearest_shape_of(scene, px, false)
}

/// [`nearest_shape`], of lanes only with `lanes_only`.
fn nearest_shape_of(scene: &crate::scene::Scene, px: Vec2, lanes_only: bool) -> Option<Edit> {
    let k = &scene.meta.intrinsics;
    let mut best: Option<(f32, Edit)> = None;
    let mut offer = |d: f32, e: Edit| {
        if d <= 12.0 && best.as_ref().is_none_or(|b| d < b.0) {
            best = Some((d, e));
        }
    };
    for (i, &o) in scene.meta.od_pool.iter().enumerate() {
        if let Some(q) = to_pixel(k, o).filter(|_| !lanes_only) {
            offer(q.distance(px), Edit::RemoveOrigin(i));
        }
    }
    for (i, lane) in scene.meta.lanes.iter().enumerate() {
        for w in lane.points.windows(2) {
            if let Some([a, b]) = segment_pixels(k, w[0], w[1]) {
                offer(to_segment(px, a, b), Edit::RemoveLane(i));
            }
        }
    }
    for (i, c) in scene.meta.crosswalks.iter().enumerate() {
        let pts: Vec<Vec2> = c.polygon.iter().filter_map(|&p| to_pixel(k, p)).collect();
        let n = pts.len();
        let inside = (0..n).fold(false, |inside, j| {
            let (a, b) = (pts[j], pts[(j + 1) % n]);
            if (a.y > px.y) != (b.y > px.y) && px.x < a.x + (px.y - a.y) / (b.y - a.y) * (b.x - a.x)
            {
                !inside
            } else {
                inside
            }
        });
        if inside && !lanes_only {
            offer(6.0, Edit::RemoveCrosswalk(i));
        }
    }
    best.map(|b| b.1)
}

/// The lanes (with their direction), crosswalks, origins and the shape being drawn, over the
/// photo.
fn draw_shapes(st: &EditorState, painter: &egui::Painter, to_screen: &dyn Fn(Vec2) -> egui::Pos2) {
    let scene = &st.editor.scene;
    let k = &scene.meta.intrinsics;
    let normal = egui::Stroke::new(2.0, egui::Color32::from_rgb(90, 160, 255));
    let picked = egui::Stroke::new(4.0, egui::Color32::from_rgb(160, 220, 255));
    for (i, l) in scene.meta.lanes.iter().enumerate() {
        let lane = if st.tool == Tool::PickLane && st.picked_lane == Some(i) {
            picked
        } else {
            normal
        };
        let segments: Vec<[Vec2; 2]> = l
            .points
            .windows(2)
            .filter_map(|w| segment_pixels(k, w[0], w[1]))
            .collect();
        for [a, b] in &segments {
            painter.line_segment([to_screen(*a), to_screen(*b)], lane);
        }
        // The driving direction: an arrow on the first segment in view, 40 px long.
        if let Some([a, b]) = segments.first() {
            let (a, b) = (to_screen(*a), to_screen(*b));
            let d = (b - a).normalized() * 40.0;
            painter.arrow(a, d, lane);
        }
    }
    let cross = egui::Stroke::new(2.0, egui::Color32::from_rgb(250, 220, 60));
    for c in &scene.meta.crosswalks {
        let pts: Vec<egui::Pos2> = c
            .polygon
            .iter()
            .filter_map(|&p| to_pixel(k, p))
            .map(to_screen)
            .collect();
        painter.add(egui::Shape::closed_line(pts, cross));
    }
    for &o in &scene.meta.od_pool {
        if let Some(q) = to_pixel(k, o) {
            painter.circle_filled(to_screen(q), 3.0, egui::Color32::from_rgb(80, 230, 120));
        }
    }
    let pending = egui::Stroke::new(2.0, egui::Color32::WHITE);
    for w in st.pending.windows(2) {
        painter.line_segment([to_screen(w[0]), to_screen(w[1])], pending);
    }
    for &p in &st.pending {
        painter.circle_filled(to_screen(p), 3.0, egui::Color32::WHITE);
    }
}

/// Paint where the left button is held on the photo (not over a panel); clicks for the tools.
pub fn brush(
    mut contexts: EguiContexts,
    mut state: ResMut<EditorState>,
    buttons: Res<ButtonInput<MouseButton>>,
    windows: Query<&Window>,
    cameras: Query<&Projection, With<PhotoCamera>>,
) -> Result {
    // The photo pixel under the pointer, unless a panel is.
    let pointer = if contexts.ctx_mut()?.is_pointer_over_egui() {
        None
    } else {
        windows
            .iter()
            .next()
            .and_then(|w| w.physical_cursor_position())
            .zip(cameras.iter().next())
            .and_then(|(cursor, projection)| {
                PhotoProjection::of(projection).map(|p| {
                    let m = p.mapping();
                    (cursor - Vec2::splat(0.5) - m.offset) / m.scale
                })
            })
    };
    let held = buttons.pressed(MouseButton::Left);
    if state.tool != Tool::Look {
        // A press (even one let go within a slow frame) clicks or grabs; holding drags.
        match pointer {
            Some(px) if buttons.just_pressed(MouseButton::Left) => state.click(px),
            Some(px) if held && state.grab.is_some() => state.drag_to(px),
            _ => {}
        }
        if !held && state.grab.is_some() {
            state.release();
        }
        return Ok(());
    }
    if !held || !state.painting {
        if state.last_paint.take().is_some() {
            state.release();
        }
        return Ok(());
    }
    let Some(photo_px) = pointer else {
        return Ok(());
    };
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
        if c.z > 0.3 { k.project(c) } else { None }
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
    fn clicks_draw_and_erase_lanes_and_origins() {
        let scene = crate::demo::render(&crate::demo::DemoParams {
            width: 160,
            height: 90,
            ..Default::default()
        });
        let road: Vec<Vec2> = scene
            .labels
            .enumerate_pixels()
            .filter(|(_, _, p)| p[0] == Label::Drivable.id())
            .map(|(x, y, _)| Vec2::new(x as f32, y as f32))
            .collect();
        let walk = scene
            .labels
            .enumerate_pixels()
            .find(|(_, y, p)| p[0] == Label::Walkable.id() && *y > 60)
            .map(|(x, y, _)| Vec2::new(x as f32, y as f32))
            .unwrap();
        let (lanes, origins) = (scene.meta.lanes.len(), scene.meta.od_pool.len());
        let mut st = EditorState::new(Editor::new(scene), PathBuf::from("x"));
        st.tool = Tool::Lane;
        st.click(road[road.len() - 1]);
        st.click(road[road.len() * 2 / 3]);
        st.finish_shape();
        assert_eq!(
            st.editor.scene.meta.lanes.len(),
            lanes + 1,
            "{}",
            st.message
        );
        // The lane just drawn is picked by a click on it.
        st.tool = Tool::PickLane;
        st.click(road[road.len() - 1]);
        assert_eq!(st.picked_lane, Some(lanes), "{}", st.message);
        st.tool = Tool::Origin;
        st.click(walk);
        assert_eq!(
            st.editor.scene.meta.od_pool.len(),
            origins + 1,
            "{}",
            st.message
        );
        // Erase the origin just made (the nearest thing under the click).
        st.tool = Tool::Erase;
        st.click(walk);
        assert_eq!(
            st.editor.scene.meta.od_pool.len(),
            origins,
            "{}",
            st.message
        );
        // A crosswalk needs three corners: two are refused, the scene unchanged.
        st.tool = Tool::Crosswalk;
        st.click(road[0]);
        st.click(road[1]);
        let n = st.editor.scene.meta.crosswalks.len();
        st.finish_shape();
        assert!(st.message.contains("three corners"), "{}", st.message);
        assert_eq!(st.editor.scene.meta.crosswalks.len(), n);
    }

    #[test]
    fn drags_move_a_lane_point_and_point_the_shadow() {
        let scene = crate::demo::render(&crate::demo::DemoParams {
            width: 160,
            height: 90,
            ..Default::default()
        });
        let k = scene.meta.intrinsics;
        let mut st = EditorState::new(Editor::new(scene), PathBuf::from("x"));
        // Grab lane 0's nearest point by a click on it and drag it along the road.
        let lane = st.editor.scene.meta.lanes[0].points.clone();
        let (j, at) = lane
            .iter()
            .enumerate()
            .filter_map(|(j, &p)| Some((j, to_pixel(&k, p)?)))
            .max_by(|a, b| a.1.y.total_cmp(&b.1.y))
            .unwrap();
        st.tool = Tool::Move;
        st.click(at);
        assert_eq!(
            st.grab,
            Some(Grab::Point(Point::Lane { lane: 0, point: j }))
        );
        let labels = &st.editor.scene.labels;
        let to = labels
            .enumerate_pixels()
            .filter(|(_, _, p)| p[0] == Label::Drivable.id())
            .map(|(x, y, _)| Vec2::new(x as f32, y as f32))
            .find(|p| (3.0..6.0).contains(&p.distance(at)))
            .expect("road near the lane's point");
        st.drag_to(at.lerp(to, 0.5).round());
        st.drag_to(to);
        st.release();
        let moved = st.editor.scene.meta.lanes[0].points[j];
        assert!(
            k.project(moved).unwrap().distance(to) < 0.01,
            "{}",
            st.message
        );
        assert!(st.editor.undo());
        assert_eq!(st.editor.scene.meta.lanes[0].points, lane, "one undo step");
        // A shadow dragged straight away from the camera: the sun is behind the camera.
        st.tool = Tool::Shadow;
        st.click(Vec2::new(80.0, 80.0));
        st.drag_to(Vec2::new(80.0, 60.0));
        st.release();
        let sun = st.editor.scene.meta.sun;
        let (az, _) = crate::reconstruct::sun::angles(&sun, &st.editor.scene.meta.ground_plane);
        assert!(
            (az.abs() - 180.0).abs() < 5.0,
            "azimuth {az}: {}",
            st.message
        );
        // The horizon tool grabs anywhere; a click above the photo's ground still grabs it.
        st.tool = Tool::Horizon;
        st.click(Vec2::new(80.0, 5.0));
        assert!(matches!(
            st.grab,
            Some(Grab::Horizon {
                ends: (true, true),
                ..
            })
        ));
    }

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

/// What the renderer last took from the edited scene: its ground plane and its sun.
#[derive(Default)]
pub struct Applied(Option<(crate::scene::GroundPlane, crate::scene::Sun)>);

/// Camera, horizon and sun edits in the picture at once: the photo camera's pose, the
/// backdrop's depth, the sun's direction and shadows, and the shadow occluder, from the edited
/// scene (label edits reach the simulation through [`rebuild_ground`]).
#[allow(clippy::too_many_arguments)]
pub fn follow_edits(
    mut commands: Commands,
    state: Res<EditorState>,
    mut applied: Local<Applied>,
    mut cameras: Query<&mut Transform, (With<PhotoCamera>, Without<DirectionalLight>)>,
    mut suns: Query<(&mut Transform, &mut DirectionalLight), Without<PhotoCamera>>,
    backdrops: Query<&MeshMaterial3d<crate::render::backdrop::BackdropMaterial>>,
    mut materials: ResMut<Assets<crate::render::backdrop::BackdropMaterial>>,
    mut images: ResMut<Assets<Image>>,
    named: Query<(Entity, &Name)>,
    mut meshes: ResMut<Assets<Mesh>>,
    mut standard: ResMut<Assets<StandardMaterial>>,
    mut tiles: Query<&mut crate::render::tiles::AgentTiles>,
    reflections: Option<Res<crate::render::environment::Reflections>>,
    mut environments: Query<&mut bevy::light::EnvironmentMapLight, With<PhotoCamera>>,
) {
    use crate::render::{backdrop, lighting, occluder};
    let scene = &state.editor.scene;
    let now = (scene.meta.ground_plane, scene.meta.sun);
    let Some(before) = applied.0 else {
        applied.0 = Some(now);
        return;
    };
    if before == now {
        return;
    }
    applied.0 = Some(now);
    let frame = scene.frame();
    if before.0 != now.0 {
        for mut t in &mut cameras {
            *t = Transform::from_translation(Vec3::Y * frame.height)
                .with_rotation(frame.bevy_camera_rotation());
        }
        let bytes = backdrop::depth_bytes(&scene.depth);
        for h in &backdrops {
            if let Some(depth) = materials.get(&h.0).map(|m| m.depth.clone())
                && let Some(mut img) = images.get_mut(&depth)
            {
                img.data = Some(bytes.clone());
            }
        }
        for mut t in &mut tiles {
            t.nearest = crate::render::tiles::nearest_surface(&scene.depth);
        }
        // What the agents reflect is the photo seen from the camera, which the plane's tilt turns.
        if reflections.is_some()
            && let Some(surroundings) = crate::render::environment::Surroundings::from_photos([(
                &scene.clean_plate,
                scene.meta.intrinsics,
                frame,
                Mat3::IDENTITY,
            )])
        {
            let specular = images.add(crate::render::environment::specular_cubemap(&surroundings));
            for mut env in &mut environments {
                env.specular_map = specular.clone();
            }
        }
    }
    // The sun (its direction in the world follows the ground frame too) and the occluder its
    // shadows come from.
    let sun = scene.meta.sun;
    let directional = sun.kind == LightKind::Directional;
    for (mut t, mut light) in &mut suns {
        *t = lighting::sun_transform(&sun, &frame);
        light.illuminance = lighting::illuminance(sun.intensity);
        light.shadow_maps_enabled = directional;
    }
    match reflections.as_deref() {
        // The sky's light is the environment map's diffuse part.
        Some(r) => {
            if let Some(mut img) = images.get_mut(&r.diffuse) {
                img.data = crate::render::environment::diffuse_cubemap(&sun).data;
            }
        }
        None => commands.insert_resource(lighting::ambient(&sun)),
    }
    for h in &backdrops {
        if let Some(mut m) = materials.get_mut(&h.0) {
            m.set_flag(backdrop::FLAG_SHADOWS, directional);
            m.params.shadow_ratio = sun.shadow_ratio;
            m.params.shadow_rgb = sun.shadow_rgb().extend(1.0);
        }
    }
    for (e, name) in &named {
        if name.as_str() == "shadow occluder" {
            commands.entity(e).despawn();
        }
    }
    let sheet = crate::scene::occluder::Occluder::from_scene(
        scene,
        &crate::scene::occluder::OccluderParams::default(),
    );
    occluder::spawn(
        &mut commands,
        &sheet,
        Quat::IDENTITY,
        &mut meshes,
        &mut standard,
    );
}
