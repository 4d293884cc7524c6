//! Reconstruction time per stage (`cargo bench --bench reconstruct`): a 1024-px photo and a
//! 12-megapixel one (4032x3024, the Berlin photo scaled up and saved as JPEG, so decoding
//! counts too), and the latter again with the detected people and vehicles removed
//! (PatchMatch); then the compositor's environment map from the 1024-px photo's clean plate
//! (`STREETLIFE_BENCH_ONLY=environment` for that alone). The photos are read from
//! ../shared/testdata.

use std::path::Path;
use std::time::Instant;

use streetlife::reconstruct::{ReconstructOptions, reconstruct_diagnosed};

fn run(label: &str, path: &Path, remove_objects: bool) {
    let mut opts = ReconstructOptions {
        remove_objects,
        ..Default::default()
    };
    opts.focal.fov_deg = Some(65.0);
    // One untimed run (page cache, allocator), then the median of three.
    let _ = reconstruct_diagnosed(path, &opts).expect("reconstructs");
    let mut runs: Vec<(f64, Vec<(&'static str, f64)>)> = (0..3)
        .map(|_| {
            let t = Instant::now();
            let (_, d) = reconstruct_diagnosed(path, &opts).expect("reconstructs");
            (t.elapsed().as_secs_f64() * 1e3, d.stages)
        })
        .collect();
    runs.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (total, stages) = &runs[1];
    println!("{label}: {total:.0} ms in all (median of 3)");
    let staged: f64 = stages.iter().map(|s| s.1).sum();
    println!("  decode, checks, EXIF: {:.0} ms", total - staged);
    for (name, ms) in stages {
        println!("  {name}: {ms:.0} ms");
    }
}

/// The environment map (the surroundings and the mipped cube map) built from a photo's scene.
fn environment(path: &Path) {
    use streetlife::render::environment::{Surroundings, specular_cubemap};
    let (scene, _) = reconstruct_diagnosed(path, &ReconstructOptions::default()).expect("scene");
    let mut ms: Vec<f64> = (0..7)
        .map(|_| {
            let t = Instant::now();
            let p = Surroundings::from_photos([(
                &scene.clean_plate,
                scene.meta.intrinsics,
                scene.frame(),
                glam::Mat3::IDENTITY,
            )])
            .expect("surroundings");
            std::hint::black_box(specular_cubemap(&p));
            t.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    ms.sort_by(f64::total_cmp);
    println!(
        "environment map ({}x{}): {:.2} ms (median of 7)",
        scene.width(),
        scene.height(),
        ms[3]
    );
}

fn main() {
    let shared = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/testdata/photos");
    if std::env::var("STREETLIFE_BENCH_ONLY").is_ok_and(|v| v == "environment") {
        environment(&shared.join("cityscapes_mmseg_demo.png"));
        return;
    }
    run(
        "1024x512 (cityscapes_mmseg_demo.png)",
        &shared.join("cityscapes_mmseg_demo.png"),
        false,
    );
    let big = image::open(shared.join("opensfm_berlin_02.jpg"))
        .expect("the Berlin photo")
        .resize_exact(4032, 3024, image::imageops::FilterType::Triangle)
        .to_rgb8();
    let dir = tempfile::tempdir().expect("a temporary folder");
    let path = dir.path().join("berlin_12mp.jpg");
    big.save(&path).expect("saved");
    run("4032x3024 (Berlin, scaled up, JPEG)", &path, false);
    run(
        "4032x3024 with --remove-objects (detector + PatchMatch)",
        &path,
        true,
    );
    environment(&shared.join("cityscapes_mmseg_demo.png"));
}
