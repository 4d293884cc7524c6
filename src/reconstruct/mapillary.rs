//! What a Mapillary upload records in its EXIF ImageDescription, a JSON object its phone apps
//! wrote into every photo: position, capture time and time zone, compass heading, and the
//! phone's make and accelerometer. Missing or unparsable fields are `None`.

use serde::Deserialize;

#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
pub struct Description {
    #[serde(rename = "MAPCompassHeading")]
    pub heading: Option<Heading>,
    /// "2014_05_26_12_56_11_489": local time.
    #[serde(rename = "MAPCaptureTime")]
    pub capture_time: Option<String>,
    /// "Europe/Berlin (GMT+2) offset 7200 (Daylight)": seconds ahead of UTC after "offset".
    #[serde(rename = "MAPLocalTimeZone")]
    pub time_zone: Option<String>,
    #[serde(rename = "MAPLatitude")]
    pub latitude: Option<String>,
    #[serde(rename = "MAPLongitude")]
    pub longitude: Option<String>,
    #[serde(rename = "MAPDeviceMake")]
    pub device_make: Option<String>,
    /// The accelerometer at capture, in g, in the phone's own axes.
    #[serde(rename = "MAPAccelerometerVector")]
    pub accelerometer: Option<Vector>,
}

#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
pub struct Heading {
    #[serde(rename = "TrueHeading")]
    pub true_heading: f64,
}

#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
pub struct Vector {
    pub x: f32,
    pub y: f32,
    pub z: f32,
}

impl Description {
    pub fn parse(json: &str) -> Option<Self> {
        serde_json::from_str(json).ok()
    }

    /// The description in a photo's EXIF, if it carries one.
    pub fn from_exif(e: &exif::Exif) -> Option<Self> {
        let field = e.get_field(exif::Tag::ImageDescription, exif::In::PRIMARY)?;
        match &field.value {
            exif::Value::Ascii(v) => Self::parse(&String::from_utf8_lossy(v.first()?)),
            _ => None,
        }
    }

    /// Seconds ahead of UTC, from the time zone's "offset N".
    pub fn utc_offset_s(&self) -> Option<i64> {
        self.time_zone
            .as_ref()?
            .split("offset ")
            .nth(1)?
            .split_whitespace()
            .next()?
            .parse()
            .ok()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_mapillary_description_parses_and_its_unknown_fields_are_ignored() {
        let d = Description::parse(
            r#"{"MAPCompassHeading":{"TrueHeading":60.5,"MagneticHeading":327.3},
                "MAPLocalTimeZone":"Europe\/Berlin (GMT+2) offset 7200 (Daylight)",
                "MAPDeviceMake":"Apple","MAPSettingsEmail":"someone",
                "MAPAccelerometerVector":{"x":0.9766708,"y":-0.01353197,"z":0.2143152}}"#,
        )
        .unwrap();
        assert_eq!(d.heading.unwrap().true_heading, 60.5);
        assert_eq!(d.utc_offset_s(), Some(7200));
        assert_eq!(d.device_make.as_deref(), Some("Apple"));
        assert_eq!(d.accelerometer.unwrap().z, 0.2143152);
        assert_eq!(d.capture_time, None);
        assert!(Description::parse("a plain caption").is_none());
    }
}
