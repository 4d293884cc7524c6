//! The limits a scene's ground is read with, which reconstruction (lanes and origins written
//! into `scene.json`) and simulation (the ground rebuilt from a scene) both use, so that
//! neither reaches into the other for them.

/// Origins and destinations farther than this are not used where nearer ones exist: people
/// there are a few pixels tall.
pub const MAX_OD_DISTANCE: f32 = 35.0;
/// Farthest origin or destination from the camera the crowd walks to, metres (where the near
/// ground has too little room or no origin at all; beyond 60 m the BEV grid is too coarse in
/// the photo to walk on).
pub const MAX_REACH: f32 = 60.0;
/// Below this drivable area (m^2) a scene is pedestrian-only, as in the paper.
pub const MIN_DRIVABLE_AREA: f32 = 40.0;
/// Cruise speed of lanes found from the drivable region, m/s (30 km/h, a city street).
pub const DEFAULT_SPEED_LIMIT: f32 = 8.3;
