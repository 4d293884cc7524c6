//! The camera's focal length: from options, else EXIF (35 mm equivalent, or focal length and
//! sensor width); where neither says, the photo's vanishing points ([`crate::reconstruct::focal_vp`]) or a
//! default field of view decide ([`from_photo`]).

use anyhow::bail;

use crate::scene::Intrinsics;

/// Diagonal of the 36x24 mm frame that "35 mm equivalent" focal lengths refer to.
const FULL_FRAME_DIAGONAL_MM: f32 = 43.266_615;

/// What the user said about the focal length (all optional).
#[derive(Clone, Copy, Debug, Default)]
pub struct FocalOptions {
    pub focal_mm: Option<f32>,
    pub sensor_mm: Option<f32>,
    pub fov_deg: Option<f32>,
    pub focal_px: Option<f32>,
}

/// Where the focal length came from (for the scene's provenance record).
#[derive(Clone, Debug, PartialEq)]
pub struct Focal {
    pub f_px: f32,
    pub source: String,
}

/// The field of view across the photo's longer side assumed when neither options, EXIF nor
/// vanishing points tell it, degrees (a phone's main camera is 65-70, a car's 50-90). The
/// longer side, so that a photo held upright gets the focal length of the same camera held
/// level.
pub const DEFAULT_FOV_DEG: f32 = 60.0;

/// Focal length in pixels for an upright image of `w` x `h`, options first, then EXIF; `None`
/// when neither says (see [`from_photo`]).
pub fn focal_length(
    w: u32,
    h: u32,
    opts: &FocalOptions,
    exif: Option<&exif::Exif>,
) -> anyhow::Result<Option<Focal>> {
    let diag = ((w as f32).powi(2) + (h as f32).powi(2)).sqrt();
    let focal = if let Some(f) = opts.focal_px {
        Focal {
            f_px: f,
            source: "option --focal-px".into(),
        }
    } else if let Some(fov) = opts.fov_deg {
        if !(5.0..=170.0).contains(&fov) {
            bail!("--fov-deg {fov} is not a horizontal field of view between 5 and 170 degrees");
        }
        Focal {
            f_px: Intrinsics::from_hfov(w, h, fov).fx,
            source: format!("option --fov-deg {fov}"),
        }
    } else if let Some(f_mm) = opts.focal_mm {
        match opts.sensor_mm {
            Some(s) if s > 0.0 => Focal {
                f_px: f_mm * w.max(h) as f32 / s,
                source: format!("options --focal-mm {f_mm} --sensor-mm {s}"),
            },
            Some(s) => bail!("--sensor-mm {s} must be the sensor's longer side in mm, > 0"),
            // Without a sensor size, a focal length is taken as 35 mm equivalent.
            None => Focal {
                f_px: f_mm * diag / FULL_FRAME_DIAGONAL_MM,
                source: format!("option --focal-mm {f_mm} (35 mm equivalent)"),
            },
        }
    } else if let Some(f) = exif.and_then(|e| exif_focal(e, w, h, opts.sensor_mm)) {
        f
    } else {
        return Ok(None);
    };
    let hfov = Intrinsics::centred(w, h, focal.f_px).hfov_deg(w);
    if !focal.f_px.is_finite() || !(5.0..=170.0).contains(&hfov) {
        bail!(
            "the focal length {:.1} px ({}) gives a {hfov:.1} degree field of view, which is absurd: \
             give a correct one with --fov-deg or --focal-mm",
            focal.f_px,
            focal.source
        );
    }
    Ok(Some(focal))
}

/// The focal length of a `w` x `h` photo that neither options nor EXIF gave: from two
/// orthogonal vanishing points of its `segments` (found at the same size), else
/// [`DEFAULT_FOV_DEG`] across the longer side, with a warning.
pub fn from_photo(w: u32, h: u32, segments: &[crate::reconstruct::segments::Segment]) -> Focal {
    let found = crate::reconstruct::focal_vp::focal_from_vanishing_points(
        w,
        h,
        segments,
        &crate::reconstruct::vanishing::VanishingParams::default(),
    );
    match found {
        Some(f) => Focal {
            f_px: f.f_px,
            source: format!(
                "two orthogonal vanishing points at ({:.0}, {:.0}) and ({:.0}, {:.0}) px ({:.0} px of lines): {:.0} deg field of view",
                f.points[0].x,
                f.points[0].y,
                f.points[1].x,
                f.points[1].y,
                f.support,
                Intrinsics::centred(w, h, f.f_px).hfov_deg(w)
            ),
        },
        None => {
            tracing::warn!(
                "no focal length in the EXIF and no two orthogonal vanishing points: assuming a {DEFAULT_FOV_DEG} degree field of view across the photo's longer side; give --fov-deg DEG (or --focal-mm MM) if it is wrong"
            );
            Focal {
                f_px: Intrinsics::from_hfov(w.max(h), h, DEFAULT_FOV_DEG).fx,
                source: format!(
                    "default: {DEFAULT_FOV_DEG} deg field of view across the longer side (no EXIF focal length, no two orthogonal vanishing points; --fov-deg sets it)"
                ),
            }
        }
    }
}

fn exif_focal(e: &exif::Exif, w: u32, h: u32, sensor_mm: Option<f32>) -> Option<Focal> {
    let diag = ((w as f32).powi(2) + (h as f32).powi(2)).sqrt();
    let f35 = e
        .get_field(exif::Tag::FocalLengthIn35mmFilm, exif::In::PRIMARY)
        .and_then(|f| f.value.get_uint(0))
        .filter(|&v| v > 0);
    if let Some(f35) = f35 {
        return Some(Focal {
            f_px: f35 as f32 * diag / FULL_FRAME_DIAGONAL_MM,
            source: format!("EXIF FocalLengthIn35mmFilm {f35} mm"),
        });
    }
    let f_mm = e
        .get_field(exif::Tag::FocalLength, exif::In::PRIMARY)
        .and_then(|f| match &f.value {
            exif::Value::Rational(v) if !v.is_empty() => Some(v[0].to_f64() as f32),
            _ => None,
        })?;
    let s = sensor_mm?;
    Some(Focal {
        f_px: f_mm * w.max(h) as f32 / s,
        source: format!("EXIF FocalLength {f_mm} mm with --sensor-mm {s}"),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thirty_five_mm_equivalent_uses_the_diagonal() {
        // A 3264x2448 phone photo at 35 mm equivalent: fx about 3300 px.
        let f = focal_length(
            3264,
            2448,
            &FocalOptions {
                focal_mm: Some(35.0),
                ..Default::default()
            },
            None,
        )
        .unwrap()
        .unwrap();
        assert!((f.f_px - 3300.5).abs() < 2.0, "{}", f.f_px);
    }

    #[test]
    fn fov_and_sensor_options() {
        let f = focal_length(
            1000,
            500,
            &FocalOptions {
                fov_deg: Some(90.0),
                ..Default::default()
            },
            None,
        )
        .unwrap()
        .unwrap();
        assert!((f.f_px - 500.0).abs() < 0.01);
        let f = focal_length(
            4000,
            3000,
            &FocalOptions {
                focal_mm: Some(4.0),
                sensor_mm: Some(8.0),
                ..Default::default()
            },
            None,
        )
        .unwrap()
        .unwrap();
        assert!((f.f_px - 2000.0).abs() < 0.01);
    }

    #[test]
    fn missing_and_absurd_focal_lengths_say_which_option_to_use() {
        assert_eq!(
            focal_length(1000, 500, &FocalOptions::default(), None).unwrap(),
            None
        );
        let guess = from_photo(1000, 500, &[]);
        assert!(guess.source.contains("--fov-deg"), "{}", guess.source);
        assert!((Intrinsics::centred(1000, 500, guess.f_px).hfov_deg(1000) - 60.0).abs() < 0.01);
        let e = focal_length(
            1000,
            500,
            &FocalOptions {
                focal_px: Some(1.0),
                ..Default::default()
            },
            None,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("absurd"), "{e}");
        assert!(
            focal_length(
                1000,
                500,
                &FocalOptions {
                    fov_deg: Some(200.0),
                    ..Default::default()
                },
                None
            )
            .is_err()
        );
    }
}
