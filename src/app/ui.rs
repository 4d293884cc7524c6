//! The live window's egui panel: play/pause, simulation speed, crowd size and spawn rate,
//! traffic size, the traffic-light override and each light's state, toggles for shadows and
//! occlusion, and a debug overlay: the bird's-eye view of the ground with lanes, crosswalks
//! coloured by their lights, goals, agents and the potential field of a chosen goal.

use bevy::prelude::*;
use bevy_egui::{EguiContexts, egui};

use crate::render::backdrop::{BackdropMaterial, FLAG_OCCLUSION, FLAG_SHADOWS};
use crate::scene::bev::{CROSSWALK, DRIVABLE, OBSTACLE, VISIBLE, WALKABLE};
use crate::simulate::lights::{CarSignal, LightMode};
use crate::simulate::pedestrians::ShowField;
use crate::simulate::{Car, CrowdFields, Ground, Motion, Pedestrian, SimSettings, TrafficLights};

#[derive(Resource)]
pub struct ViewState {
    pub shadows: bool,
    pub occlusion: bool,
    pub bev: bool,
    pub speed: f32,
    /// The goal whose potential field the overlay shows.
    pub field_goal: Option<usize>,
    bev_texture: Option<egui::TextureHandle>,
    /// The field painted into the texture now, and frames drawn.
    shown_field: Option<usize>,
    frames: u32,
}

impl ViewState {
    pub fn new(bev: bool, field_goal: Option<usize>) -> Self {
        Self {
            bev: bev || field_goal.is_some(),
            field_goal,
            ..Self::default()
        }
    }
}

impl Default for ViewState {
    fn default() -> Self {
        Self {
            shadows: true,
            occlusion: true,
            bev: false,
            speed: 1.0,
            field_goal: None,
            bev_texture: None,
            shown_field: None,
            frames: 0,
        }
    }
}

pub fn panel(
    mut contexts: EguiContexts,
    mut state: ResMut<ViewState>,
    mut settings: ResMut<SimSettings>,
    mut time: ResMut<Time<Virtual>>,
    ground: Res<Ground>,
    lights: Res<TrafficLights>,
    fields: Res<CrowdFields>,
    mut show_field: ResMut<ShowField>,
    agents: Query<(&Motion, Has<Pedestrian>, Has<Car>)>,
) -> Result {
    let ctx = contexts.ctx_mut()?;
    egui::Window::new("streetlife")
        .default_pos([10.0, 10.0])
        .resizable(false)
        .show(ctx, |ui| {
            ui.horizontal(|ui| {
                let label = if time.is_paused() { "Play" } else { "Pause" };
                if ui.button(label).clicked() {
                    if time.is_paused() {
                        time.unpause()
                    } else {
                        time.pause()
                    }
                }
                ui.label(format!("t = {:.1} s", time.elapsed_secs()));
            });
            if ui
                .add(
                    egui::Slider::new(&mut state.speed, 0.1..=4.0)
                        .text("speed")
                        .logarithmic(true),
                )
                .changed()
            {
                time.set_relative_speed(state.speed);
            }
            ui.add(egui::Slider::new(&mut settings.pedestrians, 0..=300).text("crowd size"));
            if ground.room < settings.pedestrians {
                ui.label(format!(
                    "the sidewalks hold {} ({} m2 each)",
                    ground.room, settings.space_per_person
                ));
            }
            ui.add(
                egui::Slider::new(&mut settings.spawn_rate, 0.1..=10.0)
                    .text("arrivals / s")
                    .logarithmic(true),
            );
            ui.add(egui::Slider::new(&mut settings.cars, 0..=40).text("cars"));
            if ground.lanes.is_empty() {
                ui.label("no lanes: pedestrian-only scene");
            }
            if !lights.0.is_empty() {
                ui.horizontal(|ui| {
                    ui.label("lights");
                    ui.selectable_value(&mut settings.lights, LightMode::Auto, "cycle");
                    ui.selectable_value(&mut settings.lights, LightMode::Cars, "cars go");
                    ui.selectable_value(&mut settings.lights, LightMode::Pedestrians, "people go");
                });
                for (i, l) in lights.0.iter().enumerate() {
                    let left = l.remaining();
                    let left = if left.is_finite() {
                        format!("{left:.0} s")
                    } else {
                        "held".into()
                    };
                    ui.label(format!("crossing {i}: {:?} ({left})", l.phase()));
                }
            }
            ui.checkbox(&mut state.shadows, "agent shadows");
            ui.checkbox(&mut state.occlusion, "occlusion by the photo");
            ui.checkbox(&mut state.bev, "bird's-eye view");
            let (np, nc) = agents.iter().fold((0, 0), |(p, c), (_, ip, ic)| {
                (p + ip as usize, c + ic as usize)
            });
            ui.label(format!("{np} pedestrians, {nc} cars"));
        });
    if state.bev {
        // The chosen goal's field, drawn over the ground (solved everywhere while shown).
        show_field.0 = state.field_goal;
        let phi = state
            .field_goal
            .and_then(|g| fields.potentials.get(g)?.as_ref());
        // The field is painted into the ground's texture (updated in place, a few times a
        // second: it changes smoothly).
        state.frames = state.frames.wrapping_add(1);
        // Repainted only while a field is shown, and once when the choice changes.
        let due = (phi.is_some() && state.frames % 8 == 1) || state.shown_field != state.field_goal;
        if let (Some(tex), true) = (&mut state.bev_texture, due) {
            tex.set(bev_image(&ground, phi), egui::TextureOptions::NEAREST);
        }
        state.shown_field = state.field_goal;
        egui::Window::new("potential field")
            .default_pos([340.0, 260.0])
            .show(ctx, |ui| {
                ui.horizontal_wrapped(|ui| {
                    ui.selectable_value(&mut state.field_goal, None, "none");
                    for g in 0..ground.goals.len() {
                        ui.selectable_value(&mut state.field_goal, Some(g), format!("goal {g}"));
                    }
                });
                ui.label("bands every 2 units of cost; unsolved or blocked: clear");
            });
        let tex = state
            .bev_texture
            .get_or_insert_with(|| {
                ctx.load_texture(
                    "bev",
                    bev_image(&ground, phi),
                    egui::TextureOptions::NEAREST,
                )
            })
            .clone();
        egui::Window::new("bird's-eye view")
            .default_pos([10.0, 260.0])
            .show(ctx, |ui| {
                // The part of the ground people walk on, with 3 m round it.
                let g = &ground.bev;
                let c = &ground.crowd.grid;
                let bev_hi = g.origin + g.size.as_vec2() * g.cell;
                let lo = (c.origin - 3.0).max(g.origin);
                let hi = (c.origin + c.size.as_vec2() * c.cell + 3.0).min(bev_hi);
                let extent = (hi - lo).max(Vec2::ONE);
                let scale = (320.0 / extent.x).min(420.0 / extent.y);
                let (rect, _) = ui.allocate_exact_size(
                    egui::vec2(extent.x, extent.y) * scale,
                    egui::Sense::hover(),
                );
                let uv = |p: Vec2| {
                    let q = (p - g.origin) / (bev_hi - g.origin);
                    egui::pos2(q.x, q.y)
                };
                ui.painter().image(
                    tex.id(),
                    rect,
                    egui::Rect::from_min_max(uv(lo), uv(hi)),
                    egui::Color32::WHITE,
                );
                let to_screen = |p: Vec2| {
                    let q = (p - lo) * scale;
                    rect.min + egui::vec2(q.x, q.y)
                };
                for lane in &ground.lanes {
                    let pts: Vec<_> = lane.path.points.iter().map(|&p| to_screen(p)).collect();
                    ui.painter().with_clip_rect(rect).add(egui::Shape::line(
                        pts,
                        egui::Stroke::new(1.5, egui::Color32::YELLOW),
                    ));
                }
                for (i, poly) in ground.crosswalks.iter().enumerate() {
                    let colour = match lights.0.get(i).map(|l| l.cars()) {
                        Some(CarSignal::Green) => egui::Color32::from_rgb(40, 220, 60),
                        Some(CarSignal::Amber) => egui::Color32::from_rgb(250, 180, 0),
                        _ => egui::Color32::from_rgb(230, 30, 30),
                    };
                    let pts: Vec<_> = poly.iter().map(|&p| to_screen(p)).collect();
                    ui.painter()
                        .with_clip_rect(rect)
                        .add(egui::Shape::closed_line(
                            pts,
                            egui::Stroke::new(2.0, colour),
                        ));
                }
                for (i, &g) in ground.goals.iter().enumerate() {
                    let chosen = state.field_goal == Some(i);
                    ui.painter().with_clip_rect(rect).circle_stroke(
                        to_screen(g),
                        if chosen { 5.0 } else { 3.0 },
                        egui::Stroke::new(1.5, egui::Color32::WHITE),
                    );
                }
                for (m, is_ped, _) in &agents {
                    let colour = if is_ped {
                        egui::Color32::from_rgb(80, 200, 255)
                    } else {
                        egui::Color32::from_rgb(255, 80, 60)
                    };
                    ui.painter().with_clip_rect(rect).circle_filled(
                        to_screen(m.position),
                        if is_ped { 2.0 } else { 4.0 },
                        colour,
                    );
                }
            });
    }
    Ok(())
}

/// The BEV grid's classes, with a potential field (if any) painted over the crowd's cells as
/// contour bands every 2 units of cost.
fn bev_image(ground: &Ground, phi: Option<&Vec<f32>>) -> egui::ColorImage {
    let g = &ground.bev;
    let crowd = &ground.crowd.grid;
    let pixels = (0..g.cells.len())
        .map(|k| {
            let c = g.cells[k];
            let at = g.center(k as u32 % g.size.x, k as u32 / g.size.x);
            let field = phi.and_then(|phi| {
                let v = phi[crowd.index_of(at)?];
                v.is_finite().then_some(v)
            });
            if let Some(v) = field {
                let band = (v / 2.0).fract();
                let near = (1.0 - (v / 40.0).min(1.0)) * 255.0;
                return egui::Color32::from_rgb(
                    near as u8,
                    (60.0 + 150.0 * band) as u8,
                    (255.0 - near) as u8,
                );
            }
            if c & OBSTACLE != 0 {
                egui::Color32::from_rgb(220, 220, 0)
            } else if c & CROSSWALK != 0 {
                egui::Color32::from_rgb(240, 240, 240)
            } else if c & DRIVABLE != 0 {
                egui::Color32::from_rgb(128, 64, 128)
            } else if c & WALKABLE != 0 {
                egui::Color32::from_rgb(244, 35, 232)
            } else if c & VISIBLE != 0 {
                egui::Color32::from_rgb(40, 40, 40)
            } else {
                egui::Color32::from_rgb(10, 10, 10)
            }
        })
        .collect();
    egui::ColorImage {
        size: [g.size.x as usize, g.size.y as usize],
        pixels,
        source_size: egui::vec2(g.size.x as f32, g.size.y as f32),
    }
}

/// Apply the panel's toggles to the backdrop material and the sun.
pub fn apply_toggles(
    state: Res<ViewState>,
    backdrops: Query<&MeshMaterial3d<BackdropMaterial>>,
    mut materials: ResMut<Assets<BackdropMaterial>>,
    mut suns: Query<&mut DirectionalLight>,
) {
    if !state.is_changed() {
        return;
    }
    for h in &backdrops {
        if let Some(mut m) = materials.get_mut(&h.0) {
            m.set_flag(FLAG_SHADOWS, state.shadows);
            m.set_flag(FLAG_OCCLUSION, state.occlusion);
        }
    }
    for mut sun in &mut suns {
        sun.shadow_maps_enabled = state.shadows;
    }
}
