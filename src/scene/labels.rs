//! The label map's classes: what each pixel of the photo is, as far as animation cares.

use serde::{Deserialize, Serialize};

/// One class of the label map, stored as its `u8` id in `labels.png`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[repr(u8)]
pub enum Label {
    /// Not known; treated as neither ground nor occluder.
    Unknown = 0,
    /// Ground where people walk (sidewalk, plaza, path).
    Walkable = 1,
    /// Ground where cars drive (road).
    Drivable = 2,
    /// A marked crossing: drivable, and walkable when the light lets people cross.
    Crosswalk = 3,
    /// Something standing on the ground that agents go around (pole, tree, bollard).
    Obstacle = 4,
    /// Facades and walls.
    Building = 5,
    Sky = 6,
}

impl Label {
    pub const ALL: [Label; 7] = [
        Label::Unknown,
        Label::Walkable,
        Label::Drivable,
        Label::Crosswalk,
        Label::Obstacle,
        Label::Building,
        Label::Sky,
    ];

    pub fn from_id(id: u8) -> Option<Self> {
        Self::ALL.get(id as usize).copied()
    }

    pub fn id(self) -> u8 {
        self as u8
    }

    /// Ground that lies on the ground plane.
    pub fn is_ground(self) -> bool {
        matches!(self, Label::Walkable | Label::Drivable | Label::Crosswalk)
    }

    pub fn is_walkable(self) -> bool {
        matches!(self, Label::Walkable | Label::Crosswalk)
    }

    pub fn is_drivable(self) -> bool {
        matches!(self, Label::Drivable | Label::Crosswalk)
    }

    /// A colour for debug overlays (sRGB).
    pub fn debug_colour(self) -> [u8; 3] {
        match self {
            Label::Unknown => [0, 0, 0],
            Label::Walkable => [244, 35, 232],
            Label::Drivable => [128, 64, 128],
            Label::Crosswalk => [255, 255, 255],
            Label::Obstacle => [220, 220, 0],
            Label::Building => [70, 70, 70],
            Label::Sky => [70, 130, 180],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_round_trip_and_unknown_ids_are_rejected() {
        for l in Label::ALL {
            assert_eq!(Label::from_id(l.id()), Some(l));
        }
        assert_eq!(Label::from_id(7), None);
        assert!(Label::Crosswalk.is_walkable() && Label::Crosswalk.is_drivable());
        assert!(!Label::Building.is_ground());
    }
}
