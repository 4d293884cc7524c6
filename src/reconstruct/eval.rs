//! `streetlife eval`: the reconstruction against ground truth, on demo streets rendered with
//! varied camera height, pitch, roll, field of view and sun (the demo knows every answer).
//!
//! Per scene: horizon error (pixels, largest over the image's width), plane normal error
//! (degrees), camera height error (metres), walkable and drivable IoU, photo-shadow IoU, sun
//! azimuth and elevation errors (degrees), shadow ratio error. The focal length is given (the
//! demo's), as EXIF would give it for a photo; what the vanishing points would have said of it
//! ([`super::focal_vp`], for photos without EXIF) is scored beside.

use image::GrayImage;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::camera::Focal;
use super::shadows::iou;
use super::{ReconstructOptions, reconstruct_image_diagnosed};
use crate::demo::{DemoParams, render};
use crate::scene::{Label, Scene};

#[derive(Clone, Debug, PartialEq)]
pub struct EvalRow {
    pub params: DemoParams,
    pub horizon_px: f32,
    pub normal_deg: f32,
    pub height_m: f32,
    pub walkable_iou: f32,
    pub drivable_iou: f32,
    pub shadow_iou: f32,
    /// Sun errors where the photo gave a directional sun (`None`: soft light from above, the
    /// reconstruction's answer when nothing in the photo says where the sun is).
    pub sun_azimuth_deg: Option<f32>,
    pub sun_elevation_deg: Option<f32>,
    pub shadow_ratio: f32,
    pub horizon_source: String,
    /// |f from vanishing points - f| / f, percent; `None` where they claim nothing.
    pub focal_error_pct: Option<f32>,
}

/// `n` demo streets with camera and sun drawn from plausible ranges (deterministic for a seed).
pub fn scenes(n: usize, seed: u64) -> Vec<DemoParams> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| DemoParams {
            width: 960,
            height: 540,
            hfov_deg: rng.random_range(50.0..90.0),
            eye_height: rng.random_range(1.2..2.2),
            pitch_deg: rng.random_range(-4.0..12.0),
            roll_deg: rng.random_range(-4.0..4.0),
            sun_azimuth_deg: rng.random_range(-170.0..170.0),
            sun_elevation_deg: rng.random_range(20.0..70.0),
            ..Default::default()
        })
        .collect()
}

fn mask(labels: &GrayImage, keep: impl Fn(Label) -> bool) -> GrayImage {
    GrayImage::from_fn(labels.width(), labels.height(), |x, y| {
        let set = Label::from_id(labels.get_pixel(x, y)[0]).is_some_and(&keep);
        image::Luma([if set { 255 } else { 0 }])
    })
}

/// Sun azimuth (clockwise from the view direction) and elevation, degrees, in the scene's
/// ground frame.
fn sun_angles(scene: &Scene) -> (f32, f32) {
    super::sun::angles(&scene.meta.sun, &scene.meta.ground_plane)
}

fn angle_diff(a: f32, b: f32) -> f32 {
    ((a - b + 180.0).rem_euclid(360.0) - 180.0).abs()
}

/// Reconstruct one demo street with `opts` and score it; with `dump`, write the truth and the
/// estimate as scene folders there (the estimate with its debug overlays).
pub fn evaluate(
    params: &DemoParams,
    opts: &ReconstructOptions,
    dump: Option<&std::path::Path>,
) -> anyhow::Result<EvalRow> {
    let truth = render(params);
    let k = truth.meta.intrinsics;
    let focal = Focal {
        f_px: k.fx,
        source: "the demo's".into(),
    };
    let (est, diagnostics) =
        reconstruct_image_diagnosed(truth.clean_plate.clone(), focal, opts, "demo")?;
    if let Some(dir) = dump {
        use crate::scene::io::{Overwrite, save};
        save(&truth, &dir.join("truth"), Overwrite::Replace)?;
        save(&est, &dir.join("estimate"), Overwrite::Replace)?;
        super::debug::write_overlays(&est, &diagnostics, &dir.join("estimate/debug"))?;
    }
    let (tk, ek) = (&truth.meta, &est.meta);
    let w = truth.width() as f32;
    let horizon_px = [0.0, 0.5 * w, w - 1.0]
        .iter()
        .filter_map(|&u| {
            Some(
                (tk.ground_plane.horizon_row(&k, u)?
                    - ek.ground_plane.horizon_row(&ek.intrinsics, u)?)
                .abs(),
            )
        })
        .fold(0.0, f32::max);
    let normal_deg = tk
        .ground_plane
        .up()
        .angle_between(ek.ground_plane.up())
        .to_degrees();
    let height_m = (tk.ground_plane.camera_height() - ek.ground_plane.camera_height()).abs();
    let walkable_iou = iou(
        &mask(&truth.labels, Label::is_walkable),
        &mask(&est.labels, Label::is_walkable),
    );
    let drivable_iou = iou(
        &mask(&truth.labels, |l| l == Label::Drivable),
        &mask(&est.labels, |l| l == Label::Drivable),
    );
    let shadow_iou = iou(&truth.shadow, &est.shadow);
    let (ta, te) = sun_angles(&truth);
    let (ea, ee) = sun_angles(&est);
    let directional = ek.sun.kind == crate::scene::LightKind::Directional;
    Ok(EvalRow {
        params: *params,
        horizon_px,
        normal_deg,
        height_m,
        walkable_iou,
        drivable_iou,
        shadow_iou,
        sun_azimuth_deg: directional.then(|| angle_diff(ta, ea)),
        sun_elevation_deg: directional.then(|| (te - ee).abs()),
        shadow_ratio: (tk.sun.shadow_ratio - ek.sun.shadow_ratio).abs(),
        horizon_source: ek
            .provenance
            .estimators
            .get("horizon")
            .cloned()
            .unwrap_or_default(),
        focal_error_pct: super::focal_vp::focal_from_vanishing_points(
            truth.width(),
            truth.height(),
            &diagnostics.segments,
            &super::vanishing::VanishingParams::default(),
        )
        .map(|f| 100.0 * (f.f_px - k.fx).abs() / k.fx),
    })
}

fn median(mut v: Vec<f32>) -> f32 {
    v.sort_by(f32::total_cmp);
    if v.is_empty() {
        f32::NAN
    } else {
        v[v.len() / 2]
    }
}

/// A markdown report: one row per scene, then mean and median.
pub fn report(rows: &[EvalRow]) -> String {
    let mut s = String::from(
        "| # | fov | eye h | pitch | roll | sun az/el | horizon px | normal deg | height m | walk IoU | drive IoU | shadow IoU | sun az err | sun el err | k err | focal err % |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for (i, r) in rows.iter().enumerate() {
        let p = &r.params;
        s += &format!(
            "| {i} | {:.0} | {:.2} | {:.1} | {:.1} | {:.0}/{:.0} | {:.1} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {} | {} | {:.2} | {} |\n",
            p.hfov_deg,
            p.eye_height,
            p.pitch_deg,
            p.roll_deg,
            p.sun_azimuth_deg,
            p.sun_elevation_deg,
            r.horizon_px,
            r.normal_deg,
            r.height_m,
            r.walkable_iou,
            r.drivable_iou,
            r.shadow_iou,
            r.sun_azimuth_deg
                .map_or("soft".to_string(), |e| format!("{e:.1}")),
            r.sun_elevation_deg
                .map_or("soft".to_string(), |e| format!("{e:.1}")),
            r.shadow_ratio,
            r.focal_error_pct
                .map_or("none".to_string(), |e| format!("{e:.1}"))
        );
    }
    type Metric = fn(&EvalRow) -> Option<f32>;
    let metrics: [Metric; 9] = [
        |r| Some(r.horizon_px),
        |r| Some(r.normal_deg),
        |r| Some(r.height_m),
        |r| Some(r.walkable_iou),
        |r| Some(r.drivable_iou),
        |r| Some(r.shadow_iou),
        |r| r.sun_azimuth_deg,
        |r| r.sun_elevation_deg,
        |r| Some(r.shadow_ratio),
    ];
    for (name, agg) in [
        (
            "mean",
            (|v: Vec<f32>| v.iter().sum::<f32>() / v.len() as f32) as fn(Vec<f32>) -> f32,
        ),
        ("median", median as fn(Vec<f32>) -> f32),
    ] {
        s += &format!("| **{name}** | | | | | |");
        for m in metrics {
            let v: Vec<f32> = rows.iter().filter_map(m).collect();
            s += &if v.len() == rows.len() {
                format!(" {:.2} |", agg(v))
            } else {
                format!(" {:.2} ({} of {}) |", agg(v.clone()), v.len(), rows.len())
            };
        }
        let focal: Vec<f32> = rows.iter().filter_map(|r| r.focal_error_pct).collect();
        s += &format!(
            " {:.1} ({} of {}) |\n",
            agg(focal.clone()),
            focal.len(),
            rows.len()
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_demo_horizon_is_found_within_a_few_pixels() {
        for p in scenes(3, 5) {
            let r = evaluate(&p, &ReconstructOptions::default(), None).unwrap();
            assert!(r.horizon_px < 4.0 && r.normal_deg < 0.5, "{r:?}");
            assert!(r.horizon_source.starts_with("vanishing points"), "{r:?}");
        }
    }

    #[test]
    fn the_demo_road_crosswalk_and_lanes_are_found_without_a_model() {
        let p = DemoParams::default();
        let truth = render(&p);
        let focal = Focal {
            f_px: truth.meta.intrinsics.fx,
            source: "the demo's".into(),
        };
        let opts = ReconstructOptions {
            detector: super::super::ModelChoice::Off,
            segmentation: super::super::ModelChoice::Off,
            ..Default::default()
        };
        let (est, _) =
            reconstruct_image_diagnosed(truth.clean_plate.clone(), focal, &opts, "demo").unwrap();
        let drivable = |s: &Scene| mask(&s.labels, |l| l.is_drivable());
        let road_iou = iou(&drivable(&truth), &drivable(&est));
        assert!(road_iou > 0.7, "road IoU {road_iou}");
        // The zebra crossing (13 to 17 m ahead, across the road) is found there.
        assert_eq!(est.meta.crosswalks.len(), 1, "{:?}", est.meta.crosswalks);
        let frame = est.frame();
        let centre = est.meta.crosswalks[0]
            .polygon
            .iter()
            .map(|&q| crate::scene::bev::to_sim(&frame, q))
            .sum::<glam::Vec2>()
            / 4.0;
        assert!((-centre.y - 15.0).abs() < 1.5, "crosswalk centre {centre}");
        // Lanes in both directions along the road.
        assert!(est.meta.lanes.len() >= 2, "{} lanes", est.meta.lanes.len());
    }

    #[test]
    fn angles_wrap() {
        assert!((angle_diff(170.0, -170.0) - 20.0).abs() < 1e-4);
        assert!((angle_diff(10.0, 30.0) - 20.0).abs() < 1e-4);
    }
}
