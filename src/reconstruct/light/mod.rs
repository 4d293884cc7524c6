//! The photo's light: its shadows and their ratio k, the sky (clear or overcast, the sun's disc, the clear sky's brightness), the sun (options, EXIF place and time, the shadows of vertical things, the sky, the learned direction), the light's colour, HDR skies.

pub mod cast_shadows;
pub mod hdr;
pub mod light_colour;
pub mod shadows;
pub mod sky;
pub mod sun;
