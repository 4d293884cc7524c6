//! What a Mapillary upload records in its EXIF ImageDescription, a JSON object its phone apps
//! wrote into every photo: position, capture time and time zone, compass heading, and the
//! phone's make and accelerometer. Missing or unparsable fields are `None`.

use serde::Deserialize;

#[derive(Clone, Debug, Default, PartialEq)]
pub struct Description {
    /// `MAPCompassHeading`.
    pub heading: Option<Heading>,
    /// `MAPCaptureTime`, "2014_05_26_12_56_11_489": local time.
    pub capture_time: Option<String>,
    /// `MAPLocalTimeZone`, "Europe/Berlin (GMT+2) offset 7200 (Daylight)": seconds ahead of
    /// UTC after "offset".
    pub time_zone: Option<String>,
    /// `MAPLatitude`, `MAPLongitude`: decimal degrees, as text.
    pub latitude: Option<String>,
    pub longitude: Option<String>,
    /// `MAPDeviceMake`.
    pub device_make: Option<String>,
    /// `MAPAccelerometerVector`: the accelerometer at capture, in g, in the phone's own axes.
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
    /// A JSON object's fields, each on its own: one of an unexpected type is left out, not
    /// the whole description. `None` if the text is not a JSON object.
    pub fn parse(json: &str) -> Option<Self> {
        let v: serde_json::Value = serde_json::from_str(json).ok()?;
        let o = v.as_object()?;
        fn field<T: serde::de::DeserializeOwned>(
            o: &serde_json::Map<String, serde_json::Value>,
            key: &str,
        ) -> Option<T> {
            serde_json::from_value(o.get(key)?.clone()).ok()
        }
        Some(Self {
            heading: field(o, "MAPCompassHeading"),
            capture_time: field(o, "MAPCaptureTime"),
            time_zone: field(o, "MAPLocalTimeZone"),
            latitude: field(o, "MAPLatitude"),
            longitude: field(o, "MAPLongitude"),
            device_make: field(o, "MAPDeviceMake"),
            accelerometer: field(o, "MAPAccelerometerVector"),
        })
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
        // A field of another type is left out, the rest kept.
        let d = Description::parse(r#"{"MAPAccelerometerVector":"0,0,1","MAPDeviceMake":"Apple"}"#)
            .unwrap();
        assert_eq!(d.accelerometer, None);
        assert_eq!(d.device_make.as_deref(), Some("Apple"));
    }
}
