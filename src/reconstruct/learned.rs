//! Running the learned estimators a reconstruction asks for (detector, segmentation, metric
//! depth, inpainting), each falling back to the classical estimate when its model is absent
//! (`Auto`) and saying so in the note that goes into the provenance, and the few steps that
//! read their outputs (the ground fit to metric depth, the boxes of segmented people).

use std::path::Path;

use anyhow::bail;

use super::options::{DetectorChoice, ModelChoice, ReconstructOptions};
use super::{inpaint, plane};
use crate::scene::{Intrinsics, Label};

/// The segmentation `opts` asks for: the label map and a note for the provenance.
pub(crate) fn segment(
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
            _ => {
                // Said once a process (a batch reconstructs many photos): without a model the
                // regions are the classical ones, which confuse road and sidewalk.
                static SAID: std::sync::Once = std::sync::Once::new();
                SAID.call_once(|| {
                    let searched: Vec<String> = crate::infer::manifest::model_dirs()
                        .iter()
                        .map(|d| d.display().to_string())
                        .collect();
                    tracing::warn!(
                        "no segmentation model found (searched {}): road and sidewalk come from \
                         the classical regions, which confuse them; `streetlife models list` \
                         says how to get one, or set STREETLIFE_MODELS to its folder",
                        searched.join(", ")
                    );
                });
                "none: no segmentation model in the models folders (streetlife models list)"
            }
        };
        return Ok((None, note.into()));
    };
    // The session is kept for the process, as the detector's: an upside-down check segments
    // twice, a panorama four faces, a batch many photos.
    static LOADED: std::sync::Mutex<Option<(std::path::PathBuf, Segmenter)>> =
        std::sync::Mutex::new(None);
    let mut cache = LOADED.lock().unwrap_or_else(|e| e.into_inner());
    if cache.as_ref().is_none_or(|(p, _)| *p != path) {
        *cache = None;
        match Segmenter::load(&path, entry) {
            Ok(s) => *cache = Some((path.clone(), s)),
            Err(e) => return fallback(e, opts),
        }
    }
    let loaded = match cache.as_mut() {
        Some((_, s)) => s.segment(img),
        None => return Ok((None, "none".into())),
    };
    match loaded {
        Ok(seg) => {
            let note = format!("{} ({}, {:.2} s)", entry.name, path.display(), seg.seconds);
            Ok((Some(seg), note))
        }
        Err(e) => fallback(e, opts),
    }
}

/// A segmentation model that fails: with `Auto`, the classical regions (said); else the error.
fn fallback(
    e: anyhow::Error,
    opts: &ReconstructOptions,
) -> anyhow::Result<(Option<crate::infer::segmentation::Segmentation>, String)> {
    match opts.segmentation {
        ModelChoice::Auto => {
            tracing::warn!("{e:#}: going on with the classical regions");
            Ok((None, format!("none: {e}")))
        }
        _ => Err(e),
    }
}

/// Metric depth from `--depth-map` or a depth model, at the working resolution.
pub(crate) fn metric_depth(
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

/// The sun's direction from the photo (SunCompass), where its model is present: `None` and
/// why not otherwise (a missing runtime or a broken file under `Auto` is a warning, not an
/// error, as for every learned estimator).
pub fn sun_direction(
    img: &image::RgbImage,
    opts: &ReconstructOptions,
    manifest: &crate::infer::manifest::Manifest,
) -> anyhow::Result<(Option<crate::infer::sun_direction::LearnedSun>, String)> {
    use crate::infer::manifest::Task;
    use crate::infer::sun_direction::SunDirectionEstimator;
    let Some((entry, path)) =
        opts.sun_model
            .resolve(manifest, Task::SunDirection, "sun-direction")?
    else {
        let note = match opts.sun_model {
            ModelChoice::Off => "none: --no-sun-model",
            _ => "none: no sun-direction model in the models folders",
        };
        return Ok((None, note.into()));
    };
    match (
        SunDirectionEstimator::load(&path, entry).and_then(|mut m| m.estimate(img)),
        &opts.sun_model,
    ) {
        (Ok((sun, secs)), _) => Ok((
            Some(sun),
            format!("{} ({}, {secs:.2} s)", entry.name, path.display()),
        )),
        (Err(e), ModelChoice::Auto) => {
            tracing::warn!("{e:#}: going on without a learned sun");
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
pub(crate) fn fit_ground(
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
pub(crate) fn removable_boxes(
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
pub(crate) fn fill(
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
pub(crate) fn fill_unknown_depth(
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
pub(crate) fn detect(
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
