//! The camera and the ground: line segments and vanishing points, the focal length, world up (the photo's vertical, a phone's accelerometer), the horizon, the ground plane and the camera's height, walls as vertical planes; an upside-down photo turned upright.

pub mod camera;
pub mod far_ground;
pub mod focal_vp;
pub mod gravity;
pub mod height;
pub mod mapillary;
pub mod plane;
pub mod segments;
pub mod upright;
pub mod vanishing;
pub mod walls;
