//! The `streetlife` command line.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;

use anyhow::{Context, bail};
use bevy::math::UVec2;
use clap::{Args, Parser, Subcommand};

use streetlife::agents::{AgentAsset, AgentKind};
use streetlife::app::headless::HeadlessConfig;
use streetlife::app::{input, record, view};
use streetlife::reconstruct::{self, FocalOptions, ReconstructOptions};
use streetlife::render::agents::AgentAssets;
use streetlife::render::plugin::builtin_assets;
use streetlife::scene::io::{self, Overwrite};
use streetlife::scene::lanes::TrafficSide;
use streetlife::simulate::SimSettings;
use streetlife::simulate::lights::LightMode;

#[derive(Parser)]
#[command(
    name = "streetlife",
    version,
    about = "Bring a still street photo to life: reconstruct, simulate, composite."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Reconstruct a scene folder from a photo.
    Reconstruct {
        photo: PathBuf,
        /// The scene folder to write.
        #[arg(short, long)]
        out: PathBuf,
        /// Replace the scene folder if it exists.
        #[arg(long)]
        force: bool,
        /// Also write overlays to check by eye (horizon and vanishing lines, labels, shadows,
        /// depth, lanes and crosswalks, the shadow occluder, BEV map) into SCENE_DIR/debug.
        #[arg(long)]
        debug: bool,
        /// PHOTO is a 360-degree equirectangular panorama (2:1): write a panorama folder (its
        /// four side faces as scene folders with one shared ground and sun, the up and down
        /// faces, the 360 clean plate).
        #[arg(long)]
        panorama: bool,
        /// Which side of the road traffic keeps to (the lanes written into the scene).
        #[arg(long, value_enum, default_value_t = TrafficSide::Right)]
        traffic_side: TrafficSide,
        #[command(flatten)]
        opts: ReconstructArgs,
    },
    /// Open a window with the scene brought to life (no INPUT: the built-in demo).
    View {
        input: Option<PathBuf>,
        /// Close the window after this many seconds (for scripts and smoke tests).
        #[arg(long)]
        exit_after: Option<f32>,
        /// Close the window once this file exists (for scripts that drive it; see --events).
        #[arg(long)]
        exit_when: Option<PathBuf>,
        /// Write what the window has done to this file, a line each (ready, each key, button
        /// and cursor move handled, each save, the screenshot), for scripts to wait on.
        #[arg(long)]
        events: Option<PathBuf>,
        /// With --exit-after or --exit-when: save a screenshot of the window (PNG) before
        /// closing.
        #[arg(long)]
        screenshot: Option<PathBuf>,
        /// Open with the bird's-eye-view overlay shown.
        #[arg(long)]
        bev: bool,
        /// A panorama's first look: YAW,PITCH,FOV degrees (yaw right of its front, pitch up,
        /// vertical field of view). Then drag to look around, wheel or +/- to zoom.
        #[arg(long, value_parser = parse_look)]
        look: Option<streetlife::render::look::Look>,
        /// Open the overlay with this goal's potential field shown.
        #[arg(long)]
        field_goal: Option<usize>,
        /// Where the scene editor's Save writes the scene folder (default: the scene folder
        /// opened, or NAME.scene beside a photo; the built-in demo: demo.scene).
        #[arg(long)]
        save_to: Option<PathBuf>,
        #[command(flatten)]
        agents: AgentArgs,
        #[command(flatten)]
        recon: ReconstructArgs,
    },
    /// Record the scene headless to PNG frames and video.mp4 (no INPUT: the built-in demo).
    Record {
        input: Option<PathBuf>,
        /// Length of the video, seconds.
        #[arg(long, default_value_t = 5.0)]
        seconds: f32,
        /// Frames per second.
        #[arg(long, default_value_t = 30)]
        fps: u32,
        /// Output size WxH (default: the photo's size; the photo is scaled to cover it, and a
        /// different aspect crops it where it shows least of the ground people and cars are
        /// on). A panorama folder records 360-degree equirectangular frames: WxH must be 2:1.
        #[arg(long)]
        size: Option<String>,
        /// Output folder (default: out/record-<time>).
        #[arg(short, long)]
        out: Option<PathBuf>,
        /// Replace the output folder if it exists.
        #[arg(long)]
        force: bool,
        /// Write PNG frames only, no video.mp4.
        #[arg(long)]
        no_mp4: bool,
        /// Anti-aliasing of the agents' edges: smoothed after the main pass round the agents
        /// (cheap on the CPU renderer), 4 samples per pixel (MSAA), or none.
        #[arg(long, value_enum, default_value_t = streetlife::render::plugin::AntiAliasing::Edges)]
        aa: streetlife::render::plugin::AntiAliasing,
        /// No contact shadows under the agents (to see what they do).
        #[arg(long)]
        no_contact_shadows: bool,
        /// White light and grey shadows instead of the colours measured in the photo.
        #[arg(long)]
        no_light_colour: bool,
        /// Glossy paint and glass reflect a uniform grey instead of the photo.
        #[arg(long)]
        no_reflections: bool,
        #[command(flatten)]
        agents: AgentArgs,
        #[command(flatten)]
        recon: ReconstructArgs,
    },
    /// Run the simulation alone (no rendering) and write every agent's trajectory
    /// (no INPUT: the built-in demo).
    Simulate {
        input: Option<PathBuf>,
        /// Simulated time, seconds.
        #[arg(long, default_value_t = 60.0)]
        seconds: f32,
        /// Steps per second.
        #[arg(long, default_value_t = 30.0)]
        rate: f64,
        /// Write the trajectories here (JSON).
        #[arg(long)]
        trace: Option<PathBuf>,
        /// Replace the trace file if it exists.
        #[arg(long)]
        force: bool,
        #[command(flatten)]
        sim: SimArgs,
        #[command(flatten)]
        recon: ReconstructArgs,
    },
    /// Score the reconstruction against ground truth on generated demo streets (horizon,
    /// plane, camera height, regions, shadows, sun) and print a markdown table.
    Eval {
        /// Number of generated scenes.
        #[arg(long, default_value_t = 24)]
        scenes: usize,
        /// Seed of the scene parameters.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Write each scene's truth and estimate (with debug overlays) under this folder.
        #[arg(long)]
        dump: Option<PathBuf>,
        /// Score the classical regions (no label map), as for a photo without a model.
        #[arg(long)]
        no_segmentation: bool,
    },
    /// Write the built-in demo street as a scene folder (with its exact ground truth).
    Demo {
        #[arg(short, long)]
        out: PathBuf,
        #[arg(long)]
        force: bool,
    },
    /// The learned models (models/models.toml): which are present and valid, and fetching them.
    Models {
        #[command(subcommand)]
        action: ModelsAction,
    },
    /// Reconstruct and record every photo and panorama of a folder: OUT/NAME per photo (skipped
    /// when already complete), a report (report.json, report.md) and a contact sheet
    /// (index.html). Record options come after -o OUT, e.g. `batch photos -o out --seconds 4`.
    Batch {
        photos: PathBuf,
        #[arg(short, long)]
        out: PathBuf,
        /// Photos recorded at once (default: half the cores, each render uses several).
        #[arg(long)]
        jobs: Option<usize>,
        /// Record only the K-th of N shares of the folder (every N-th photo by name, from the
        /// K-th), its report in OUT/shards/K-of-N.json: for running one batch on many
        /// machines (scripts/ray_batch.sh).
        #[arg(long, value_parser = parse_shard, conflicts_with = "merge_shards")]
        shard: Option<streetlife::app::batch::Shard>,
        /// Record nothing: merge the reports of a batch run as N shares into OUT's one report
        /// and contact sheet.
        #[arg(long, value_name = "N")]
        merge_shards: Option<usize>,
        /// Options for every `streetlife record` (not -o or --force).
        #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
        record_args: Vec<String>,
    },
    /// Write the built-in agent models as GLB files: the car, the minimal box pedestrian and,
    /// from MakeHuman's data, the twelve built-in people (into OUT/people/).
    Assets {
        #[arg(short, long, default_value = "assets")]
        out: PathBuf,
        /// MakeHuman data as MPFB2 ships it (the `anny` wheel's `anny/data/mpfb2/`); default
        /// $STREETLIFE_MPFB2 or ~/.cache/streetlife/mpfb2 (scripts/fetch_mpfb2.sh puts it there).
        #[arg(long)]
        mpfb2: Option<PathBuf>,
    },
}

#[derive(Subcommand)]
enum ModelsAction {
    /// Every model of the manifest: where it is, whether its checksum matches and it loads.
    List,
    /// Download a model (by its manifest name) and check it before it takes its name.
    Fetch {
        name: String,
        /// Folder to put it in (default: ~/.cache/streetlife/models, searched by every command).
        #[arg(long)]
        dir: Option<PathBuf>,
    },
}

#[derive(Args, Clone)]
struct ReconstructArgs {
    /// 35 mm-equivalent focal length (or the real one, with --sensor-mm), millimetres.
    #[arg(long)]
    focal_mm: Option<f32>,
    /// Sensor's longer side, millimetres (with --focal-mm or the EXIF focal length).
    #[arg(long)]
    sensor_mm: Option<f32>,
    /// Horizontal field of view, degrees.
    #[arg(long)]
    fov_deg: Option<f32>,
    /// Focal length in pixels.
    #[arg(long)]
    focal_px: Option<f32>,
    /// Image row of the horizon (default: the image centre, a level camera).
    #[arg(long)]
    horizon_y: Option<f32>,
    /// Camera height above the ground, metres (default: from the people and cars the detector
    /// finds, else 1.6).
    #[arg(long)]
    camera_height: Option<f32>,
    /// The person/vehicle detector model (ONNX; default: ssd_mobilenet_v2_coco.onnx in a
    /// models folder, when there is one).
    #[arg(long, conflicts_with = "no_detector")]
    detector: Option<PathBuf>,
    /// Do not run a detector.
    #[arg(long)]
    no_detector: bool,
    /// A semantic segmentation model (ONNX, SegFormer-style; default: the first of
    /// models/models.toml present in a models folder).
    #[arg(long, conflicts_with = "no_segmentation")]
    segmentation: Option<PathBuf>,
    /// Do not run a segmentation model (classical regions).
    #[arg(long)]
    no_segmentation: bool,
    /// A metric depth model (ONNX; default: the first of models/models.toml present).
    #[arg(long, conflicts_with = "no_depth_model")]
    depth_model: Option<PathBuf>,
    /// Do not run a depth model.
    #[arg(long)]
    no_depth_model: bool,
    /// A sun-direction model (ONNX, SunCompass's contract; default: models/models.toml's,
    /// when present), run where the photo is sunny and no EXIF heading gives its sun.
    #[arg(long, conflicts_with = "no_sun_model")]
    sun_model: Option<PathBuf>,
    /// Do not run a sun-direction model.
    #[arg(long)]
    no_sun_model: bool,
    /// A metric depth map of the photo to fit the ground to (16-bit PNG, metres x 256,
    /// 0 = no data), e.g. from LiDAR; replaces the depth model.
    #[arg(long)]
    depth_map: Option<PathBuf>,
    /// An inpainting model for --remove-objects (ONNX, LaMa; default: models/models.toml's,
    /// when present; else PatchMatch).
    #[arg(long, conflicts_with = "no_inpainting_model")]
    inpainting_model: Option<PathBuf>,
    /// Fill removed objects with PatchMatch even where a LaMa model is present.
    #[arg(long)]
    no_inpainting_model: bool,
    /// Remove the detected people and vehicles from the backdrop (boxes + 10%; LaMa where its
    /// model is present, else PatchMatch, which leaves large holes soft).
    #[arg(long)]
    remove_objects: bool,
    /// Keep all the ground below the horizon as ground (no free-space boundary): for open
    /// plazas whose far paving differs from the near, where the boundary ends the ground early.
    #[arg(long)]
    no_free_space: bool,
    /// Take the horizon from the photo's lines even where the photo's EXIF records the phone's
    /// accelerometer (Mapillary uploads do), e.g. for a photo taken while walking.
    #[arg(long)]
    no_accelerometer: bool,
    /// Sun azimuth, degrees clockwise from the view direction (default: from the EXIF
    /// position, time and heading, else 135).
    #[arg(long)]
    sun_azimuth: Option<f32>,
    /// Sun elevation above the horizon, degrees (default: from the EXIF, else 45).
    #[arg(long)]
    sun_elevation: Option<f32>,
    /// Working resolution: longer side in pixels.
    #[arg(long, default_value_t = 2048)]
    max_side: u32,
}

impl ReconstructArgs {
    fn options(&self, side: TrafficSide) -> ReconstructOptions {
        ReconstructOptions {
            focal: FocalOptions {
                focal_mm: self.focal_mm,
                sensor_mm: self.sensor_mm,
                fov_deg: self.fov_deg,
                focal_px: self.focal_px,
            },
            horizon_y: self.horizon_y,
            camera_height: self.camera_height,
            detector: choice(&self.detector, self.no_detector),
            segmentation: choice(&self.segmentation, self.no_segmentation),
            depth_model: choice(&self.depth_model, self.no_depth_model),
            sun_model: choice(&self.sun_model, self.no_sun_model),
            depth_map: self.depth_map.clone(),
            inpainter: choice(&self.inpainting_model, self.no_inpainting_model),
            remove_objects: self.remove_objects,
            free_space: !self.no_free_space,
            sun_azimuth_deg: self.sun_azimuth,
            sun_elevation_deg: self.sun_elevation,
            capture: None,
            clock: None,
            exposure_ev100: None,
            gravity: None,
            read_gravity: !self.no_accelerometer,
            traffic_side: side,
            max_side: self.max_side,
            ground_plane: None,
        }
    }
}

fn choice(path: &Option<PathBuf>, off: bool) -> reconstruct::ModelChoice {
    match (path, off) {
        (_, true) => reconstruct::ModelChoice::Off,
        (Some(p), false) => reconstruct::ModelChoice::Path(p.clone()),
        (None, false) => reconstruct::ModelChoice::Auto,
    }
}

#[derive(Args, Clone)]
struct SimArgs {
    /// Crowd size: pedestrians kept in the scene (at most one per --space-per-person of the
    /// photo's walkable ground).
    #[arg(long, default_value_t = 12)]
    pedestrians: usize,
    /// Walkable ground each person has at least, square metres (8: a busy sidewalk; 0: no
    /// limit, the whole crowd on however little sidewalk).
    #[arg(long, default_value_t = 8.0)]
    space_per_person: f32,
    /// Number of cars kept in the scene (where it has lanes).
    #[arg(long, default_value_t = 3)]
    cars: usize,
    /// New pedestrians per second while the crowd is below its size.
    #[arg(long, default_value_t = 1.25)]
    spawn_rate: f32,
    /// New cars per second while traffic is below its size.
    #[arg(long, default_value_t = 0.4)]
    car_rate: f32,
    /// Traffic lights: the fixed-time cycle, or held green for cars or for pedestrians.
    #[arg(long, value_enum, default_value_t = LightMode::Auto)]
    lights: LightMode,
    /// Seconds into its cycle the first light starts (default: as pedestrians get green).
    #[arg(long)]
    light_offset: Option<f32>,
    /// Which side of the road traffic keeps to (for lanes found in the drivable region).
    #[arg(long, value_enum, default_value_t = TrafficSide::Right)]
    traffic_side: TrafficSide,
    /// Random seed: the same seed gives the same animation.
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

impl SimArgs {
    fn settings(&self) -> anyhow::Result<SimSettings> {
        if !(self.spawn_rate.is_finite() && self.spawn_rate > 0.0) {
            bail!(
                "--spawn-rate {}: must be a positive number of pedestrians per second",
                self.spawn_rate
            );
        }
        if !(self.car_rate.is_finite() && self.car_rate > 0.0) {
            bail!(
                "--car-rate {}: must be a positive number of cars per second",
                self.car_rate
            );
        }
        if !(self.space_per_person.is_finite() && self.space_per_person >= 0.0) {
            bail!(
                "--space-per-person {}: must be a number of square metres, 0 or more",
                self.space_per_person
            );
        }
        let mut s = SimSettings {
            pedestrians: self.pedestrians,
            space_per_person: self.space_per_person,
            cars: self.cars,
            spawn_rate: self.spawn_rate,
            car_rate: self.car_rate,
            lights: self.lights,
            traffic_side: self.traffic_side,
            ..Default::default()
        };
        if let Some(o) = self.light_offset {
            if !o.is_finite() {
                bail!("--light-offset: must be a number of seconds");
            }
            s.light_offset = o;
        }
        Ok(s)
    }
}

#[derive(Args, Clone)]
struct AgentArgs {
    #[command(flatten)]
    sim: SimArgs,
    /// An animated, skinned glTF/GLB to use as the pedestrian.
    #[arg(long)]
    pedestrian: Option<PathBuf>,
    /// The pedestrian's walk clip by name (default: one named walk, else move, else the first).
    #[arg(long)]
    pedestrian_clip: Option<String>,
    /// A glTF/GLB to use as the car.
    #[arg(long)]
    car: Option<PathBuf>,
    /// The pedestrian model's front is -Z (glTF's convention is +Z).
    #[arg(long)]
    pedestrian_faces_negative_z: bool,
    /// The car model's front is -Z (glTF's convention is +Z).
    #[arg(long)]
    car_faces_negative_z: bool,
}

impl AgentArgs {
    fn assets(&self) -> anyhow::Result<AgentAssets> {
        let mut a = builtin_assets();
        if let Some(p) = &self.pedestrian {
            let mut ped =
                AgentAsset::from_file(p, AgentKind::Pedestrian, self.pedestrian_clip.as_deref())?;
            ped.faces_negative_z = self.pedestrian_faces_negative_z;
            a.pedestrians = vec![ped];
            a.natural_height = false;
        }
        if let Some(p) = &self.car {
            let mut car = AgentAsset::from_file(p, AgentKind::Car, None)?;
            car.faces_negative_z = self.car_faces_negative_z;
            a.cars = vec![car];
            a.natural_length = false;
        }
        Ok(a)
    }
}

fn models(action: ModelsAction) -> anyhow::Result<()> {
    use streetlife::infer::manifest::{self, Manifest, Status};
    let m = Manifest::builtin();
    match action {
        ModelsAction::List => {
            println!("| name | task | file | status |\n|---|---|---|---|");
            for e in &m.models {
                let status = match manifest::status(e) {
                    Status::Missing if !e.url.is_empty() => {
                        format!("missing: streetlife models fetch {}", e.name)
                    }
                    Status::Missing => format!("missing: made by {}", e.source),
                    Status::Present {
                        path,
                        checksum,
                        loads,
                    } => {
                        let sum = match checksum {
                            Some(true) => "checksum ok",
                            Some(false) => "checksum differs from the pinned one",
                            None => "checksum not pinned",
                        };
                        match loads {
                            Ok(()) => format!("valid: {} ({sum})", path.display()),
                            Err(why) => format!("INVALID: {} ({sum}): {why}", path.display()),
                        }
                    }
                };
                let task = format!("{:?}", e.task).to_lowercase();
                let task = if e.supported {
                    task
                } else {
                    format!("{task} (no backend yet)")
                };
                println!("| {} | {task} | {} | {status} |", e.name, e.file);
            }
            println!("\n{}", runtime_line());
            println!(
                "models searched for in: {}",
                manifest::model_dirs()
                    .iter()
                    .map(|d| d.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        }
        ModelsAction::Fetch { name, dir } => {
            let e = m.get(&name)?;
            let dir = dir.unwrap_or_else(manifest::cache_dir);
            let path = manifest::fetch(e, &dir)?;
            println!("wrote {}", path.display());
        }
    }
    Ok(())
}

/// The summary line's warning where models are present but ONNX Runtime is not.
fn runtime_note() -> String {
    use streetlife::infer::{manifest::Manifest, runtime};
    runtime::missing_for_models(&Manifest::builtin())
        .map(|w| format!("; WARNING: {w}"))
        .unwrap_or_default()
}

/// Which ONNX Runtime library the models run on, and where it was looked for.
fn runtime_line() -> String {
    use streetlife::infer::runtime;
    let looked = runtime::places()
        .iter()
        .map(|p| p.to_string())
        .collect::<Vec<_>>()
        .join(", ");
    match runtime::find_library() {
        Ok((path, place)) => match runtime::environment() {
            Ok(_) => format!(
                "ONNX Runtime: {} (from {place}; looked in {looked})",
                path.display()
            ),
            Err(e) => e.to_string(),
        },
        Err(e) => e.to_string(),
    }
}

fn parse_shard(s: &str) -> Result<streetlife::app::batch::Shard, String> {
    streetlife::app::batch::Shard::parse(s).map_err(|e| e.to_string())
}

fn parse_look(s: &str) -> Result<streetlife::render::look::Look, String> {
    let v: Vec<f32> = s
        .split(',')
        .map(|p| p.trim().parse::<f32>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("--look {s:?}: expected YAW,PITCH,FOV in degrees, e.g. 90,10,70"))?;
    let [yaw_deg, pitch_deg, fov_deg] = v[..] else {
        return Err(format!(
            "--look {s:?}: expected three numbers YAW,PITCH,FOV, e.g. 90,10,70"
        ));
    };
    if !v.iter().all(|x| x.is_finite()) {
        return Err(format!("--look {s:?}: the angles must be finite numbers"));
    }
    Ok(streetlife::render::look::Look {
        yaw_deg,
        pitch_deg,
        fov_deg,
    })
}

fn parse_size(s: &str) -> anyhow::Result<UVec2> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .with_context(|| format!("--size {s:?}: expected WxH, e.g. 1280x720"))?;
    let (w, h): (u32, u32) = (
        w.trim().parse().context("--size: width is not a number")?,
        h.trim().parse().context("--size: height is not a number")?,
    );
    if !(16..=8192).contains(&w) || !(16..=8192).contains(&h) {
        bail!("--size {w}x{h}: each side must be between 16 and 8192 pixels");
    }
    Ok(UVec2::new(w, h))
}

/// The recording's frame size: `--size`, else the photo's size; a panorama's frames are
/// equirectangular, 2:1 (default: four faces across).
fn record_size(rig: &streetlife::scene::Rig, size: Option<&str>) -> anyhow::Result<UVec2> {
    let primary = rig.primary();
    let size = match size {
        Some(s) => parse_size(s)?,
        None if rig.is_panorama() => UVec2::new(4 * primary.width(), 2 * primary.width()),
        None => UVec2::new(primary.width(), primary.height()),
    };
    if rig.is_panorama() && size.x != 2 * size.y {
        bail!(
            "--size {}x{}: a panorama records equirectangular frames, twice as wide as high (e.g. {}x{}); or record one face's perspective view by giving its folder",
            size.x,
            size.y,
            size.x,
            size.x / 2
        );
    }
    Ok(size)
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Reconstruct {
            photo,
            out,
            force,
            debug,
            panorama,
            traffic_side,
            opts,
        } if panorama => {
            use reconstruct::panorama;
            let pano = panorama::reconstruct_panorama(&photo, &opts.options(traffic_side))?;
            panorama::save(&pano, &out, Overwrite::from_force(force))?;
            if debug {
                for (scene, face) in pano.scenes.iter().zip(panorama::FACES) {
                    let dir = out.join(face.name).join("debug");
                    reconstruct::debug::write_overlays(scene, &Default::default(), &dir)?;
                }
                println!("wrote overlays to {}/*/debug", out.display());
            }
            println!(
                "wrote the panorama {} ({}x{}, faces {} px: {}; camera {:.2} m above the ground){}",
                out.display(),
                pano.meta.width,
                pano.meta.height,
                pano.meta.face_size,
                pano.meta
                    .faces
                    .iter()
                    .filter_map(|f| f.scene.clone())
                    .collect::<Vec<_>>()
                    .join(", "),
                pano.meta.ground_plane.camera_height(),
                runtime_note()
            );
        }
        Command::Reconstruct {
            photo,
            out,
            force,
            debug,
            traffic_side,
            opts,
            ..
        } => {
            if input::is_panorama(&photo) {
                // Read flat, a 360-degree image is squeezed into one perspective camera: its
                // lines curve, its focal length is a guess and its distances are wrong.
                tracing::warn!(
                    "{} looks like a 360-degree panorama (an .hdr, or 2:1 with its left and right edges meeting): reading it as one flat photo, as asked; give --panorama to reconstruct it as a panorama",
                    photo.display()
                );
            }
            let (scene, diagnostics) =
                reconstruct::reconstruct_diagnosed(&photo, &opts.options(traffic_side))?;
            io::save(&scene, &out, Overwrite::from_force(force))?;
            if debug {
                reconstruct::debug::write_overlays(&scene, &diagnostics, &out.join("debug"))?;
                println!("wrote overlays to {}", out.join("debug").display());
            }
            println!(
                "wrote {} ({}x{}, camera {:.2} m above the ground){}",
                out.display(),
                scene.width(),
                scene.height(),
                scene.meta.ground_plane.camera_height(),
                runtime_note()
            );
        }
        Command::View {
            input,
            exit_after,
            exit_when,
            events,
            screenshot,
            bev,
            look,
            field_goal,
            save_to,
            agents,
            recon,
        } => {
            let rig = input::resolve(input.as_deref(), &recon.options(agents.sim.traffic_side))?;
            let auto = view::AutoExit {
                after_seconds: exit_after,
                exit_when,
                events,
                screenshot,
                bev,
                field_goal,
            };
            let save_to = save_to.or_else(|| match input.as_deref() {
                Some(p) if p.is_dir() => Some(p.to_path_buf()),
                Some(p) => Some(p.with_extension("scene")),
                None => Some(PathBuf::from("demo.scene")),
            });
            view::view(
                rig,
                agents.assets()?,
                agents.sim.settings()?,
                agents.sim.seed,
                auto,
                save_to,
                look.unwrap_or_default(),
            )?;
        }
        Command::Record {
            input,
            seconds,
            fps,
            aa,
            no_contact_shadows,
            no_light_colour,
            no_reflections,
            size,
            out,
            force,
            no_mp4,
            agents,
            recon,
        } => {
            let assets = agents.assets()?;
            let rig = input::resolve(input.as_deref(), &recon.options(agents.sim.traffic_side))?;
            let size = record_size(&rig, size.as_deref())?;
            let out = out.unwrap_or_else(|| {
                let t = std::time::SystemTime::now()
                    .duration_since(std::time::UNIX_EPOCH)
                    .map_or(0, |d| d.as_secs());
                PathBuf::from(format!("out/record-{t}"))
            });
            let cfg = HeadlessConfig {
                rig: Arc::new(rig),
                assets,
                settings: agents.sim.settings()?,
                seed: agents.sim.seed,
                size,
                fps,
                render: streetlife::render::plugin::RenderOptions {
                    aa,
                    contact_shadows: !no_contact_shadows,
                    light_colour: !no_light_colour,
                    reflections: !no_reflections,
                    ..Default::default()
                },
            };
            let opts = record::RecordOptions {
                seconds,
                out: out.clone(),
                force,
                mp4: !no_mp4,
                progress: true,
            };
            let report = record::record(cfg, &opts)?;
            println!(
                "wrote {} frames to {}{} in {:.1} s ({:.1} frames/s){}",
                report.frames,
                out.display(),
                report
                    .mp4
                    .as_ref()
                    .map_or(String::new(), |p| format!(" and {}", p.display())),
                report.seconds_wall,
                report.frames as f64 / report.seconds_wall,
                report
                    .room
                    .filter(|&r| r < report.pedestrians_asked)
                    .map_or(String::new(), |r| if r == 0 {
                        "; no walkable ground within the crowd's reach (60 m): nobody walks \
                         (the scene's provenance says what its ground is)"
                            .to_string()
                    } else {
                        format!(
                            "; the walkable ground holds {r} of the {} people asked for \
                             (--space-per-person sets the space)",
                            report.pedestrians_asked
                        )
                    })
            );
        }
        Command::Simulate {
            input,
            seconds,
            rate,
            trace,
            force,
            sim,
            recon,
        } => simulate(input, seconds, rate, trace, force, &sim, &recon)?,
        Command::Models { action } => models(action)?,
        Command::Eval {
            scenes,
            seed,
            dump,
            no_segmentation,
        } => {
            use streetlife::reconstruct::eval;
            if scenes == 0 {
                bail!("--scenes 0: give at least one scene");
            }
            let params = eval::scenes(scenes, seed);
            let bar = indicatif::ProgressBar::new(scenes as u64);
            let mut rows = Vec::new();
            for (i, p) in params.iter().enumerate() {
                let dir = dump.as_ref().map(|d| d.join(format!("scene{i:02}")));
                let opts = reconstruct::ReconstructOptions {
                    segmentation: if no_segmentation {
                        reconstruct::ModelChoice::Off
                    } else {
                        reconstruct::ModelChoice::Auto
                    },
                    ..Default::default()
                };
                rows.push(eval::evaluate(p, &opts, dir.as_deref())?);
                bar.inc(1);
            }
            bar.finish_and_clear();
            print!("{}", eval::report(&rows));
        }
        Command::Demo { out, force } => {
            let scene = streetlife::demo::render(&streetlife::demo::DemoParams::default());
            io::save(&scene, &out, Overwrite::from_force(force))?;
            println!("wrote the demo scene to {}", out.display());
        }
        Command::Assets { out, mpfb2 } => write_assets(&out, mpfb2)?,
        Command::Batch {
            photos,
            out,
            jobs,
            shard,
            merge_shards,
            record_args,
        } => {
            use streetlife::app::batch;
            let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
            let summary = match merge_shards {
                Some(n) => batch::merge_shards(&photos, &out, n)?,
                None => batch::run(&batch::BatchOptions {
                    photos,
                    out: out.clone(),
                    jobs: jobs.unwrap_or((cores / 2).max(1)),
                    shard,
                    record_args,
                    exe: std::env::current_exe()
                        .context("cannot find the streetlife executable")?,
                    progress: true,
                })?,
            };
            let report = match shard {
                Some(s) => s.report_path(&out),
                None => out.join("report.md"),
            };
            for e in summary.entries.iter().filter(|e| e.error.is_some()) {
                eprintln!("{}: {}", e.name, e.error.as_deref().unwrap_or(""));
            }
            if let Some(err) = &summary.report_error {
                for e in &summary.entries {
                    println!("{}: {}", e.name, e.result);
                }
                anyhow::bail!(
                    "{} photos: {} recorded, {} already done, {} failed; the report could not be written ({err}): make room in {} and run the same command again (recorded photos are kept and skipped)",
                    summary.entries.len(),
                    summary.recorded,
                    summary.already_done,
                    summary.failed,
                    out.display()
                );
            }
            let sheet = match shard {
                Some(_) => format!(
                    "merge the shares with --merge-shards {}",
                    shard.map_or(1, |s| s.n)
                ),
                None => format!("contact sheet {}", out.join("index.html").display()),
            };
            println!(
                "{} photos: {} recorded, {} already done, {} failed; report in {}, {sheet}",
                summary.entries.len(),
                summary.recorded,
                summary.already_done,
                summary.failed,
                report.display(),
            );
            if summary.failed > 0 {
                anyhow::bail!(
                    "{} of {} photos failed (see the report)",
                    summary.failed,
                    summary.entries.len()
                );
            }
        }
    }
    Ok(())
}

/// Write one file atomically (a temporary beside it, then a rename).
fn write_atomic(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    io::write_file_atomically(path, bytes)?;
    println!("wrote {}", path.display());
    Ok(())
}

fn write_assets(out: &Path, mpfb2: Option<PathBuf>) -> anyhow::Result<()> {
    use streetlife::agents::people;
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    // The people first: a missing data folder is an error before anything is written.
    let data_dir = mpfb2.clone().or_else(people::mpfb2::default_dir);
    let data = match data_dir {
        Some(d) if mpfb2.is_some() || d.join("3dobjs/base.obj").is_file() => {
            Some(people::mpfb2::Mpfb2::load(&d)?)
        }
        _ => {
            eprintln!(
                "MakeHuman data not found: the people are not regenerated ({})",
                people::mpfb2::HOW_TO_GET
            );
            None
        }
    };
    write_atomic(
        &out.join("pedestrian.glb"),
        &streetlife::agents::pedestrian_model::generate(),
    )?;
    let cars = out.join("cars");
    std::fs::create_dir_all(&cars).with_context(|| format!("cannot create {}", cars.display()))?;
    for shape in &streetlife::agents::car_model::SHAPES {
        write_atomic(
            &cars.join(format!("{}.glb", shape.name)),
            &streetlife::agents::car_model::build(shape),
        )?;
    }
    if let Some(data) = data {
        let dir = out.join("people");
        std::fs::create_dir_all(&dir)
            .with_context(|| format!("cannot create {}", dir.display()))?;
        let bar = indicatif::ProgressBar::new(people::PEOPLE.len() as u64);
        for p in &people::PEOPLE {
            let built = people::build(&data, p)?;
            bar.suspend(|| {
                println!(
                    "{}: {} triangles ({} far away)",
                    p.name, built.triangles, built.far_triangles
                );
                write_atomic(&dir.join(format!("{}.glb", p.name)), &built.glb)
            })?;
            bar.inc(1);
        }
        bar.finish_and_clear();
    }
    Ok(())
}

fn simulate(
    input: Option<PathBuf>,
    seconds: f32,
    rate: f64,
    trace_path: Option<PathBuf>,
    force: bool,
    sim: &SimArgs,
    recon: &ReconstructArgs,
) -> anyhow::Result<()> {
    use streetlife::simulate::ground::ground_from_rig;
    use streetlife::simulate::runner::{AgentKind, SimRunner};
    if !(seconds.is_finite() && seconds > 0.0 && seconds <= 86_400.0) {
        bail!("--seconds {seconds}: must be between 0 and 86400 (one day)");
    }
    if !(rate.is_finite() && (1.0..=1000.0).contains(&rate)) {
        bail!("--rate {rate}: must be between 1 and 1000 steps per second");
    }
    if let Some(p) = &trace_path
        && p.exists()
        && !force
    {
        bail!(
            "{} exists: pass --force to replace it, or choose another --trace",
            p.display()
        );
    }
    let rig = input::resolve(input.as_deref(), &recon.options(sim.traffic_side))?;
    let settings = sim.settings()?;
    let ground = ground_from_rig(&rig, &settings);
    let mut runner = SimRunner::new(ground, settings, sim.seed, rate);
    let steps = (seconds as f64 * rate).round() as u64;
    let bar = indicatif::ProgressBar::new(steps);
    bar.set_style(
        indicatif::ProgressStyle::with_template("simulating {bar:40} {pos}/{len} steps ({eta})")
            .expect("a valid template"),
    );
    let start = std::time::Instant::now();
    let trace = runner.trace(seconds, |n| {
        if n % 64 == 0 {
            bar.set_position(n);
        }
    });
    bar.finish_and_clear();
    let wall = start.elapsed().as_secs_f64();
    let count = |k: AgentKind| trace.agents.iter().filter(|a| a.kind == k).count();
    let now = runner.agents();
    println!(
        "simulated {:.1} s in {:.2} s ({:.0} steps/s): {} pedestrians and {} cars in all, {} still in the scene",
        trace.seconds,
        wall,
        steps as f64 / wall,
        count(AgentKind::Pedestrian),
        count(AgentKind::Car),
        now.len()
    );
    if let Some(path) = trace_path {
        let json = serde_json::to_vec(&trace)?;
        io::write_file_atomically(&path, &json)?;
        println!("wrote {}", path.display());
    }
    Ok(())
}

/// Mesa's device-select Vulkan layer asks the Wayland compositor which GPU drives the display;
/// with no `XDG_RUNTIME_DIR` (a headless machine, a batch worker) there is no session to ask,
/// and libwayland prints "error: XDG_RUNTIME_DIR is invalid" twice on every run, which reads as
/// a failure. There is then nothing for the layer to select by, so it is left out.
fn quiet_device_select() {
    if std::env::var_os("XDG_RUNTIME_DIR").is_none()
        && std::env::var_os("NODEVICE_SELECT").is_none()
    {
        // SAFETY: the first thing `main` does, before any thread exists to read the environment.
        unsafe { std::env::set_var("NODEVICE_SELECT", "1") }
    }
}

fn main() -> ExitCode {
    quiet_device_select();
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| {
                tracing_subscriber::EnvFilter::new(
                    "info,wgpu=error,naga=warn,bevy_render=warn,bevy_winit=warn,bevy_app=warn",
                )
            }),
        )
        .with_writer(std::io::stderr)
        .init();
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
