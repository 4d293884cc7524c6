//! The scene: what reconstruction produces and what simulation and rendering consume.
//!
//! A scene folder holds `scene.json` ([`SceneMeta`]) beside four images named in its `files`
//! field: the clean plate, the label map, the metric depth map and the photo-shadow mask.
//! [`io`] loads (validating everything) and saves (atomically) such folders. What follows from
//! these (the [`bev`] grid, the shadow [`occluder`]) is derived when a scene is used, never stored,
//! so a corrected scene.json or mask cannot leave it stale.

pub mod bev;
pub mod format;
pub mod geometry;
pub mod io;
pub mod labels;
pub mod lanes;
pub mod limits;
pub mod occluder;
pub mod od_pool;
pub mod parts;
pub mod rig;
pub mod street;

use image::{GrayImage, ImageBuffer, Luma, RgbImage};

pub use format::{
    Crosswalk, FORMAT_NAME, FORMAT_VERSION, ImageSize, Lane, LightColour, LightKind, Provenance,
    RemovedObject, SceneFiles, SceneMeta, Sun,
};
pub use geometry::{GroundFrame, GroundPlane, Intrinsics};
pub use io::SceneError;
pub use labels::Label;
pub use rig::{Rig, RigOutput, RigView};

/// Metric depth along the optical axis, metres; 0 where there is none (sky, unknown).
pub type DepthMap = ImageBuffer<Luma<f32>, Vec<f32>>;

/// A scene in memory.
#[derive(Clone, Debug)]
pub struct Scene {
    pub meta: SceneMeta,
    pub clean_plate: RgbImage,
    pub labels: GrayImage,
    pub depth: DepthMap,
    /// Ground shadows already in the photo, 255 = fully shadowed.
    pub shadow: GrayImage,
}

impl Scene {
    pub fn width(&self) -> u32 {
        self.meta.image.width
    }

    pub fn height(&self) -> u32 {
        self.meta.image.height
    }

    pub fn label_at(&self, x: u32, y: u32) -> Label {
        Label::from_id(self.labels.get_pixel(x, y)[0]).unwrap_or(Label::Unknown)
    }

    pub fn frame(&self) -> GroundFrame {
        GroundFrame::new(&self.meta.ground_plane)
    }
}
