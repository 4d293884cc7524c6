//! The sun on real skies: photos cut from HDR panoramas with their sun in view
//! (`scripts/make_sun_test_set.py OUT HDRI...` writes them and their truth):
//!
//!     cargo bench --bench sun -- --set DIR
//!
//! For each photo: the scene's sun after reconstruction (defaults: the photo has no EXIF),
//! whether it is directional, and its azimuth error (soft light counts 90 degrees, as the
//! issue's targets do); and the sun-direction model alone, run on every photo whatever the
//! sunny gate says, to tell the model's error from the gate's.

use std::path::PathBuf;

use streetlife::infer::manifest::{Manifest, Task};
use streetlife::infer::sun_direction::SunDirectionEstimator;
use streetlife::reconstruct::{ReconstructOptions, reconstruct, sky, sun};
use streetlife::scene::LightKind;

#[derive(serde::Deserialize)]
struct Truth {
    file: String,
    hdri: String,
    sun_azimuth_deg: f32,
    sun_elevation_deg: f32,
}

/// The smaller angle between two azimuths, degrees.
fn azimuth_error(a: f32, b: f32) -> f32 {
    let d = (a - b).rem_euclid(360.0);
    d.min(360.0 - d)
}

fn mean(v: &[f32]) -> f32 {
    v.iter().sum::<f32>() / v.len().max(1) as f32
}

fn median(v: &[f32]) -> f32 {
    let mut v = v.to_vec();
    v.sort_by(f32::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f32::NAN)
}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let Some(set) = args
        .iter()
        .position(|a| a == "--set")
        .and_then(|i| args.get(i + 1))
        .map(PathBuf::from)
    else {
        println!(
            "sun: no --set DIR given (scripts/make_sun_test_set.py makes one); nothing measured"
        );
        return Ok(());
    };
    let truth: Vec<Truth> =
        serde_json::from_str(&std::fs::read_to_string(set.join("truth.json"))?)?;
    let manifest = Manifest::builtin();
    let mut model = match manifest.find_task(Task::SunDirection) {
        Some((entry, path)) => Some(SunDirectionEstimator::load(&path, entry)?),
        None => None,
    };
    let opts = ReconstructOptions {
        max_side: 640,
        ..Default::default()
    };
    let (mut scene_errors, mut model_errors, mut el_errors) = (Vec::new(), Vec::new(), Vec::new());
    let mut directional = 0;
    // The photos whose sky reads clear.
    let mut clear = 0;
    println!("photo                      truth az/el   scene          model                   sky");
    for t in &truth {
        let photo = set.join(&t.file);
        let scene = reconstruct(&photo, &opts)?;
        let s = &scene.meta.sun;
        let scene_cell = if s.kind == LightKind::Directional {
            directional += 1;
            let (az, el) = sun::angles(s, &scene.meta.ground_plane);
            scene_errors.push(azimuth_error(az, t.sun_azimuth_deg));
            el_errors.push((el - t.sun_elevation_deg).abs());
            format!("{az:5.0} / {el:3.0}")
        } else {
            scene_errors.push(90.0);
            "soft light".to_string()
        };
        let model_cell = match model.as_mut() {
            Some(m) => {
                let img = image::open(&photo)?.to_rgb8();
                let (l, _) = m.estimate(&img)?;
                model_errors.push(azimuth_error(l.azimuth_deg, t.sun_azimuth_deg));
                format!("{:5.0} (agreement {:.2})", l.azimuth_deg, l.agreement)
            }
            None => "no model".to_string(),
        };
        let reading = sky::read_sky(&scene.clean_plate, &scene.labels);
        clear += (reading.clearness == sky::Clearness::Clear) as usize;
        let sky_cell = format!("{:?} (blue {:.2})", reading.clearness, reading.blue);
        println!(
            "{:26} {:5.0} / {:3.0}   {scene_cell:14} {model_cell:23} {sky_cell}",
            t.file, t.sun_azimuth_deg, t.sun_elevation_deg
        );
    }
    let hdris: std::collections::BTreeSet<&str> = truth.iter().map(|t| t.hdri.as_str()).collect();
    println!(
        "\n{} photos from {} HDRIs ({}):",
        truth.len(),
        hdris.len(),
        hdris.into_iter().collect::<Vec<_>>().join(", ")
    );
    println!(
        "  scene: directional sun on {directional} of {} ({:.0}%); azimuth error mean {:.1} deg, \
         median {:.1} (soft light counts 90); elevation error where directional mean {:.1} deg",
        truth.len(),
        100.0 * directional as f32 / truth.len().max(1) as f32,
        mean(&scene_errors),
        median(&scene_errors),
        mean(&el_errors)
    );
    if !model_errors.is_empty() {
        let within = |d: f32| model_errors.iter().filter(|&&e| e <= d).count();
        println!(
            "  the model alone: azimuth error mean {:.1} deg, median {:.1}; within 30 deg on {} \
             of {}, within 60 on {}",
            mean(&model_errors),
            median(&model_errors),
            within(30.0),
            model_errors.len(),
            within(60.0)
        );
    }
    println!("  the sky: clear on {clear} of {}", truth.len());
    Ok(())
}
