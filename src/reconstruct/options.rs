//! What `streetlife reconstruct` can be told: the options and the model each learned step runs.

use anyhow::bail;

use super::camera::FocalOptions;
use super::sun;

/// Which model a learned step runs.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum ModelChoice {
    /// The manifest's model of that task in a models folder (see
    /// [`crate::infer::manifest::model_dirs`]) if there is one and it loads; otherwise go on
    /// with the classical estimate, saying so.
    #[default]
    Auto,
    /// This model; failing to load it is an error.
    Path(std::path::PathBuf),
    Off,
}

/// The detector's choice (a [`ModelChoice`]).
pub type DetectorChoice = ModelChoice;

impl ModelChoice {
    /// The manifest entry and model file this choice names for `task`: `None` when off, or
    /// (Auto) when no model of that task is in the models folders; a path the manifest has no
    /// entry of that task for is an error (`what`: the task's name in it).
    pub(crate) fn resolve<'m>(
        &self,
        manifest: &'m crate::infer::manifest::Manifest,
        task: crate::infer::manifest::Task,
        what: &str,
    ) -> anyhow::Result<Option<(&'m crate::infer::manifest::ModelEntry, std::path::PathBuf)>> {
        match self {
            ModelChoice::Off => Ok(None),
            ModelChoice::Path(p) => match manifest.for_path(task, p) {
                Some(e) => Ok(Some((e, p.clone()))),
                None => bail!("no {what} entry in models/models.toml"),
            },
            ModelChoice::Auto => Ok(manifest.find_task(task)),
        }
    }
}

/// Everything `streetlife reconstruct` can be told.
#[derive(Clone, Debug)]
pub struct ReconstructOptions {
    pub focal: FocalOptions,
    /// Horizon row in the original photo's pixels; default: the principal point's row (level).
    pub horizon_y: Option<f32>,
    /// Camera height above the ground, metres; `None`: from detected people and cars where a
    /// detector is available, else [`DEFAULT_CAMERA_HEIGHT`].
    pub camera_height: Option<f32>,
    pub detector: ModelChoice,
    pub segmentation: ModelChoice,
    pub depth_model: ModelChoice,
    /// The sun-direction model (SunCompass), run where the photo is sunny and nothing better
    /// says where its sun is.
    pub sun_model: ModelChoice,
    /// A metric depth map to use instead of a depth model (16-bit PNG, metres = value / 256,
    /// 0 = no data: KITTI's and the scene format's convention), at the photo's size.
    pub depth_map: Option<std::path::PathBuf>,
    pub inpainter: ModelChoice,
    /// Cut detected people and vehicles out of the clean plate (PatchMatch fill, or LaMa where
    /// its model is present; PatchMatch leaves large holes soft, so it is not the default).
    pub remove_objects: bool,
    /// Without a label map, end each column's ground at its free-space boundary (facades seen
    /// below the horizon are not ground); off: all the ground below the horizon is ground.
    pub free_space: bool,
    /// Sun azimuth, degrees clockwise from the view direction, and elevation above the horizon;
    /// `None`: from the EXIF position, time and heading, else a default.
    pub sun_azimuth_deg: Option<f32>,
    pub sun_elevation_deg: Option<f32>,
    /// Where and when the photo was taken (read from its EXIF by [`reconstruct`]).
    pub capture: Option<sun::Capture>,
    /// The camera's clock (read from its EXIF by [`reconstruct`]), for the sun's elevation
    /// where `capture` is not known.
    pub clock: Option<sun::Clock>,
    /// The camera's exposure value at ISO 100 (read from its EXIF by [`reconstruct`]): too dim
    /// for direct sun rules the sun out ([`super::exposure`]).
    pub exposure_ev100: Option<f32>,
    /// The phone's accelerometer at capture (read from its EXIF by [`reconstruct`]): the
    /// camera's pitch and roll, where the photo does not give the horizon.
    pub gravity: Option<super::gravity::DeviceGravity>,
    /// Whether [`reconstruct`] reads `gravity` from the EXIF (`--no-accelerometer` turns it off).
    pub read_gravity: bool,
    /// Which side of the road traffic keeps to, for the lanes written into the scene.
    pub traffic_side: crate::scene::lanes::TrafficSide,
    /// Longer side of the working resolution.
    pub max_side: u32,
    /// A ground plane already known (a panorama's face gets the one shared by all faces):
    /// no vanishing points, camera height or plane fit are estimated.
    pub ground_plane: Option<crate::scene::GroundPlane>,
}

impl Default for ReconstructOptions {
    fn default() -> Self {
        Self {
            focal: FocalOptions::default(),
            horizon_y: None,
            camera_height: None,
            detector: ModelChoice::Auto,
            segmentation: ModelChoice::Auto,
            depth_model: ModelChoice::Auto,
            sun_model: ModelChoice::Auto,
            depth_map: None,
            inpainter: ModelChoice::Auto,
            remove_objects: false,
            free_space: true,
            sun_azimuth_deg: None,
            sun_elevation_deg: None,
            capture: None,
            clock: None,
            exposure_ev100: None,
            gravity: None,
            read_gravity: true,
            traffic_side: crate::scene::lanes::TrafficSide::Right,
            max_side: 2048,
            ground_plane: None,
        }
    }
}
