//! The camera's up from the phone's accelerometer at capture, as Mapillary's apps recorded it
//! (`MAPAccelerometerVector` in the photo's description).
//!
//! A phone held still measures gravity, so the reading is world down in the phone's own axes
//! (x to the right of the screen held upright, y to its top, z out of the screen; the back
//! camera looks along -z). This is the horizon from a sensor rather than from the photo's lines,
//! which a facade's leaning columns, a lens's distortion or a focal length a few per cent off
//! can move by tens of pixels (Berlin's vertical vanishing point puts the horizon 3 degrees
//! below where the phone says it is). The reading is used when it is 1 g within
//! [`MAX_G_ERROR`] (the phone was not swung), the photo is upright as decoded, and it is the
//! whole frame the phone took (a crop moves the image's centre off the optical axis, so the
//! horizon the reading gives would be off by as much).
//!
//! Which way the axes point in the photo: its down is whichever of the phone's +-x, +-y
//! carries the most of gravity (the photo is upright after its EXIF orientation), its right
//! follows from the camera looking along -z. Which sign the reading has: Apple's CoreMotion
//! reports where gravity pulls (a phone face up on a table reads z = -1); other makes are not
//! documented here, so the sign that agrees with the photo's vanishing point is taken, and
//! without one the reading is used only if the camera is near level either way.

use glam::Vec3;

use crate::reconstruct::mapillary;

/// How far from 1 g a reading may be and still be gravity alone.
pub const MAX_G_ERROR: f32 = 0.08;
/// The pitch's error, one sigma, degrees: a hand-held phone's reading and the camera's mounting.
pub const PITCH_SIGMA_DEG: f32 = 1.0;
/// Without a vanishing point to choose the sign, a reading is used only within this pitch.
const UNSIGNED_MAX_PITCH_DEG: f32 = 2.0;

/// Which way a make's accelerometer reading points.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Sign {
    /// Toward the ground (Apple's CoreMotion).
    Gravity,
    /// Not known.
    Unknown,
}

/// The accelerometer reading of the phone that took the photo.
#[derive(Clone, Debug, PartialEq)]
pub struct DeviceGravity {
    /// In g, the phone's axes.
    pub reading: Vec3,
    pub sign: Sign,
    pub make: String,
    /// The frame's size the EXIF records (PixelXDimension, PixelYDimension), if it does.
    pub frame: Option<(u32, u32)>,
}

impl DeviceGravity {
    pub fn from_description(d: &mapillary::Description) -> Option<Self> {
        let v = d.accelerometer?;
        let make = d.device_make.clone().unwrap_or_default();
        let sign = if make.eq_ignore_ascii_case("apple") {
            Sign::Gravity
        } else {
            Sign::Unknown
        };
        Some(Self {
            reading: Vec3::new(v.x, v.y, v.z),
            sign,
            make,
            frame: None,
        })
    }

    pub fn from_exif(e: &exif::Exif) -> Option<Self> {
        let dimension = |t: exif::Tag| e.get_field(t, exif::In::PRIMARY)?.value.get_uint(0);
        let frame =
            dimension(exif::Tag::PixelXDimension).zip(dimension(exif::Tag::PixelYDimension));
        Some(Self {
            frame,
            ..Self::from_description(&mapillary::Description::from_exif(e)?)?
        })
    }

    /// Why a `w` x `h` photo is not the frame the reading was taken with, if it is not: its
    /// shape differs from the recorded frame's (turned a quarter or not), so it was cropped.
    pub fn cropped(&self, (w, h): (u32, u32)) -> Option<String> {
        let (fw, fh) = self.frame.filter(|&(a, b)| a > 0 && b > 0)?;
        let aspect = |a: u32, b: u32| a.max(b) as f32 / a.min(b) as f32;
        ((aspect(w, h) / aspect(fw, fh) - 1.0).abs() > 0.01).then(|| {
            format!("the photo ({w}x{h}) is a crop of the {fw}x{fh} frame the EXIF records")
        })
    }

    /// World up in camera coordinates (x right, y down, z forward: unit, toward the image's
    /// top), or why the reading cannot give it. `vanishing_up` (the photo's own estimate, if
    /// any) picks the sign where the make's is not known.
    pub fn camera_up(&self, vanishing_up: Option<Vec3>) -> Result<Vec3, String> {
        let g = self.reading;
        let m = g.length();
        if !m.is_finite() || (m - 1.0).abs() > MAX_G_ERROR {
            return Err(format!(
                "the accelerometer read {m:.2} g, not gravity alone (the phone was moving)"
            ));
        }
        let down = upright_down(g / m)
            .ok_or("the phone was held flat (looking up or down), not at a street")?;
        let up = match (self.sign, vanishing_up) {
            (Sign::Gravity, _) => down.up,
            (Sign::Unknown, Some(v)) => {
                if down.up.dot(v) >= down.flipped_up().dot(v) {
                    down.up
                } else {
                    down.flipped_up()
                }
            }
            (Sign::Unknown, None) => {
                let pitch = down.up.z.abs().asin().to_degrees();
                if pitch > UNSIGNED_MAX_PITCH_DEG {
                    return Err(format!(
                        "which way a {} phone's accelerometer points is not known, and no vanishing point tells whether the camera looks {pitch:.0} degrees up or down",
                        if self.make.is_empty() {
                            "nameless"
                        } else {
                            &self.make
                        }
                    ));
                }
                down.up
            }
        };
        Ok(up)
    }
}

/// Up in camera coordinates from a unit gravity reading, taking it as pointing to the ground.
struct Upright {
    up: Vec3,
}

impl Upright {
    /// The same reading taken as pointing away from the ground: the photo's own axes are fixed
    /// by the larger in-plane component either way, so only the component along the view turns.
    fn flipped_up(&self) -> Vec3 {
        Vec3::new(self.up.x, self.up.y, -self.up.z)
    }
}

fn upright_down(g: Vec3) -> Option<Upright> {
    // Most of gravity in the screen's plane: looking no more than 60 degrees up or down.
    if g.truncate().length() < 0.5 {
        return None;
    }
    // The photo's down and right in the phone's axes; forward is -z.
    let (down, right) = if g.x.abs() >= g.y.abs() {
        let s = g.x.signum();
        (Vec3::X * s, Vec3::Y * s)
    } else {
        let s = g.y.signum();
        (Vec3::Y * s, -Vec3::X * s)
    };
    let forward = -Vec3::Z;
    let in_camera = Vec3::new(g.dot(right), g.dot(down), g.dot(forward));
    Some(Upright { up: -in_camera })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn apple(x: f32, y: f32, z: f32) -> DeviceGravity {
        DeviceGravity {
            reading: Vec3::new(x, y, z),
            sign: Sign::Gravity,
            make: "Apple".into(),
            frame: Some((3264, 2448)),
        }
    }

    #[test]
    fn a_crop_of_the_frame_is_told_from_a_resize() {
        let g = apple(1.0, 0.0, 0.0);
        assert_eq!(g.cropped((2048, 1536)), None);
        assert_eq!(
            g.cropped((1536, 2048)),
            None,
            "turned upright by the EXIF orientation"
        );
        let why = g.cropped((2048, 900)).unwrap();
        assert!(why.contains("crop of the 3264x2448"), "{why}");
        let unrecorded = DeviceGravity { frame: None, ..g };
        assert_eq!(unrecorded.cropped((2048, 900)), None);
    }

    /// Pitch (positive looks down) and roll (positive: up tilts to the image's right), as
    /// [`crate::reconstruct::vanishing::CameraUp::pitch_roll_deg`] reads them.
    fn pitch_roll(up: Vec3) -> (f32, f32) {
        ((-up.z).asin().to_degrees(), up.x.atan2(-up.y).to_degrees())
    }

    #[test]
    fn an_upright_phone_looking_level_gives_up_as_the_images_top() {
        // Portrait, home button down: gravity along -y.
        let up = apple(0.0, -1.0, 0.0).camera_up(None).unwrap();
        assert!(up.abs_diff_eq(-Vec3::Y, 1e-6), "{up}");
        // Landscape either way round: gravity along +x or -x.
        for x in [1.0, -1.0] {
            let up = apple(x, 0.0, 0.0).camera_up(None).unwrap();
            assert!(up.abs_diff_eq(-Vec3::Y, 1e-6), "{x}: {up}");
        }
    }

    #[test]
    fn the_berlin_phones_reading_is_a_camera_looking_12_degrees_up() {
        // opensfm_berlin_02.jpg: an iPhone 4S in landscape, tilted up at the cathedral.
        let up = apple(0.9766708, -0.01353197, 0.2143152)
            .camera_up(None)
            .unwrap();
        let (pitch, roll) = pitch_roll(up);
        assert!((pitch + 12.38).abs() < 0.05, "{pitch}");
        // Up tilts right by 0.8 degrees; the vertical vanishing point said 1.1.
        assert!((roll - 0.79).abs() < 0.05, "{roll}");
        assert!((up.length() - 1.0).abs() < 1e-3);
    }

    #[test]
    fn a_phone_turned_a_quarter_reads_the_same_view() {
        // Looking 10 degrees down with a 5 degree roll, held in each of the four ways: the
        // camera's up must not depend on which of the phone's edges is at the bottom.
        let (p, r) = (10f32.to_radians(), 5f32.to_radians());
        let inplane = p.cos();
        let (a, b) = (inplane * r.cos(), inplane * r.sin());
        // Looking down puts gravity along the view, i.e. along the phone's -z.
        let z = p.sin();
        let readings = [
            Vec3::new(-b, -a, -z), // portrait
            Vec3::new(b, a, -z),   // portrait, upside down
            Vec3::new(a, -b, -z),  // landscape
            Vec3::new(-a, b, -z),  // landscape, the other way round
        ];
        let ups: Vec<Vec3> = readings
            .iter()
            .map(|g| apple(g.x, g.y, g.z).camera_up(None).unwrap())
            .collect();
        for u in &ups {
            let (pitch, roll) = pitch_roll(*u);
            assert!((pitch - 10.0).abs() < 1e-3, "{pitch}");
            assert!((roll - 5.0).abs() < 1e-3, "{roll}");
            assert!(u.abs_diff_eq(ups[0], 1e-5), "{u} vs {}", ups[0]);
        }
    }

    #[test]
    fn a_moving_or_flat_phone_or_an_unknown_sign_is_refused() {
        let moving = apple(1.3, 0.0, 0.2).camera_up(None).unwrap_err();
        assert!(moving.contains("1.32 g"), "{moving}");
        let flat = apple(0.1, 0.0, -0.99).camera_up(None).unwrap_err();
        assert!(flat.contains("flat"), "{flat}");
        let unknown = DeviceGravity {
            make: "Acme".into(),
            sign: Sign::Unknown,
            ..apple(0.9766708, -0.01353197, 0.2143152)
        };
        let why = unknown.camera_up(None).unwrap_err();
        assert!(why.contains("Acme") && why.contains("12 degrees"), "{why}");
        // A vanishing point looking up picks the sign; one looking down the other.
        let up = unknown.camera_up(Some(Vec3::new(0.0, -0.95, 0.3))).unwrap();
        assert!(pitch_roll(up).0 < -12.0);
        let down = unknown
            .camera_up(Some(Vec3::new(0.0, -0.95, -0.3)))
            .unwrap();
        assert!(pitch_roll(down).0 > 12.0);
    }
}
