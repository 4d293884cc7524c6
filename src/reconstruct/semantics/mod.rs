//! What the ground is: regions from the label map (or the classical free-space estimate), the road band, crosswalks, the photo's own people as evidence, road islands, and the special cases the label map misses (gravel, track beds, steps).

pub mod crosswalks;
pub mod evidence;
pub mod free_space;
pub mod gravel;
pub mod islands;
pub mod rails;
pub mod regions;
pub mod road;
pub mod steps;
