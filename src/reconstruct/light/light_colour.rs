//! The light's colour, per channel, from the photo's ground (Section 3.3 matches shadow colour
//! per channel; this goes on to the sun's and the sky's colours).
//!
//! Where shadowed and lit ground lie side by side, the shadow is lit by the sky alone and the
//! lit ground by sun and sky: with the ground taken as grey, the sky's colour is the shadowed
//! ground's, the sun's is lit minus shadowed, and the shadow factor per channel is shadowed over
//! lit. Under an overcast sky the sky's colour is the ground's. Ground is only roughly grey, so a
//! colour may lean at most `MAX_TINT` from white per channel.

use glam::Vec3;

use crate::scene::LightColour;

/// Rec. 709 luminance weights (linear RGB).
pub const LUMA: Vec3 = Vec3::new(0.2126, 0.7152, 0.0722);

/// How far a measured colour may lean from white, per channel (relative to its luminance).
pub const MAX_TINT: f32 = 0.25;

/// `c` scaled to luminance 1, each channel within `MAX_TINT` of 1; `None` for black or non-finite.
pub fn normalised(c: Vec3) -> Option<Vec3> {
    let l = c.dot(LUMA);
    if !c.is_finite() || l.is_nan() || l <= 1e-5 || c.min_element() < 0.0 {
        return None;
    }
    let t = (c / l).clamp(Vec3::splat(1.0 - MAX_TINT), Vec3::splat(1.0 + MAX_TINT));
    Some(t / t.dot(LUMA))
}

/// Colours from the mean linear colours of shadowed and lit ground side by side.
pub fn from_shadows(shadowed: Vec3, lit: Vec3) -> Option<LightColour> {
    if lit.min_element() <= 1e-5 || shadowed.min_element() < 0.0 {
        return None;
    }
    let k = (shadowed / lit).clamp(Vec3::splat(0.02), Vec3::ONE);
    Some(LightColour {
        sun: normalised(lit - shadowed)?,
        ambient: normalised(shadowed)?,
        shadow: Some(k),
    })
}

/// Under an overcast sky: the sky's colour from the ground's mean colour.
pub fn overcast(ground: Vec3) -> LightColour {
    let sky = normalised(ground).unwrap_or(Vec3::ONE);
    LightColour {
        sun: sky,
        ambient: sky,
        shadow: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_warm_sun_and_a_blue_sky_are_told_apart() {
        // Grey ground (albedo 0.3) under a warm sun and a bluish sky.
        let (sun, sky) = (Vec3::new(1.1, 1.0, 0.8), Vec3::new(0.85, 1.0, 1.2));
        let (i, a) = (2.0, 0.6);
        let lit = 0.3 * (i * sun + a * sky);
        let shadowed = 0.3 * a * sky;
        let c = from_shadows(shadowed, lit).unwrap();
        let want_sun = normalised(sun).unwrap();
        let want_sky = normalised(sky).unwrap();
        assert!(
            (c.sun - want_sun).abs().max_element() < 1e-4,
            "{} {}",
            c.sun,
            want_sun
        );
        assert!((c.ambient - want_sky).abs().max_element() < 1e-4);
        // The shadow is bluer than the ground: k is largest in blue.
        let k = c.shadow.unwrap();
        assert!(k.z > k.y && k.y > k.x, "{k}");
        assert!((k - shadowed / lit).abs().max_element() < 1e-5);
    }

    #[test]
    fn tints_are_limited_and_nonsense_is_refused() {
        let n = normalised(Vec3::new(0.0, 0.0, 1.0)).unwrap();
        assert!((n.dot(LUMA) - 1.0).abs() < 1e-5);
        assert!(n.max_element() / n.min_element() <= (1.0 + MAX_TINT) / (1.0 - MAX_TINT) + 1e-4);
        assert!(normalised(Vec3::ZERO).is_none());
        assert!(normalised(Vec3::new(f32::NAN, 1.0, 1.0)).is_none());
        assert!(from_shadows(Vec3::splat(0.1), Vec3::ZERO).is_none());
        assert_eq!(overcast(Vec3::ZERO).ambient, Vec3::ONE);
        // Grey ground: white light.
        let c = from_shadows(Vec3::splat(0.1), Vec3::splat(0.3)).unwrap();
        assert!((c.sun - Vec3::ONE).abs().max_element() < 1e-5);
    }
}
