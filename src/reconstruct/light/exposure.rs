//! The camera's exposure as evidence of the weather. An auto-exposed photo's exposure value at
//! ISO 100, EV100 = log2(N^2 / t) - log2(ISO / 100), measures the scene's light: the
//! incident-light meter's E = 2.5 * 2^EV lux puts a street in direct sun at EV100 14-15
//! (40,000-100,000 lux), an overcast one or a street in shade at 11-13, and under 12
//! (10,000 lux) no ground in direct sun. The test photos: sunny Berlin 14.0 and the Lund lanes
//! 14.0 and 14.4; the overcast Arezzo street 11.4 and its hazy piazza 11.9 (both, at 4:43 pm
//! in October, with the sun 15 degrees up).
//!
//! So a photo exposed under [`NO_DIRECT_SUN_EV100`] is not sunny, whatever darker patches its
//! ground has, unless its sun is low (under [`LOW_SUN_DEG`] by the EXIF place and time, else
//! by the camera's clock's prior for the hour, `sun::hour_prior`; or a golden sky): the last
//! light of the day is dim and still casts shadows.

/// EV100 under which no ground of the photo is in direct sun.
pub const NO_DIRECT_SUN_EV100: f32 = 12.0;
/// A sun this low (degrees) lights a street dimly: the exposure says nothing then.
pub const LOW_SUN_DEG: f32 = 10.0;

/// EV100 of an exposure: f-number `n`, time `t` seconds, sensitivity `iso`; `None` for values
/// no camera writes.
pub fn ev100(n: f64, t: f64, iso: f64) -> Option<f32> {
    let valid = (0.5..=128.0).contains(&n) && t > 0.0 && t <= 3600.0 && (1.0..=1e6).contains(&iso);
    valid.then(|| ((n * n / t).log2() - (iso / 100.0).log2()) as f32)
}

/// EV100 from the photo's EXIF (FNumber, ExposureTime, PhotographicSensitivity), where it has
/// all three.
pub fn from_exif(e: &exif::Exif) -> Option<f32> {
    use exif::{In, Tag, Value};
    let field = |t: Tag| e.get_field(t, In::PRIMARY).map(|f| &f.value);
    let rational = |t: Tag| match field(t)? {
        Value::Rational(v) => v.first().map(|r| r.to_f64()),
        _ => None,
    };
    let iso = field(Tag::PhotographicSensitivity)?.get_uint(0)?;
    ev100(
        rational(Tag::FNumber)?,
        rational(Tag::ExposureTime)?,
        iso as f64,
    )
}

/// Whether an exposure of `ev100` rules out direct sun, the sun's elevation (degrees) being
/// `elevation` where the place and time give it and `low` where the sky says it is low.
pub fn rules_out_sun(ev100: f32, elevation: Option<f32>, low: bool) -> bool {
    ev100 < NO_DIRECT_SUN_EV100 && !low && elevation.is_none_or(|e| e >= LOW_SUN_DEG)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_test_photos_exposures_give_their_ev100() {
        // Berlin's phone (f/2.4, 1/1453 s, ISO 50) in sun; the Arezzo street's Coolpix (f/3.7,
        // 1/123 s, ISO 64) under cloud.
        let berlin = ev100(2.4, 0.000_688_2, 50.0).unwrap();
        let arezzo = ev100(3.7, 0.008_137, 64.0).unwrap();
        assert!((berlin - 14.03).abs() < 0.02, "{berlin}");
        assert!((arezzo - 11.36).abs() < 0.02, "{arezzo}");
        // The sunny 16 rule: f/16 at 1/100 s, ISO 100, is EV100 14.6.
        assert!((ev100(16.0, 0.01, 100.0).unwrap() - 14.64).abs() < 0.01);
        assert_eq!(ev100(0.0, 0.01, 100.0), None);
        assert_eq!(ev100(2.8, 0.0, 100.0), None);
        assert_eq!(ev100(2.8, 0.01, 0.0), None);
    }

    #[test]
    fn a_dim_exposure_rules_out_the_sun_unless_the_sun_is_low() {
        assert!(rules_out_sun(11.4, Some(15.0), false));
        assert!(rules_out_sun(11.4, None, false));
        assert!(!rules_out_sun(14.0, Some(50.0), false));
        // At dusk, or under a golden sky, a dim exposure is the low sun's.
        assert!(!rules_out_sun(11.4, Some(6.0), false));
        assert!(!rules_out_sun(11.4, None, true));
    }
}
