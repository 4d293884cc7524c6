//! The sun from where and when the photo was taken: EXIF GPS position, capture time and compass
//! heading (or a Mapillary description carrying them) through a solar position algorithm (the
//! `sun` crate, a port of suncalc), turned into the view's frame; and the scene's light from
//! that, the options or a default ([`estimate`]). Where the EXIF has the camera's clock but
//! not the place, the hour still says how high the sun stands ([`hour_prior`]).

use glam::Vec3;

use crate::scene::{LightKind, Sun};

/// Where, when and which way the photo was taken.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Capture {
    pub latitude: f64,
    pub longitude: f64,
    /// Unix time, milliseconds (UTC).
    pub unix_ms: i64,
    /// Compass heading of the view, degrees clockwise from true north (EXIF often has the
    /// place and time without it: then the sun's elevation is known, its azimuth is not).
    pub heading_deg: Option<f64>,
}

/// The camera's clock at capture (EXIF DateTimeOriginal), where the place is not known: local
/// time, in no stated time zone.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Clock {
    pub date: (i64, u32, u32),
    pub time: (u32, u32, f64),
}

/// The latitude [`hour_prior`] assumes: the middle of where most street photos are taken
/// (Europe, North America, East Asia lie between 30 and 60 degrees north).
pub const PRIOR_LATITUDE: f64 = 45.0;

/// The sun's elevation (degrees) at `clock`'s hour and date where the place is unknown: at
/// [`PRIOR_LATITUDE`] north, the clock read as local solar time, less the hour a clock runs
/// ahead of the sun from April to October (daylight saving in Europe and North America). At
/// 45 degrees north the elevation changes by 10-12 degrees an hour in the morning and
/// evening, and by the latitude's difference at noon: a prior, not a measure, but the hour
/// alone tells a low morning sun from a high noon one.
pub fn hour_prior(clock: &Clock) -> f32 {
    let saving = if (4..=10).contains(&clock.date.1) {
        3600
    } else {
        0
    };
    let ms = unix_ms(clock.date, clock.time, saving);
    sun::pos(ms, PRIOR_LATITUDE, 0.0).altitude.to_degrees() as f32
}

/// The sun's compass bearing (degrees clockwise from true north) and elevation above the
/// horizon (degrees) at the capture's place and time.
pub fn solar_position(c: &Capture) -> (f64, f32) {
    let p = sun::pos(c.unix_ms, c.latitude, c.longitude);
    // The `sun` crate's azimuth is a bearing already (suncalc's, from south, turned).
    let bearing = p.azimuth.to_degrees().rem_euclid(360.0);
    (bearing, p.altitude.to_degrees() as f32)
}

/// The sun seen from the camera: azimuth clockwise from the view direction, elevation above the
/// horizon, degrees; `None` without the view's heading.
pub fn sun_in_view(c: &Capture) -> Option<(f32, f32)> {
    let (bearing, elevation) = solar_position(c);
    let relative = (bearing - c.heading_deg?).rem_euclid(360.0);
    Some((relative as f32, elevation))
}

/// Days since 1970-01-01 of a civil date (proleptic Gregorian).
pub fn days_from_civil(y: i64, m: u32, d: u32) -> i64 {
    let y = if m <= 2 { y - 1 } else { y };
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let mp = (m as i64 + 9) % 12;
    let doy = (153 * mp + 2) / 5 + d as i64 - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    era * 146_097 + doe - 719_468
}

/// Unix milliseconds of a date and time, `offset_s` ahead of UTC.
pub fn unix_ms(date: (i64, u32, u32), time: (u32, u32, f64), offset_s: i64) -> i64 {
    let secs = days_from_civil(date.0, date.1, date.2) * 86_400
        + time.0 as i64 * 3600
        + time.1 as i64 * 60
        - offset_s;
    secs * 1000 + (time.2 * 1000.0).round() as i64
}

/// "YYYY:MM:DD" (EXIF's date form; any of `:-_` as separators).
fn parse_date(s: &str) -> Option<(i64, u32, u32)> {
    let mut it = s.trim().split([':', '-', '_']);
    Some((
        it.next()?.parse().ok()?,
        it.next()?.parse().ok()?,
        it.next()?.parse().ok()?,
    ))
}

fn rationals(f: &exif::Field) -> Option<Vec<f64>> {
    match &f.value {
        exif::Value::Rational(v) => Some(v.iter().map(|r| r.to_f64()).collect()),
        _ => None,
    }
}

fn ascii(f: &exif::Field) -> Option<String> {
    match &f.value {
        exif::Value::Ascii(v) => v.first().map(|s| String::from_utf8_lossy(s).into_owned()),
        _ => None,
    }
}

/// The camera's clock from EXIF DateTimeOriginal ("YYYY:MM:DD HH:MM:SS"); `None` for a clock
/// never set ("0000:00:00 00:00:00", as many cameras write) or not a time.
pub fn clock_from_exif(e: &exif::Exif) -> Option<Clock> {
    let s = ascii(e.get_field(exif::Tag::DateTimeOriginal, exif::In::PRIMARY)?)?;
    let (d, t) = s.trim().split_once(' ')?;
    let mut hms = t.split(':').map(|x| x.parse::<f64>().ok());
    let time = (hms.next()?? as u32, hms.next()?? as u32, hms.next()??);
    let date = parse_date(d)?;
    let valid = date.0 >= 1900
        && (1..=12).contains(&date.1)
        && (1..=31).contains(&date.2)
        && time.0 < 24
        && time.1 < 60;
    valid.then_some(Clock { date, time })
}

/// The capture from EXIF: GPS position (GPSLatitude/Longitude), time (GPSDateStamp +
/// GPSTimeStamp in UTC, else DateTimeOriginal with OffsetTimeOriginal or, without it, the
/// longitude's solar zone), heading
/// (GPSImgDirection); missing parts from a Mapillary JSON ImageDescription. `None` unless the
/// position and time are known (the heading may be missing).
pub fn capture_from_exif(e: &exif::Exif) -> Option<Capture> {
    use exif::{In, Tag};
    let field = |t: Tag| e.get_field(t, In::PRIMARY);
    let dms = |t: Tag, r: Tag, neg: &str| -> Option<f64> {
        let v = rationals(field(t)?)?;
        let deg = v.first()? + v.get(1).unwrap_or(&0.0) / 60.0 + v.get(2).unwrap_or(&0.0) / 3600.0;
        let sign = field(r).and_then(ascii).is_some_and(|s| s.trim() == neg);
        Some(if sign { -deg } else { deg })
    };
    let mapillary = crate::reconstruct::mapillary::Description::from_exif(e);
    let latitude = dms(Tag::GPSLatitude, Tag::GPSLatitudeRef, "S")
        .or_else(|| mapillary.as_ref()?.latitude.as_ref()?.parse().ok())?;
    let longitude = dms(Tag::GPSLongitude, Tag::GPSLongitudeRef, "W")
        .or_else(|| mapillary.as_ref()?.longitude.as_ref()?.parse().ok())?;
    let gps_time = || -> Option<i64> {
        let date = parse_date(&ascii(field(Tag::GPSDateStamp)?)?)?;
        let t = rationals(field(Tag::GPSTimeStamp)?)?;
        Some(unix_ms(
            date,
            (*t.first()? as u32, *t.get(1)? as u32, *t.get(2)?),
            0,
        ))
    };
    let exif_time = || -> Option<i64> {
        let clock = clock_from_exif(e)?;
        // "+02:00"; without it the clock is taken to keep its longitude's solar zone (15
        // degrees an hour; said nowhere: a guess, nearer than UTC).
        let offset = field(Tag::OffsetTimeOriginal)
            .and_then(ascii)
            .and_then(|o| {
                let sign = if o.starts_with('-') { -1 } else { 1 };
                let (h, m) = o.trim_start_matches(['+', '-']).split_once(':')?;
                Some(sign * (h.parse::<i64>().ok()? * 3600 + m.parse::<i64>().ok()? * 60))
            })
            .unwrap_or((longitude / 15.0).round() as i64 * 3600);
        Some(unix_ms(clock.date, clock.time, offset))
    };
    let mapillary_time = || -> Option<i64> {
        let m = mapillary.as_ref()?;
        // "2014_05_26_12_56_11_489", local time; "... offset 7200 ..." seconds ahead of UTC.
        let parts: Vec<&str> = m.capture_time.as_ref()?.split('_').collect();
        let n = |i: usize| parts.get(i).and_then(|s| s.parse::<u32>().ok());
        let offset = m.utc_offset_s().unwrap_or(0);
        Some(unix_ms(
            (n(0)? as i64, n(1)?, n(2)?),
            (
                n(3)?,
                n(4)?,
                n(5)? as f64 + n(6).unwrap_or(0) as f64 / 1000.0,
            ),
            offset,
        ))
    };
    let unix_ms = gps_time().or_else(exif_time).or_else(mapillary_time)?;
    let heading_deg = field(Tag::GPSImgDirection)
        .and_then(rationals)
        .and_then(|v| v.first().copied())
        .or_else(|| Some(mapillary.as_ref()?.heading.as_ref()?.true_heading));
    Some(Capture {
        latitude,
        longitude,
        unix_ms,
        heading_deg,
    })
}

/// The least agreement of the learned sun's crops for its direction to be used.
pub const MIN_AGREEMENT: f32 = 0.5;

/// What the photo says about its sun, besides the options.
#[derive(Clone, Copy, Debug, Default)]
pub struct SunEvidence<'a> {
    /// Where and when it was taken (with or without the view's heading).
    pub capture: Option<&'a Capture>,
    /// The camera's clock, where the place is not known ([`hour_prior`]).
    pub clock: Option<&'a Clock>,
    /// The shadows of vertical things.
    pub cast: Option<&'a crate::reconstruct::cast_shadows::CastShadowSun>,
    /// The learned direction (SunCompass), run only where the photo is sunny.
    pub learned: Option<&'a crate::infer::sun_direction::LearnedSun>,
    /// Whether the photo is sunny: hard shadows beside lit ground of the same kind, or a clear
    /// sky.
    pub sunny: bool,
    /// What its sky's colour says: clear or golden, the sun is out even where no ground shadow
    /// shows; golden, it is low, so a prior elevation is [`LOW_SUN`]'s.
    pub sky: crate::reconstruct::sky::Clearness,
    /// The camera's EV100 where it rules out direct sun ([`crate::reconstruct::exposure`]).
    pub dim: Option<f32>,
}

/// The photo's light, by confidence: the options (1.0), else the EXIF capture through a solar
/// position algorithm (0.8), else the shadows of vertical things (0.5), else, where the photo
/// is sunny, the learned direction (0.3; its elevation from the EXIF place and time where
/// known, else a prior). Without any of them, and for an overcast photo (no ground shadows at
/// all), a diffuse light from above. A model's guess never overrides a measured sun.
pub fn estimate(
    plane: &crate::scene::GroundPlane,
    (azimuth, elevation): (Option<f32>, Option<f32>),
    evidence: SunEvidence,
    found: &crate::reconstruct::shadows::PhotoShadows,
) -> (Sun, String) {
    use crate::reconstruct::sky::Clearness;
    let low_sun = evidence.sky == Clearness::Golden;
    let sun_out = matches!(evidence.sky, Clearness::Clear | Clearness::Golden);
    let in_view = evidence.capture.and_then(|c| Some((c, sun_in_view(c)?)));
    // The elevation the place and time give, heading or not.
    let timed = evidence.capture.map(|c| solar_position(c).1);
    let timed_note = |e: f32| format!("{e:.0} deg from the EXIF place and time");
    let learned = evidence
        .learned
        .filter(|l| evidence.sunny && l.agreement >= MIN_AGREEMENT);
    let (az, el, mut note, confidence) = match (azimuth, elevation, in_view) {
        (Some(a), Some(e), _) => (
            a,
            e,
            "options --sun-azimuth/--sun-elevation".to_string(),
            1.0,
        ),
        (a, e, Some((c, (sa, se)))) => (
            a.unwrap_or(sa),
            e.unwrap_or(se),
            format!(
                "solar position at {:.4}, {:.4} at unix time {} s, heading {:.0} deg (EXIF): the sun at bearing {:.0} deg from north, {sa:.0} deg clockwise from the view, elevation {se:.0} deg",
                c.latitude,
                c.longitude,
                c.unix_ms / 1000,
                c.heading_deg.unwrap_or_default(),
                (sa as f64 + c.heading_deg.unwrap_or_default()).rem_euclid(360.0)
            ),
            0.8,
        ),
        (a, e, None) => match (evidence.cast, learned) {
            (Some(c), _) => {
                let (el, el_note) = match (e, c.elevation_deg, timed) {
                    (Some(e), _, _) => (e, format!("{e:.0} deg (--sun-elevation)")),
                    (None, Some(e), _) => (e, format!("{e:.0} deg from their lengths")),
                    (None, None, Some(t)) => (t, timed_note(t)),
                    (None, None, None) => {
                        prior_elevation(low_sun, evidence.clock, "default: no shadow's end in view")
                    }
                };
                (
                    a.unwrap_or(c.azimuth_deg),
                    el,
                    format!(
                        "classical: the shadows of {} vertical things (poles, trunks; {} of the photo's people): azimuth {:.0} deg, elevation {el_note}",
                        c.feet, c.people, c.azimuth_deg
                    ),
                    0.5,
                )
            }
            (None, Some(l)) => {
                let (el, el_note) = match (e, timed) {
                    (Some(e), _) => (e, format!("{e:.0} deg (--sun-elevation)")),
                    (None, Some(t)) => (t, timed_note(t)),
                    (None, None) => {
                        prior_elevation(low_sun, evidence.clock, "a prior: no EXIF place and time")
                    }
                };
                (
                    a.unwrap_or(l.azimuth_deg),
                    el,
                    format!(
                        "learned (SunCompass, a sunny photo): azimuth {:.0} deg clockwise from the view ({} crops, agreement {:.2}), elevation {el_note}",
                        l.azimuth_deg, l.crops, l.agreement
                    ),
                    0.3,
                )
            }
            (None, None) => (
                a.unwrap_or(DEFAULT_SUN.0),
                e.or(timed).unwrap_or(DEFAULT_SUN.1),
                format!(
                    "default (no --sun-azimuth/--sun-elevation, no EXIF position, time and heading, no clear cast shadow{})",
                    match (evidence.sunny, evidence.learned) {
                        (false, _) if evidence.dim.is_some() => ", not sunny",
                        (false, _) =>
                            ", not sunny: no hard shadows beside lit ground, no clear sky",
                        (true, Some(_)) => ", the learned sun's crops disagree",
                        (true, None) => ", the sun-direction model did not run (see sun_model)",
                    }
                ),
                0.0,
            ),
        },
    };
    if el <= 0.0 {
        note.push_str("; the sun is below the horizon: diffuse light");
    }
    let mut sun = from_angles(plane, az, el.max(1.0));
    sun.confidence = confidence;
    let no_shadows = found.coverage < 0.005 && found.ratio.is_none() && !sun_out;
    let overcast = (no_shadows || evidence.dim.is_some()) && confidence < 1.0;
    // A guessed direction would cast hard shadows that can cross the photo's own: without a
    // source for the sun, the light is soft, from above.
    let guessed = confidence == 0.0;
    if overcast || guessed || el <= 0.0 {
        sun = Sun {
            colour: crate::scene::LightColour::default(),
            confidence,
            ..diffuse(plane)
        };
        if let (true, Some(ev)) = (overcast, evidence.dim) {
            note.push_str(&format!(
                "; the camera's exposure, EV100 {ev:.1}, is too dim for direct sun: overcast or in shade, diffuse light from above"
            ));
        } else if overcast {
            note.push_str("; no ground shadows in the photo: overcast, diffuse light from above");
        } else if guessed {
            note.push_str(
                "; with no source for its direction, diffuse light from above (no hard shadows that could contradict the photo's; --sun-azimuth/--sun-elevation set it)",
            );
        }
    }
    (sun, note)
}

/// A sun's elevation where nothing measures it, and its words: a golden sky's low sun (the
/// photo's own evidence), else the camera's clock's [`hour_prior`] (at least [`LOW_SUN`]: the
/// photo is sunny, so the sun is up), else the default. A clock that puts a sunny photo's sun
/// below the horizon is wrong (or its zone is far from the prior's): the default then.
fn prior_elevation(low_sun: bool, clock: Option<&Clock>, why: &str) -> (f32, String) {
    if low_sun {
        return (
            LOW_SUN,
            format!("{LOW_SUN} deg ({why}; a golden sky: a low sun)"),
        );
    }
    let default = (DEFAULT_SUN.1, format!("{} deg ({why})", DEFAULT_SUN.1));
    let Some(c) = clock else {
        return default;
    };
    let prior = hour_prior(c);
    let at = format!(
        "{:02}:{:02} on {}-{:02}-{:02} by the camera's clock",
        c.time.0, c.time.1, c.date.0, c.date.1, c.date.2
    );
    if prior <= 0.0 {
        let (e, note) = default;
        return (
            e,
            format!("{note}; at {at} the sun would be down: the clock is not believed"),
        );
    }
    let e = prior.max(LOW_SUN);
    (
        e,
        format!(
            "{e:.0} deg (a prior for the hour, no EXIF place: {at}, at {PRIOR_LATITUDE} deg north)"
        ),
    )
}

/// Light from the whole sky: from above, soft, and no cast shadow of its own.
pub fn diffuse(plane: &crate::scene::GroundPlane) -> Sun {
    Sun {
        colour: crate::scene::LightColour::default(),
        kind: LightKind::Diffuse,
        direction: plane.up(),
        intensity: 0.35,
        ambient: 0.65,
        shadow_ratio: 0.65,
        confidence: 0.0,
    }
}

/// The sun when nothing tells it: azimuth and elevation, degrees.
const DEFAULT_SUN: (f32, f32) = (135.0, 45.0);
/// The elevation a golden sky's sun is given when nothing measures it, degrees (a sky reddens
/// when the sun is within about 15 degrees of the horizon).
pub const LOW_SUN: f32 = 8.0;

/// Azimuth (clockwise from the view direction) and elevation, degrees, of a sun in a scene
/// with this ground plane: what [`from_angles`] was given.
pub fn angles(sun: &Sun, plane: &crate::scene::GroundPlane) -> (f32, f32) {
    let frame = crate::scene::GroundFrame::new(plane);
    let d = frame.dir_to_world(sun.direction).normalize();
    (d.x.atan2(-d.z).to_degrees(), d.y.asin().to_degrees())
}

/// A sun from azimuth (clockwise from the view direction, seen from above) and elevation.
pub fn from_angles(plane: &crate::scene::GroundPlane, azimuth_deg: f32, elevation_deg: f32) -> Sun {
    let frame = crate::scene::GroundFrame::new(plane);
    let (az, el) = (azimuth_deg.to_radians(), elevation_deg.to_radians());
    // Ground frame: forward is -Z, right is +X, up is +Y.
    let world = Vec3::new(az.sin() * el.cos(), el.sin(), -az.cos() * el.cos());
    let direction = frame.rotation.transpose() * world;
    let (intensity, ambient) = (1.0, 0.45);
    Sun {
        colour: crate::scene::LightColour::default(),
        direction,
        intensity,
        ambient,
        kind: LightKind::Directional,
        shadow_ratio: ambient / (ambient + intensity * el.sin().max(0.05)),
        confidence: 0.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn civil_days_by_hand() {
        assert_eq!(days_from_civil(1970, 1, 1), 0);
        assert_eq!(days_from_civil(2000, 3, 1), 11_017);
        assert_eq!(
            unix_ms((2014, 5, 26), (12, 56, 11.489), 7200),
            1_401_101_771_489
        );
    }

    #[test]
    fn the_noon_sun_is_south_and_high_in_summer() {
        // Berlin, 21 June 2020, 11:08 UTC (solar noon): south, 60.9 degrees up.
        let c = Capture {
            latitude: 52.52,
            longitude: 13.40,
            unix_ms: unix_ms((2020, 6, 21), (11, 8, 0.0), 0),
            heading_deg: Some(180.0),
        };
        let (az, el) = sun_in_view(&c).unwrap();
        assert!(az.min(360.0 - az) < 3.0, "straight ahead: {az}");
        assert!((el - 60.9).abs() < 0.5, "{el}");
        // Facing east at 05:00 UTC (07:00 local) the summer sun is a little north of east, low:
        // just left of ahead.
        let morning = Capture {
            unix_ms: unix_ms((2020, 6, 21), (5, 0, 0.0), 0),
            heading_deg: Some(90.0),
            ..c
        };
        let (az, el) = sun_in_view(&morning).unwrap();
        assert!(
            (320.0..360.0).contains(&az) && (10.0..30.0).contains(&el),
            "{az} {el}"
        );
    }

    /// EXIF as a camera writes it: these ASCII and rational fields in the primary IFD.
    fn exif_with(ascii: &[(exif::Tag, &str)], rational: &[(exif::Tag, &[f64])]) -> exif::Exif {
        use exif::{Field, In, Rational, Value};
        let mut fields: Vec<Field> = ascii
            .iter()
            .map(|&(tag, s)| Field {
                tag,
                ifd_num: In::PRIMARY,
                value: Value::Ascii(vec![s.as_bytes().to_vec()]),
            })
            .collect();
        fields.extend(rational.iter().map(|&(tag, v)| {
            Field {
                tag,
                ifd_num: In::PRIMARY,
                value: Value::Rational(
                    v.iter()
                        .map(|&x| Rational::from(((x * 1000.0).round() as u32, 1000)))
                        .collect(),
                ),
            }
        }));
        let mut w = exif::experimental::Writer::new();
        for f in &fields {
            w.push_field(f);
        }
        let mut buf = std::io::Cursor::new(Vec::new());
        w.write(&mut buf, true).unwrap();
        exif::Reader::new().read_raw(buf.into_inner()).unwrap()
    }

    #[test]
    fn the_cameras_clock_alone_gives_a_prior_for_the_hour() {
        use exif::Tag;
        let e = exif_with(&[(Tag::DateTimeOriginal, "2021:06:21 08:00:00")], &[]);
        // No place: no capture, but the clock.
        assert_eq!(capture_from_exif(&e), None);
        let clock = clock_from_exif(&e).unwrap();
        assert_eq!(clock.date, (2021, 6, 21));
        // 08:00 summer time is 07:00 by the sun: at 45 degrees north on midsummer's day the
        // sun is 26 degrees up; at 13:00 (solar noon) 68.4; at noon in midwinter 21.6; at
        // 23:00 it is down.
        let at = |date, h| {
            hour_prior(&Clock {
                date,
                time: (h, 0, 0.0),
            })
        };
        assert!(
            (hour_prior(&clock) - 26.5).abs() < 1.0,
            "{}",
            hour_prior(&clock)
        );
        assert!((at((2021, 6, 21), 13) - 68.4).abs() < 1.0);
        assert!((at((2021, 12, 21), 12) - 21.6).abs() < 1.0);
        assert!(at((2021, 6, 21), 23) < 0.0);
        // A clock that is not a time, or was never set, says nothing.
        for bad in [
            "2021:06:21 27:00:00",
            "0000:00:00 00:00:00",
            "    :  :     :  :  ",
        ] {
            let e = exif_with(&[(Tag::DateTimeOriginal, bad)], &[]);
            assert_eq!(clock_from_exif(&e), None, "{bad}");
        }
    }

    #[test]
    fn a_clock_with_no_zone_keeps_its_longitudes_solar_zone() {
        use exif::Tag;
        // Arezzo (11.9 E) at 16:43 by the camera, no offset and no GPS time: taken as one hour
        // ahead of UTC (its longitude's zone), not as UTC.
        let e = exif_with(
            &[
                (Tag::DateTimeOriginal, "2008:10:22 16:43:00"),
                (Tag::GPSLatitudeRef, "N"),
                (Tag::GPSLongitudeRef, "E"),
            ],
            &[
                (Tag::GPSLatitude, &[43.0, 28.0, 6.1]),
                (Tag::GPSLongitude, &[11.0, 52.0, 53.9]),
            ],
        );
        let c = capture_from_exif(&e).unwrap();
        assert!((c.longitude - 11.88).abs() < 0.01);
        assert_eq!(c.unix_ms, unix_ms((2008, 10, 22), (16, 43, 0.0), 3600));
    }

    #[test]
    fn a_sunny_photos_learned_sun_takes_its_elevation_from_the_hour() {
        let plane = crate::scene::GroundPlane::from_pose(1.6, 0.0, 0.0);
        let learned = learned_on_the_right();
        let morning = Clock {
            date: (2021, 6, 21),
            time: (8, 0, 0.0),
        };
        let night = Clock {
            time: (23, 0, 0.0),
            ..morning
        };
        let evidence = SunEvidence {
            learned: Some(&learned),
            sunny: true,
            clock: Some(&morning),
            ..Default::default()
        };
        let (sun, note) = estimate(&plane, (None, None), evidence, &shadows(Some(0.5)));
        assert!((angles(&sun, &plane).1 - 26.5).abs() < 1.0, "{note}");
        assert!(note.contains("a prior for the hour"), "{note}");
        // A golden sky is the photo's own word: low.
        let golden = SunEvidence {
            sky: crate::reconstruct::sky::Clearness::Golden,
            ..evidence
        };
        let (sun, note) = estimate(&plane, (None, None), golden, &shadows(Some(0.5)));
        assert!((angles(&sun, &plane).1 - LOW_SUN).abs() < 0.5, "{note}");
        // A clock that puts a sunny photo's sun below the horizon is not believed.
        let wrong = SunEvidence {
            clock: Some(&night),
            ..evidence
        };
        let (sun, note) = estimate(&plane, (None, None), wrong, &shadows(Some(0.5)));
        assert_eq!(sun.kind, LightKind::Directional, "{note}");
        assert!(
            (angles(&sun, &plane).1 - DEFAULT_SUN.1).abs() < 0.5,
            "{note}"
        );
        assert!(note.contains("would be down"), "{note}");
    }

    /// The model's sun 100 degrees clockwise from the view, its crops agreeing.
    fn learned_on_the_right() -> crate::infer::sun_direction::LearnedSun {
        crate::infer::sun_direction::LearnedSun {
            azimuth_deg: 100.0,
            agreement: 0.9,
            crops: 20,
        }
    }

    fn shadows(ratio: Option<f32>) -> crate::reconstruct::shadows::PhotoShadows {
        crate::reconstruct::shadows::PhotoShadows {
            mask: image::GrayImage::new(4, 4),
            ratio,
            coverage: 0.1,
            shadowed_and_lit: None,
            ground: Vec3::splat(0.2),
        }
    }

    #[test]
    fn a_learned_sun_lights_a_sunny_photo_and_never_overrides_a_measured_one() {
        let plane = crate::scene::GroundPlane::from_pose(1.6, 0.0, 0.0);
        let learned = learned_on_the_right();
        let sunny = SunEvidence {
            learned: Some(&learned),
            sunny: true,
            ..Default::default()
        };
        let (sun, note) = estimate(&plane, (None, None), sunny, &shadows(Some(0.5)));
        assert_eq!(sun.kind, LightKind::Directional, "{note}");
        assert!((angles(&sun, &plane).0 - 100.0).abs() < 0.5, "{note}");
        assert!(note.contains("learned"), "{note}");
        // The place and time give its elevation (no heading: the azimuth stays the model's).
        let capture = Capture {
            latitude: 52.52,
            longitude: 13.40,
            unix_ms: unix_ms((2020, 6, 21), (11, 8, 0.0), 0),
            heading_deg: None,
        };
        let timed = SunEvidence {
            capture: Some(&capture),
            ..sunny
        };
        let (sun, note) = estimate(&plane, (None, None), timed, &shadows(Some(0.5)));
        let (az, el) = angles(&sun, &plane);
        assert!(
            (az - 100.0).abs() < 0.5 && (el - 60.9).abs() < 0.6,
            "{az} {el}: {note}"
        );
        // A golden sky's sun is low where nothing measures its elevation; the place and time
        // still give it where they are known.
        let golden = SunEvidence {
            sky: crate::reconstruct::sky::Clearness::Golden,
            ..sunny
        };
        let (sun, note) = estimate(&plane, (None, None), golden, &shadows(Some(0.5)));
        assert!((angles(&sun, &plane).1 - LOW_SUN).abs() < 0.5, "{note}");
        let golden_timed = SunEvidence {
            sky: crate::reconstruct::sky::Clearness::Golden,
            ..timed
        };
        let (sun, note) = estimate(&plane, (None, None), golden_timed, &shadows(Some(0.5)));
        assert!((angles(&sun, &plane).1 - 60.9).abs() < 0.6, "{note}");
        // Not sunny: soft light, whatever the model says.
        let dull = SunEvidence {
            sunny: false,
            ..sunny
        };
        let (sun, note) = estimate(&plane, (None, None), dull, &shadows(Some(0.9)));
        assert_eq!(sun.kind, LightKind::Diffuse, "{note}");
        // Crops that disagree are no evidence.
        let unsure = crate::infer::sun_direction::LearnedSun {
            agreement: 0.2,
            ..learned
        };
        let (sun, _) = estimate(
            &plane,
            (None, None),
            SunEvidence {
                learned: Some(&unsure),
                ..sunny
            },
            &shadows(Some(0.5)),
        );
        assert_eq!(sun.kind, LightKind::Diffuse);
        // The EXIF heading's sun wins over the model's.
        let headed = Capture {
            heading_deg: Some(180.0),
            ..capture
        };
        let (sun, note) = estimate(
            &plane,
            (None, None),
            SunEvidence {
                capture: Some(&headed),
                ..sunny
            },
            &shadows(Some(0.5)),
        );
        let az = angles(&sun, &plane).0.rem_euclid(360.0);
        assert!(az.min(360.0 - az) < 3.0, "{az}: {note}");
        assert!(note.contains("EXIF"), "{note}");
        // An exposure too dim for direct sun makes even the EXIF's sun soft, the options' not.
        let dim = SunEvidence {
            capture: Some(&headed),
            dim: Some(11.4),
            ..sunny
        };
        let (sun, note) = estimate(&plane, (None, None), dim, &shadows(Some(0.5)));
        assert_eq!(sun.kind, LightKind::Diffuse, "{note}");
        assert!(note.contains("EV100 11.4"), "{note}");
        let (sun, note) = estimate(&plane, (Some(30.0), Some(40.0)), dim, &shadows(Some(0.5)));
        assert_eq!(sun.kind, LightKind::Directional, "{note}");
    }

    #[test]
    fn a_clear_sky_keeps_the_sun_out_where_the_ground_shows_no_shadow() {
        use crate::infer::sun_direction::LearnedSun;
        let plane = crate::scene::GroundPlane::from_pose(1.6, 0.0, 0.0);
        let learned = LearnedSun {
            azimuth_deg: 250.0,
            agreement: 0.9,
            crops: 12,
        };
        // A park's grass: no ground shadow at all.
        let none = crate::reconstruct::shadows::PhotoShadows {
            coverage: 0.0,
            ..shadows(None)
        };
        let evidence = SunEvidence {
            learned: Some(&learned),
            sunny: true,
            ..Default::default()
        };
        let (sun, note) = estimate(&plane, (None, None), evidence, &none);
        assert_eq!(
            sun.kind,
            LightKind::Diffuse,
            "no shadows, no clear sky: {note}"
        );
        let clear = SunEvidence {
            sky: crate::reconstruct::sky::Clearness::Clear,
            ..evidence
        };
        let (sun, note) = estimate(&plane, (None, None), clear, &none);
        assert_eq!(sun.kind, LightKind::Directional, "{note}");
        assert!(
            (angles(&sun, &plane).0.rem_euclid(360.0) - 250.0).abs() < 0.5,
            "{note}"
        );
    }
}
