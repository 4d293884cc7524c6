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
    // No focal length anywhere and no lines to find one: a default field of view, said.
    let (ok, msg) = streetlife(&["reconstruct", "plain.png", "-o", "s0"], d);
    assert!(ok && msg.contains("--fov-deg"), "no focal length: {msg}");
    let meta = std::fs::read_to_string(d.join("s0/scene.json")).unwrap();
    assert!(meta.contains("default: 60 deg field of view"), "{meta}");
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
            "models/cars/hatchback.glb",
            "-o",
            "rec",
            "--seconds",
            "0.1",
        ],
        d,
    );
    assert!(
        !ok && msg.contains("hatchback.glb") && msg.contains("no skin"),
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
    // An anti-aliasing the tool does not offer (MSAA 2 and 8: not every device has them) is
    // refused before anything starts, with the ones it does.
    let (ok, msg) = streetlife(&["record", "--aa", "msaa2", "-o", "rec"], d);
    assert!(!ok && msg.contains("edges, msaa, off"), "{msg}");
    assert!(!d.join("rec").exists());
}

#[test]
fn models_are_listed_and_bad_fetches_explain_themselves() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let (ok, msg) = streetlife(&["models", "list"], d);
    assert!(ok, "{msg}");
    for name in [
        "ssd-mobilenet-v2-coco",
        "segformer-b0-cityscapes",
        "segformer-b0-ade20k",
        "depth-anything-v2-metric-outdoor-small",
        "lama",
    ] {
        assert!(msg.contains(name), "{name} missing from:\n{msg}");
    }
    // The shared test models hold the detector: it is found and loads.
    assert!(
        msg.contains("| ssd-mobilenet-v2-coco | detection | ssd_mobilenet_v2_coco.onnx | valid"),
        "{msg}"
    );
    let (ok, msg) = streetlife(&["models", "fetch", "nonesuch"], d);
    assert!(
        !ok && msg.contains("nonesuch") && msg.contains("lama"),
        "{msg}"
    );
    let (ok, msg) = streetlife(
        &["models", "fetch", "ssd-mobilenet-v2-coco", "--dir", "m"],
        d,
    );
    assert!(
        !ok && msg.contains("made locally") && msg.contains("convert_detector.sh"),
        "{msg}"
    );
    assert!(!d.join("m/ssd_mobilenet_v2_coco.onnx").exists());
}

#[test]
fn a_depth_map_of_the_wrong_size_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let photo = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/testdata/photos/kitti_0000000050.png");
    image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::new(100, 50)
        .save(d.join("depth.png"))
        .unwrap();
    let (ok, msg) = streetlife(
        &[
            "reconstruct",
            photo.to_str().unwrap(),
            "-o",
            "s",
            "--focal-px",
            "707",
            "--depth-map",
            "depth.png",
        ],
        d,
    );
    assert!(
        !ok && msg.contains("100x50") && msg.contains("1242x375"),
        "{msg}"
    );
    assert!(!d.join("s").exists(), "nothing written");
}

#[test]
fn panoramas_reconstruct_into_faces_and_bad_ones_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    image::RgbImage::new(300, 200)
        .save(d.join("wide.png"))
        .unwrap();
    let (ok, msg) = streetlife(&["reconstruct", "wide.png", "--panorama", "-o", "p1"], d);
    assert!(
        !ok && msg.contains("300x200") && msg.contains("2:1"),
        "{msg}"
    );
    assert!(!d.join("p1").exists());

    let pano = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/testdata/panoramas/dresden_square_1k_tonemapped.jpg");
    let pano = pano.to_str().unwrap();
    let (ok, msg) = streetlife(
        &[
            "reconstruct",
            pano,
            "--panorama",
            "--no-detector",
            "-o",
            "p2",
        ],
        d,
    );
    assert!(ok, "{msg}");
    for face in ["front", "right", "back", "left"] {
        assert!(
            d.join("p2").join(face).join("scene.json").is_file(),
            "{face}"
        );
    }
    for face in ["up", "down"] {
        assert!(d.join(format!("p2/faces/{face}.png")).is_file(), "{face}");
    }
    let plate = image::open(d.join("p2/clean_plate_360.png")).unwrap();
    assert_eq!((plate.width(), plate.height()), (1024, 512));
    // A panorama folder records 360-degree frames (four faces across by default, 2:1);
    // a size that is not 2:1 is refused before anything is written.
    let record = |size: Option<&str>, out: &str| {
        let mut args = vec![
            "record",
            "p2",
            "-o",
            out,
            "--seconds",
            "0.2",
            "--fps",
            "10",
            "--no-mp4",
        ];
        if let Some(s) = size {
            args.extend(["--size", s]);
        }
        streetlife(&args, d)
    };
    let (ok, msg) = record(Some("640x480"), "bad");
    assert!(
        !ok && msg.contains("640x480") && msg.contains("640x320"),
        "{msg}"
    );
    assert!(!d.join("bad").exists());
    let (ok, msg) = record(None, "rec");
    assert!(ok && msg.contains("six faces"), "{msg}");
    let frame = image::open(d.join("rec/frame_000001.png")).unwrap();
    assert_eq!((frame.width(), frame.height()), (1024, 512));
    // A face folder records that face's perspective view.
    let (ok, msg) = streetlife(
        &[
            "record",
            "p2/right",
            "-o",
            "rec_right",
            "--seconds",
            "0.1",
            "--fps",
            "10",
            "--no-mp4",
        ],
        d,
    );
    assert!(ok, "{msg}");
    let frame = image::open(d.join("rec_right/frame_000000.png")).unwrap();
    assert_eq!((frame.width(), frame.height()), (256, 256));
}

/// A GLB's JSON and binary chunks (the format's two chunks, as `streetlife assets` writes them).
/// A panorama image given to `simulate` (as to `view` and `record`) is reconstructed as a
/// panorama, saying so (it was read as one flat photo 360 degrees wide); a 2:1 street photo
/// whose sides do not meet is still a photo. `reconstruct` reads what it is given as asked, and
/// warns where a flat photo looks like a panorama.
#[test]
fn a_panorama_image_is_simulated_as_a_panorama_and_a_wide_photo_as_a_photo() {
    let tmp = tempfile::tempdir().unwrap();
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/testdata");
    let run = |input: &Path| {
        streetlife(
            &[
                "simulate",
                input.to_str().unwrap(),
                "--seconds",
                "0.5",
                "--no-detector",
            ],
            tmp.path(),
        )
    };
    let (ok, msg) = run(&data.join("panoramas/dresden_square_1k.hdr"));
    assert!(ok && msg.contains("as a 360-degree panorama"), "{msg}");
    let (ok, msg) = run(&data.join("photos/cityscapes_mmseg_demo.png"));
    assert!(ok && !msg.contains("panorama"), "{msg}");
    // `reconstruct` without --panorama reads it flat, as asked, and says what it looks like.
    let flat = |input: &Path, out: &str| {
        streetlife(
            &[
                "reconstruct",
                input.to_str().unwrap(),
                "-o",
                out,
                "--no-detector",
                "--no-segmentation",
            ],
            tmp.path(),
        )
    };
    let (ok, msg) = flat(&data.join("panoramas/dresden_square_1k.hdr"), "flat");
    assert!(
        ok && msg.contains("looks like a 360-degree panorama") && msg.contains("--panorama"),
        "{msg}"
    );
    assert!(tmp.path().join("flat/scene.json").is_file());
    let (ok, msg) = flat(&data.join("photos/cityscapes_mmseg_demo.png"), "photo");
    assert!(ok && !msg.contains("panorama"), "{msg}");
}

fn glb_chunks(glb: &[u8]) -> (serde_json::Value, Vec<u8>) {
    streetlife::agents::glb::split(glb).expect("a two-chunk GLB")
}

#[test]
fn cut_photos_strips_and_cyclic_models_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    // A JPEG cut to a third of its bytes: its decoder would fill the rest with grey.
    let photo = image::RgbImage::from_fn(640, 480, |x, y| {
        image::Rgb([(x % 251) as u8, (y % 241) as u8, ((x * y) % 239) as u8])
    });
    let mut jpeg = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, 90)
        .encode_image(&photo)
        .unwrap();
    std::fs::write(d.join("whole.jpg"), &jpeg).unwrap();
    std::fs::write(d.join("cut.jpg"), &jpeg[..jpeg.len() / 3]).unwrap();
    let (ok, msg) = streetlife(
        &["reconstruct", "cut.jpg", "-o", "s1", "--fov-deg", "60"],
        d,
    );
    assert!(
        !ok && msg.contains("cut.jpg") && msg.contains("truncated"),
        "{msg}"
    );
    // A strip no camera makes, and one too thin at the working size.
    image::RgbImage::new(12_000, 40)
        .save(d.join("strip.png"))
        .unwrap();
    let (ok, msg) = streetlife(
        &["reconstruct", "strip.png", "-o", "s2", "--fov-deg", "60"],
        d,
    );
    assert!(
        !ok && msg.contains("strip.png") && msg.contains("--panorama"),
        "{msg}"
    );
    let (ok, msg) = streetlife(
        &[
            "reconstruct",
            "whole.jpg",
            "-o",
            "s3",
            "--fov-deg",
            "60",
            "--max-side",
            "40",
        ],
        d,
    );
    assert!(!ok && msg.contains("--max-side"), "{msg}");
    for s in ["s1", "s2", "s3"] {
        assert!(!d.join(s).exists(), "{s} must not be written");
    }

    // A car whose nodes form a cycle (it used to overflow the stack), and one whose indices
    // point past its vertices.
    let (ok, msg) = streetlife(&["assets", "-o", "models"], d);
    assert!(ok, "{msg}");
    let car = std::fs::read(d.join("models/cars/hatchback.glb")).unwrap();
    let (mut json, bin) = glb_chunks(&car);
    let root = json["scenes"][0]["nodes"][0].as_u64().unwrap() as usize;
    let child = json["nodes"][root]["children"][0].as_u64().unwrap() as usize;
    json["nodes"][child]["children"] = serde_json::json!([root]);
    json["buffers"][0] = serde_json::json!({"byteLength": bin.len(), "uri": "car.bin"});
    std::fs::write(d.join("cycle.gltf"), serde_json::to_vec(&json).unwrap()).unwrap();
    std::fs::write(d.join("car.bin"), &bin).unwrap();
    let (ok, msg) = streetlife(
        &[
            "record",
            "--car",
            "cycle.gltf",
            "-o",
            "rec",
            "--seconds",
            "0.1",
        ],
        d,
    );
    assert!(
        !ok && msg.contains("cycle.gltf") && msg.contains("cycle"),
        "{msg}"
    );
    assert!(!msg.contains("overflow"), "{msg}");
    assert!(!d.join("rec").exists());
}

#[test]
fn a_gltf_with_embedded_buffers_walks() {
    use base64::Engine;
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let (ok, msg) = streetlife(&["assets", "-o", "models"], d);
    assert!(ok, "{msg}");
    // The built-in pedestrian as a .gltf whose one buffer is a data: URI (as many exporters
    // write them; it was refused with "convert it to .glb").
    let (mut json, bin) = glb_chunks(&std::fs::read(d.join("models/pedestrian.glb")).unwrap());
    json["buffers"][0] = serde_json::json!({
        "byteLength": bin.len(),
        "uri": format!(
            "data:application/octet-stream;base64,{}",
            base64::engine::general_purpose::STANDARD.encode(&bin)
        ),
    });
    std::fs::write(d.join("walker.gltf"), serde_json::to_vec(&json).unwrap()).unwrap();
    let (ok, msg) = streetlife(
        &[
            "record",
            "--pedestrian",
            "walker.gltf",
            "--pedestrians",
            "6",
            "-o",
            "rec",
            "--seconds",
            "0.2",
            "--size",
            "320x240",
            "--no-mp4",
        ],
        d,
    );
    assert!(ok, "{msg}");
    let frames = std::fs::read_dir(d.join("rec")).unwrap().count();
    assert!(frames >= 6, "{frames} files recorded");
}

/// `batch` over the test photos: every photo recorded with people, a report and a contact
/// sheet; a second run skips them all; a broken file fails alone; an empty folder is refused.
#[test]
fn batch_records_a_folder_resumably_and_reports_each_photo() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let photos = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/testdata/photos");
    let photos = photos.to_str().unwrap();
    let args = [
        "batch",
        photos,
        "-o",
        "out",
        "--jobs",
        "2",
        "--seconds",
        "0.6",
        "--fps",
        "5",
        "--size",
        "256x144",
        "--no-mp4",
        "--pedestrians",
        "5",
    ];
    let (ok, msg) = streetlife(&args, d);
    assert!(ok, "{msg}");
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(d.join("out/report.json")).unwrap()).unwrap();
    let entries = report["entries"].as_array().unwrap();
    assert_eq!(entries.len(), 5, "{report}");
    for e in entries {
        let name = e["name"].as_str().unwrap();
        assert_eq!(e["result"], "recorded", "{e}");
        // Not a panorama: Cityscapes' photo is 2:1 but its edges do not meet.
        assert_eq!(e["panorama"], false, "{name}");
        let r = &e["report"];
        assert_eq!(r["frames"], 3, "{name}");
        // KITTI 100's walkable ground lies beyond the crowd's reach: room for nobody, and
        // nobody (tests/testdata_photos.rs says why); every other photo has people.
        if r["room"] == 0 {
            assert_eq!(name, "kitti_0000000100", "{r}");
            assert_eq!(r["most_pedestrians"], 0, "{r}");
        } else {
            assert!(
                r["most_pedestrians"].as_u64().unwrap() >= 1,
                "{name}: nobody"
            );
        }
        // The crowd's cap is reported: never more people than asked or than the room.
        assert_eq!(r["pedestrians_asked"], 5, "{name}");
        let most = r["most_pedestrians"].as_u64().unwrap();
        assert!(
            most <= 5 && r["room"].as_u64().is_none_or(|room| most <= room),
            "{r}"
        );
        assert!(
            r["provenance"]["estimators"]["segmentation"].is_string(),
            "{name}"
        );
        assert!(d.join("out").join(name).join("frame_000001.png").is_file());
    }
    let sheet = std::fs::read_to_string(d.join("out/index.html")).unwrap();
    assert_eq!(sheet.matches("<img ").count(), 5, "{sheet}");
    assert!(
        sheet.contains("kitti_0000000050/frame_000001.png"),
        "{sheet}"
    );
    assert!(
        std::fs::read_to_string(d.join("out/report.md"))
            .unwrap()
            .contains("| opensfm_berlin_02 | recorded |")
    );

    // Again: nothing to do.
    let (ok, msg) = streetlife(&args, d);
    assert!(
        ok && msg.contains("0 recorded, 5 already done, 0 failed"),
        "{msg}"
    );

    // A folder with a photo and a broken file: the photo is recorded, the file reported.
    std::fs::create_dir(d.join("mixed")).unwrap();
    std::fs::copy(
        Path::new(photos).join("kitti_0000000100.png"),
        d.join("mixed/street.png"),
    )
    .unwrap();
    std::fs::write(d.join("mixed/broken.jpg"), b"not a jpeg").unwrap();
    let (ok, msg) = streetlife(
        &[
            "batch",
            "mixed",
            "-o",
            "mixed_out",
            "--seconds",
            "0.2",
            "--fps",
            "5",
            "--size",
            "128x72",
            "--no-mp4",
        ],
        d,
    );
    assert!(
        !ok && msg.contains("1 recorded, 0 already done, 1 failed"),
        "{msg}"
    );
    let md = std::fs::read_to_string(d.join("mixed_out/report.md")).unwrap();
    assert!(md.contains("| street | recorded |"), "{md}");
    assert!(
        md.contains("| broken | failed |") && md.contains("broken.jpg"),
        "{md}"
    );

    // No photos at all; and options batch sets itself.
    std::fs::create_dir(d.join("empty")).unwrap();
    let (ok, msg) = streetlife(&["batch", "empty", "-o", "e"], d);
    assert!(!ok && msg.contains("no photos"), "{msg}");
    let (ok, msg) = streetlife(&["batch", "mixed", "-o", "e", "--force"], d);
    assert!(!ok && msg.contains("--force"), "{msg}");
}

/// A small tmpfs mounted for a test and unmounted after it, even when it fails.
struct TinyDisk(std::path::PathBuf);

impl TinyDisk {
    /// `None` where mounting is not allowed (it needs root, as CI's containers have).
    fn mount(at: &Path, size: &str) -> Option<Self> {
        std::fs::create_dir_all(at).ok()?;
        let ok = Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={size}"), "tmpfs"])
            .arg(at)
            .output()
            .is_ok_and(|o| o.status.success());
        ok.then(|| Self(at.to_path_buf()))
    }
}

impl Drop for TinyDisk {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).output();
    }
}

/// A batch onto a disk that fills up: the photo that does not fit is reported with the disk's
/// own reason, the one recorded before is kept whole; then with the disk full to the last
/// byte even the report cannot be written, and the summary printed says how to go on.
#[test]
fn a_full_disk_is_reported_per_photo_and_in_the_summary() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let Some(disk) = TinyDisk::mount(&d.join("disk"), "300k") else {
        eprintln!("cannot mount a tmpfs here (needs root): the full-disk case is not exercised");
        return;
    };
    let photos = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/testdata/photos");
    std::fs::create_dir(d.join("two")).unwrap();
    for name in ["cityscapes_mmseg_demo.png", "kitti_0000000050.png"] {
        std::fs::copy(photos.join(name), d.join("two").join(name)).unwrap();
    }
    let out = disk.0.join("out");
    let args = [
        "batch",
        "two",
        "-o",
        out.to_str().unwrap(),
        "--jobs",
        "1",
        "--seconds",
        "0.4",
        "--fps",
        "5",
        "--size",
        "320x180",
        "--no-mp4",
        "--pedestrians",
        "4",
    ];
    let (ok, msg) = streetlife(&args, d);
    assert!(
        !ok && msg.contains("1 recorded, 0 already done, 1 failed"),
        "{msg}"
    );
    assert!(
        msg.contains("kitti_0000000050: ") && msg.contains("No space left on device"),
        "the failed photo's reason: {msg}"
    );
    let report = std::fs::read_to_string(out.join("report.json")).unwrap();
    assert!(report.contains("No space left on device"), "{report}");
    // What was recorded is whole; what failed left nothing half-written.
    assert!(out.join("cityscapes_mmseg_demo/record.json").is_file());
    assert!(!out.join("kitti_0000000050").exists());

    // Fill the disk to the last byte: now the report cannot be written either.
    {
        use std::io::Write;
        let mut f = std::fs::File::create(disk.0.join("filler")).unwrap();
        let block = vec![0u8; 4096];
        while f.write_all(&block).is_ok() {}
        while f.write_all(&block[..1]).is_ok() {}
    }
    let (ok, msg) = streetlife(&args, d);
    assert!(!ok, "{msg}");
    assert!(
        msg.contains("cityscapes_mmseg_demo: already done")
            && msg.contains("kitti_0000000050: failed")
            && msg.contains("the report could not be written")
            && msg.contains("run the same command again"),
        "{msg}"
    );
    assert!(out.join("cityscapes_mmseg_demo/record.json").is_file());
}

/// After the README's set-up, which installs ONNX Runtime into a virtual environment of its
/// own when python3 has none, the binary finds it there: with `ORT_DYLIB_PATH` unset and a
/// python3 on `PATH` that cannot import onnxruntime, reconstruct uses the segmentation model,
/// and `models list` names the library and where it came from. Without the library, the
/// summary line says the models did not run and what fixes it.
#[test]
fn the_set_ups_onnx_runtime_is_found_without_the_scripts_shell() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let (lib, _) = streetlife::infer::runtime::find_library()
        .expect("ONNX Runtime for the tests (scripts/test installs it)");
    let tmp = tempfile::tempdir().unwrap();
    // A cache laid out as scripts/setup.sh leaves it, holding the library the tests use.
    let cache = tmp.path().join("cache");
    let capi = cache.join("ort-venv/lib/python3.11/site-packages/onnxruntime/capi");
    std::fs::create_dir_all(&capi).unwrap();
    std::os::unix::fs::symlink(&lib, capi.join("libonnxruntime.so.1")).unwrap();
    // python3 and python without onnxruntime, first on PATH.
    let bin = tmp.path().join("bin");
    std::fs::create_dir_all(&bin).unwrap();
    for py in ["python3", "python"] {
        let p = bin.join(py);
        std::fs::write(
            &p,
            "#!/bin/sh\necho \"ModuleNotFoundError: No module named 'onnxruntime'\" >&2\nexit 1\n",
        )
        .unwrap();
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o755)).unwrap();
    }
    let path = format!("{}:{}", bin.display(), std::env::var("PATH").unwrap());
    let photo = root.join("../shared/testdata/photos/kitti_0000000050.png");
    let run = |cache: &Path, args: &[&str]| {
        let out = Command::new(env!("CARGO_BIN_EXE_streetlife"))
            .args(args)
            .current_dir(tmp.path())
            .env_remove("ORT_DYLIB_PATH")
            .env("STREETLIFE_CACHE", cache)
            .env("PATH", &path)
            .output()
            .unwrap();
        (
            out.status.success(),
            String::from_utf8_lossy(&out.stdout).to_string(),
            String::from_utf8_lossy(&out.stderr).to_string(),
        )
    };
    let photo = photo.to_str().unwrap();
    let (ok, stdout, stderr) = run(
        &cache,
        &["reconstruct", photo, "-o", "found", "--max-side", "640"],
    );
    assert!(ok, "{stderr}");
    assert!(!stdout.contains("WARNING"), "{stdout}");
    let meta: serde_json::Value =
        serde_json::from_slice(&std::fs::read(tmp.path().join("found/scene.json")).unwrap())
            .unwrap();
    let seg = meta["provenance"]["estimators"]["segmentation"]
        .as_str()
        .unwrap();
    assert!(!seg.starts_with("none"), "the model ran: {seg}");
    let (ok, stdout, stderr) = run(&cache, &["models", "list"]);
    assert!(ok, "{stderr}");
    assert!(
        stdout.contains("ONNX Runtime: ")
            && stdout.contains("libonnxruntime.so.1")
            && stdout.contains("the set-up's venv"),
        "{stdout}"
    );
    // No library anywhere: the run still goes on (classical regions), and its summary line
    // says that the models did not run and the command that fixes it.
    let empty = tmp.path().join("empty-cache");
    let (ok, stdout, stderr) = run(
        &empty,
        &["reconstruct", photo, "-o", "missing", "--max-side", "640"],
    );
    assert!(ok, "{stderr}");
    let last = stdout.lines().last().unwrap_or_default();
    assert!(
        last.starts_with("wrote ")
            && last.contains("did not run")
            && last.contains("bash scripts/setup.sh"),
        "{stdout}"
    );
    let (_, stdout, _) = run(&empty, &["models", "list"]);
    assert!(
        stdout.contains("not found") && stdout.contains("ort-venv"),
        "{stdout}"
    );
}
