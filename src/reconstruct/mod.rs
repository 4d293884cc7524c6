//! Reconstruction: a photo in, a scene out.
//!
//! Steps (each its own file):
//! 1. [`photo`]: read and check the photo, turn it upright, bring it to the working resolution.
//! 2. [`camera`]: the focal length (EXIF or options) and so the intrinsics.
//! 3. [`segments`] and [`vanishing`]: line segments, the vertical (else the street's) vanishing
//!    point, and so world up, pitch and roll (unless `--horizon-y` is given).
//! 4. [`plane`]: the ground plane from world up (or the horizon row) and the camera height.
//! 5. [`regions`]: ground below the horizon is walkable, at the plane's depth.
//! 6. [`shadows`]: the photo's ground shadows and their ratio k (classical), which set the
//!    ambient light.
//! 7. The origin/destination pool from the BEV grid's border ([`crate::scene::bev`]).
//!
//! Later estimators (segmentation, depth, vanishing points, inpainting) replace steps, not the
//! scene they produce.

pub mod camera;
pub mod debug;
pub mod eval;
pub mod height;
pub mod inpaint;
pub mod photo;
pub mod plane;
pub mod regions;
pub mod segments;
pub mod shadows;
pub mod vanishing;

use std::path::Path;

use anyhow::bail;
use glam::Vec3;

use crate::scene::bev::{BevConfig, BevGrid, from_sim};
use crate::scene::{
    FORMAT_NAME, FORMAT_VERSION, ImageSize, Intrinsics, LightKind, Provenance, Scene, SceneFiles,
    SceneMeta, Sun,
};
pub use camera::FocalOptions;

/// The camera height when nothing tells it, metres (eye level).
pub const DEFAULT_CAMERA_HEIGHT: f32 = 1.6;

/// Which person and vehicle detector to run.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum DetectorChoice {
    /// The model in a models folder (see [`crate::infer::detector::find_model`]) if there is one
    /// and ONNX Runtime loads; otherwise go on without.
    #[default]
    Auto,
    /// This model; failing to load it is an error.
    Path(std::path::PathBuf),
    Off,
}

/// Everything `streetlife reconstruct` can be told.
#[derive(Clone, Debug)]
pub struct ReconstructOptions {
    pub focal: FocalOptions,
    /// Horizon row in the original photo's pixels; default: the principal point's row (level).
    pub horizon_y: Option<f32>,
    /// Camera height above the ground, metres; `None`: from detected people and cars where a
    /// detector is available, else [`DEFAULT_CAMERA_HEIGHT`].
    pub camera_height: Option<f32>,
    pub detector: DetectorChoice,
    /// Cut detected people and vehicles out of the clean plate (PatchMatch fill; large holes
    /// still come out soft, so it is not the default yet).
    pub remove_objects: bool,
    /// Sun azimuth, degrees clockwise from the view direction, and elevation above the horizon.
    pub sun_azimuth_deg: f32,
    pub sun_elevation_deg: f32,
    /// Longer side of the working resolution.
    pub max_side: u32,
}

impl Default for ReconstructOptions {
    fn default() -> Self {
        Self {
            focal: FocalOptions::default(),
            horizon_y: None,
            camera_height: None,
            detector: DetectorChoice::Auto,
            remove_objects: false,
            sun_azimuth_deg: 135.0,
            sun_elevation_deg: 45.0,
            max_side: 2048,
        }
    }
}

/// Origins and destinations farther than this are not used: people there are a few pixels tall.
const MAX_OD_DISTANCE: f32 = 35.0;

/// Ground farther than this is left unlabelled (its cells are tiny and its depth unreliable).
const MAX_GROUND_DEPTH: f32 = 150.0;

/// Reconstruct a scene from a photo file.
pub fn reconstruct(path: &Path, opts: &ReconstructOptions) -> anyhow::Result<Scene> {
    reconstruct_diagnosed(path, opts).map(|(scene, _)| scene)
}

/// Reconstruct from a decoded, upright photo and its focal length (in the photo's pixels).
pub fn reconstruct_image(
    image: image::RgbImage,
    focal: camera::Focal,
    opts: &ReconstructOptions,
    source: &str,
) -> anyhow::Result<Scene> {
    reconstruct_image_diagnosed(image, focal, opts, source).map(|(scene, _)| scene)
}

/// What the estimators saw on the way, for `--debug` overlays.
#[derive(Clone, Debug, Default)]
pub struct Diagnostics {
    /// Line segments at the working resolution.
    pub segments: Vec<segments::Segment>,
    pub camera_up: Option<vanishing::CameraUp>,
    /// People and vehicles found, at the working resolution.
    pub detections: Vec<crate::infer::detector::Detection>,
    /// Wall time of each step, milliseconds, in order.
    pub stages: Vec<(&'static str, f64)>,
}

/// Reconstruct a scene from a photo file, with the estimators' diagnostics.
pub fn reconstruct_diagnosed(
    path: &Path,
    opts: &ReconstructOptions,
) -> anyhow::Result<(Scene, Diagnostics)> {
    let p = photo::load(path)?;
    let (w0, h0) = p.original_size;
    let focal = camera::focal_length(w0, h0, &opts.focal, p.exif.as_ref())
        .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    reconstruct_image_diagnosed(p.image, focal, opts, &path.display().to_string())
}

/// [`reconstruct_image`] with the estimators' diagnostics.
pub fn reconstruct_image_diagnosed(
    image: image::RgbImage,
    focal: camera::Focal,
    opts: &ReconstructOptions,
    source: &str,
) -> anyhow::Result<(Scene, Diagnostics)> {
    let (w0, h0) = image.dimensions();
    if let Some(hc) = opts.camera_height
        && !(hc.is_finite() && (0.2..=100.0).contains(&hc))
    {
        bail!("--camera-height {hc} must be between 0.2 and 100 metres");
    }
    let k0 = Intrinsics::centred(w0, h0, focal.f_px);
    let horizon0 = opts.horizon_y.unwrap_or(k0.cy);
    if !horizon0.is_finite() || horizon0 >= h0 as f32 - 1.0 {
        bail!(
            "{source}: --horizon-y {horizon0} leaves no ground in the {w0}x{h0} photo (the horizon must be above the bottom row)"
        );
    }
    let mut stages: Vec<(&'static str, f64)> = Vec::new();
    let mut clock = std::time::Instant::now();
    let mut lap = |name: &'static str| {
        stages.push((name, clock.elapsed().as_secs_f64() * 1e3));
        clock = std::time::Instant::now();
    };
    let (img, s) = photo::to_working_resolution(image, opts.max_side);
    lap("working resolution");
    let (w, h) = img.dimensions();
    let k = k0.scaled(w as f32 / w0 as f32, h as f32 / h0 as f32);
    let horizon = (horizon0 + 0.5) * s - 0.5;
    // Horizon: given, else from vanishing points, else a level camera (said in the log and the
    // provenance).
    let segments = if opts.horizon_y.is_some() {
        Vec::new()
    } else {
        segments::detect_segments(&img, &segments::SegmentParams::default())
    };
    lap("line segments");
    let camera_up = if opts.horizon_y.is_some() {
        None
    } else {
        vanishing::camera_up(&k, &segments, &vanishing::VanishingParams::default())
    };
    let (unit_plane, horizon_estimate) = match (&opts.horizon_y, &camera_up) {
        (Some(_), _) => (
            plane::plane_from_horizon(&k, horizon, 1.0),
            "option --horizon-y".to_string(),
        ),
        (None, Some(up)) => (plane::plane_from_up(up.up, 1.0), up.describe()),
        (None, None) => {
            tracing::warn!(
                "{source}: no vanishing lines found (no verticals, no lines into the distance): assuming a level camera; give --horizon-y ROW to set the horizon"
            );
            (
                plane::plane_from_horizon(&k, horizon, 1.0),
                "default: level camera (no vanishing lines found)".to_string(),
            )
        }
    };
    // Checked before any costly step: the orientation alone decides it.
    if !unit_plane.camera_is_above() {
        bail!(
            "{source}: the horizon at row {horizon0} means the camera looks almost straight down; give --horizon-y"
        );
    }
    lap("vanishing points");
    // People and vehicles: their boxes give the camera height.
    let (detections, detector_note) = detect(&img, opts)?;
    lap("detector");
    let estimate = height::camera_height(&detections, &k, &unit_plane, (w, h));
    let (camera_height, height_estimate) = match (opts.camera_height, estimate) {
        (Some(hc), _) => (hc, format!("option --camera-height: {hc} m")),
        (None, Some(e)) => (
            e.height,
            format!(
                "from {} people and {} cars standing on the ground (Hoiem et al.): {:.2} m",
                e.people, e.cars, e.height
            ),
        ),
        (None, None) => (
            DEFAULT_CAMERA_HEIGHT,
            format!("default {DEFAULT_CAMERA_HEIGHT} m ({detector_note})"),
        ),
    };
    let plane = plane::with_height(&unit_plane, camera_height);
    // The clean plate: people and vehicles cut out (their boxes grown by 10%, as in the paper)
    // and filled from the photo's own textures.
    let boxes: Vec<_> = detections.iter().map(|d| (d.min, d.max)).collect();
    let (img, plate_estimate) = if !opts.remove_objects {
        (
            img,
            "the photo itself (no removal asked: --remove-objects)".to_string(),
        )
    } else if boxes.is_empty() {
        (
            img,
            "the photo itself (nothing detected to remove)".to_string(),
        )
    } else {
        let hole = inpaint::box_mask(w, h, &boxes, 0.1);
        let filled = inpaint::inpaint(&img, &hole, &inpaint::InpaintParams::default());
        (
            filled,
            format!(
                "{} people and vehicles removed (detector boxes + 10%), filled by PatchMatch",
                boxes.len()
            ),
        )
    };
    lap("clean plate");
    let (mut labels, mut depth) = regions::ground_below_horizon(w, h, &k, &plane, MAX_GROUND_DEPTH);
    // Objects left in the photo stand where they touch the ground: each box becomes an
    // obstacle at its foot's depth, so agents go round parked cars and pass behind them.
    if !opts.remove_objects {
        regions::stand_up(&mut labels, &mut depth, &k, &plane, &boxes);
    }
    lap("regions and depth");
    let mut sun = sun_from_angles(&plane, opts.sun_azimuth_deg, opts.sun_elevation_deg);
    // The photo's own shadows, and their ratio k where lit and shadowed ground lie side by
    // side: the ambient light follows from k (k = A / (A + I cos)), so agents' shadows match.
    let found = shadows::photo_shadows(&img, &labels, &shadows::ShadowParams::default());
    lap("photo shadows");
    let shadow_estimate = match found.ratio {
        Some(k) if (0.05..0.95).contains(&k) => {
            let cos = sun.direction.dot(plane.up()).max(0.05);
            sun.ambient = k * sun.intensity * cos / (1.0 - k);
            sun.shadow_ratio = k;
            format!(
                "classical: darker ground of like colour, {:.0}% of the ground, k = {k:.2} measured",
                100.0 * found.coverage
            )
        }
        _ => format!(
            "classical: darker ground of like colour, {:.0}% of the ground, k from the default light (no lit and shadowed ground side by side)",
            100.0 * found.coverage
        ),
    };
    let mut meta = SceneMeta {
        format: FORMAT_NAME.into(),
        version: FORMAT_VERSION,
        image: ImageSize {
            width: w,
            height: h,
        },
        intrinsics: k,
        ground_plane: plane,
        sun,
        lanes: Vec::new(),
        crosswalks: Vec::new(),
        od_pool: Vec::new(),
        files: SceneFiles::default(),
        provenance: Provenance {
            source: source.into(),
            generator: format!(
                "streetlife {} reconstruct (geometric)",
                env!("CARGO_PKG_VERSION")
            ),
            estimators: [
                ("focal_length".to_string(), focal.source.clone()),
                ("horizon".into(), horizon_estimate),
                ("camera_height".into(), height_estimate),
                ("detector".into(), detector_note.clone()),
                (
                    "regions".into(),
                    "geometric: ground below the horizon".into(),
                ),
                ("sun".into(), "options --sun-azimuth/--sun-elevation".into()),
                ("shadows".into(), shadow_estimate),
                ("clean_plate".into(), plate_estimate),
                (
                    "depth".into(),
                    if opts.remove_objects || boxes.is_empty() {
                        "the ground plane below the horizon".to_string()
                    } else {
                        format!(
                            "the ground plane below the horizon; {} detected objects stand at their foot's depth (obstacles)",
                            boxes.len()
                        )
                    },
                ),
            ]
            .into_iter()
            .collect(),
        },
    };
    let mut scene = Scene {
        meta: meta.clone(),
        clean_plate: img,
        labels,
        depth,
        shadow: found.mask,
    };
    let frame = scene.frame();
    let grid = BevGrid::from_scene(&scene, BevConfig::default());
    lap("BEV grid");
    meta.od_pool = grid
        .border_points(12, MAX_OD_DISTANCE)
        .into_iter()
        .map(|p| from_sim(&frame, p))
        .collect();
    lap("origins and destinations");
    scene.meta = meta;
    Ok((
        scene,
        Diagnostics {
            segments,
            camera_up,
            detections,
            stages,
        },
    ))
}

/// Run the detector `opts` asks for on the working image: its detections and a note for the
/// provenance. `Auto` goes on without one (saying why); an explicit model that fails is an error.
fn detect(
    img: &image::RgbImage,
    opts: &ReconstructOptions,
) -> anyhow::Result<(Vec<crate::infer::detector::Detection>, String)> {
    use crate::infer::detector::{Detector, find_model};
    let path = match &opts.detector {
        DetectorChoice::Off => return Ok((Vec::new(), "no detector: --no-detector".into())),
        DetectorChoice::Path(p) => p.clone(),
        DetectorChoice::Auto => match find_model() {
            Some(p) => p,
            None => {
                return Ok((
                    Vec::new(),
                    "no detector: no model in models/ (see models/README.md)".into(),
                ));
            }
        },
    };
    let loaded = Detector::load(&path);
    let mut detector = match (loaded, &opts.detector) {
        (Ok(d), _) => d,
        (Err(e), DetectorChoice::Auto) => {
            tracing::warn!("{e:#}: going on without a detector");
            return Ok((Vec::new(), format!("no detector: {e}")));
        }
        (Err(e), _) => return Err(e),
    };
    let (found, secs) = detector.detect(img, 0.5)?;
    let note = format!(
        "{} ({} people and vehicles, {:.2} s)",
        path.display(),
        found.len(),
        secs
    );
    Ok((found, note))
}

/// A sun from azimuth (clockwise from the view direction, seen from above) and elevation.
pub fn sun_from_angles(
    plane: &crate::scene::GroundPlane,
    azimuth_deg: f32,
    elevation_deg: f32,
) -> Sun {
    let frame = crate::scene::GroundFrame::new(plane);
    let (az, el) = (azimuth_deg.to_radians(), elevation_deg.to_radians());
    // Ground frame: forward is -Z, right is +X, up is +Y.
    let world = Vec3::new(az.sin() * el.cos(), el.sin(), -az.cos() * el.cos());
    let direction = frame.rotation.transpose() * world;
    let (intensity, ambient) = (1.0, 0.45);
    Sun {
        direction,
        intensity,
        ambient,
        kind: LightKind::Directional,
        shadow_ratio: ambient / (ambient + intensity * el.sin().max(0.05)),
        confidence: 0.0,
    }
}
