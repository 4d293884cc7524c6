//! Semantic segmentation (the project's street model trained on several cities, its earlier
//! CamVid model, or SegFormer exports for Cityscapes or ADE20K): the label map the paper's
//! regions, obstacles, walls and removal masks come from.
//!
//! Pre-processing: the photo is scaled so that its height is the model's input height (a model
//! with a dynamic input gets the manifest's size, rounded to its multiple); a wider photo is cut
//! into overlapping tiles whose logits are averaged, a narrower one is padded. Post-processing:
//! logits (at 1/4 of the input, SegFormer's stride) are sampled bilinearly at every photo pixel,
//! the arg-max taken and the model's classes mapped to [`Semantic`] classes.

use std::path::Path;

use anyhow::bail;
use image::RgbImage;

use super::manifest::{LabelSet, ModelEntry};
use super::session::{Runner, nchw, static_size};

/// The classes the rest of streetlife cares about (Cityscapes' 19 train ids, in their order,
/// plus street furniture and "other" for ADE20K).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Semantic {
    Road,
    Sidewalk,
    Building,
    Wall,
    Fence,
    Pole,
    TrafficLight,
    TrafficSign,
    Vegetation,
    Terrain,
    Sky,
    Person,
    Rider,
    Car,
    Truck,
    Bus,
    Train,
    Motorcycle,
    Bicycle,
    /// Benches, bins, fountains: things standing on the ground (ADE20K only).
    Furniture,
    /// Tram and railway track (the street model's; Cityscapes labels it, without a train id).
    RailTrack,
    Other,
}

impl Semantic {
    const CITYSCAPES: [Semantic; 19] = [
        Semantic::Road,
        Semantic::Sidewalk,
        Semantic::Building,
        Semantic::Wall,
        Semantic::Fence,
        Semantic::Pole,
        Semantic::TrafficLight,
        Semantic::TrafficSign,
        Semantic::Vegetation,
        Semantic::Terrain,
        Semantic::Sky,
        Semantic::Person,
        Semantic::Rider,
        Semantic::Car,
        Semantic::Truck,
        Semantic::Bus,
        Semantic::Train,
        Semantic::Motorcycle,
        Semantic::Bicycle,
    ];

    /// A Cityscapes train id (0..18; 255 and others are `Other`).
    pub fn from_cityscapes(id: u32) -> Self {
        Self::CITYSCAPES
            .get(id as usize)
            .copied()
            .unwrap_or(Semantic::Other)
    }

    /// An ADE20K class (SceneParse150, 0-based: 0 wall, 1 building, 2 sky, 6 road, 11 sidewalk...).
    pub fn from_ade20k(id: u32) -> Self {
        use Semantic::*;
        match id {
            6 => Road,
            3 | 11 | 52 | 53 | 59 | 121 => Sidewalk,
            1 | 25 | 48 | 79 | 84 => Building,
            0 => Wall,
            32 | 38 | 95 => Fence,
            42 | 87 | 93 => Pole,
            136 => TrafficLight,
            43 => TrafficSign,
            4 | 17 | 72 => Vegetation,
            9 | 13 | 29 | 46 | 91 | 94 => Terrain,
            2 => Sky,
            12 => Person,
            20 | 102 => Car,
            83 => Truck,
            80 => Bus,
            116 => Motorcycle,
            127 => Bicycle,
            69 | 104 | 111 | 132 | 138 => Furniture,
            _ => Other,
        }
    }

    /// A CamVid class (SegNet's 11, 0-based; 11 is "unlabelled" and others are `Other`).
    /// Pavement is the sidewalk; a bicyclist is a rider (and is cut out like one).
    pub fn from_camvid(id: u32) -> Self {
        use Semantic::*;
        match id {
            0 => Sky,
            1 => Building,
            2 => Pole,
            3 => Road,
            4 => Sidewalk,
            5 => Vegetation,
            6 => TrafficSign,
            7 => Fence,
            8 => Car,
            9 => Person,
            10 => Rider,
            _ => Other,
        }
    }

    /// The project's street model (`scripts/train_segmentation.py`'s CLASSES): road, sidewalk,
    /// terrain, rail track, building (walls and fences too), pole (signs and lights too),
    /// vegetation, sky, person (riders too), vehicle (every kind: a car to the scene).
    pub fn from_streets(id: u32) -> Self {
        use Semantic::*;
        match id {
            0 => Road,
            1 => Sidewalk,
            2 => Terrain,
            3 => RailTrack,
            4 => Building,
            5 => Pole,
            6 => Vegetation,
            7 => Sky,
            8 => Person,
            9 => Car,
            _ => Other,
        }
    }

    pub fn from_class(set: LabelSet, id: u32) -> Self {
        match set {
            LabelSet::Streets => Self::from_streets(id),
            LabelSet::Cityscapes => Self::from_cityscapes(id),
            LabelSet::Ade20k => Self::from_ade20k(id),
            LabelSet::Camvid => Self::from_camvid(id),
            LabelSet::Coco => Semantic::Other,
        }
    }

    /// People and vehicles: cut out of the clean plate.
    pub fn is_removable(self) -> bool {
        use Semantic::*;
        matches!(
            self,
            Person | Rider | Car | Truck | Bus | Train | Motorcycle | Bicycle
        )
    }

    /// The scene label this class becomes (before depth refinement).
    pub fn scene_label(self) -> crate::scene::Label {
        use crate::scene::Label;
        use Semantic::*;
        match self {
            Road => Label::Drivable,
            Sidewalk => Label::Walkable,
            Building | Wall | Fence => Label::Building,
            Pole | TrafficLight | TrafficSign | Vegetation | Furniture => Label::Obstacle,
            Sky => Label::Sky,
            // People and vehicles are cut out and filled: what lies under them is found from
            // the surrounding ground (see `reconstruct::regions`).
            _ => Label::Unknown,
        }
    }
}

/// A per-pixel class map at the photo's resolution.
#[derive(Clone, Debug)]
pub struct Segmentation {
    pub width: u32,
    pub height: u32,
    pub classes: Vec<Semantic>,
    /// Inference time summed over tiles, seconds.
    pub seconds: f64,
}

impl Segmentation {
    pub fn at(&self, x: u32, y: u32) -> Semantic {
        self.classes[(y * self.width + x) as usize]
    }
}

pub struct Segmenter {
    runner: Runner,
    entry: ModelEntry,
    labels: LabelSet,
}

const HINT: &str = "expected a segmentation export (pixel_values -> logits at 1/4 of the input), see models/models.toml; --no-segmentation goes on without";

impl Segmenter {
    /// Load a segmentation model described by a manifest entry.
    pub fn load(path: &Path, entry: &ModelEntry) -> anyhow::Result<Self> {
        let runner = Runner::open(
            path,
            "segmentation model",
            &[&entry.input.name],
            &[&entry.output.name],
            HINT,
        )?;
        let Some(labels) = entry.labels else {
            bail!("{}: the manifest names no label set", entry.name);
        };
        Ok(Self {
            runner,
            entry: entry.clone(),
            labels,
        })
    }

    /// The size the model is given: its static input size, else the manifest's.
    fn input_size(&self) -> (Option<(u32, u32)>, u32) {
        let fixed = self
            .runner
            .input_shape(&self.entry.input.name)
            .and_then(|s| static_size(&s));
        let h = self.entry.input.height.unwrap_or(512);
        (fixed, h)
    }

    pub fn segment(&mut self, photo: &RgbImage) -> anyhow::Result<Segmentation> {
        let (w, h) = photo.dimensions();
        let (fixed, dyn_h) = self.input_size();
        let mult = self.entry.input.multiple.max(4);
        let round = |v: f32| (((v / mult as f32).round() as u32).max(1)) * mult;
        // The scaled photo and the tile size.
        let (tile_w, tile_h, sw, sh) = match fixed {
            Some((tw, th)) => {
                let s = th as f32 / h as f32;
                (tw, th, ((w as f32 * s).round() as u32).max(1), th)
            }
            None => {
                let s = dyn_h as f32 / h as f32;
                let sw = round(w as f32 * s).min(4 * round(dyn_h as f32));
                (sw, dyn_h, sw, dyn_h)
            }
        };
        let scaled = image::imageops::resize(photo, sw, sh, image::imageops::FilterType::Triangle);
        // Tile origins: one tile when it fits (padded), else overlapping by a quarter, the last
        // flush with the right edge; all on the logits' grid.
        let mut xs = vec![0u32];
        if sw > tile_w {
            let stride = ((tile_w * 3 / 4) / mult).max(1) * mult;
            let last = (sw - tile_w) / mult * mult;
            let mut x = stride;
            while x < last {
                xs.push(x);
                x += stride;
            }
            xs.push(last);
        }
        let norm = self.entry.input.normalisation();
        let mut canvas: Vec<f32> = Vec::new();
        let mut counts: Vec<f32> = Vec::new();
        let (mut cw, mut ch, mut classes, mut ratio) = (0usize, 0usize, 0usize, 1u32);
        let mut seconds = 0.0;
        for &x0 in &xs {
            let mut tile = RgbImage::new(tile_w, tile_h);
            // Padding with the mean colour (zero once normalised).
            let mean = norm.mean.map(|m| (m * norm.range).round() as u8);
            for p in tile.pixels_mut() {
                *p = image::Rgb(mean);
            }
            image::imageops::replace(
                &mut tile,
                &image::imageops::crop_imm(&scaled, x0, 0, tile_w.min(sw - x0), sh).to_image(),
                0,
                0,
            );
            let input = nchw(&tile, &norm)?;
            let name = self.entry.input.name.clone();
            let out_name = self.entry.output.name.clone();
            let model_path = self.runner.path.display().to_string();
            let outputs = self.runner.run(vec![(name.as_str(), input)])?;
            let (shape, logits) = outputs[out_name.as_str()].try_extract_tensor::<f32>()?;
            let [_, c, lh, lw] = shape[..] else {
                bail!(
                    "segmentation model {}: logits of shape {:?}, expected [1, classes, h, w]",
                    model_path,
                    &shape[..]
                );
            };
            let (c, lh, lw) = (c as usize, lh as usize, lw as usize);
            if canvas.is_empty() {
                ratio = (tile_w / lw as u32).max(1);
                classes = c;
                cw = (sw as usize).div_ceil(ratio as usize);
                ch = lh;
                canvas = vec![0.0; c * cw * ch];
                counts = vec![0.0; cw * ch];
            }
            let cx0 = (x0 / ratio) as usize;
            for y in 0..lh.min(ch) {
                for x in 0..lw {
                    let cx = cx0 + x;
                    if cx >= cw || (x0 + x as u32 * ratio) >= sw {
                        continue;
                    }
                    counts[y * cw + cx] += 1.0;
                    for k in 0..classes {
                        canvas[(k * ch + y) * cw + cx] += logits[(k * lh + y) * lw + x];
                    }
                }
            }
            drop(outputs);
            seconds += self.runner.last_seconds;
        }
        for k in 0..classes {
            for i in 0..cw * ch {
                if counts[i] > 0.0 {
                    canvas[k * cw * ch + i] /= counts[i];
                }
            }
        }
        // Photo pixel -> scaled pixel -> logit cell (centres), bilinear, arg-max.
        let (fx, fy) = (sw as f32 / w as f32, sh as f32 / h as f32);
        let mut out = Vec::with_capacity((w * h) as usize);
        let mut scores = vec![0f32; classes];
        for y in 0..h {
            let ly = (((y as f32 + 0.5) * fy) / ratio as f32 - 0.5).clamp(0.0, ch as f32 - 1.0);
            let (y0, ty) = (ly.floor() as usize, ly.fract());
            let y1 = (y0 + 1).min(ch - 1);
            for x in 0..w {
                let lx = (((x as f32 + 0.5) * fx) / ratio as f32 - 0.5).clamp(0.0, cw as f32 - 1.0);
                let (x0, tx) = (lx.floor() as usize, lx.fract());
                let x1 = (x0 + 1).min(cw - 1);
                for (k, s) in scores.iter_mut().enumerate() {
                    let at = |yy: usize, xx: usize| canvas[(k * ch + yy) * cw + xx];
                    let top = at(y0, x0) * (1.0 - tx) + at(y0, x1) * tx;
                    let bottom = at(y1, x0) * (1.0 - tx) + at(y1, x1) * tx;
                    *s = top * (1.0 - ty) + bottom * ty;
                }
                let best = scores
                    .iter()
                    .enumerate()
                    .fold(
                        (0, f32::NEG_INFINITY),
                        |b, (i, &v)| if v > b.1 { (i, v) } else { b },
                    )
                    .0;
                out.push(Semantic::from_class(self.labels, best as u32));
            }
        }
        Ok(Segmentation {
            width: w,
            height: h,
            classes: out,
            seconds,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cityscapes_and_ade_agree_on_street_classes() {
        assert_eq!(Semantic::from_cityscapes(0), Semantic::Road);
        assert_eq!(Semantic::from_cityscapes(13), Semantic::Car);
        assert_eq!(Semantic::from_cityscapes(255), Semantic::Other);
        assert_eq!(Semantic::from_ade20k(6), Semantic::Road);
        assert_eq!(Semantic::from_ade20k(11), Semantic::Sidewalk);
        assert_eq!(Semantic::from_ade20k(20), Semantic::Car);
        assert_eq!(Semantic::from_ade20k(12), Semantic::Person);
        assert_eq!(Semantic::from_ade20k(7), Semantic::Other, "bed");
        assert_eq!(Semantic::from_camvid(3), Semantic::Road);
        assert_eq!(Semantic::from_camvid(4), Semantic::Sidewalk);
        assert_eq!(Semantic::from_camvid(9), Semantic::Person);
        assert_eq!(Semantic::from_camvid(11), Semantic::Other, "unlabelled");
        assert_eq!(Semantic::from_streets(0), Semantic::Road);
        assert_eq!(Semantic::from_streets(1), Semantic::Sidewalk);
        assert_eq!(Semantic::from_streets(3), Semantic::RailTrack);
        assert_eq!(Semantic::from_streets(9), Semantic::Car);
        assert_eq!(Semantic::from_streets(10), Semantic::Other);
        assert!(Semantic::from_streets(8).is_removable());
        assert!(!Semantic::RailTrack.scene_label().is_walkable());
        assert!(Semantic::from_camvid(10).is_removable());
        assert!(Semantic::Rider.is_removable() && !Semantic::Pole.is_removable());
        assert_eq!(Semantic::Pole.scene_label(), crate::scene::Label::Obstacle);
    }
}
