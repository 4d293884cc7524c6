//! `streetlife view`: the scene brought to life in a window, with an egui control panel.

use std::sync::Arc;

use bevy::log::LogPlugin;
use bevy::prelude::*;
use bevy::window::WindowResolution;
use bevy_egui::{EguiPlugin, EguiPrimaryContextPass};

use super::ui::{self, ViewState};
use crate::render::agents::AgentAssets;
use crate::render::{CompositePlugin, OutputTarget, SceneData};
use crate::scene::Scene;
use crate::simulate::ground::ground_from_scene;
use crate::simulate::{SimSettings, SimulationPlugin};

/// Open the window and run until it is closed.
pub fn view(
    scene: Scene,
    assets: AgentAssets,
    settings: SimSettings,
    seed: u64,
) -> anyhow::Result<()> {
    let (w, h) = (scene.width() as f32, scene.height() as f32);
    // Fit the photo into 1600x900 at most, keeping its aspect.
    let s = (1600.0 / w).min(900.0 / h).min(1.0);
    let ground = ground_from_scene(&scene);
    App::new()
        .add_plugins(
            DefaultPlugins
                .set(WindowPlugin {
                    primary_window: Some(Window {
                        title: "streetlife".into(),
                        resolution: WindowResolution::new(
                            (w * s).round() as u32,
                            (h * s).round() as u32,
                        ),
                        ..default()
                    }),
                    ..default()
                })
                .disable::<LogPlugin>(),
        )
        .add_plugins(EguiPlugin::default())
        .insert_resource(Time::<Fixed>::from_hz(60.0))
        .insert_resource(ground)
        .insert_resource(settings)
        .insert_resource(SceneData(Arc::new(scene)))
        .insert_resource(OutputTarget::PrimaryWindow)
        .insert_resource(assets)
        .init_resource::<ViewState>()
        .add_plugins((SimulationPlugin { seed }, CompositePlugin))
        .add_systems(EguiPrimaryContextPass, ui::panel)
        .add_systems(Update, ui::apply_toggles)
        .run();
    Ok(())
}
