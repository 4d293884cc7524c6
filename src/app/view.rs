//! `streetlife view`: the scene brought to life in a window, with an egui control panel.

use std::sync::Arc;

use bevy::log::LogPlugin;
use bevy::prelude::*;
use bevy::window::WindowResolution;
use bevy_egui::{EguiPlugin, EguiPrimaryContextPass};

use super::ui::{self, ViewState};
use crate::render::agents::AgentAssets;
use crate::render::look::{Look, LookAroundPlugin};
use crate::render::{CompositePlugin, OutputTarget, SceneRig};
use crate::scene::Rig;
use crate::simulate::ground::ground_from_rig;
use crate::simulate::{SimSettings, SimulationPlugin};

/// For scripted runs and smoke tests: close after this many seconds, or once a file exists,
/// saving a screenshot; log what the window did ([`super::script_events`]).
#[derive(Resource, Clone, Debug, Default)]
pub struct AutoExit {
    pub after_seconds: Option<f32>,
    /// Close once this file exists (`--exit-when`).
    pub exit_when: Option<std::path::PathBuf>,
    /// Write what the window has done to this file (`--events`).
    pub events: Option<std::path::PathBuf>,
    /// Open with the bird's-eye view shown.
    pub bev: bool,
    /// With `bev`: show this goal's potential field.
    pub field_goal: Option<usize>,
    pub screenshot: Option<std::path::PathBuf>,
}

/// Open the window and run until it is closed (or `auto` says). A photo fills the window; a
/// panorama is looked around from `look` (its six faces render into images, the window's
/// camera shows them: [`LookAroundPlugin`]).
pub fn view(
    rig: Rig,
    assets: AgentAssets,
    settings: SimSettings,
    seed: u64,
    auto: AutoExit,
    save_to: Option<std::path::PathBuf>,
    look: Look,
) -> anyhow::Result<()> {
    let panorama = rig.is_panorama();
    let (w, h) = if panorama {
        (1280.0, 720.0)
    } else {
        (rig.primary().width() as f32, rig.primary().height() as f32)
    };
    // Fit the photo into 1600x900 at most, keeping its aspect; small photos are shown 720 px
    // high so the panel leaves room to see them.
    let s = (1600.0 / w).min(900.0 / h).min((720.0 / h).max(1.0));
    let ground = ground_from_rig(&rig, &settings);
    // The editor works on a photo's scene (a panorama's six are not edited in the window).
    let editing = (!panorama).then(|| save_to.clone()).flatten().map(|dir| {
        super::editing::EditorState::new(crate::editor::Editor::new(rig.primary().clone()), dir)
    });
    // A panorama's faces at their photo's size, so agents are as sharp as the photo around
    // them (at most 1024 px, so a frame stays cheap on a CPU renderer).
    let face_size = rig.primary().width().clamp(64, 1024);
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
    .insert_resource(assets)
    .insert_resource(ViewState::new(auto.bev, auto.field_goal))
    .add_plugins((SimulationPlugin { seed }, CompositePlugin))
    .add_plugins(super::script_events::ScriptEventsPlugin {
        events: auto.events.clone(),
    })
    .add_systems(EguiPrimaryContextPass, ui::panel)
    .add_systems(Update, (ui::apply_toggles, auto_exit))
    .insert_resource(auto);
    if panorama {
        let faces = (0..6)
            .map(|_| {
                let image = face_image(face_size);
                let handle = app.world_mut().resource_mut::<Assets<Image>>().add(image);
                (handle, UVec2::splat(face_size))
            })
            .collect();
        app.insert_resource(OutputTarget::Images(faces))
            .insert_resource(look.clamped())
            .insert_resource(bevy_egui::EguiGlobalSettings {
                auto_create_primary_context: false,
                ..default()
            })
            .add_plugins(LookAroundPlugin);
    } else {
        app.insert_resource(OutputTarget::PrimaryWindow);
    }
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

/// A cube face's render target, sampled by the look camera.
fn face_image(size: u32) -> Image {
    use bevy::render::render_resource::{Extent3d, TextureDimension, TextureFormat, TextureUsages};
    let mut image = Image::new_uninit(
        Extent3d {
            width: size,
            height: size,
            depth_or_array_layers: 1,
        },
        TextureDimension::D2,
        TextureFormat::Rgba8UnormSrgb,
        bevy::asset::RenderAssetUsages::RENDER_WORLD,
    );
    image.texture_descriptor.usage |=
        TextureUsages::RENDER_ATTACHMENT | TextureUsages::TEXTURE_BINDING | TextureUsages::COPY_SRC;
    image
}

/// Take the screenshot at the deadline (or once the exit file exists), exit once it is written.
fn auto_exit(
    mut commands: Commands,
    auto: Res<AutoExit>,
    time: Res<Time<Real>>,
    mut state: Local<u32>,
    mut exit: MessageWriter<AppExit>,
    frames: Res<bevy::diagnostic::FrameCount>,
    log: Option<Res<super::script_events::ScriptEvents>>,
) {
    let due = auto
        .after_seconds
        .is_some_and(|after| time.elapsed_secs() >= after)
        || auto.exit_when.as_ref().is_some_and(|f| f.exists());
    if *state == 0 && !due {
        return;
    }
    if *state == 0 {
        let secs = time.elapsed_secs();
        tracing::info!(
            "drew {} frames in {secs:.1} s ({:.1} frames/s with start-up)",
            frames.0,
            frames.0 as f32 / secs
        );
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
            if path.exists() {
                if let Some(log) = &log {
                    log.say(&format!("screenshot {}", path.display()));
                }
                exit.write(AppExit::Success);
            } else if n > 600 {
                tracing::error!("the screenshot {} was not written", path.display());
                exit.write(AppExit::error());
            }
        }
        _ => {}
    }
}
