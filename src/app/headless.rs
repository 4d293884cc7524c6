//! The frame-exact headless app: Bevy without a window or winit, pumped one update per frame.
//!
//! Time is driven, never read from the clock: the fixed step is `1 / (fps * substeps)` and each
//! frame's update runs exactly `substeps` simulation steps (`TimeUpdateStrategy::FixedTimesteps`),
//! so frame N shows simulation time N / fps exactly, on any machine.
//!
//! Every view of the rig renders into its own image each frame; a photo's frame is its one
//! image, a panorama's the six faces stitched into an equirectangular image
//! ([`EquirectMap`]) once all six have come back from the GPU.

use std::sync::Arc;
use std::time::Duration;

use bevy::app::AppExit;
use bevy::asset::RenderAssetUsages;
use bevy::log::LogPlugin;
use bevy::prelude::*;
use bevy::render::RenderPlugin;
use bevy::render::render_resource::{Extent3d, TextureDimension, TextureFormat, TextureUsages};
use bevy::render::view::screenshot::{Screenshot, ScreenshotCaptured};
use bevy::time::TimeUpdateStrategy;
use bevy::window::ExitCondition;
use bevy::winit::WinitPlugin;
use crossbeam_channel::{Receiver, Sender};

use crate::reconstruct::panorama::rig::EquirectMap;
use crate::render::agents::{AgentAssets, AgentModels, Animator};
use crate::render::{CompositePlugin, OutputTarget, SceneRig, ViewIndex};
use crate::scene::{Rig, RigOutput};
use crate::simulate::ground::ground_from_rig;
use crate::simulate::{SimSettings, SimulationPlugin};

/// Everything a headless run needs.
#[derive(Clone)]
pub struct HeadlessConfig {
    pub rig: Arc<Rig>,
    pub assets: AgentAssets,
    pub settings: SimSettings,
    pub seed: u64,
    /// Output frame size; for a panorama its width sets the equirectangular frame (width x
    /// width / 2) and the faces render a quarter of it across.
    pub size: UVec2,
    pub fps: u32,
    /// Anti-aliasing and the refinements that can be switched off.
    pub render: crate::render::plugin::RenderOptions,
}

impl HeadlessConfig {
    /// The frames' size.
    pub fn frame_size(&self) -> UVec2 {
        match self.rig.output {
            RigOutput::Perspective => self.size,
            RigOutput::Equirect => UVec2::new(self.size.x, self.size.x / 2),
        }
    }

    /// Each view's render size.
    fn view_size(&self) -> UVec2 {
        match self.rig.output {
            RigOutput::Perspective => self.size,
            RigOutput::Equirect => UVec2::splat(self.size.x.div_ceil(4)),
        }
    }
}

/// Simulation steps per second at least (the step count per frame is rounded up from this).
pub const MIN_SIM_RATE: u32 = 60;

/// A captured frame: its index and its RGBA8 (sRGB) pixels.
pub struct Frame {
    pub index: u64,
    pub image: image::RgbaImage,
}

#[derive(Component)]
struct FrameIndex(u64);

/// Where finished frames go, and the views' images of frames not yet complete.
#[derive(Resource)]
struct FrameSink {
    tx: Sender<Frame>,
    views: usize,
    pending: std::collections::HashMap<u64, Vec<Option<image::RgbaImage>>>,
    stitch: Option<EquirectMap>,
    /// The last start-up probe (see [`HeadlessApp::warm_up`]).
    probe: Option<image::RgbaImage>,
}

/// The frame index of start-up probes: never a recorded frame.
const PROBE: u64 = u64::MAX;
/// Start-up probes before giving up on a settled picture.
const MAX_PROBES: usize = 30;

/// A headless streetlife app that renders frames on request.
pub struct HeadlessApp {
    pub app: App,
    targets: Vec<Handle<Image>>,
    frames: Receiver<Frame>,
    substeps: u32,
    next_frame: u64,
    warm: bool,
}

impl HeadlessApp {
    pub fn new(cfg: HeadlessConfig, frame_buffer: usize) -> Self {
        let substeps = MIN_SIM_RATE.div_ceil(cfg.fps.max(1)).max(1);
        let step = Duration::from_nanos((1e9 / (cfg.fps as f64 * substeps as f64)).round() as u64);
        let mut app = App::new();
        app.add_plugins(
            DefaultPlugins
                .set(WindowPlugin {
                    primary_window: None,
                    exit_condition: ExitCondition::DontExit,
                    ..default()
                })
                .set(RenderPlugin {
                    synchronous_pipeline_compilation: true,
                    ..default()
                })
                .disable::<WinitPlugin>()
                .disable::<LogPlugin>(),
        );
        // Each render pass's GPU time and shader invocations, logged every second (to profile
        // the CPU renderer: BENCHMARKS.md, "The README's demo command").
        if std::env::var_os("STREETLIFE_GPU_DIAGNOSTICS").is_some() {
            app.add_plugins((
                bevy::render::diagnostic::RenderDiagnosticsPlugin,
                bevy::diagnostic::LogDiagnosticsPlugin::default(),
            ));
        }
        let view_size = cfg.view_size();
        let views = match cfg.rig.output {
            RigOutput::Perspective => 1,
            RigOutput::Equirect => cfg.rig.views.len(),
        };
        let targets: Vec<Handle<Image>> = (0..views)
            .map(|_| {
                let mut image = Image::new_uninit(
                    Extent3d {
                        width: view_size.x,
                        height: view_size.y,
                        depth_or_array_layers: 1,
                    },
                    TextureDimension::D2,
                    TextureFormat::Rgba8UnormSrgb,
                    RenderAssetUsages::RENDER_WORLD,
                );
                image.texture_descriptor.usage |=
                    TextureUsages::RENDER_ATTACHMENT | TextureUsages::COPY_SRC;
                app.world_mut().resource_mut::<Assets<Image>>().add(image)
            })
            .collect();
        let stitch = (cfg.rig.output == RigOutput::Equirect)
            .then(|| EquirectMap::new(view_size.x, cfg.frame_size().x));
        let (tx, rx) = crossbeam_channel::bounded(frame_buffer.max(1));
        app.insert_resource(Time::<Fixed>::from_duration(step))
            .insert_resource(crate::render::agents::Interpolate(false))
            .insert_resource(TimeUpdateStrategy::ManualDuration(Duration::ZERO))
            .insert_resource(ground_from_rig(&cfg.rig, &cfg.settings))
            .insert_resource(cfg.settings.clone())
            .insert_resource(SceneRig(cfg.rig.clone()))
            .insert_resource(OutputTarget::Images(
                targets.iter().map(|t| (t.clone(), view_size)).collect(),
            ))
            .insert_resource(cfg.assets.clone())
            .insert_resource(cfg.render)
            .insert_resource(FrameSink {
                tx,
                views,
                pending: Default::default(),
                stitch,
                probe: None,
            })
            .add_plugins((SimulationPlugin { seed: cfg.seed }, CompositePlugin))
            .add_observer(forward_frame);
        app.finish();
        app.cleanup();
        Self {
            app,
            targets,
            frames: rx,
            substeps,
            next_frame: 0,
            warm: false,
        }
    }

    /// Update with time standing still until the models are loaded and on their agents, and
    /// the picture has settled: two probe renders in a row come back identical (pipelines and
    /// GPU assets a first sight of something needs can take an update or two to be ready, and
    /// how many varies with the machine's load, so frame 0 would not be the same every run).
    pub fn warm_up(&mut self) -> anyhow::Result<()> {
        let mut ready = false;
        for i in 0..600 {
            self.app.update();
            if let Some(exit) = self.app.should_exit() {
                anyhow::bail!(
                    "the renderer stopped during start-up ({exit:?}): is a Vulkan driver installed (mesa-vulkan-drivers)?"
                );
            }
            if i > 2 && self.models_ready()? {
                ready = true;
                break;
            }
        }
        if !ready {
            anyhow::bail!("the agent models did not load within 600 updates: check the glTF files");
        }
        let mut last: Option<image::RgbaImage> = None;
        let settled = (1..=MAX_PROBES).find_map(|n| match self.probe() {
            Ok(probe) if last.as_ref() == Some(&probe) => Some(Ok(n)),
            Ok(probe) => {
                last = Some(probe);
                None
            }
            Err(e) => Some(Err(e)),
        });
        match settled.transpose()? {
            Some(n) => tracing::debug!("the picture settled after {n} probe renders"),
            None => tracing::warn!(
                "the picture still changed after {MAX_PROBES} probe renders with time standing still"
            ),
        }
        self.warm = true;
        Ok(())
    }

    /// Render and read back one frame with time standing still, outside the recording.
    fn probe(&mut self) -> anyhow::Result<image::RgbaImage> {
        self.app
            .insert_resource(TimeUpdateStrategy::ManualDuration(Duration::ZERO));
        for (i, target) in self.targets.iter().enumerate() {
            self.app.world_mut().spawn((
                Screenshot::image(target.clone()),
                FrameIndex(PROBE),
                ViewIndex(i),
            ));
        }
        for _ in 0..20 {
            self.app.update();
            if let Some(img) = self
                .app
                .world_mut()
                .resource_mut::<FrameSink>()
                .probe
                .take()
            {
                return Ok(img);
            }
        }
        anyhow::bail!("the renderer returned no picture within 20 updates")
    }

    fn models_ready(&mut self) -> anyhow::Result<bool> {
        let world = self.app.world_mut();
        let Some(models) = world.get_resource::<AgentModels>().cloned() else {
            return Ok(false);
        };
        let server = world.resource::<AssetServer>();
        for m in models.all() {
            if let bevy::asset::LoadState::Failed(e) = server.load_state(&m.scene) {
                anyhow::bail!("{}: Bevy cannot load this model: {e}", m.asset.name);
            }
        }
        let loaded = models
            .all()
            .all(|m| server.is_loaded_with_dependencies(&m.scene));
        let mut q = world.query::<&Animator>();
        // Every agent whose model has a clip is playing it.
        let all_playing = q
            .iter(world)
            .all(|a| a.player.is_some() || a.clips.is_none());
        Ok(loaded && all_playing)
    }

    /// Pedestrians and cars in the simulation now.
    pub fn agent_counts(&mut self) -> (usize, usize) {
        let world = self.app.world_mut();
        let p = world
            .query::<&crate::simulate::Pedestrian>()
            .iter(world)
            .count();
        let c = world.query::<&crate::simulate::Car>().iter(world).count();
        (p, c)
    }

    /// Render the next frame (frame N shows time N / fps) and request its capture.
    pub fn render_frame(&mut self) -> anyhow::Result<()> {
        if !self.warm {
            self.warm_up()?;
        }
        let strategy = if self.next_frame == 0 {
            TimeUpdateStrategy::ManualDuration(Duration::ZERO)
        } else {
            TimeUpdateStrategy::FixedTimesteps(self.substeps)
        };
        self.app.insert_resource(strategy);
        for (i, target) in self.targets.iter().enumerate() {
            self.app.world_mut().spawn((
                Screenshot::image(target.clone()),
                FrameIndex(self.next_frame),
                ViewIndex(i),
            ));
        }
        self.app.update();
        self.next_frame += 1;
        Ok(())
    }

    /// Update with time standing still so pending captures arrive.
    pub fn flush(&mut self) {
        self.app
            .insert_resource(TimeUpdateStrategy::ManualDuration(Duration::ZERO));
        for _ in 0..4 {
            self.app.update();
        }
    }

    pub fn frames(&self) -> &Receiver<Frame> {
        &self.frames
    }

    pub fn frames_requested(&self) -> u64 {
        self.next_frame
    }

    /// Render `n` frames and return them in order (for tests and small jobs).
    pub fn render_frames(&mut self, n: u64) -> anyhow::Result<Vec<Frame>> {
        let mut out = Vec::new();
        for _ in 0..n {
            self.render_frame()?;
            out.extend(self.frames.try_iter());
        }
        for _ in 0..10 {
            if out.len() as u64 >= n {
                break;
            }
            self.flush();
            out.extend(self.frames.try_iter());
        }
        out.sort_by_key(|f| f.index);
        anyhow::ensure!(
            out.len() as u64 == n,
            "only {} of {n} frames came back from the GPU",
            out.len()
        );
        Ok(out)
    }

    pub fn exit(mut self) {
        self.app.world_mut().write_message(AppExit::Success);
        self.app.update();
    }
}

fn forward_frame(
    captured: On<ScreenshotCaptured>,
    index: Query<(&FrameIndex, &ViewIndex)>,
    mut sink: ResMut<FrameSink>,
    mut commands: Commands,
) {
    let Ok((&FrameIndex(i), &ViewIndex(view))) = index.get(captured.entity) else {
        return;
    };
    commands.entity(captured.entity).despawn();
    let image = match captured.image.clone().try_into_dynamic() {
        Ok(d) => d.to_rgba8(),
        Err(e) => {
            tracing::error!("frame {i}: cannot read the captured image: {e}");
            return;
        }
    };
    let views = sink.views;
    let parts = sink.pending.entry(i).or_insert_with(|| vec![None; views]);
    parts[view] = Some(image);
    if parts.iter().any(Option::is_none) {
        return;
    }
    let parts: Vec<image::RgbaImage> = sink
        .pending
        .remove(&i)
        .into_iter()
        .flatten()
        .flatten()
        .collect();
    let image = match &sink.stitch {
        Some(map) => map.stitch(&parts),
        None => parts.into_iter().next().expect("one view"),
    };
    if i == PROBE {
        sink.probe = Some(image);
        return;
    }
    // A closed receiver means the consumer gave up; nothing to do then.
    let _ = sink.tx.send(Frame { index: i, image });
}
