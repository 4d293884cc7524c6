//! The photo's light: its shadows and their ratio k, the sky (clear, golden or overcast), the
//! sun (options, EXIF place and time, the shadows of vertical things and people, the learned
//! direction, the sky's and the camera's exposure's say on whether it is out and low), the
//! light's colour, HDR skies.

pub mod cast_shadows;
pub mod exposure;
pub mod hdr;
pub mod light_colour;
pub mod shadows;
pub mod sky;
pub mod sun;
