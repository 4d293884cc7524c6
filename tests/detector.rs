//! The real detector (SSD-MobileNet-v2, ../shared/models) through ONNX Runtime, end to end on
//! the test photos that show people and cars.

use std::path::PathBuf;

use streetlife::infer::detector::{Class, Detector, MODEL_FILE};

/// The detector the models folders hold: CI converts one (scripts/convert_detector.sh) into
/// the cache folder, searched before the shared test models.
fn model() -> PathBuf {
    let found = streetlife::infer::detector::find_model().unwrap_or_else(|| {
        PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("../shared/models")
            .join(MODEL_FILE)
    });
    eprintln!("detector model: {}", found.display());
    found
}

fn photo(name: &str) -> image::RgbImage {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/testdata/photos")
        .join(name);
    image::open(&p).unwrap().to_rgb8()
}

#[test]
fn people_and_cars_are_found_where_the_photos_show_them() {
    let mut d =
        Detector::load(&model()).expect("the detector (ONNX Runtime: pip install onnxruntime)");
    let count = |found: &[streetlife::infer::detector::Detection], c: Class| {
        found.iter().filter(|x| x.class == c).count()
    };
    // Cityscapes street in Muenster: several pedestrians and parked cars.
    let img = photo("cityscapes_mmseg_demo.png");
    let (found, secs) = d.detect(&img, 0.4).unwrap();
    eprintln!("cityscapes: {found:?} in {secs:.3} s");
    assert!(count(&found, Class::Person) >= 2, "{found:?}");
    assert!(count(&found, Class::Car) >= 2, "{found:?}");
    for f in &found {
        assert!(f.min.x >= -1.0 && f.min.y >= -1.0 && f.max.x <= img.width() as f32 + 1.0);
        assert!(f.max.y <= img.height() as f32 + 1.0 && f.min.x < f.max.x && f.min.y < f.max.y);
    }
    // KITTI: cars along the road, boxes in the lower half (on the ground).
    let img = photo("kitti_0000000050.png");
    let (found, _) = d.detect(&img, 0.4).unwrap();
    eprintln!("kitti: {found:?}");
    let cars: Vec<_> = found.iter().filter(|x| x.class == Class::Car).collect();
    assert!(!cars.is_empty(), "{found:?}");
    assert!(
        cars.iter().all(|c| c.max.y > 0.45 * img.height() as f32),
        "{cars:?}"
    );
    // Nothing in an empty grey picture.
    let (found, _) = d
        .detect(
            &image::RgbImage::from_pixel(320, 240, image::Rgb([128, 128, 128])),
            0.4,
        )
        .unwrap();
    assert!(found.is_empty(), "{found:?}");
}

#[test]
fn a_damaged_model_is_a_clear_error() {
    let tmp = tempfile::tempdir().unwrap();
    let bad = tmp.path().join("truncated.onnx");
    let bytes = std::fs::read(model()).unwrap();
    std::fs::write(&bad, &bytes[..bytes.len() / 3]).unwrap();
    let err = Detector::load(&bad).err().expect("an error").to_string();
    assert!(
        err.contains("truncated.onnx") && err.contains("cannot be loaded"),
        "{err}"
    );
    let missing = Detector::load(&tmp.path().join("none.onnx"))
        .err()
        .unwrap()
        .to_string();
    assert!(
        missing.contains("not found") && missing.contains("--detector"),
        "{missing}"
    );
}

/// The Cityscapes photo (a car-mounted camera about 1.2 m up; f = 2262 px at 2048 px, 48.7
/// deg) and options that run the detector on it.
fn cityscapes() -> (PathBuf, streetlife::reconstruct::ReconstructOptions) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/testdata/photos/cityscapes_mmseg_demo.png");
    let mut opts = streetlife::reconstruct::ReconstructOptions {
        detector: streetlife::reconstruct::DetectorChoice::Path(model()),
        ..Default::default()
    };
    opts.focal.fov_deg = Some(48.0);
    (path, opts)
}

#[test]
fn reconstruction_takes_the_camera_height_from_the_cars_in_the_photo() {
    use streetlife::reconstruct::{DetectorChoice, reconstruct};
    let (path, mut opts) = cityscapes();
    let scene = reconstruct(&path, &opts).unwrap();
    let notes = &scene.meta.provenance.estimators;
    let h = scene.meta.ground_plane.camera_height();
    assert!(notes["camera_height"].starts_with("from "), "{notes:?}");
    assert!((0.9..1.5).contains(&h), "camera {h} m above the ground");
    // Told the height, it keeps it; told no detector, it says so.
    opts.camera_height = Some(1.5);
    let told = reconstruct(&path, &opts).unwrap();
    assert!((told.meta.ground_plane.camera_height() - 1.5).abs() < 1e-4);
    opts.camera_height = None;
    opts.detector = DetectorChoice::Off;
    let none = reconstruct(&path, &opts).unwrap();
    assert!(none.meta.provenance.estimators["camera_height"].contains("--no-detector"));
    // A model that is not there is an error that names it.
    opts.detector = DetectorChoice::Path("/nonexistent/detector.onnx".into());
    let err = reconstruct(&path, &opts).err().unwrap().to_string();
    assert!(err.contains("/nonexistent/detector.onnx"), "{err}");
}

#[test]
fn removal_changes_only_the_detected_boxes() {
    use streetlife::reconstruct::reconstruct_diagnosed;
    let (path, mut opts) = cityscapes();
    // The classical regions: detected objects kept in the photo become obstacles (with a
    // label map, its own classes say what each pixel is).
    opts.segmentation = streetlife::reconstruct::ModelChoice::Off;
    let (kept, kept_diag) = reconstruct_diagnosed(&path, &opts).unwrap();
    // Kept in the photo, each object stands at its foot's depth as an obstacle.
    for d in &kept_diag.detections {
        let c = ((d.min + d.max) * 0.5).as_uvec2();
        assert_eq!(
            kept.labels.get_pixel(c.x, c.y)[0],
            streetlife::scene::Label::Obstacle.id()
        );
        let foot = glam::Vec2::new(c.x as f32, d.max.y.min(kept.height() as f32 - 1.0));
        let z = kept.meta.ground_plane.depth_at(&kept.meta.intrinsics, foot);
        let at = kept.depth.get_pixel(c.x, c.y)[0];
        // The nearest box over this pixel wins, so the depth is the foot's or nearer.
        assert!(
            z.is_some_and(|z| at <= z + 1e-3),
            "{at} behind the foot at {z:?}"
        );
    }
    opts.remove_objects = true;
    let (removed, diag) = reconstruct_diagnosed(&path, &opts).unwrap();
    assert!(!diag.detections.is_empty());
    let hole = streetlife::reconstruct::inpaint::box_mask(
        kept.width(),
        kept.height(),
        &diag
            .detections
            .iter()
            .map(|d| (d.min, d.max))
            .collect::<Vec<_>>(),
        0.1,
    );
    let mut changed_inside = 0;
    for (k, (a, b)) in kept
        .clean_plate
        .pixels()
        .zip(removed.clean_plate.pixels())
        .enumerate()
    {
        if hole[k] {
            changed_inside += (a != b) as usize;
        } else {
            assert_eq!(a, b, "pixel {k} outside every box changed");
        }
    }
    assert!(changed_inside > hole.iter().filter(|&&h| h).count() / 2);
    assert!(removed.meta.provenance.estimators["clean_plate"].contains("removed"));
    // Each removed object is recorded where it stood: on the ground plane, of a plausible
    // height (people and cars, 0.5 to 4 m).
    assert!(kept.meta.removed.is_empty());
    assert!(!removed.meta.removed.is_empty());
    for r in &removed.meta.removed {
        let above = removed.meta.ground_plane.height_of(r.foot);
        assert!(above.abs() < 1e-3, "{r:?} is {above} m off the ground");
        assert!((0.3..4.0).contains(&r.height), "{r:?}");
    }
}

/// KITTI's rig is 1.65 m up (the LiDAR ground fit says so, `testdata_photos.rs`). Its frames
/// show one far car (0000000050) and four parked cars behind a hedge (0000000100) under a
/// horizon from the street's lines that is 13-20 px off; each car alone said 0.80 m and
/// 2.56-2.78 m. With the horizon and height estimated together, with their priors, both
/// frames come within 0.5 m of the rig's height.
#[test]
fn the_camera_height_from_kittis_cars_is_near_the_rigs() {
    use streetlife::reconstruct::{DetectorChoice, ReconstructOptions, reconstruct};
    for frame in ["0000000050", "0000000100"] {
        let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join(format!("../shared/testdata/photos/kitti_{frame}.png"));
        let opts = ReconstructOptions {
            detector: DetectorChoice::Path(model()),
            ..Default::default()
        };
        let scene = reconstruct(&path, &opts).unwrap();
        let note = &scene.meta.provenance.estimators["camera_height"];
        let h = scene.meta.ground_plane.camera_height();
        assert!(note.contains("cars standing on the ground"), "{note}");
        assert!((h - 1.65).abs() < 0.5, "{frame}: {h:.2} m ({note})");
    }
}

/// The Berlin photo was taken with an iPhone whose accelerometer Mapillary recorded: the camera
/// looks 12.4 degrees up, where the facade's vertical lines say 15.5. Under that horizon five
/// of the seven people standing say 1.5-1.7 m and two on the terrace by the steps about 0.6;
/// the camera comes out at eye height, not at the 1.05 m the vanishing points' horizon gave.
#[test]
fn the_berlin_camera_is_at_eye_height_under_its_phones_horizon() {
    use streetlife::reconstruct::{DetectorChoice, ReconstructOptions, reconstruct};
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/testdata/photos/opensfm_berlin_02.jpg");
    let opts = ReconstructOptions {
        detector: DetectorChoice::Path(model()),
        ..Default::default()
    };
    let scene = reconstruct(&path, &opts).unwrap();
    let horizon = &scene.meta.provenance.estimators["horizon"];
    assert!(
        horizon.starts_with("the phone's accelerometer"),
        "{horizon}"
    );
    let up = scene.meta.ground_plane.up();
    let pitch = (-up.z).asin().to_degrees();
    assert!((pitch + 12.4).abs() < 1.0, "pitch {pitch} ({horizon})");
    let note = &scene.meta.provenance.estimators["camera_height"];
    let h = scene.meta.ground_plane.camera_height();
    assert!((1.45..1.8).contains(&h), "{h:.2} m ({note})");
    // Without the reading, the horizon is the vanishing points' again.
    let lines = reconstruct(
        &path,
        &ReconstructOptions {
            read_gravity: false,
            max_side: 1024,
            detector: DetectorChoice::Off,
            ..Default::default()
        },
    )
    .unwrap();
    let horizon = &lines.meta.provenance.estimators["horizon"];
    assert!(horizon.starts_with("vanishing points"), "{horizon}");
}
