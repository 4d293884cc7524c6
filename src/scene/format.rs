//! `scene.json`: the versioned description of a scene folder (see README "Scene format").

use std::collections::BTreeMap;

use glam::Vec3;
use serde::{Deserialize, Serialize};

use super::geometry::{GroundPlane, Intrinsics};

/// The `format` field every scene.json carries.
pub const FORMAT_NAME: &str = "streetlife-scene";
/// The version this build writes and reads.
pub const FORMAT_VERSION: u32 = 1;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ImageSize {
    pub width: u32,
    pub height: u32,
}

/// Directional sunlight or an overcast sky (diffuse light from above, no sharp shadows).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LightKind {
    Directional,
    Diffuse,
}

/// The light of the photo.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sun {
    /// Unit vector toward the sun, camera coordinates.
    pub direction: Vec3,
    /// Irradiance of the sun on a surface facing it, in units where a white surface lit by
    /// `intensity + ambient` looks white (1.0) in the photo.
    pub intensity: f32,
    /// Irradiance of the sky (ambient light), same units.
    pub ambient: f32,
    pub kind: LightKind,
    /// Shadow colour ratio k: shadowed ground over lit ground (the paper's k), in (0, 1].
    pub shadow_ratio: f32,
    /// How sure the estimate is, 0..1 (1 for ground truth).
    pub confidence: f32,
    /// The colours of the sun, the sky and the shadows (white and grey when not measured).
    #[serde(default)]
    pub colour: LightColour,
}

/// The light's colour, per channel (linear RGB). The sun's and the sky's colours are
/// normalised to a luminance of 1 (their strengths are `Sun::intensity` and `Sun::ambient`);
/// `shadow` is the paper's shadow factor per channel, shadowed over lit ground.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LightColour {
    pub sun: Vec3,
    pub ambient: Vec3,
    /// `None`: grey, every channel `Sun::shadow_ratio`.
    pub shadow: Option<Vec3>,
}

impl Default for LightColour {
    fn default() -> Self {
        Self {
            sun: Vec3::ONE,
            ambient: Vec3::ONE,
            shadow: None,
        }
    }
}

impl Sun {
    /// The shadow factor per channel.
    pub fn shadow_rgb(&self) -> Vec3 {
        self.colour.shadow.unwrap_or(Vec3::splat(self.shadow_ratio))
    }
}

/// A traffic lane: a polyline on the ground in camera coordinates, driven from first to last point.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Lane {
    pub points: Vec<Vec3>,
    /// Cruise speed, m/s.
    pub speed_limit: f32,
}

/// A marked crossing: a polygon on the ground in camera coordinates.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Crosswalk {
    pub polygon: Vec<Vec3>,
}

/// A person or vehicle cut out of the clean plate, where it stood.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RemovedObject {
    /// What it was ("person", "car", ...).
    pub class: String,
    /// Its ground contact (the middle of its box's bottom edge) on the plane, camera coordinates.
    pub foot: Vec3,
    /// Its height in the photo, metres at the foot's depth.
    pub height: f32,
}

/// The names of the scene's image files, relative to the scene folder.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct SceneFiles {
    /// The photo with people and vehicles removed (RGB PNG): the backdrop.
    pub clean_plate: String,
    /// Label ids (8-bit PNG, see `Label`).
    pub labels: String,
    /// Metric depth along the optical axis (16-bit PNG, metres = value / 256, 0 = none/far).
    pub depth: String,
    /// Ground shadows already in the photo (8-bit PNG, 255 = in shadow).
    pub shadow: String,
}

impl Default for SceneFiles {
    fn default() -> Self {
        Self {
            clean_plate: "clean_plate.png".into(),
            labels: "labels.png".into(),
            depth: "depth.png".into(),
            shadow: "shadow.png".into(),
        }
    }
}

/// Where the scene came from and which estimator produced each part.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    pub source: String,
    pub generator: String,
    #[serde(default)]
    pub estimators: BTreeMap<String, String>,
}

/// Everything in scene.json.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SceneMeta {
    pub format: String,
    pub version: u32,
    pub image: ImageSize,
    pub intrinsics: Intrinsics,
    pub ground_plane: GroundPlane,
    pub sun: Sun,
    #[serde(default)]
    pub lanes: Vec<Lane>,
    #[serde(default)]
    pub crosswalks: Vec<Crosswalk>,
    /// Origins and destinations of pedestrians: points on the walkable ground, camera coordinates.
    #[serde(default)]
    pub od_pool: Vec<Vec3>,
    /// A road, a shared street whose paving people walk on, a path or a pedestrian place (see
    /// [`super::street`]).
    #[serde(default)]
    pub street: super::street::StreetKind,
    /// The photo's own cars, buses or lorries stand on its road near the camera and none of its
    /// people do: a road, however little of it is seen (the simulation walks no road too small
    /// to drive where this is set; see [`super::street::StreetEvidence::traffic_on_road`]).
    #[serde(default)]
    pub traffic_on_road: bool,
    /// People and vehicles removed from the clean plate and where they stood (their contacts
    /// told the camera height).
    #[serde(default)]
    pub removed: Vec<RemovedObject>,
    #[serde(default)]
    pub files: SceneFiles,
    #[serde(default)]
    pub provenance: Provenance,
}
