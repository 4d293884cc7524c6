//! `streetlife view`: the scene brought to life in a window, with an egui control panel.

use std::sync::Arc;

use bevy::log::LogPlugin;
use bevy::prelude::*;
use bevy::window::WindowResolution;
use bevy_egui::{EguiPlugin, EguiPrimaryContextPass};

use super::ui::{self, ViewState};
use crate::render::agents::AgentAssets;
use crate::render::{CompositePlugin, OutputTarget, SceneRig};
use crate::scene::Rig;
use crate::simulate::ground::ground_from_rig;
use crate::simulate::{SimSettings, SimulationPlugin};

/// For scripted runs and smoke tests: close after this many seconds, saving a screenshot.
#[derive(Resource, Clone, Debug, Default)]
pub struct AutoExit {
    pub after_seconds: Option<f32>,
    /// Open with the bird's-eye view shown.
    pub bev: bool,
    /// With `bev`: show this goal's potential field.
    pub field_goal: Option<usize>,
    pub screenshot: Option<std::path::PathBuf>,
}

/// Open the window and run until it is closed (or `auto` says). It shows the rig's first view
/// (a panorama's front face) of the whole rig's world.
pub fn view(
    rig: Rig,
    assets: AgentAssets,
    settings: SimSettings,
    seed: u64,
    auto: AutoExit,
    save_to: Option<std::path::PathBuf>,
) -> anyhow::Result<()> {
    let (w, h) = (rig.primary().width() as f32, rig.primary().height() as f32);
    // Fit the photo into 1600x900 at most, keeping its aspect; small photos (a panorama's
    // 256-px faces) are shown 720 px high so the panel leaves room to see them.
    let s = (1600.0 / w).min(900.0 / h).min((720.0 / h).max(1.0));
    let ground = ground_from_rig(&rig, &settings);
    // The editor works on a photo's scene; a panorama's faces are one world (not yet).
    let editing = (!rig.is_panorama())
        .then(|| save_to.clone())
        .flatten()
        .map(|dir| {
            super::editing::EditorState::new(crate::editor::Editor::new(rig.primary().clone()), dir)
        });
    let mut app = App::new();
    app.add_plugins(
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
    .init_resource::<crate::simulate::pedestrians::ShowField>()
    .insert_resource(settings)
    .insert_resource(SceneRig(Arc::new(rig)))
    .insert_resource(OutputTarget::PrimaryWindow)
    .insert_resource(assets)
    .insert_resource(ViewState::new(auto.bev, auto.field_goal))
    .add_plugins((SimulationPlugin { seed }, CompositePlugin))
    .add_systems(EguiPrimaryContextPass, ui::panel)
    .add_systems(Update, (ui::apply_toggles, auto_exit))
    .insert_resource(auto);
    if let Some(state) = editing {
        use super::editing;
        app.insert_resource(state)
            .add_systems(
                EguiPrimaryContextPass,
                (editing::editor_panel, editing::shortcuts, editing::brush),
            )
            // Before the fixed steps and the models' attachment, so no agent is despawned
            // while a command for it is in flight.
            .add_systems(PreUpdate, editing::rebuild_ground)
            .add_systems(Update, editing::follow_edits);
    }
    app.run();
    Ok(())
}

/// Take the screenshot at the deadline, exit once it is written.
fn auto_exit(
    mut commands: Commands,
    auto: Res<AutoExit>,
    time: Res<Time<Real>>,
    mut state: Local<u32>,
    mut exit: MessageWriter<AppExit>,
) {
    let Some(after) = auto.after_seconds else {
        return;
    };
    if time.elapsed_secs() < after {
        return;
    }
    match (*state, &auto.screenshot) {
        (0, Some(path)) => {
            // A file left from before must not read as this screenshot written.
            let _ = std::fs::remove_file(path);
            commands
                .spawn(bevy::render::view::screenshot::Screenshot::primary_window())
                .observe(bevy::render::view::screenshot::save_to_disk(path.clone()));
            *state = 1;
        }
        (0, None) => {
            exit.write(AppExit::Success);
        }
        (n, Some(path)) => {
            *state = n + 1;
            if path.exists() || n > 600 {
                exit.write(AppExit::Success);
            }
        }
        _ => {}
    }
}
