//! The sun of an HDR panorama's sky: where its brightest disc is, how much of the level
//! ground's light it gives against the rest of the sky, and the scene light that follows.

use glam::{Vec2, Vec3};

use crate::reconstruct::hdr::{HdrImage, luminance};
use crate::reconstruct::sun::diffuse;
use crate::scene::{LightKind, Sun};

/// What an HDR panorama's sky says of the sun.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SkySun {
    /// Toward the sun, the panorama's frame.
    pub direction: Vec3,
    /// Share of the horizontal irradiance from the sun's disc (0 under an even overcast).
    pub share: f32,
    /// Irradiance on level ground from the sky alone over that from sky and sun: the shadow
    /// ratio k of level ground.
    pub shadow_ratio: f32,
}

/// How far from the brightest sky pixel the sun's disc (and the glare an HDR keeps around it)
/// is gathered, degrees.
const SUN_RADIUS_DEG: f32 = 6.0;
/// Below this share of the level ground's irradiance the sun casts no sharp shadows.
pub const MIN_SUN_SHARE: f32 = 0.25;

/// The sun of an equirectangular HDR panorama with world `up` (panorama frame): the brightest
/// sky pixel, the radiance within a few degrees of it as the sun, the rest of the upper
/// hemisphere as the sky. `None` when the sky is dark (no light above the horizon).
pub fn sun_from_sky(img: &HdrImage, up: Vec3) -> Option<SkySun> {
    let (w, h) = (img.width, img.height);
    let up = up.normalize();
    let d_omega = (std::f32::consts::TAU / w as f32) * (std::f32::consts::PI / h as f32);
    let direction = |x: u32, y: u32| super::pixel_direction(Vec2::new(x as f32, y as f32), w, h);
    let sky: Vec<(Vec3, f32, f32)> = (0..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .filter_map(|(x, y)| {
            let d = direction(x, y);
            let cos_up = d.dot(up);
            // Solid angle of an equirectangular pixel: cos(latitude) of its row.
            let lat_cos = (1.0 - d.y * d.y).max(0.0).sqrt();
            (cos_up > 0.0).then(|| {
                let l = luminance(img.data[(y * w + x) as usize]);
                (d, l, l * lat_cos * d_omega * cos_up)
            })
        })
        .collect();
    let peak = sky.iter().max_by(|a, b| a.1.total_cmp(&b.1))?;
    if peak.1 <= 0.0 {
        return None;
    }
    let cos_r = SUN_RADIUS_DEG.to_radians().cos();
    let (mut e_sun, mut e_sky, mut towards) = (0.0f32, 0.0f32, Vec3::ZERO);
    for &(d, l, e) in &sky {
        if d.dot(peak.0) >= cos_r {
            e_sun += e;
            towards += d * l;
        } else {
            e_sky += e;
        }
    }
    let total = e_sun + e_sky;
    if total <= 0.0 {
        return None;
    }
    Some(SkySun {
        direction: towards.normalize_or(peak.0),
        share: e_sun / total,
        shadow_ratio: e_sky / total,
    })
}

/// The sun of a panorama's HDR sky (see [`sun_from_sky`]), `plane` and the sky's
/// direction in the same frame: directional when the sun's disc gives enough of the level
/// ground's light, its strength from the sky's share; diffuse otherwise.
pub fn from_sky(plane: &crate::scene::GroundPlane, sky: &SkySun) -> (Sun, String) {
    let sin_el = sky.direction.dot(plane.up());
    if sky.share < MIN_SUN_SHARE || sin_el < 2f32.to_radians().sin() {
        let sun = Sun {
            colour: crate::scene::LightColour::default(),
            confidence: 0.9,
            ..diffuse(plane)
        };
        let note = format!(
            "HDR sky: the brightest spot gives {:.0}% of the level ground's light: overcast, diffuse light from above",
            100.0 * sky.share
        );
        return (sun, note);
    }
    let k = sky.shadow_ratio.clamp(0.05, 0.95);
    let intensity = 1.0;
    let sun = Sun {
        colour: crate::scene::LightColour::default(),
        direction: sky.direction,
        intensity,
        // The model's k = A / (A + I sin(el)).
        ambient: k * intensity * sin_el / (1.0 - k),
        kind: LightKind::Directional,
        shadow_ratio: k,
        confidence: 0.9,
    };
    let note = format!(
        "HDR sky: the sun {:.0} deg up, {:.0}% of the level ground's light (k = {k:.2})",
        sin_el.asin().to_degrees(),
        100.0 * sky.share
    );
    (sun, note)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A sky of even radiance `sky` with a sun disc of radiance `sun` toward `to_sun`, ground
    /// of radiance 0.05 below the horizon.
    fn sky(w: u32, sky: f32, sun: f32, to_sun: Vec3) -> HdrImage {
        let h = w / 2;
        let data = (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .map(|(x, y)| {
                let d = super::super::pixel_direction(Vec2::new(x as f32, y as f32), w, h);
                let l = if d.y >= 0.0 {
                    0.05
                } else if d.dot(to_sun) > 1.5f32.to_radians().cos() {
                    sun
                } else {
                    sky
                };
                Vec3::splat(l)
            })
            .collect();
        HdrImage {
            width: w,
            height: h,
            data,
        }
    }

    #[test]
    fn a_clear_sky_gives_its_sun_and_an_overcast_one_none() {
        // Panorama frame: up is -Y. The sun 40 degrees up, to the front-right.
        let to_sun = Vec3::new(0.5, -40f32.to_radians().tan(), 0.866).normalize();
        let clear = sun_from_sky(&sky(1024, 1.0, 20_000.0, to_sun), Vec3::NEG_Y).unwrap();
        assert!(
            clear.direction.dot(to_sun) > 0.9995,
            "{} vs {to_sun}",
            clear.direction
        );
        assert!(clear.share > 0.6, "share {}", clear.share);
        assert!((clear.shadow_ratio - (1.0 - clear.share)).abs() < 1e-4);
        // An even overcast with a slightly brighter patch where the sun is behind the clouds.
        let overcast = sun_from_sky(&sky(1024, 1.0, 3.0, to_sun), Vec3::NEG_Y).unwrap();
        assert!(overcast.share < 0.05, "share {}", overcast.share);
        assert!(overcast.share < MIN_SUN_SHARE);
        // No light above the horizon: nothing to say.
        assert!(sun_from_sky(&sky(256, 0.0, 0.0, to_sun), Vec3::NEG_Y).is_none());
    }

    #[test]
    fn an_hdr_sky_sets_the_kind_direction_and_shadow_ratio() {
        let plane = crate::scene::GroundPlane::from_pose(1.6, 0.0, 0.0);
        let to_sun = glam::Vec3::new(0.3, -0.6, 0.74).normalize();
        let clear = SkySun {
            direction: to_sun,
            share: 0.7,
            shadow_ratio: 0.3,
        };
        let (sun, note) = from_sky(&plane, &clear);
        assert_eq!(sun.kind, LightKind::Directional, "{note}");
        assert_eq!(sun.direction, to_sun);
        // The scene's light model gives back the sky's k.
        let sin_el = to_sun.dot(plane.up());
        let k = sun.ambient / (sun.ambient + sun.intensity * sin_el);
        assert!((k - 0.3).abs() < 1e-5 && (sun.shadow_ratio - 0.3).abs() < 1e-6);
        let overcast = SkySun {
            share: 0.05,
            ..clear
        };
        assert_eq!(from_sky(&plane, &overcast).0.kind, LightKind::Diffuse);
        // A sun on the horizon casts no shadow to speak of.
        let low = SkySun {
            direction: glam::Vec3::new(0.0, -0.01, 1.0).normalize(),
            ..clear
        };
        assert_eq!(from_sky(&plane, &low).0.kind, LightKind::Diffuse);
    }
}
