//! Reconstruction: a photo in, a scene out (Section 3.1 of the paper).
//!
//! Steps (each its own file):
//! 1. [`photo`]: read and check the photo, turn it upright, bring it to the working resolution.
//! 2. [`camera`]: the focal length (EXIF or options) and so the intrinsics.
//! 3. [`segments`] and [`vanishing`]: line segments, the vertical (else the street's) vanishing
//!    point, and so world up, pitch and roll (unless `--horizon-y` is given).
//! 4. Learned estimators where their models are present ([`crate::infer`]): people and
//!    vehicles (detector), a label map (segmentation), metric depth (model or `--depth-map`).
//! 5. [`plane`]: the ground plane fit to the metric depth of ground pixels (RANSAC, then least
//!    squares), else from world up and the camera height ([`height`]: people and cars).
//! 6. The clean plate: people and vehicles cut out (boxes + 10%) and filled ([`inpaint`], or
//!    LaMa), with `--remove-objects`.
//! 7. [`regions`]: labels from the label map, else ground below the horizon split into road and
//!    sidewalk by colour across the street ([`road`]); zebra stripes ([`crosswalks`]); depth
//!    for ground (the plane), standing things (their ground contact) and walls (vertical
//!    planes fitted to their feet, [`walls`]).
//! 8. [`shadows`] and [`sun`]: photo shadows and k; the sun from options, else EXIF position,
//!    time and heading, else the shadows vertical things cast ([`cast_shadows`]), else a
//!    default; overcast photos get a diffuse light.
//! 9. Lanes from the drivable region, the origin/destination pool from the BEV grid's border.
//!
//! Every estimate's source goes into the scene's provenance. 360-degree panoramas go through
//! [`panorama`]: six cube faces, the side faces reconstructed as above with one shared plane
//! and sun.

pub mod camera;
pub mod cast_shadows;
pub mod crosswalks;
pub mod debug;
pub mod eval;
pub mod free_space;
pub mod hdr;
pub mod height;
pub mod inpaint;
pub mod panorama;
pub mod panorama_rig;
pub mod photo;
pub mod plane;
pub mod regions;
pub mod road;
pub mod segments;
pub mod shadows;
pub mod sun;
pub mod vanishing;
pub mod walls;

use std::path::Path;

use anyhow::bail;
use glam::Vec3;

use crate::scene::bev::{BevConfig, BevGrid, DRIVABLE, from_sim};
use crate::scene::lanes::{LaneParams, lanes_from_drivable};
use crate::scene::{
    Crosswalk, FORMAT_NAME, FORMAT_VERSION, ImageSize, Intrinsics, Label, Lane, LightKind,
    Provenance, Scene, SceneFiles, SceneMeta, Sun,
};
pub use camera::FocalOptions;

/// The camera height when nothing tells it, metres (eye level).
pub const DEFAULT_CAMERA_HEIGHT: f32 = 1.6;

/// Which model a learned step runs.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum ModelChoice {
    /// The manifest's model of that task in a models folder (see
    /// [`crate::infer::manifest::model_dirs`]) if there is one and it loads; otherwise go on
    /// with the classical estimate, saying so.
    #[default]
    Auto,
    /// This model; failing to load it is an error.
    Path(std::path::PathBuf),
    Off,
}

/// The detector's choice (a [`ModelChoice`]).
pub type DetectorChoice = ModelChoice;

impl ModelChoice {
    /// The manifest entry and model file this choice names for `task`: `None` when off, or
    /// (Auto) when no model of that task is in the models folders; a path the manifest has no
    /// entry of that task for is an error (`what`: the task's name in it).
    fn resolve<'m>(
        &self,
        manifest: &'m crate::infer::manifest::Manifest,
        task: crate::infer::manifest::Task,
        what: &str,
    ) -> anyhow::Result<Option<(&'m crate::infer::manifest::ModelEntry, std::path::PathBuf)>> {
        match self {
            ModelChoice::Off => Ok(None),
            ModelChoice::Path(p) => match manifest.for_path(task, p) {
                Some(e) => Ok(Some((e, p.clone()))),
                None => bail!("no {what} entry in models/models.toml"),
            },
            ModelChoice::Auto => Ok(manifest.find_task(task)),
        }
    }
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
    pub detector: ModelChoice,
    pub segmentation: ModelChoice,
    pub depth_model: ModelChoice,
    /// A metric depth map to use instead of a depth model (16-bit PNG, metres = value / 256,
    /// 0 = no data: KITTI's and the scene format's convention), at the photo's size.
    pub depth_map: Option<std::path::PathBuf>,
    pub inpainter: ModelChoice,
    /// Cut detected people and vehicles out of the clean plate (PatchMatch fill, or LaMa where
    /// its model is present; PatchMatch leaves large holes soft, so it is not the default).
    pub remove_objects: bool,
    /// Without a label map, end each column's ground at its free-space boundary (facades seen
    /// below the horizon are not ground); off: all the ground below the horizon is ground.
    pub free_space: bool,
    /// Sun azimuth, degrees clockwise from the view direction, and elevation above the horizon;
    /// `None`: from the EXIF position, time and heading, else a default.
    pub sun_azimuth_deg: Option<f32>,
    pub sun_elevation_deg: Option<f32>,
    /// Where and when the photo was taken (read from its EXIF by [`reconstruct`]).
    pub capture: Option<sun::Capture>,
    /// Which side of the road traffic keeps to, for the lanes written into the scene.
    pub traffic_side: crate::scene::lanes::TrafficSide,
    /// Longer side of the working resolution.
    pub max_side: u32,
    /// A ground plane already known (a panorama's face gets the one shared by all faces):
    /// no vanishing points, camera height or plane fit are estimated.
    pub ground_plane: Option<crate::scene::GroundPlane>,
}

impl Default for ReconstructOptions {
    fn default() -> Self {
        Self {
            focal: FocalOptions::default(),
            horizon_y: None,
            camera_height: None,
            detector: ModelChoice::Auto,
            segmentation: ModelChoice::Auto,
            depth_model: ModelChoice::Auto,
            depth_map: None,
            inpainter: ModelChoice::Auto,
            remove_objects: false,
            free_space: true,
            sun_azimuth_deg: None,
            sun_elevation_deg: None,
            capture: None,
            traffic_side: crate::scene::lanes::TrafficSide::Right,
            max_side: 2048,
            ground_plane: None,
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
    let mut opts = opts.clone();
    if opts.capture.is_none() {
        opts.capture = p.exif.as_ref().and_then(sun::capture_from_exif);
    }
    reconstruct_image_diagnosed(p.image, focal, &opts, &path.display().to_string())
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
    let shared = opts.ground_plane.is_some();
    let segments = if opts.horizon_y.is_some() || shared {
        Vec::new()
    } else {
        segments::detect_segments(&img, &segments::SegmentParams::default())
    };
    lap("line segments");
    let camera_up = if opts.horizon_y.is_some() || shared {
        None
    } else {
        vanishing::camera_up(&k, &segments, &vanishing::VanishingParams::default())
    };
    let (unit_plane, horizon_estimate) = match (opts.ground_plane, &opts.horizon_y, &camera_up) {
        (Some(p), _, _) => (
            plane::plane_from_up(p.up(), 1.0),
            "shared by the panorama's faces".to_string(),
        ),
        (None, Some(_), _) => (
            plane::plane_from_horizon(&k, horizon, 1.0),
            "option --horizon-y".to_string(),
        ),
        (None, None, Some(up)) => (plane::plane_from_up(up.up, 1.0), up.describe()),
        (None, None, None) => {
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
    let manifest = crate::infer::manifest::Manifest::builtin();
    let (segmentation, segmentation_note) = segment(&img, opts, &manifest)?;
    lap("segmentation");
    let (model_depth, depth_note) = metric_depth(&img, opts, &manifest, (w0, h0))?;
    lap("depth");
    // The ground plane: fit to metric depth where there is some, else world up and a height.
    let fit = model_depth
        .as_ref()
        .and_then(|d| fit_ground(d, &k, &unit_plane, segmentation.as_ref()));
    let estimate = height::camera_height(&detections, &k, &unit_plane, (w, h));
    let (plane, height_estimate, plane_estimate) = match (
        opts.ground_plane,
        &fit,
        opts.camera_height,
        estimate,
    ) {
        (Some(p), _, _, _) => (
            p,
            format!("shared by the panorama's faces: {:.2} m", p.camera_height()),
            "shared by the panorama's faces".to_string(),
        ),
        (None, Some(f), hc, _) => {
            let plane = hc.map_or(f.plane, |hc| plane::with_height(&f.plane, hc));
            let note = format!(
                "fit to metric depth ({depth_note}): RANSAC + least squares, {} of {} points within 0.15 m, rms {:.3} m",
                f.inliers, f.points, f.rms
            );
            let height = match hc {
                Some(hc) => format!("option --camera-height: {hc} m"),
                None => format!(
                    "the plane fit to metric depth: {:.2} m",
                    f.plane.camera_height()
                ),
            };
            (plane, height, note)
        }
        (None, None, Some(hc), _) => (
            plane::with_height(&unit_plane, hc),
            format!("option --camera-height: {hc} m"),
            "world up and the camera height".to_string(),
        ),
        (None, None, None, Some(e)) => (
            plane::with_height(&unit_plane, e.height),
            format!(
                "from {} people and {} cars standing on the ground (Hoiem et al.): {:.2} m",
                e.people, e.cars, e.height
            ),
            "world up and the camera height".to_string(),
        ),
        (None, None, None, None) => (
            plane::with_height(&unit_plane, DEFAULT_CAMERA_HEIGHT),
            format!("default {DEFAULT_CAMERA_HEIGHT} m ({detector_note})"),
            "world up and the camera height".to_string(),
        ),
    };
    if !plane.camera_is_above() {
        bail!(
            "{source}: the ground fit to the depth map is not under the camera (a photo taken upside down or straight down?); give --horizon-y and --camera-height, or leave out the depth"
        );
    }
    if plane.camera_height() > MAX_CAMERA_HEIGHT {
        bail!(
            "{source}: the camera is {:.0} m above the ground: a photo from high above (a roof, a drone) is not a street view streetlife can animate; if that is wrong, give --camera-height",
            plane.camera_height()
        );
    }
    lap("ground plane");
    // The clean plate: people and vehicles cut out (boxes grown by 10%, as in the paper) and
    // filled. Segmented people and vehicles count too.
    let mut boxes: Vec<_> = detections.iter().map(|d| (d.min, d.max)).collect();
    if let Some(seg) = &segmentation {
        boxes.extend(removable_boxes(seg));
    }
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
        fill(img, &hole, opts, &manifest, boxes.len())?
    };
    lap("clean plate");
    let keep_objects = !opts.remove_objects;
    let (mut labels, mut depth, mut regions_estimate) = match &segmentation {
        Some(seg) => {
            let (l, d) = regions::from_semantics(seg, &k, &plane, MAX_GROUND_DEPTH, keep_objects);
            (l, d, format!("label map ({segmentation_note})"))
        }
        None => {
            let (mut l, d) = regions::ground_below_horizon(w, h, &k, &plane, MAX_GROUND_DEPTH);
            // Facades and other upright things seen below the horizon are not ground: each
            // column's ground ends at its free-space boundary.
            let note = if opts.free_space {
                let detected;
                let lines = if segments.is_empty() {
                    detected = segments::detect_segments(&img, &segments::SegmentParams::default());
                    &detected
                } else {
                    &segments
                };
                let params = free_space::FreeSpaceParams::default();
                let walls = free_space::free_space(&img, &k, &plane, lines, &boxes, &params)
                    .map_or(0, |fs| {
                        free_space::apply(&fs, &mut l, &k, &plane, params.wall_height)
                    });
                format!(
                    "classical: ground below the horizon up to each column's free-space boundary (colour and vertical lines; {walls} pixels of upright things)"
                )
            } else {
                "classical: ground below the horizon (--no-free-space)".to_string()
            };
            (l, d, note)
        }
    };
    // Road and sidewalk by colour across the street where no label map says; the road band
    // also frames the search for zebra stripes.
    let split = road::split_road(&img, &labels, &k, &plane);
    if segmentation.is_none() {
        let n = road::apply(&split, &mut labels, &k, &plane);
        regions_estimate = match split.road {
            Some((u0, u1)) => format!(
                "{regions_estimate}; road by colour across the street: {:.1} m wide ({u0:.1}..{u1:.1} m), axis {:.0} deg from the view, {n} pixels",
                u1 - u0,
                split.frame.angle.to_degrees()
            ),
            None => format!(
                "{regions_estimate}; no road band found by colour (all walkable: a pedestrian scene)"
            ),
        };
    }
    // With a label map the road band is where its drivable pixels are.
    let split = if segmentation.is_some() {
        road::RoadSplit {
            road: road::drivable_band(&labels, &k, &plane, split.frame),
            ..split
        }
    } else {
        split
    };
    let zebras = crosswalks::find_crosswalks(&img, &labels, &k, &plane, &split);
    crosswalks::apply(&zebras, &mut labels, &k, &plane, &split);
    lap("regions");
    // Depth of things standing on the ground.
    let depth_estimate = if segmentation.is_some() {
        let n = regions::stand_on_ground(&labels, &mut depth, &k, &plane, model_depth.as_ref());
        let wall_pixels = walls::walls_as_planes(&labels, &mut depth, &k, &plane);
        if let Some(m) = &model_depth {
            fill_unknown_depth(&labels, &mut depth, m);
        }
        format!(
            "ground: the plane; {n} column runs of walls, poles and other standing things at their ground contact; {wall_pixels} wall pixels on fitted vertical planes{}",
            if model_depth.is_some() {
                ", the rest from the depth map"
            } else {
                ""
            }
        )
    } else {
        let n = regions::stand_on_ground(&labels, &mut depth, &k, &plane, None);
        let wall_pixels = walls::walls_as_planes(&labels, &mut depth, &k, &plane);
        let objects = if keep_objects && !boxes.is_empty() {
            regions::stand_up(&mut labels, &mut depth, &k, &plane, &boxes);
            format!(
                "; {} detected objects stand at their foot's depth (obstacles)",
                boxes.len()
            )
        } else {
            String::new()
        };
        format!(
            "ground: the plane; {n} column runs of upright things at their free-space boundary; {wall_pixels} wall pixels on fitted vertical planes{objects}"
        )
    };
    lap("depth refinement");
    // The photo's own shadows, and their ratio k where lit and shadowed ground lie side by
    // side: the ambient light follows from k (k = A / (A + I cos)), so agents' shadows match.
    let found = shadows::photo_shadows(&img, &labels, &shadows::ShadowParams::default());
    lap("photo shadows");
    let cast = cast_shadows::sun_from_cast_shadows(&segments, &labels, &found.mask, &k, &plane);
    let (mut sun, sun_estimate) = sun::estimate(
        &plane,
        (opts.sun_azimuth_deg, opts.sun_elevation_deg),
        opts.capture.as_ref(),
        cast.as_ref(),
        &found,
    );
    let shadow_estimate = match found.ratio {
        Some(k) if (0.05..0.95).contains(&k) && sun.kind == LightKind::Directional => {
            let cos = sun.direction.dot(plane.up()).max(0.05);
            sun.ambient = k * sun.intensity * cos / (1.0 - k);
            sun.shadow_ratio = k;
            format!(
                "classical: darker ground of like colour, {:.0}% of the ground, k = {k:.2} measured",
                100.0 * found.coverage
            )
        }
        _ => format!(
            "classical: darker ground of like colour, {:.0}% of the ground, k from the light (no lit and shadowed ground side by side)",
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
        crosswalks: zebras
            .iter()
            .map(|z| Crosswalk {
                polygon: crosswalks::polygon(z, &plane, &split),
            })
            .collect(),
        od_pool: Vec::new(),
        removed: if opts.remove_objects {
            removed_objects(&detections, &k, &plane)
        } else {
            Vec::new()
        },
        files: SceneFiles::default(),
        provenance: Provenance {
            source: source.into(),
            generator: format!("streetlife {} reconstruct", env!("CARGO_PKG_VERSION")),
            estimators: [
                ("focal_length".to_string(), focal.source.clone()),
                ("horizon".into(), horizon_estimate),
                ("ground_plane".into(), plane_estimate),
                ("camera_height".into(), height_estimate),
                ("detector".into(), detector_note.clone()),
                ("segmentation".into(), segmentation_note),
                ("regions".into(), regions_estimate),
                (
                    "crosswalks".into(),
                    format!(
                        "classical: zebra stripes on the road, {} found",
                        zebras.len()
                    ),
                ),
                ("sun".into(), sun_estimate),
                ("shadows".into(), shadow_estimate),
                ("clean_plate".into(), plate_estimate),
                ("depth".into(), depth_estimate),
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
    // Lanes in the drivable region (a scene with too little road is pedestrian-only).
    if grid.area(DRIVABLE) >= crate::simulate::ground::MIN_DRIVABLE_AREA {
        meta.lanes = lanes_from_drivable(&grid, opts.traffic_side, &LaneParams::default())
            .into_iter()
            .map(|l| Lane {
                points: l.into_iter().map(|p| from_sim(&frame, p)).collect(),
                speed_limit: crate::simulate::ground::DEFAULT_SPEED_LIMIT,
            })
            .collect();
    }
    meta.od_pool = grid
        .border_points(12, MAX_OD_DISTANCE)
        .into_iter()
        .map(|p| from_sim(&frame, p))
        .collect();
    lap("lanes, origins and destinations");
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

/// The detected objects cut out of the plate, at their ground contacts.
fn removed_objects(
    detections: &[crate::infer::detector::Detection],
    k: &Intrinsics,
    plane: &crate::scene::GroundPlane,
) -> Vec<crate::scene::RemovedObject> {
    detections
        .iter()
        .filter_map(|d| {
            let foot = plane.intersect(k, d.foot())?;
            Some(crate::scene::RemovedObject {
                class: format!("{:?}", d.class).to_lowercase(),
                foot,
                height: (d.max.y - d.min.y) * foot.z / k.fy,
            })
        })
        .collect()
}

/// The camera is never higher above the ground than this in a street view, metres.
const MAX_CAMERA_HEIGHT: f32 = 30.0;

/// The segmentation `opts` asks for: the label map and a note for the provenance.
fn segment(
    img: &image::RgbImage,
    opts: &ReconstructOptions,
    manifest: &crate::infer::manifest::Manifest,
) -> anyhow::Result<(Option<crate::infer::segmentation::Segmentation>, String)> {
    use crate::infer::manifest::Task;
    use crate::infer::segmentation::Segmenter;
    let Some((entry, path)) =
        opts.segmentation
            .resolve(manifest, Task::Segmentation, "segmentation")?
    else {
        let note = match opts.segmentation {
            ModelChoice::Off => "none: --no-segmentation",
            _ => "none: no segmentation model in the models folders (streetlife models list)",
        };
        return Ok((None, note.into()));
    };
    let loaded = Segmenter::load(&path, entry).and_then(|mut s| s.segment(img));
    match (loaded, &opts.segmentation) {
        (Ok(seg), _) => {
            let note = format!("{} ({}, {:.2} s)", entry.name, path.display(), seg.seconds);
            Ok((Some(seg), note))
        }
        (Err(e), ModelChoice::Auto) => {
            tracing::warn!("{e:#}: going on with the classical regions");
            Ok((None, format!("none: {e}")))
        }
        (Err(e), _) => Err(e),
    }
}

/// Metric depth from `--depth-map` or a depth model, at the working resolution.
fn metric_depth(
    img: &image::RgbImage,
    opts: &ReconstructOptions,
    manifest: &crate::infer::manifest::Manifest,
    original: (u32, u32),
) -> anyhow::Result<(Option<crate::scene::DepthMap>, String)> {
    use crate::infer::depth::DepthEstimator;
    use crate::infer::manifest::Task;
    let (w, h) = img.dimensions();
    if let Some(p) = &opts.depth_map {
        let d = read_depth_map(p, original)?;
        let d = nearest_resize(&d, w, h);
        return Ok((Some(d), format!("--depth-map {}", p.display())));
    }
    let Some((entry, path)) = opts.depth_model.resolve(manifest, Task::Depth, "depth")? else {
        let note = match opts.depth_model {
            ModelChoice::Off => "none: --no-depth-model",
            _ => "none: no depth model in the models folders",
        };
        return Ok((None, note.into()));
    };
    match (
        DepthEstimator::load(&path, entry).and_then(|mut d| d.estimate(img)),
        &opts.depth_model,
    ) {
        (Ok((d, secs)), _) => Ok((
            Some(d),
            format!("{} ({}, {secs:.2} s)", entry.name, path.display()),
        )),
        (Err(e), ModelChoice::Auto) => {
            tracing::warn!("{e:#}: going on without metric depth");
            Ok((None, format!("none: {e}")))
        }
        (Err(e), _) => Err(e),
    }
}

/// Read a metric depth PNG (16-bit, metres = value / 256, 0 = none) of the photo's size.
pub fn read_depth_map(path: &Path, size: (u32, u32)) -> anyhow::Result<crate::scene::DepthMap> {
    let img = image::open(path).map_err(|e| {
        anyhow::anyhow!(
            "--depth-map {}: cannot be read ({e}): give a 16-bit PNG, metres x 256",
            path.display()
        )
    })?;
    let image::DynamicImage::ImageLuma16(d) = img else {
        bail!(
            "--depth-map {}: is not a 16-bit greyscale PNG (metres x 256, 0 = no data)",
            path.display()
        );
    };
    if d.dimensions() != size {
        bail!(
            "--depth-map {}: is {}x{}, the photo {}x{}: give the depth map of this photo",
            path.display(),
            d.width(),
            d.height(),
            size.0,
            size.1
        );
    }
    Ok(crate::scene::DepthMap::from_fn(
        d.width(),
        d.height(),
        |x, y| image::Luma([d.get_pixel(x, y)[0] as f32 / 256.0]),
    ))
}

/// Nearest-neighbour resize (keeps "no data" zeros out of the valid depths).
fn nearest_resize(d: &crate::scene::DepthMap, w: u32, h: u32) -> crate::scene::DepthMap {
    if d.dimensions() == (w, h) {
        return d.clone();
    }
    let (sw, sh) = d.dimensions();
    crate::scene::DepthMap::from_fn(w, h, |x, y| {
        let sx = (((x as f32 + 0.5) * sw as f32 / w as f32) as u32).min(sw - 1);
        let sy = (((y as f32 + 0.5) * sh as f32 / h as f32) as u32).min(sh - 1);
        *d.get_pixel(sx, sy)
    })
}

/// The ground plane fit to the 3D points of ground pixels: road and sidewalk where there is a
/// label map, else everything below the prior horizon.
fn fit_ground(
    depth: &crate::scene::DepthMap,
    k: &Intrinsics,
    prior: &crate::scene::GroundPlane,
    seg: Option<&crate::infer::segmentation::Segmentation>,
) -> Option<plane::PlaneFit> {
    use crate::infer::segmentation::Semantic;
    let (w, h) = depth.dimensions();
    let step = (((w * h) as f32 / 60_000.0).sqrt().floor() as u32).max(1);
    let mut points = Vec::new();
    for y in (0..h).step_by(step as usize) {
        for x in (0..w).step_by(step as usize) {
            let z = depth.get_pixel(x, y)[0];
            if !(0.5..=80.0).contains(&z) {
                continue;
            }
            let px = glam::Vec2::new(x as f32, y as f32);
            let ground = match seg {
                Some(s) => matches!(s.at(x, y), Semantic::Road | Semantic::Sidewalk),
                None => prior.depth_at(k, px).is_some(),
            };
            if ground {
                points.push(k.ray(px) * z);
            }
        }
    }
    let fit = plane::fit_plane(&points, prior.up(), 20.0, 0.15, 400)?;
    (fit.inliers >= 200).then_some(fit)
}

/// Boxes of the segmented people and vehicles (connected parts), in pixels.
fn removable_boxes(
    seg: &crate::infer::segmentation::Segmentation,
) -> Vec<(glam::Vec2, glam::Vec2)> {
    let mask = image::GrayImage::from_fn(seg.width, seg.height, |x, y| {
        image::Luma([if seg.at(x, y).is_removable() { 255 } else { 0 }])
    });
    crate::infer::inpainting::hole_boxes(&mask)
        .into_iter()
        .filter(|(lo, hi)| (hi.x - lo.x) * (hi.y - lo.y) >= 16)
        .map(|(lo, hi)| (lo.as_vec2(), hi.as_vec2()))
        .collect()
}

/// Fill the hole: LaMa where its model is present (or given), else PatchMatch.
fn fill(
    img: image::RgbImage,
    hole: &[bool],
    opts: &ReconstructOptions,
    manifest: &crate::infer::manifest::Manifest,
    count: usize,
) -> anyhow::Result<(image::RgbImage, String)> {
    use crate::infer::inpainting::LamaInpainter;
    use crate::infer::manifest::Task;
    let found = opts
        .inpainter
        .resolve(manifest, Task::Inpainting, "inpainting")?;
    if let Some((entry, path)) = found {
        match (
            LamaInpainter::load(&path, entry).and_then(|mut m| {
                let (w, h) = img.dimensions();
                let mask = image::GrayImage::from_fn(w, h, |x, y| {
                    image::Luma([if hole[(y * w + x) as usize] { 255 } else { 0 }])
                });
                m.inpaint(&img, &mask)
            }),
            &opts.inpainter,
        ) {
            (Ok((out, secs)), _) => {
                return Ok((
                    out,
                    format!(
                        "{count} people and vehicles removed (boxes + 10%), filled by {} ({}, {secs:.2} s)",
                        entry.name,
                        path.display()
                    ),
                ));
            }
            (Err(e), ModelChoice::Auto) => {
                tracing::warn!("{e:#}: filling with PatchMatch instead");
            }
            (Err(e), _) => return Err(e),
        }
    }
    let filled = inpaint::inpaint(&img, hole, &inpaint::InpaintParams::default());
    Ok((
        filled,
        format!("{count} people and vehicles removed (boxes + 10%), filled by PatchMatch"),
    ))
}

/// Pixels neither ground nor standing nor sky take the depth map's value (they still occlude).
fn fill_unknown_depth(
    labels: &image::GrayImage,
    depth: &mut crate::scene::DepthMap,
    model: &crate::scene::DepthMap,
) {
    for (x, y, l) in labels.enumerate_pixels() {
        if l[0] == Label::Unknown.id() && depth.get_pixel(x, y)[0] <= 0.0 {
            depth.put_pixel(x, y, *model.get_pixel(x, y));
        }
    }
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
    // The session is kept for the process: creating it (graph optimisation) costs 1.4 s, the
    // inference 0.05 s, and a panorama or a batch runs it many times.
    static LOADED: std::sync::Mutex<Option<(std::path::PathBuf, Detector)>> =
        std::sync::Mutex::new(None);
    let mut cache = LOADED.lock().unwrap_or_else(|e| e.into_inner());
    if cache.as_ref().is_none_or(|(p, _)| *p != path) {
        *cache = match (Detector::load(&path), &opts.detector) {
            (Ok(d), _) => Some((path.clone(), d)),
            (Err(e), DetectorChoice::Auto) => {
                tracing::warn!("{e:#}: going on without a detector");
                return Ok((Vec::new(), format!("no detector: {e}")));
            }
            (Err(e), _) => return Err(e),
        };
    }
    let Some((_, detector)) = cache.as_mut() else {
        return Ok((Vec::new(), "no detector".into()));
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
