//! Bad input through the command line: a clear message naming the file, a non-zero exit, and
//! nothing half-written.

use std::path::Path;
use std::process::Command;

fn streetlife(args: &[&str], cwd: &Path) -> (bool, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_streetlife"))
        .args(args)
        .current_dir(cwd)
        .output()
        .unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stderr).to_string() + &String::from_utf8_lossy(&out.stdout),
    )
}

#[test]
fn bad_photos_get_clear_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    std::fs::write(d.join("notes.jpg"), "this is not an image").unwrap();
    let (ok, msg) = streetlife(&["reconstruct", "notes.jpg", "-o", "s1"], d);
    assert!(
        !ok && msg.contains("notes.jpg") && msg.contains("not an image"),
        "{msg}"
    );

    let mut png = Vec::new();
    image::RgbImage::new(64, 64)
        .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .unwrap();
    std::fs::write(d.join("cut.png"), &png[..png.len() / 2]).unwrap();
    let (ok, msg) = streetlife(
        &["reconstruct", "cut.png", "-o", "s2", "--fov-deg", "60"],
        d,
    );
    assert!(!ok && msg.contains("cut.png"), "{msg}");

    image::RgbImage::new(12_001, 16)
        .save(d.join("wide.png"))
        .unwrap();
    let (ok, msg) = streetlife(
        &["reconstruct", "wide.png", "-o", "s3", "--fov-deg", "60"],
        d,
    );
    assert!(!ok && msg.contains("12000"), "{msg}");

    image::RgbImage::new(64, 48)
        .save(d.join("plain.png"))
        .unwrap();
    let (ok, msg) = streetlife(&["reconstruct", "plain.png", "-o", "s4"], d);
    assert!(!ok && msg.contains("--fov-deg"), "no focal length: {msg}");
    let (ok, msg) = streetlife(
        &["reconstruct", "plain.png", "-o", "s4", "--focal-px", "2"],
        d,
    );
    assert!(!ok && msg.contains("absurd"), "{msg}");
    for s in ["s1", "s2", "s3", "s4"] {
        assert!(!d.join(s).exists(), "{s} must not be written");
    }
    // A good one works, and a second run does not overwrite it.
    let (ok, msg) = streetlife(
        &["reconstruct", "plain.png", "-o", "s5", "--fov-deg", "60"],
        d,
    );
    assert!(ok, "{msg}");
    let (ok, msg) = streetlife(
        &["reconstruct", "plain.png", "-o", "s5", "--fov-deg", "60"],
        d,
    );
    assert!(!ok && msg.contains("exists already"), "{msg}");
    // A damaged scene folder names the file.
    std::fs::remove_file(d.join("s5/shadow.png")).unwrap();
    let (ok, msg) = streetlife(&["record", "s5", "-o", "rec", "--seconds", "0.1"], d);
    assert!(
        !ok && msg.contains("shadow.png") && msg.contains("missing"),
        "{msg}"
    );
    assert!(!d.join("rec").exists());
}

#[test]
fn bad_agent_models_get_clear_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let (ok, msg) = streetlife(&["assets", "-o", "models"], d);
    assert!(ok, "{msg}");
    // A car has no skin: it cannot walk.
    let (ok, msg) = streetlife(
        &[
            "record",
            "--pedestrian",
            "models/car.glb",
            "-o",
            "rec",
            "--seconds",
            "0.1",
        ],
        d,
    );
    assert!(
        !ok && msg.contains("car.glb") && msg.contains("no skin"),
        "{msg}"
    );
    std::fs::write(d.join("broken.glb"), b"glTF garbage").unwrap();
    let (ok, msg) = streetlife(
        &[
            "record",
            "--pedestrian",
            "broken.glb",
            "-o",
            "rec",
            "--seconds",
            "0.1",
        ],
        d,
    );
    assert!(!ok && msg.contains("broken.glb"), "{msg}");
    let (ok, msg) = streetlife(
        &[
            "record",
            "--size",
            "10x10000",
            "-o",
            "rec",
            "--seconds",
            "0.1",
        ],
        d,
    );
    assert!(!ok && msg.contains("--size"), "{msg}");
    assert!(!d.join("rec").exists());
}
