//! The live window's egui panel: play/pause, simulation speed, crowd and traffic sizes, toggles
//! for shadows and occlusion, and a bird's-eye-view overlay of the ground and the agents.

use bevy::prelude::*;
use bevy_egui::{EguiContexts, egui};

use crate::render::backdrop::{BackdropMaterial, FLAG_OCCLUSION, FLAG_SHADOWS};
use crate::scene::bev::{CROSSWALK, DRIVABLE, OBSTACLE, VISIBLE, WALKABLE};
use crate::simulate::{Car, Ground, Motion, Pedestrian, SimSettings};

#[derive(Resource)]
pub struct ViewState {
    pub shadows: bool,
    pub occlusion: bool,
    pub bev: bool,
    pub speed: f32,
    bev_texture: Option<egui::TextureHandle>,
}

impl ViewState {
    pub fn new(bev: bool) -> Self {
        Self {
            bev,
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
            bev_texture: None,
        }
    }
}

pub fn panel(
    mut contexts: EguiContexts,
    mut state: ResMut<ViewState>,
    mut settings: ResMut<SimSettings>,
    mut time: ResMut<Time<Virtual>>,
    ground: Res<Ground>,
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
            ui.add(egui::Slider::new(&mut settings.pedestrians, 0..=200).text("pedestrians"));
            ui.add(egui::Slider::new(&mut settings.cars, 0..=40).text("cars"));
            if ground.lanes.is_empty() {
                ui.label("no lanes: pedestrian-only scene");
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
        let tex = state
            .bev_texture
            .get_or_insert_with(|| {
                ctx.load_texture("bev", bev_image(&ground), egui::TextureOptions::NEAREST)
            })
            .clone();
        egui::Window::new("bird's-eye view")
            .default_pos([10.0, 260.0])
            .show(ctx, |ui| {
                let size = egui::vec2(ground.bev.size.x as f32, ground.bev.size.y as f32);
                let scale = (320.0 / size.x).min(320.0 / size.y);
                let (rect, _) = ui.allocate_exact_size(size * scale, egui::Sense::hover());
                ui.painter().image(
                    tex.id(),
                    rect,
                    egui::Rect::from_min_max(egui::pos2(0.0, 0.0), egui::pos2(1.0, 1.0)),
                    egui::Color32::WHITE,
                );
                let g = &ground.bev;
                let to_screen = |p: Vec2| {
                    let q = (p - g.origin) / g.cell;
                    rect.min + egui::vec2(q.x, q.y) * scale
                };
                for lane in &ground.lanes {
                    let pts: Vec<_> = lane.path.points.iter().map(|&p| to_screen(p)).collect();
                    ui.painter().with_clip_rect(rect).add(egui::Shape::line(
                        pts,
                        egui::Stroke::new(1.5, egui::Color32::YELLOW),
                    ));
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

fn bev_image(ground: &Ground) -> egui::ColorImage {
    let g = &ground.bev;
    let pixels = g
        .cells
        .iter()
        .map(|&c| {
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
