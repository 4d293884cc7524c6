//! The scene folder: a round trip keeps everything, and every kind of damage is reported by
//! file and field without touching what was there.

use std::fs;
use std::path::Path;

use streetlife::demo::{self, DemoParams};
use streetlife::scene::io::{self, Overwrite};

fn demo_scene() -> streetlife::scene::Scene {
    demo::render(&DemoParams {
        width: 160,
        height: 90,
        ..Default::default()
    })
}

fn edit_json(dir: &Path, f: impl FnOnce(&mut serde_json::Value)) {
    let p = dir.join("scene.json");
    let mut v: serde_json::Value = serde_json::from_str(&fs::read_to_string(&p).unwrap()).unwrap();
    f(&mut v);
    fs::write(&p, serde_json::to_string(&v).unwrap()).unwrap();
}

fn saved() -> (
    tempfile::TempDir,
    std::path::PathBuf,
    streetlife::scene::Scene,
) {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("scene");
    let scene = demo_scene();
    io::save(&scene, &dir, Overwrite::Refuse).unwrap();
    (tmp, dir, scene)
}

#[test]
fn round_trip_keeps_everything() {
    let (_tmp, dir, scene) = saved();
    let back = io::load(&dir).unwrap();
    assert_eq!(back.meta, scene.meta);
    assert_eq!(back.clean_plate, scene.clean_plate);
    assert_eq!(back.labels, scene.labels);
    assert_eq!(back.shadow, scene.shadow);
    for (a, b) in back.depth.pixels().zip(scene.depth.pixels()) {
        assert!(
            (a[0] - b[0]).abs() <= 0.5 / 256.0 + 1e-6 || b[0] > 255.9,
            "{} vs {}",
            a[0],
            b[0]
        );
    }
    // No staging folders are left beside it.
    let leftovers: Vec<_> = fs::read_dir(dir.parent().unwrap())
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().starts_with('.'))
        .collect();
    assert!(leftovers.is_empty());
}

#[test]
fn saving_over_an_existing_scene_is_refused_unless_forced() {
    let (_tmp, dir, scene) = saved();
    let before = fs::read(dir.join("scene.json")).unwrap();
    let e = io::save(&scene, &dir, Overwrite::Refuse)
        .unwrap_err()
        .to_string();
    assert!(e.contains("exists already") && e.contains("--force"), "{e}");
    assert_eq!(fs::read(dir.join("scene.json")).unwrap(), before);
    io::save(&scene, &dir, Overwrite::Replace).unwrap();
    io::load(&dir).unwrap();
}

fn load_err(dir: &Path) -> io::SceneError {
    io::load(dir).expect_err("the damaged scene must not load")
}

#[test]
fn wrong_version_and_format() {
    let (_tmp, dir, _) = saved();
    edit_json(&dir, |v| v["version"] = 99.into());
    let e = load_err(&dir);
    assert_eq!(e.field.as_deref(), Some("version"));
    assert!(e.to_string().contains("newer"), "{e}");
    edit_json(&dir, |v| {
        v["version"] = 1.into();
        v["format"] = "something-else".into();
    });
    assert_eq!(load_err(&dir).field.as_deref(), Some("format"));
}

#[test]
fn missing_file() {
    let (_tmp, dir, _) = saved();
    fs::remove_file(dir.join("depth.png")).unwrap();
    let e = load_err(&dir);
    assert!(
        e.file.ends_with("depth.png") && e.to_string().contains("missing"),
        "{e}"
    );
}

#[test]
fn size_mismatch() {
    let (_tmp, dir, _) = saved();
    image::GrayImage::new(10, 10)
        .save(dir.join("labels.png"))
        .unwrap();
    let e = load_err(&dir);
    assert!(
        e.file.ends_with("labels.png") && e.to_string().contains("10x10"),
        "{e}"
    );
}

#[test]
fn nan_and_bad_numbers() {
    let (_tmp, dir, _) = saved();
    // JSON has no NaN: a NaN written by another tool arrives as null or a string.
    edit_json(&dir, |v| v["intrinsics"]["fx"] = serde_json::Value::Null);
    assert!(load_err(&dir).to_string().contains("does not match"));
    edit_json(&dir, |v| v["intrinsics"]["fx"] = (-5.0).into());
    assert_eq!(load_err(&dir).field.as_deref(), Some("intrinsics.fx"));
    // And in memory, a NaN is caught before anything is written.
    let mut s = demo_scene();
    s.meta.sun.intensity = f32::NAN;
    let tmp = tempfile::tempdir().unwrap();
    let e = io::save(&s, &tmp.path().join("x"), Overwrite::Refuse)
        .unwrap_err()
        .to_string();
    assert!(e.contains("sun.intensity"), "{e}");
    assert!(!tmp.path().join("x").exists());
}

#[test]
fn camera_under_the_plane() {
    let (_tmp, dir, _) = saved();
    edit_json(&dir, |v| {
        let b = v["ground_plane"]["b"].as_f64().unwrap();
        v["ground_plane"]["b"] = (-b).into();
    });
    let e = load_err(&dir);
    assert_eq!(e.field.as_deref(), Some("ground_plane"));
    assert!(e.to_string().contains("under the ground"), "{e}");
}

#[test]
fn lane_off_the_plane() {
    let (_tmp, dir, _) = saved();
    edit_json(&dir, |v| {
        v["lanes"][0]["points"][0] = serde_json::json!([0.0, -5.0, 10.0])
    });
    assert_eq!(load_err(&dir).field.as_deref(), Some("lanes[0].points[0]"));
}

#[test]
fn a_missing_or_broken_sun_becomes_soft_light() {
    use streetlife::scene::LightKind;
    for breakage in ["missing", "null direction", "negative intensity", "ratio 0"] {
        let (_tmp, dir, _) = saved();
        edit_json(&dir, |v| match breakage {
            "missing" => {
                v.as_object_mut().unwrap().remove("sun");
            }
            "null direction" => v["sun"]["direction"] = serde_json::Value::Null,
            "negative intensity" => v["sun"]["intensity"] = (-1.0).into(),
            _ => v["sun"]["shadow_ratio"] = 0.0.into(),
        });
        let scene = io::load(&dir).unwrap_or_else(|e| panic!("{breakage}: {e}"));
        let sun = scene.meta.sun;
        assert_eq!(sun.kind, LightKind::Diffuse, "{breakage}");
        assert_eq!(sun.confidence, 0.0);
        // From above: along the ground's up.
        let up = scene.meta.ground_plane.up();
        assert!(sun.direction.normalize().dot(up) > 0.999, "{breakage}");
    }
}
