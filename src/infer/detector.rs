//! A COCO person and vehicle detector: SSD-MobileNet-v2 (TensorFlow's detection model zoo,
//! converted to ONNX), input `image_tensor:0` uint8 [1, H, W, 3] (the graph resizes to 300x300),
//! outputs `num_detections:0`, `detection_boxes:0` (ymin, xmin, ymax, xmax, normalised),
//! `detection_scores:0`, `detection_classes:0` (COCO ids).

use std::path::{Path, PathBuf};

use glam::Vec2;
use image::RgbImage;
use ort::value::Tensor;

use super::session::Runner;

/// The model's file name in a models folder.
pub const MODEL_FILE: &str = "ssd_mobilenet_v2_coco.onnx";
const INPUT: &str = "image_tensor:0";
const OUTPUTS: [&str; 4] = [
    "num_detections:0",
    "detection_boxes:0",
    "detection_scores:0",
    "detection_classes:0",
];
/// The image is given to the network at most this wide (it sees 300x300 anyway).
const MAX_INPUT_SIDE: u32 = 640;

/// What was found (the COCO classes the paper removes and uses).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Class {
    Person,
    Bicycle,
    Car,
    Motorcycle,
    Bus,
    Truck,
}

impl Class {
    pub fn from_coco(id: u32) -> Option<Self> {
        Some(match id {
            1 => Class::Person,
            2 => Class::Bicycle,
            3 => Class::Car,
            4 => Class::Motorcycle,
            6 => Class::Bus,
            8 => Class::Truck,
            _ => return None,
        })
    }

    pub fn is_vehicle(self) -> bool {
        !matches!(self, Class::Person | Class::Bicycle)
    }
}

/// A box in the photo's pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Detection {
    pub class: Class,
    pub score: f32,
    pub min: Vec2,
    pub max: Vec2,
}

impl Detection {
    /// The middle of the box's bottom edge: where it stands on the ground.
    pub fn foot(&self) -> Vec2 {
        Vec2::new(0.5 * (self.min.x + self.max.x), self.max.y)
    }

    /// Whether it stands on wheels: a vehicle, a bicycle, or a person riding one (a bicycle's
    /// or motorcycle's box covering a third of the lower half of the person's). `all`: every
    /// detection of the photo.
    pub fn on_wheels(&self, all: &[Detection]) -> bool {
        match self.class {
            Class::Person => {
                let (lo, hi) = (
                    Vec2::new(self.min.x, 0.5 * (self.min.y + self.max.y)),
                    self.max,
                );
                let area = (hi - lo).max(Vec2::ZERO);
                all.iter()
                    .filter(|b| matches!(b.class, Class::Bicycle | Class::Motorcycle))
                    .any(|b| {
                        let overlap = (hi.min(b.max) - lo.max(b.min)).max(Vec2::ZERO);
                        overlap.x * overlap.y > area.x * area.y / 3.0
                    })
            }
            _ => true,
        }
    }
}

pub struct Detector {
    runner: Runner,
    pub path: PathBuf,
}

/// The detector model in the model folders ([`super::manifest::model_dirs`]), if any.
pub fn find_model() -> Option<PathBuf> {
    super::manifest::locate(MODEL_FILE)
}

const HINT: &str =
    "expected the SSD-MobileNet-v2 COCO export (scripts/convert_detector.sh, models/README.md)";

impl Detector {
    /// Load and check a detector model.
    pub fn load(path: &Path) -> anyhow::Result<Self> {
        if !path.is_file() {
            anyhow::bail!(
                "detector model {} not found: give --detector PATH or run scripts/convert_detector.sh",
                path.display()
            );
        }
        let runner = Runner::open(path, "detector model", &[INPUT], &OUTPUTS, HINT)?;
        Ok(Self {
            runner,
            path: path.to_path_buf(),
        })
    }

    /// People and vehicles in `photo` scoring at least `min_score`, and the inference time (s).
    pub fn detect(
        &mut self,
        photo: &RgbImage,
        min_score: f32,
    ) -> anyhow::Result<(Vec<Detection>, f64)> {
        let (w, h) = photo.dimensions();
        let s = (MAX_INPUT_SIDE as f32 / w.max(h) as f32).min(1.0);
        let input = if s < 1.0 {
            image::imageops::resize(
                photo,
                ((w as f32 * s).round() as u32).max(1),
                ((h as f32 * s).round() as u32).max(1),
                image::imageops::FilterType::Triangle,
            )
        } else {
            photo.clone()
        };
        let (iw, ih) = input.dimensions();
        let tensor = Tensor::<u8>::from_array((
            vec![1i64, ih as i64, iw as i64, 3],
            input.into_raw().into_boxed_slice(),
        ))?;
        let outputs = self.runner.run(vec![(INPUT, tensor)])?;
        let (_, n) = outputs[OUTPUTS[0]].try_extract_tensor::<f32>()?;
        let (_, boxes) = outputs[OUTPUTS[1]].try_extract_tensor::<f32>()?;
        let (_, scores) = outputs[OUTPUTS[2]].try_extract_tensor::<f32>()?;
        let (_, classes) = outputs[OUTPUTS[3]].try_extract_tensor::<f32>()?;
        let count = (n.first().copied().unwrap_or(0.0) as usize)
            .min(scores.len())
            .min(boxes.len() / 4);
        let mut found = Vec::new();
        for i in 0..count {
            let Some(class) = Class::from_coco(classes[i] as u32) else {
                continue;
            };
            if scores[i] < min_score {
                continue;
            }
            let b = &boxes[4 * i..4 * i + 4];
            found.push(Detection {
                class,
                score: scores[i],
                min: Vec2::new(b[1] * w as f32, b[0] * h as f32),
                max: Vec2::new(b[3] * w as f32, b[2] * h as f32),
            });
        }
        drop(outputs);
        Ok((found, self.runner.last_seconds))
    }
}
