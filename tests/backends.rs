//! Pre- and post-processing of the learned backends, on tiny ONNX graphs with the real exports'
//! contracts (tests/models, made by scripts/make_test_models.py) whose outputs are known by hand.

use std::path::PathBuf;

use image::{GrayImage, Luma, Rgb, RgbImage};
use streetlife::infer::depth::DepthEstimator;
use streetlife::infer::inpainting::LamaInpainter;
use streetlife::infer::manifest::{LabelSet, Manifest, ModelEntry, Task};
use streetlife::infer::segmentation::{Segmenter, Semantic};

fn tiny(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/models")
        .join(name)
}

fn entry(task: Task, labels: Option<LabelSet>) -> ModelEntry {
    let m = Manifest::builtin();
    m.of_task(task)
        .find(|e| labels.is_none() || e.labels == labels)
        .unwrap()
        .clone()
}

/// Four vertical bands: red, green, blue, black; a grey block in the blue band's lower half.
fn bands() -> RgbImage {
    RgbImage::from_fn(256, 64, |x, y| match x / 64 {
        0 => Rgb([255, 0, 0]),
        1 => Rgb([0, 255, 0]),
        2 if y >= 40 => Rgb([128, 128, 128]),
        2 => Rgb([0, 0, 255]),
        _ => Rgb([0, 0, 0]),
    })
}

fn check_bands(seg: &streetlife::infer::segmentation::Segmentation) {
    assert_eq!((seg.width, seg.height), (256, 64));
    // Away from the bands' borders (the logits are at 1/4 resolution of a half-size input).
    for y in [4, 30, 60] {
        for (x, want) in [
            (20, Semantic::Road),
            (100, Semantic::Sidewalk),
            (160, Semantic::Building),
            (230, Semantic::Car),
        ] {
            let want = if x == 160 && y >= 40 {
                // Grey is "building" only once normalised with ImageNet's mean and std (raw
                // 0..1 values would tie and give road).
                Semantic::Building
            } else {
                want
            };
            assert_eq!(seg.at(x, y), want, "at ({x}, {y})");
        }
    }
    // Band borders land within one logit cell (8 photo pixels) of where they are.
    let row: Vec<Semantic> = (0..256).map(|x| seg.at(x, 10)).collect();
    let first_sidewalk = row.iter().position(|&s| s == Semantic::Sidewalk).unwrap();
    assert!((56..=72).contains(&first_sidewalk), "{first_sidewalk}");
}

#[test]
fn segformer_cityscapes_tiles_a_wide_photo_and_maps_its_classes() {
    let e = entry(Task::Segmentation, Some(LabelSet::Cityscapes));
    let mut s = Segmenter::load(&tiny("tiny_segformer_cityscapes.onnx"), &e)
        .expect("ONNX Runtime (pip install onnxruntime)");
    // 256x64 becomes 128x32 for a 64x32 model: three overlapping tiles.
    let seg = s.segment(&bands()).unwrap();
    check_bands(&seg);
}

#[test]
fn segformer_ade20k_maps_to_the_same_classes() {
    let e = entry(Task::Segmentation, Some(LabelSet::Ade20k));
    let mut s = Segmenter::load(&tiny("tiny_segformer_ade20k.onnx"), &e).unwrap();
    check_bands(&s.segment(&bands()).unwrap());
}

#[test]
fn a_narrow_photo_is_padded_not_stretched() {
    let e = entry(Task::Segmentation, Some(LabelSet::Cityscapes));
    let mut s = Segmenter::load(&tiny("tiny_segformer_cityscapes.onnx"), &e).unwrap();
    // 32x64 (portrait) -> 16x32 in a 64x32 tile: left half red, right half green.
    let img = RgbImage::from_fn(32, 64, |x, _| {
        if x < 16 {
            Rgb([255, 0, 0])
        } else {
            Rgb([0, 255, 0])
        }
    });
    let seg = s.segment(&img).unwrap();
    assert_eq!(seg.at(3, 30), Semantic::Road);
    assert_eq!(seg.at(28, 30), Semantic::Sidewalk);
}

#[test]
fn depth_is_resized_back_and_scaled_to_metres() {
    let e = entry(Task::Depth, None);
    let mut d = DepthEstimator::load(&tiny("tiny_depth_metric.onnx"), &e).unwrap();
    // depth = 20 + 10 * R (R ImageNet-normalised): uniform red 200 is 33.07 m everywhere.
    let img = RgbImage::from_pixel(50, 40, Rgb([200, 10, 10]));
    let (depth, _) = d.estimate(&img).unwrap();
    assert_eq!(depth.dimensions(), (50, 40));
    let expect = 20.0 + 10.0 * ((200.0 / 255.0 - 0.485) / 0.229);
    for (x, y) in [(0, 0), (25, 20), (49, 39)] {
        assert!((depth.get_pixel(x, y)[0] - expect).abs() < 1e-3);
    }
    // A left-to-right ramp of red stays a ramp: depth rises with x, linear in the middle.
    let ramp = RgbImage::from_fn(64, 16, |x, _| Rgb([(x * 4) as u8, 0, 0]));
    let (depth, _) = d.estimate(&ramp).unwrap();
    let at = |x: u32| depth.get_pixel(x, 8)[0];
    let by_hand = |x: u32| 20.0 + 10.0 * (((x * 4) as f32 / 255.0 - 0.485) / 0.229);
    for x in [16, 32, 48] {
        assert!(
            (at(x) - by_hand(x)).abs() < 0.6,
            "x {x}: {} vs {}",
            at(x),
            by_hand(x)
        );
    }
    assert!(at(10) < at(30) && at(30) < at(50));
}

#[test]
fn lama_changes_only_the_hole_and_blends_its_border() {
    let e = entry(Task::Inpainting, None);
    let mut m = LamaInpainter::load(&tiny("tiny_lama.onnx"), &e).unwrap();
    let img = RgbImage::from_fn(120, 90, |x, y| {
        Rgb([(x * 2) as u8, (y * 2) as u8, ((x + y) % 256) as u8])
    });
    let mut hole = GrayImage::new(120, 90);
    for y in 30..50 {
        for x in 40..64 {
            hole.put_pixel(x, y, Luma([255]));
        }
    }
    let (out, _) = m.inpaint(&img, &hole).unwrap();
    for (x, y, p) in out.enumerate_pixels() {
        if hole.get_pixel(x, y)[0] == 0 {
            assert_eq!(
                p,
                img.get_pixel(x, y),
                "({x}, {y}) outside the hole changed"
            );
        }
    }
    // The tiny model fills with mid-grey; the hole's middle is grey (resampling blurs the
    // boundary by a pixel or two), its outermost ring is mixed with the photo.
    for c in 0..3 {
        assert!(
            (out.get_pixel(52, 40)[c] as i32 - 128).abs() <= 2,
            "{:?}",
            out.get_pixel(52, 40)
        );
    }
    assert_ne!(out.get_pixel(40, 40), &Rgb([128, 128, 128]));
}

#[test]
fn a_model_of_the_wrong_task_or_a_damaged_file_is_a_clear_error() {
    let seg = entry(Task::Segmentation, Some(LabelSet::Cityscapes));
    let err = format!(
        "{:#}",
        Segmenter::load(&tiny("tiny_depth_metric.onnx"), &seg)
            .err()
            .unwrap()
    );
    assert!(
        err.contains("logits") && err.contains("tiny_depth_metric"),
        "{err}"
    );
    let tmp = tempfile::tempdir().unwrap();
    let broken = tmp.path().join("half.onnx");
    let bytes = std::fs::read(tiny("tiny_segformer_ade20k.onnx")).unwrap();
    std::fs::write(&broken, &bytes[..bytes.len() / 2]).unwrap();
    let err = format!("{:#}", Segmenter::load(&broken, &seg).err().unwrap());
    assert!(
        err.contains("cannot be loaded") && err.contains("half.onnx"),
        "{err}"
    );
    let err = format!(
        "{:#}",
        DepthEstimator::load(&tmp.path().join("none.onnx"), &entry(Task::Depth, None))
            .err()
            .unwrap()
    );
    assert!(err.contains("not found"), "{err}");
}

/// The sun-direction model's crops are ImageNet-normalised, each also run mirrored with its
/// answer mirrored back, and the (forward, left) median becomes an azimuth clockwise from the
/// view: the tiny graph answers each crop's mean normalised (R, G) whichever way it faces, so a
/// red photo's crops say (2.25, -2.04) and, mirrored back, (2.25, 2.04): the median is straight
/// ahead, the crops agreeing 2.25 / 3.04; a green one's (-2.12, +-2.43) is straight behind.
#[test]
fn the_sun_direction_models_crops_are_normalised_and_its_answer_turned_into_an_azimuth() {
    use streetlife::infer::sun_direction::SunDirectionEstimator;
    let e = entry(Task::SunDirection, None);
    let mut m = SunDirectionEstimator::load(&tiny("tiny_suncompass.onnx"), &e).unwrap();
    for (colour, azimuth, agreement) in [([255, 0, 0], 0.0, 0.741), ([0, 255, 0], 180.0, 0.657)] {
        let photo = RgbImage::from_pixel(1280, 960, Rgb(colour));
        let (sun, _) = m.estimate(&photo).unwrap();
        let off = (sun.azimuth_deg - azimuth + 180.0).rem_euclid(360.0) - 180.0;
        assert!(off.abs() < 0.5, "{colour:?}: {sun:?}, expected {azimuth}");
        assert_eq!(sun.crops, 20);
        assert!((sun.agreement - agreement).abs() < 0.01, "{sun:?}");
    }
    // A photo too small for one crop even enlarged twice is a clear error, not a panic.
    let err = m
        .estimate(&RgbImage::new(400, 100))
        .unwrap_err()
        .to_string();
    assert!(err.contains("too small"), "{err}");
}
