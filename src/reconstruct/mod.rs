//! Reconstruction: a photo in, a scene out (Section 3.1 of the paper).
//!
//! [`reconstruct_image_diagnosed`] runs the steps below in order, each a function from the
//! typed results of the ones before it to its own:
//!
//! 1. [`working_photo`] ([`photo`]): the photo checked, at the working resolution.
//! 2. [`label_map`] ([`crate::infer::segmentation`]): the learned label map where a model is
//!    present; a photo whose sky lies below its ground is turned upright ([`upright`]).
//! 3. [`camera_pose`] ([`segments`], [`vanishing`], [`camera`], [`focal_vp`]): line segments
//!    (those on the label map's people and vehicles left out: they lean); the focal length
//!    (options, EXIF, two orthogonal vanishing points, else a default); world up from the
//!    phone's accelerometer, the vertical (else the street's) vanishing point, or
//!    `--horizon-y`; where two of them disagree, the one that puts less of the label map's sky
//!    below its horizon.
//! 4. [`learned_geometry`] ([`learned`]): people and vehicles (detector), metric depth (model
//!    or `--depth-map`).
//! 5. [`ground_plane`] ([`plane`], [`height`], [`far_ground`]): the plane fit to metric depth,
//!    else world up and a camera height from people and cars, the option or a default; the
//!    horizon moved within its error by them and by the label map's farthest ground.
//! 6. [`clean_plate`] ([`inpaint`], LaMa): people and vehicles cut out (boxes + 10%) and
//!    filled, with `--remove-objects`.
//! 7. [`regions`] ([`regions`](mod@regions), [`gravel`], [`rails`], [`steps`], [`free_space`],
//!    [`road`], [`crosswalks`], [`evidence`], [`islands`], [`walls`]): walkable, drivable
//!    (the photo's own people overruling the label map where several stand on unmarked paving,
//!    road islands no car could reach made walkable), crosswalks, walls and obstacles, and the
//!    depth of every
//!    pixel (ground on the plane, standing things at their ground contact, walls on fitted
//!    vertical planes).
//! 8. [`light`] ([`shadows`], [`sun`], [`cast_shadows`]): the photo's shadows and k, the sun.
//! 9. [`assemble`]: the scene, its lanes and its origins and destinations (from the BEV grid).
//!
//! Every estimate's source goes into the scene's provenance. 360-degree panoramas go through
//! [`panorama`]: six cube faces, the side faces reconstructed as above with one shared plane
//! and sun.
//!
//! The steps' helpers live in rooms by what they find: [`geometry`] (camera, focal length,
//! horizon, plane, height, walls), [`semantics`] (regions, road, crosswalks, the photo's people,
//! the special cases), [`light`](mod@light) (shadows, sun, light colour, HDR skies), [`plate`]
//! (the clean plate) and [`panorama`]; each module keeps its path here too
//! (`reconstruct::sun`).

pub mod debug;
pub mod eval;
pub mod geometry;
pub mod learned;
pub mod light;
pub mod options;
pub mod panorama;
pub mod photo;
pub mod plate;
pub mod semantics;
// The rooms' modules keep their old paths (`reconstruct::sun`, ...).
pub use geometry::{
    camera, far_ground, focal_vp, gravity, height, mapillary, plane, segments, upright, vanishing,
    walls,
};
pub use light::{cast_shadows, exposure, hdr, light_colour, shadows, sky, sun};
pub use plate::inpaint;
pub use semantics::{
    crosswalks, evidence, free_space, gravel, islands, rails, regions, road, steps,
};

use std::path::Path;

use anyhow::bail;
use glam::Vec2;
use image::RgbImage;

use crate::infer::detector::Detection;
use crate::infer::manifest::Manifest;
use crate::infer::segmentation::Segmentation;
use crate::scene::bev::{BevConfig, BevGrid, DRIVABLE, from_sim};
use crate::scene::lanes::street_lanes;
use crate::scene::street::StreetEvidence;
use crate::scene::{
    Crosswalk, DepthMap, FORMAT_NAME, FORMAT_VERSION, GroundPlane, ImageSize, Intrinsics, Lane,
    LightKind, Provenance, Scene, SceneFiles, SceneMeta, Sun,
};
pub use camera::FocalOptions;
pub(crate) use learned::detect;
pub use learned::read_depth_map;
pub use options::{DetectorChoice, ModelChoice, ReconstructOptions};
pub use sun::from_angles as sun_from_angles;

/// The camera height when nothing tells it, metres (eye level).
pub const DEFAULT_CAMERA_HEIGHT: f32 = 1.6;

/// The horizon's error, one sigma, as a share of the image's height: from the photo's vanishing
/// lines (3.5-5% on the KITTI and Cityscapes photos: a focal length guessed, a street's lines
/// on a bend or a slope), from the vertical vanishing point with a focal length given (which
/// then fixes the horizon well), and from a level camera assumed (Havana: 7%). From a phone's
/// accelerometer it is [`gravity::PITCH_SIGMA_DEG`] through the focal length.
const HORIZON_SIGMA_LINES: f32 = 0.04;
const HORIZON_SIGMA_VERTICAL_FOCAL: f32 = 0.015;
const HORIZON_SIGMA_LEVEL: f32 = 0.08;
/// The vanishing point's scatter understates its error (inliers are cut at 1 degree, lines
/// lean): this many times it, with the floors above.
const HORIZON_SCATTER_FACTOR: f32 = 2.0;

/// Ground farther than this is left unlabelled (its cells are tiny and its depth unreliable).
const MAX_GROUND_DEPTH: f32 = 150.0;

/// The camera is never higher above the ground than this in a street view, metres.
const MAX_CAMERA_HEIGHT: f32 = 30.0;

/// Reconstruct a scene from a photo file.
pub fn reconstruct(path: &Path, opts: &ReconstructOptions) -> anyhow::Result<Scene> {
    reconstruct_diagnosed(path, opts).map(|(scene, _)| scene)
}

/// Reconstruct from a decoded, upright photo and its focal length (in the photo's pixels).
pub fn reconstruct_image(
    image: RgbImage,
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
    pub detections: Vec<Detection>,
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
    photo::check_perspective(path, w0, h0, opts.max_side)?;
    let focal = camera::focal_length(w0, h0, &opts.focal, p.exif.as_ref())
        .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    let mut opts = opts.clone();
    if opts.capture.is_none() {
        opts.capture = p.exif.as_ref().and_then(sun::capture_from_exif);
    }
    if opts.clock.is_none() {
        opts.clock = p.exif.as_ref().and_then(sun::clock_from_exif);
    }
    if opts.exposure_ev100.is_none() {
        opts.exposure_ev100 = p.exif.as_ref().and_then(exposure::from_exif);
    }
    if opts.gravity.is_none() && opts.read_gravity {
        opts.gravity = p.exif.as_ref().and_then(gravity::DeviceGravity::from_exif);
    }
    run(p.image, focal, &opts, &path.display().to_string())
}

/// [`reconstruct_image`] with the estimators' diagnostics.
pub fn reconstruct_image_diagnosed(
    image: RgbImage,
    focal: camera::Focal,
    opts: &ReconstructOptions,
    source: &str,
) -> anyhow::Result<(Scene, Diagnostics)> {
    run(image, Some(focal), opts, source)
}

/// The pipeline; `focal`: `None` when neither the options nor EXIF gave one.
fn run(
    image: RgbImage,
    focal: Option<camera::Focal>,
    opts: &ReconstructOptions,
    source: &str,
) -> anyhow::Result<(Scene, Diagnostics)> {
    let mut clock = Stages::start();
    let manifest = crate::infer::manifest::Manifest::builtin();
    let photo = working_photo(image, opts, source)?;
    clock.lap("working resolution");
    let (photo, labels) = label_map(photo, opts, &manifest)?;
    clock.lap("segmentation");
    let camera = camera_pose(&photo, &labels, focal, opts)?;
    clock.lap("camera");
    let learned = learned_geometry(&photo, opts, &manifest)?;
    clock.lap("detector and depth");
    let ground = ground_plane(&photo, &camera, &labels, &learned, opts)?;
    clock.lap("ground plane");
    let plate = clean_plate(photo.image, &labels, &learned, opts, &manifest)?;
    clock.lap("clean plate");
    let regions = regions(&plate, &camera, &ground, &labels, &learned, opts);
    clock.lap("regions and depth");
    let light = light(
        &plate,
        &camera,
        &ground,
        &regions,
        &learned.detections,
        opts,
        &manifest,
    )?;
    clock.lap("photo shadows and sun");
    let scene = assemble(
        plate, camera, ground, labels, learned, regions, light, opts, source,
    );
    clock.lap("lanes, origins and destinations");
    let (scene, mut diagnostics) = scene;
    diagnostics.stages = clock.0;
    Ok((scene, diagnostics))
}

/// Wall time of each step, milliseconds.
struct Stages(Vec<(&'static str, f64)>, std::time::Instant);

impl Stages {
    fn start() -> Self {
        Self(Vec::new(), std::time::Instant::now())
    }

    /// The time since the last lap (or the start), as step `name`'s.
    fn lap(&mut self, name: &'static str) {
        let now = std::time::Instant::now();
        self.0.push((name, (now - self.1).as_secs_f64() * 1e3));
        self.1 = now;
    }
}

/// Step 1: the photo at the working resolution.
pub struct WorkingPhoto {
    pub image: RgbImage,
    /// Working size over the original size.
    pub scale: f32,
    /// The original size.
    pub original: (u32, u32),
    /// `--horizon-y` in the working image's pixels.
    pub horizon_y: Option<f32>,
    /// Whether the photo was turned by 180 degrees (found upside down).
    pub turned: bool,
    pub source: String,
}

fn working_photo(
    image: RgbImage,
    opts: &ReconstructOptions,
    source: &str,
) -> anyhow::Result<WorkingPhoto> {
    let (w0, h0) = image.dimensions();
    if let Some(hc) = opts.camera_height
        && !(hc.is_finite() && (0.2..=100.0).contains(&hc))
    {
        bail!("--camera-height {hc} must be between 0.2 and 100 metres");
    }
    if let Some(y) = opts.horizon_y
        && (!y.is_finite() || y >= h0 as f32 - 1.0)
    {
        bail!(
            "{source}: --horizon-y {y} leaves no ground in the {w0}x{h0} photo (the horizon must be above the bottom row)"
        );
    }
    let (image, scale) = photo::to_working_resolution(image, opts.max_side);
    Ok(WorkingPhoto {
        image,
        scale,
        original: (w0, h0),
        horizon_y: opts.horizon_y.map(|y| (y + 0.5) * scale - 0.5),
        turned: false,
        source: source.to_string(),
    })
}

/// Step 2: the learned label map, if a model is present.
pub struct LabelMap {
    pub segmentation: Option<Segmentation>,
    pub note: String,
    /// How the photo's orientation was checked (for the provenance).
    pub upright_note: String,
}

fn label_map(
    mut photo: WorkingPhoto,
    opts: &ReconstructOptions,
    manifest: &Manifest,
) -> anyhow::Result<(WorkingPhoto, LabelMap)> {
    let (segmentation, note) = learned::segment(&photo.image, opts, manifest)?;
    let Some(seg) = segmentation else {
        let labels = LabelMap {
            segmentation: None,
            note,
            upright_note: "not checked (no label map)".into(),
        };
        return Ok((photo, labels));
    };
    let order = upright::sky_ground_order(&seg);
    if opts.horizon_y.is_some() {
        let labels = LabelMap {
            segmentation: Some(seg),
            note,
            upright_note: order.describe(),
        };
        return Ok((photo, labels));
    }
    // Is it more of a street the other way up? Asked of every photo: a model may read one
    // turned over as a fair street.
    let turned = image::imageops::rotate180(&photo.image);
    let (again, again_note) = learned::segment(&turned, opts, manifest)?;
    let turned_order = again.as_ref().map(upright::sky_ground_order);
    match (again, turned_order) {
        (Some(seg_turned), Some(t)) if t.score > order.score + upright::TURN_MARGIN => {
            tracing::warn!(
                "{}: the photo is upside down (its label map reads as a street only turned over): turned by 180 degrees",
                photo.source
            );
            photo.image = turned;
            photo.turned = true;
            let labels = LabelMap {
                upright_note: format!(
                    "turned by 180 degrees: as given, {}; turned, {}",
                    order.describe(),
                    t.describe()
                ),
                segmentation: Some(seg_turned),
                note: again_note,
            };
            Ok((photo, labels))
        }
        (_, t) => Ok((
            photo,
            LabelMap {
                upright_note: format!(
                    "kept as given: {}{}",
                    order.describe(),
                    t.map_or(String::new(), |t| format!(
                        " (turned over: score {:.2})",
                        t.score
                    ))
                ),
                segmentation: Some(seg),
                note,
            },
        )),
    }
}

/// Step 3: intrinsics and orientation.
pub struct CameraPose {
    pub k: Intrinsics,
    pub focal_note: String,
    /// Whether the focal length was given (options, EXIF), not estimated or assumed.
    pub focal_given: bool,
    /// The ground plane one metre below the camera (world up; the height comes later).
    pub unit_plane: GroundPlane,
    pub horizon_note: String,
    pub segments: Vec<segments::Segment>,
    pub camera_up: Option<vanishing::CameraUp>,
}

/// The first estimate of world up (the phone's, the vertical vanishing point's), or the other
/// (`other_name`: the photo's lines, the street's vanishing point) where the two disagree by
/// more than either's error ([`upright::MAX_DISAGREEMENT_DEG`]) and the first puts clearly more
/// of the label map's sky below its horizon; with why the first was overruled, if it was.
fn judged(
    first: vanishing::CameraUp,
    other: Option<vanishing::CameraUp>,
    other_name: &str,
    labels: &LabelMap,
    k: &Intrinsics,
    size: (u32, u32),
) -> (vanishing::CameraUp, Option<String>) {
    let (Some(other), Some(seg)) = (other, labels.segmentation.as_ref()) else {
        return (first, None);
    };
    let apart = first.up.angle_between(other.up).to_degrees();
    if apart <= upright::MAX_DISAGREEMENT_DEG {
        return (first, None);
    }
    let wrong = |up| upright::sky_below(seg, k, size, up);
    match (wrong(first.up), wrong(other.up)) {
        (Some(by_first), Some(by_other)) if by_other + upright::JUDGE_MARGIN < by_first => {
            let (pitch, roll) = first.pitch_roll_deg();
            let why = format!(
                "it said pitch {pitch:.1} deg, roll {roll:.1} deg, {apart:.0} degrees from {other_name}, and its horizon puts {:.0}% of the label map's sky below it ({other_name}: {:.0}%)",
                100.0 * by_first,
                100.0 * by_other
            );
            (other, Some(why))
        }
        _ => (first, None),
    }
}

fn camera_pose(
    photo: &WorkingPhoto,
    labels: &LabelMap,
    focal: Option<camera::Focal>,
    opts: &ReconstructOptions,
) -> anyhow::Result<CameraPose> {
    let (w, h) = photo.image.dimensions();
    let (w0, h0) = photo.original;
    let shared = opts.ground_plane.is_some();
    let focal_given = focal.is_some();
    // Lines are needed for the vanishing points, and for the focal length when nothing gave it.
    let segments = if (opts.horizon_y.is_some() || shared) && focal.is_some() {
        Vec::new()
    } else {
        let found = segments::detect_segments(&photo.image, &segments::SegmentParams::default());
        match &labels.segmentation {
            Some(seg) => segments::on_the_built_world(found, seg, (w, h)),
            None => found,
        }
    };
    let focal = match focal {
        Some(f) => camera::Focal {
            f_px: f.f_px * photo.scale,
            source: f.source,
        },
        None => camera::from_photo(w, h, &segments),
    };
    let k = Intrinsics::centred(w0, h0, focal.f_px / photo.scale)
        .scaled(w as f32 / w0 as f32, h as f32 / h0 as f32);
    let horizon = photo.horizon_y.unwrap_or(k.cy);
    // An estimate of up the sky's judge set aside: warned of, and noted in the provenance.
    let set_aside = |what: &str, why: String| {
        tracing::warn!("{}: the {what} is not used: {why}", photo.source);
        format!("the {what} not used: {why}")
    };
    let mut overruled = None;
    let camera_up = if opts.horizon_y.is_some() || shared {
        None
    } else {
        let (vertical, street) =
            vanishing::candidates(&k, &segments, &vanishing::VanishingParams::default());
        // The vertical point first; the street's where the label map sides with it (a long
        // lens's nearly parallel verticals place the vertical point poorly).
        let lines = match vertical {
            Some(v) => {
                let (up, why) = judged(
                    v,
                    street,
                    "the street's vanishing point",
                    labels,
                    &k,
                    (w, h),
                );
                overruled = why.map(|why| set_aside("vertical vanishing point", why));
                Some(up)
            }
            None => street,
        };
        match &opts.gravity {
            // A photo found upside down was not upright as the phone held it: its reading
            // would put the sky below.
            Some(g) if !photo.turned => match g
                .cropped(photo.original)
                .map_or_else(|| g.camera_up(lines.as_ref().map(|u| u.up)), Err)
            {
                Ok(up) => {
                    let phone = vanishing::CameraUp {
                        up,
                        source: vanishing::UpSource::Accelerometer {
                            vanishing: lines.as_ref().map(|u| u.pitch_roll_deg()),
                        },
                    };
                    let (up, why) = judged(phone, lines, "the photo's lines", labels, &k, (w, h));
                    // The phone's reading stands or falls alone: which of the lines' points
                    // was taken is its note's business only if it is overruled.
                    overruled = why.map(|why| set_aside("phone's accelerometer", why));
                    Some(up)
                }
                Err(why) => {
                    tracing::warn!(
                        "{}: the phone's accelerometer is not used: {why}; the horizon comes from the photo's lines",
                        photo.source
                    );
                    lines
                }
            },
            _ => lines,
        }
    };
    let (unit_plane, horizon_note) = match (opts.ground_plane, &opts.horizon_y, &camera_up) {
        (Some(p), _, _) => (
            plane::plane_from_up(p.up(), 1.0),
            "shared by the panorama's faces".to_string(),
        ),
        (None, Some(_), _) => (
            plane::plane_from_horizon(&k, horizon, 1.0),
            "option --horizon-y".to_string(),
        ),
        (None, None, Some(up)) => (
            plane::plane_from_up(up.up, 1.0),
            match &overruled {
                Some(why) => format!("{} ({why})", up.describe()),
                None => up.describe(),
            },
        ),
        (None, None, None) => {
            tracing::warn!(
                "{}: no vanishing lines found (no verticals, no lines into the distance): assuming a level camera; give --horizon-y ROW to set the horizon",
                photo.source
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
            "{}: the horizon at row {horizon} means the camera looks almost straight down; give --horizon-y",
            photo.source
        );
    }
    Ok(CameraPose {
        k,
        focal_note: focal.source,
        focal_given,
        unit_plane,
        horizon_note,
        segments,
        camera_up,
    })
}

/// Step 4: what the detector and the depth model (or map) say.
pub struct LearnedGeometry {
    pub detections: Vec<Detection>,
    pub detector_note: String,
    pub depth: Option<DepthMap>,
    pub depth_note: String,
}

fn learned_geometry(
    photo: &WorkingPhoto,
    opts: &ReconstructOptions,
    manifest: &Manifest,
) -> anyhow::Result<LearnedGeometry> {
    let (detections, detector_note) = learned::detect(&photo.image, opts)?;
    let (depth, depth_note) = learned::metric_depth(&photo.image, opts, manifest, photo.original)?;
    let depth = match (depth, photo.turned) {
        (Some(d), true) if opts.depth_map.is_some() => Some(image::imageops::rotate180(&d)),
        (d, _) => d,
    };
    Ok(LearnedGeometry {
        detections,
        detector_note,
        depth,
        depth_note,
    })
}

/// Step 5: the ground plane and how it was found.
pub struct Ground {
    pub plane: GroundPlane,
    pub plane_note: String,
    pub height_note: String,
}

fn ground_plane(
    photo: &WorkingPhoto,
    camera: &CameraPose,
    labels: &LabelMap,
    learned: &LearnedGeometry,
    opts: &ReconstructOptions,
) -> anyhow::Result<Ground> {
    let (w, h) = photo.image.dimensions();
    let k = &camera.k;
    let fit = learned
        .depth
        .as_ref()
        .and_then(|d| learned::fit_ground(d, k, &camera.unit_plane, labels.segmentation.as_ref()));
    // The horizon may move with the camera height only where it came from the photo's lines or
    // a level camera assumed, not where it was given (or shared by a panorama's faces).
    let horizon_sigma = match (opts.horizon_y, opts.ground_plane, &camera.camera_up) {
        (None, None, Some(up))
            if matches!(up.source, vanishing::UpSource::Accelerometer { .. }) =>
        {
            k.fy * gravity::PITCH_SIGMA_DEG.to_radians().tan()
        }
        (None, None, Some(up)) => {
            // The lines' own scatter where it is wider than the floor (a vertical point from six
            // short lines at 512x256 was 15% of the height off on Cityscapes' val photos).
            let floor =
                if camera.focal_given && matches!(up.source, vanishing::UpSource::Vertical(_)) {
                    HORIZON_SIGMA_VERTICAL_FOCAL
                } else {
                    HORIZON_SIGMA_LINES
                } * h as f32;
            let scatter = up.pitch_sigma().map_or(0.0, |s| k.fy * s.tan());
            floor.hypot(HORIZON_SCATTER_FACTOR * scatter)
        }
        (None, None, None) => HORIZON_SIGMA_LEVEL * h as f32,
        _ => 0.0,
    };
    let objects = height::standing(&learned.detections, k, &camera.unit_plane, (w, h));
    // The search only where nothing else gives the ground.
    let estimate = (opts.ground_plane.is_none() && fit.is_none() && opts.camera_height.is_none())
        .then(|| {
            let far = labels
                .segmentation
                .as_ref()
                .and_then(|seg| far_ground::far_ground(seg, k, &camera.unit_plane));
            height::viewpoint(&objects, far.as_ref(), horizon_sigma)
        })
        .flatten();
    let (plane, height_note, plane_note) = match (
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
                "fit to metric depth ({}): RANSAC + least squares, {} of {} points within 0.15 m, rms {:.3} m",
                learned.depth_note, f.inliers, f.points, f.rms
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
            plane::with_height(&camera.unit_plane, hc),
            format!("option --camera-height: {hc} m"),
            "world up and the camera height".to_string(),
        ),
        (None, None, None, Some(e)) => (
            plane::with_height(
                &height::shift_horizon(&camera.unit_plane, k, e.horizon_shift),
                e.height,
            ),
            if e.people + e.cars == 0 {
                format!(
                    "default {DEFAULT_CAMERA_HEIGHT} m ({})",
                    learned.detector_note
                )
            } else {
                format!(
                    "from {} people and {} cars standing on the ground and a prior of {} m (Hoiem et al.): {:.2} m (alone they give {})",
                    e.people,
                    e.cars,
                    height::PRIOR_HEIGHT,
                    e.height,
                    objects
                        .iter()
                        .map(|o| format!("{:.2}", o.height_alone()))
                        .collect::<Vec<_>>()
                        .join(", ")
                )
            },
            format!(
                "world up (+- {horizon_sigma:.0} px), its horizon moved {:.0} px {} by {}, and the camera height",
                e.horizon_shift.abs(),
                if e.horizon_shift >= 0.0 { "down" } else { "up" },
                match (e.people + e.cars, e.far_ground) {
                    (0, Some(r)) => format!("the label map's farthest ground ({r:.0} px under it)"),
                    (_, Some(r)) => format!(
                        "the people and cars and the label map's farthest ground ({r:.0} px under it)"
                    ),
                    _ => "the people and cars".to_string(),
                }
            ),
        ),
        (None, None, None, None) => (
            plane::with_height(&camera.unit_plane, DEFAULT_CAMERA_HEIGHT),
            format!(
                "default {DEFAULT_CAMERA_HEIGHT} m ({})",
                learned.detector_note
            ),
            "world up and the camera height".to_string(),
        ),
    };
    if !plane.camera_is_above() {
        bail!(
            "{}: the ground fit to the depth map is not under the camera (a photo taken upside down or straight down?); give --horizon-y and --camera-height, or leave out the depth",
            photo.source
        );
    }
    if plane.camera_height() > MAX_CAMERA_HEIGHT {
        bail!(
            "{}: the camera is {:.0} m above the ground: a photo from high above (a roof, a drone) is not a street view streetlife can animate; if that is wrong, give --camera-height",
            photo.source,
            plane.camera_height()
        );
    }
    Ok(Ground {
        plane,
        plane_note,
        height_note,
    })
}

/// Step 6: the backdrop, with people and vehicles removed when asked.
pub struct CleanPlate {
    pub image: RgbImage,
    /// Boxes of the detected and segmented people and vehicles, pixels.
    pub boxes: Vec<(Vec2, Vec2)>,
    pub note: String,
}

fn clean_plate(
    image: RgbImage,
    labels: &LabelMap,
    learned: &LearnedGeometry,
    opts: &ReconstructOptions,
    manifest: &Manifest,
) -> anyhow::Result<CleanPlate> {
    let (w, h) = image.dimensions();
    // Boxes grown by 10%, as in the paper; segmented people and vehicles count too.
    let mut boxes: Vec<_> = learned.detections.iter().map(|d| (d.min, d.max)).collect();
    if let Some(seg) = &labels.segmentation {
        boxes.extend(learned::removable_boxes(seg));
    }
    let (image, note) = if !opts.remove_objects {
        (
            image,
            "the photo itself (no removal asked: --remove-objects)".to_string(),
        )
    } else if boxes.is_empty() {
        (
            image,
            "the photo itself (nothing detected to remove)".to_string(),
        )
    } else {
        let hole = inpaint::box_mask(w, h, &boxes, 0.1);
        learned::fill(image, &hole, opts, manifest, boxes.len())?
    };
    Ok(CleanPlate { image, boxes, note })
}

/// Step 7: what each pixel is and how far it is.
pub struct Regions {
    pub labels: image::GrayImage,
    pub depth: DepthMap,
    pub split: road::RoadSplit,
    pub zebras: Vec<crosswalks::Zebra>,
    /// Painted lines along the road band (lateral positions, metres): a road, not a shared
    /// street.
    pub lane_lines: Vec<f32>,
    /// Share of the near road's pixels that are busy: setts and cobbles, not asphalt.
    pub paving_texture: f32,
    /// Groups of the photo's people standing where the label map says road, before their
    /// evidence made any of it walkable (`evidence::groups_on_road`).
    pub people_on_road: usize,
    pub regions_note: String,
    pub depth_note: String,
}

fn regions(
    plate: &CleanPlate,
    camera: &CameraPose,
    ground: &Ground,
    labels: &LabelMap,
    learned: &LearnedGeometry,
    opts: &ReconstructOptions,
) -> Regions {
    let img = &plate.image;
    let (w, h) = img.dimensions();
    let (k, plane) = (&camera.k, &ground.plane);
    let keep_objects = !opts.remove_objects;
    let segmentation = labels.segmentation.as_ref();
    // Rough patches within the road: unknown to the readers of the road's paint and paving
    // below, drivable after them.
    let mut rough_road = Vec::new();
    let (mut map, mut depth, mut regions_note) = match segmentation {
        Some(seg) => {
            let (mut l, d) = regions::from_semantics(seg, k, plane, MAX_GROUND_DEPTH, keep_objects);
            // The label map has no class for a track bed's stones: it calls them road.
            let mut patches = gravel::apply(img, &mut l, k, plane);
            // Nor for rails: it calls a track bed's rails and sleepers sidewalk or road.
            let n = rails::apply(img, &mut l, k, plane);
            if n > 0 {
                // Where a track is, edges running one way may be its rails in the ballast, and a
                // dark patch its bed in shade.
                for p in &mut patches {
                    p.painted = false;
                    p.shaded = false;
                }
            }
            let rails = if n > 0 {
                format!(
                    "; {n} pixels of a track bed labelled sidewalk or road are not ground (rails a gauge apart)"
                )
            } else {
                String::new()
            };
            // Rough patches where the road ends are gravel; within it, rough road.
            let on_road = |x, y| seg.at(x, y).is_removable();
            let found = gravel::sort(patches, &l, k, plane, &on_road);
            let n = found.beside;
            let mut gravel = if n > 0 {
                format!(
                    "; {n} pixels of gravel labelled road are not drivable (rough against the road at their distance, where the road ends)"
                )
            } else {
                String::new()
            };
            if found.painted > 0 {
                gravel += &format!(
                    "; {} pixels rough against the road but with their edges running one way are painted lines in it",
                    found.painted
                );
            }
            if found.shaded > 0 {
                gravel += &format!(
                    "; {} pixels rough against the road but much darker than the rest of it are the road in a tree's shade",
                    found.shaded
                );
            }
            rough_road = found.within;
            // Nor for steps: it calls a flight of steps pavement, which the plane cannot hold.
            let steps = steps::apply(img, &mut l, k, plane).describe();
            (
                l,
                d,
                format!("label map ({}){gravel}{rails}{steps}", labels.note),
            )
        }
        None => {
            let (mut l, d) = regions::ground_below_horizon(w, h, k, plane, MAX_GROUND_DEPTH);
            // Facades and other upright things seen below the horizon are not ground: each
            // column's ground ends at its free-space boundary.
            let note = if opts.free_space {
                let detected;
                let lines = if camera.segments.is_empty() {
                    detected = segments::detect_segments(img, &segments::SegmentParams::default());
                    &detected
                } else {
                    &camera.segments
                };
                let params = free_space::FreeSpaceParams::default();
                let walls = free_space::free_space(img, k, plane, lines, &plate.boxes, &params)
                    .map_or(0, |fs| {
                        free_space::apply(&fs, &mut l, k, plane, params.wall_height)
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
    let split = road::split_road(img, &map, k, plane);
    let split = if segmentation.is_some() {
        // With a label map the road band is where its drivable pixels are.
        road::RoadSplit {
            road: road::drivable_band(&map, k, plane, split.frame),
            ..split
        }
    } else {
        let n = road::apply(&split, &mut map, k, plane);
        regions_note = match split.road {
            Some((u0, u1)) => format!(
                "{regions_note}; road by colour across the street: {:.1} m wide ({u0:.1}..{u1:.1} m), axis {:.0} deg from the view, {n} pixels",
                u1 - u0,
                split.frame.angle.to_degrees()
            ),
            None => format!(
                "{regions_note}; no road band found by colour (all walkable: a pedestrian scene)"
            ),
        };
        split
    };
    let zebras = crosswalks::find_crosswalks(img, &map, k, plane, &split);
    crosswalks::apply(&zebras, &mut map, k, plane, &split);
    let lane_lines = split.road.map_or_else(Vec::new, |band| {
        road::lane_lines(img, &map, k, plane, split.frame, band)
    });
    let people_on_road = evidence::groups_on_road(&map, k, plane, &learned.detections);
    if segmentation.is_some() {
        let changed = people_and_islands(
            img,
            &mut map,
            k,
            plane,
            learned,
            lane_lines.len(),
            people_on_road,
        );
        regions_note = format!("{regions_note}{changed}");
    }
    let paving_texture = road::paving_texture(img, &map, k, plane);
    let n = gravel::restore(&rough_road, &mut map);
    if n > 0 {
        regions_note = format!(
            "{regions_note}; {n} pixels rough like gravel but painted, in shade or with the road going on past them on both hands stay drivable (not read for crossings or setts)"
        );
    }
    // Depth of things standing on the ground.
    let depth_note = if segmentation.is_some() {
        let n = regions::stand_on_ground(&map, &mut depth, k, plane, learned.depth.as_ref());
        let wall_pixels = walls::walls_as_planes(&map, &mut depth, k, plane);
        if let Some(m) = &learned.depth {
            learned::fill_unknown_depth(&map, &mut depth, m);
        }
        format!(
            "ground: the plane; {n} column runs of walls, poles and other standing things at their ground contact; {wall_pixels} wall pixels on fitted vertical planes{}",
            if learned.depth.is_some() {
                ", the rest from the depth map"
            } else {
                ""
            }
        )
    } else {
        let n = regions::stand_on_ground(&map, &mut depth, k, plane, None);
        let wall_pixels = walls::walls_as_planes(&map, &mut depth, k, plane);
        let objects = if keep_objects && !plate.boxes.is_empty() {
            regions::stand_up(&mut map, &mut depth, k, plane, &plate.boxes);
            format!(
                "; {} detected objects stand at their foot's depth (obstacles)",
                plate.boxes.len()
            )
        } else {
            String::new()
        };
        format!(
            "ground: the plane; {n} column runs of upright things at their free-space boundary; {wall_pixels} wall pixels on fitted vertical planes{objects}"
        )
    };
    Regions {
        labels: map,
        depth,
        split,
        zebras,
        lane_lines,
        paving_texture,
        people_on_road,
        regions_note,
        depth_note,
    }
}

/// Where the label map's road is walkable after all (the provenance's words for it): the
/// photo's own people stand on it, unless lines are painted along it (a road, whose people are
/// crossing it or keeping to its edge: Cityscapes' crowds at a crossing light once made their
/// lanes walkable); the label map's sidewalk is drivable where the photo's cars stand on it and
/// none of its people; and what is left of the road with walkable ground all round, no car
/// could reach.
fn people_and_islands(
    img: &RgbImage,
    map: &mut image::GrayImage,
    k: &Intrinsics,
    plane: &GroundPlane,
    learned: &LearnedGeometry,
    lane_lines: usize,
    people_on_road: usize,
) -> String {
    let mut note = if lane_lines < evidence::MARKED_ROAD_LINES {
        evidence::apply(img, map, k, plane, &learned.detections).describe()
    } else if people_on_road >= evidence::MIN_GROUPS {
        format!(
            "; the photo's people on the road are taken as crossing it ({lane_lines} lines painted along it)"
        )
    } else {
        String::new()
    };
    let (groups, n) = evidence::apply_vehicles(img, map, k, plane, &learned.detections);
    if n > 0 {
        note.push_str(&format!(
            "; {n} pixels labelled sidewalk are drivable: {groups} of the photo's cars, buses or trucks stand on that paving and none of its people"
        ));
    }
    let n = islands::apply(map);
    if n > 0 {
        note.push_str(&format!(
            "; {n} pixels of road walled in by walkable ground are walkable (no car could reach them)"
        ));
    }
    note
}

/// Step 8: the photo's shadows and the sun.
pub struct Light {
    pub shadow: image::GrayImage,
    pub sun: Sun,
    pub sun_note: String,
    /// What the sun-direction model did.
    pub sun_model_note: String,
    /// What the sky said.
    pub sky_note: String,
    pub shadow_note: String,
}

fn light(
    plate: &CleanPlate,
    camera: &CameraPose,
    ground: &Ground,
    regions: &Regions,
    detections: &[crate::infer::detector::Detection],
    opts: &ReconstructOptions,
    manifest: &Manifest,
) -> anyhow::Result<Light> {
    let plane = &ground.plane;
    // The photo's own shadows, and their ratio k where lit and shadowed ground lie side by
    // side: the ambient light follows from k (k = A / (A + I cos)), so agents' shadows match.
    let found = shadows::photo_shadows(
        &plate.image,
        &regions.labels,
        &shadows::ShadowParams::default(),
    );
    let cast = cast_shadows::sun_from_cast_shadows(
        &camera.segments,
        detections,
        &regions.labels,
        &found.mask,
        &camera.k,
        plane,
    );
    // The sky's colour: a clear sky says the sun is out where the ground shows no shadow (a
    // park's grass), a golden one that it is out and low, a grey one that it is not, whatever
    // the ground's darker patches.
    let sky = sky::read_sky(&plate.image, &regions.labels);
    // The camera's exposure: too dim a scene for direct sun is overcast or in shade.
    let dim = opts.exposure_ev100.filter(|&ev| {
        // The place and time, else the camera's clock alone, say whether the sun is low.
        let elevation = opts
            .capture
            .map(|c| sun::solar_position(&c).1)
            .or_else(|| opts.clock.as_ref().map(sun::hour_prior));
        exposure::rules_out_sun(ev, elevation, sky.clearness == sky::Clearness::Golden)
    });
    let sunny = dim.is_none()
        && (cast.is_some()
            || match sky.clearness {
                sky::Clearness::Clear | sky::Clearness::Golden => true,
                sky::Clearness::Overcast => false,
                sky::Clearness::Unknown => shadows::is_sunny(&found),
            });
    // The learned sun only where it could be used: a sunny photo whose sun nothing measured.
    let heading = opts.capture.is_some_and(|c| c.heading_deg.is_some());
    let (learned, learned_note) =
        if sunny && opts.sun_azimuth_deg.is_none() && !heading && cast.is_none() {
            learned::sun_direction(&plate.image, opts, manifest).unwrap_or_else(|e| {
                tracing::warn!("{e:#}");
                (None, format!("none: {e}"))
            })
        } else {
            let why = if sunny {
                "the sun is known otherwise"
            } else {
                "not a sunny photo"
            };
            (None, format!("not run ({why})"))
        };
    let (mut sun, sun_note) = sun::estimate(
        plane,
        (opts.sun_azimuth_deg, opts.sun_elevation_deg),
        sun::SunEvidence {
            capture: opts.capture.as_ref(),
            clock: opts.clock.as_ref(),
            cast: cast.as_ref(),
            learned: learned.as_ref(),
            sunny,
            sky: sky.clearness,
            dim,
        },
        &found,
    );
    let shadow_note = match found.ratio {
        Some(k) if (0.05..0.95).contains(&k) && sun.kind == LightKind::Directional => {
            let cos = sun.direction.dot(plane.up()).max(0.05);
            sun.ambient = k * sun.intensity * cos / (1.0 - k);
            sun.shadow_ratio = k;
            format!(
                "classical: darker ground of like colour, {:.0}% of the ground, k = {k:.2} measured",
                100.0 * found.coverage
            )
        }
        Some(k) => format!(
            "classical: darker ground of like colour, {:.0}% of the ground, k = {k:.2} measured, {} (diffuse light)",
            100.0 * found.coverage,
            if sunny { "unused" } else { "not a sun's" }
        ),
        None => format!(
            "classical: darker ground of like colour, {:.0}% of the ground, k from the light (no lit and shadowed ground side by side)",
            100.0 * found.coverage
        ),
    };
    // Colours per channel: from the shadowed and lit ground, or the overcast ground.
    let colour_note = match (sun.kind, found.shadowed_and_lit) {
        (LightKind::Directional, Some((shadowed, lit))) => {
            match light_colour::from_shadows(shadowed, lit) {
                Some(c) => {
                    sun.colour = c;
                    format!(
                        "sun {:.2} {:.2} {:.2}, sky {:.2} {:.2} {:.2} (from shadowed and lit ground)",
                        c.sun.x, c.sun.y, c.sun.z, c.ambient.x, c.ambient.y, c.ambient.z
                    )
                }
                None => "white (the ground's colours were unusable)".to_string(),
            }
        }
        (LightKind::Diffuse, _) => {
            sun.colour = light_colour::overcast(found.ground);
            let a = sun.colour.ambient;
            format!(
                "sky {:.2} {:.2} {:.2} (from the ground's colour)",
                a.x, a.y, a.z
            )
        }
        _ => "white (no lit and shadowed ground side by side)".to_string(),
    };
    tracing::info!("light colour: {colour_note}");
    Ok(Light {
        shadow: found.mask,
        sun,
        sun_note,
        sun_model_note: learned_note,
        sky_note: sky.note(),
        shadow_note: format!("{shadow_note}; colour: {colour_note}"),
    })
}

/// Step 9: the scene, with its lanes, crosswalks and origin/destination pool.
#[allow(clippy::too_many_arguments)]
fn assemble(
    plate: CleanPlate,
    camera: CameraPose,
    ground: Ground,
    labels: LabelMap,
    learned: LearnedGeometry,
    regions: Regions,
    light: Light,
    opts: &ReconstructOptions,
    source: &str,
) -> (Scene, Diagnostics) {
    let (w, h) = plate.image.dimensions();
    let (k, plane) = (camera.k, ground.plane);
    let crosswalk_note = format!(
        "classical: zebra stripes on the road, {} found",
        regions.zebras.len()
    );
    let mut meta = SceneMeta {
        format: FORMAT_NAME.into(),
        version: FORMAT_VERSION,
        image: ImageSize {
            width: w,
            height: h,
        },
        intrinsics: k,
        ground_plane: plane,
        sun: light.sun,
        lanes: Vec::new(),
        crosswalks: regions
            .zebras
            .iter()
            .map(|z| Crosswalk {
                polygon: crosswalks::polygon(z, &plane, &regions.split),
            })
            .collect(),
        od_pool: Vec::new(),
        street: Default::default(),
        traffic_on_road: false,
        removed: if opts.remove_objects {
            removed_objects(&learned.detections, &k, &plane)
        } else {
            Vec::new()
        },
        files: SceneFiles::default(),
        provenance: Provenance {
            source: source.into(),
            generator: format!("streetlife {} reconstruct", env!("CARGO_PKG_VERSION")),
            estimators: [
                ("focal_length".to_string(), camera.focal_note),
                ("orientation".into(), labels.upright_note),
                ("horizon".into(), camera.horizon_note),
                ("ground_plane".into(), ground.plane_note),
                ("camera_height".into(), ground.height_note),
                ("detector".into(), learned.detector_note),
                ("segmentation".into(), labels.note),
                ("regions".into(), regions.regions_note),
                ("crosswalks".into(), crosswalk_note),
                ("sun".into(), light.sun_note),
                ("sun_model".into(), light.sun_model_note),
                ("sky".into(), light.sky_note),
                ("shadows".into(), light.shadow_note),
                ("clean_plate".into(), plate.note),
                ("depth".into(), regions.depth_note),
            ]
            .into_iter()
            .collect(),
        },
    };
    let mut scene = Scene {
        meta: meta.clone(),
        clean_plate: plate.image,
        labels: regions.labels,
        depth: regions.depth,
        shadow: light.shadow,
    };
    let frame = scene.frame();
    let grid = BevGrid::from_scene(&scene, BevConfig::default());
    // A road, a shared street (no lines painted along the paving, no sidewalk beside it) or a
    // pedestrian place (the photo's people all over its paving, no vehicle in view).
    let vehicles = traffic_near(&learned.detections, &k, &plane);
    let evidence = StreetEvidence {
        paving_texture: regions.paving_texture,
        people_on_road: regions.people_on_road,
        vehicles_in_view: motor_vehicles(&learned.detections),
        ..StreetEvidence::measure(&grid, regions.lane_lines.len(), vehicles)
    };
    let (street, street_note) = evidence.decide();
    meta.street = street;
    meta.traffic_on_road = evidence.traffic_on_road();
    meta.provenance
        .estimators
        .insert("street".into(), street_note);
    let speed_limit = street.speed_limit();
    // Lanes in the drivable region (a scene with too little road is pedestrian-only).
    if grid.area(DRIVABLE) >= crate::scene::limits::MIN_DRIVABLE_AREA {
        meta.lanes = street_lanes(&grid, opts.traffic_side, street)
            .into_iter()
            .map(|l| Lane {
                points: l.into_iter().map(|p| from_sim(&frame, p)).collect(),
                speed_limit,
            })
            .collect();
    }
    meta.od_pool = crate::scene::od_pool::scene_od_pool(&grid)
        .into_iter()
        .map(|p| from_sim(&frame, p))
        .collect();
    scene.meta = meta;
    let diagnostics = Diagnostics {
        segments: camera.segments,
        camera_up: camera.camera_up,
        detections: learned.detections,
        stages: Vec::new(),
    };
    (scene, diagnostics)
}

/// The photo's cars, buses and lorries standing on the ground within the street's reach
/// (`scene::street::NEAR`): traffic, which a shared street does not have.
fn traffic_near(detections: &[Detection], k: &Intrinsics, plane: &GroundPlane) -> usize {
    use crate::infer::detector::Class;
    detections
        .iter()
        .filter(|d| matches!(d.class, Class::Car | Class::Bus | Class::Truck))
        .filter(|d| {
            plane
                .depth_at(k, d.foot())
                .is_some_and(|z| z <= crate::scene::street::NEAR)
        })
        .count()
}

/// The photo's motor vehicles, near or far, parked or moving: where one is in view, cars
/// come there.
fn motor_vehicles(detections: &[Detection]) -> usize {
    use crate::infer::detector::Class;
    detections
        .iter()
        .filter(|d| {
            matches!(
                d.class,
                Class::Car | Class::Bus | Class::Truck | Class::Motorcycle
            )
        })
        .count()
}

/// The detected objects cut out of the plate, at their ground contacts.
fn removed_objects(
    detections: &[Detection],
    k: &Intrinsics,
    plane: &GroundPlane,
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

#[cfg(test)]
mod tests {
    use glam::Vec3;

    use super::*;
    use crate::infer::segmentation::Semantic;

    /// A level street's label map: sky above row 40, road below row 60.
    fn level_street() -> LabelMap {
        let (w, h) = (100u32, 100u32);
        let classes = (0..h)
            .flat_map(|y| {
                (0..w).map(move |_| match y {
                    0..40 => Semantic::Sky,
                    40..60 => Semantic::Building,
                    _ => Semantic::Road,
                })
            })
            .collect();
        LabelMap {
            segmentation: Some(Segmentation {
                width: w,
                height: h,
                classes,
                seconds: 0.0,
            }),
            note: String::new(),
            upright_note: String::new(),
        }
    }

    fn up(pitch_deg: f32, roll_deg: f32) -> vanishing::CameraUp {
        let (p, r) = (pitch_deg.to_radians(), roll_deg.to_radians());
        vanishing::CameraUp {
            up: Vec3::new(r.sin() * p.cos(), -r.cos() * p.cos(), -p.sin()),
            source: vanishing::UpSource::Accelerometer { vanishing: None },
        }
    }

    #[test]
    fn the_label_map_judges_a_phone_and_lines_that_disagree() {
        let labels = level_street();
        let k = Intrinsics::centred(100, 100, 80.0);
        let judge = |phone, lines| judged(phone, Some(lines), "the lines", &labels, &k, (100, 100));
        // A reading of 31 degrees' roll for a level photo (taken as the phone was raised):
        // the lines.
        let (lines, why) = judge(up(0.0, 31.0), up(0.0, 0.0));
        let why = why.expect("the phone overruled");
        assert!(lines.up.y < -0.999 && why.contains("sky below"), "{why}");
        // Lines that pitch a level photo 20 degrees down: the phone.
        let (phone, why) = judge(up(0.0, 0.0), up(20.0, 0.0));
        assert!(why.is_none() && phone.up.y < -0.999);
        // Within a few degrees the phone stands, whatever the map says.
        let (phone, why) = judge(up(3.0, 1.0), up(0.0, 0.0));
        assert!(why.is_none() && phone.up.z < -0.05);
        // No label map: the phone.
        let none = LabelMap {
            segmentation: None,
            ..level_street()
        };
        let (phone, why) = judged(
            up(0.0, 31.0),
            Some(up(0.0, 0.0)),
            "the lines",
            &none,
            &k,
            (100, 100),
        );
        assert!(why.is_none() && phone.up.x > 0.5);
    }
}
