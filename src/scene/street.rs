//! Road or shared street. Residential lanes, pedestrian zones, piazzas and many streets of
//! India and southern Europe have no sidewalk: people walk on the paving itself, and a car (if
//! the street has one) goes at walking pace and gives way. The label map calls such paving road
//! all the same, so the scene tells the two apart by what a road has and such a street lacks:
//!
//! - painted lines along the paving (lane, edge and centre lines; `reconstruct::road`'s
//!   `lane_lines`),
//! - sidewalks beside it: walkable ground within [`NEAR`] metres of the camera at least
//!   [`MIN_SIDEWALK_SHARE`] of the drivable ground's area, and
//! - traffic: [`MAX_SHARED_VEHICLES`] or more of the photo's cars, buses or lorries standing on
//!   its ground within [`NEAR`];
//!
//! and by what such a street has and a road lacks: setts, cobbles or slabs, busy at the pixel's
//! scale where asphalt is smooth ([`MIN_SHARED_TEXTURE`] of the near road's pixels). Without
//! the last two, Cityscapes' streets (unmarked at its 512 px, their sidewalks behind parked
//! cars) had a third of their photos called shared; with them 2 of 100.
//!
//! Paving with no line, no sidewalk and no traffic, and paved, is a shared street ([`StreetKind::Shared`]): reconstruction writes its
//! lanes at [`SHARED_SPEED_LIMIT`], and the simulation lets people walk all of its paving,
//! keeping to the edges where they can (`simulate::ground`); cars yield to people in their lane
//! as everywhere.
//!
//! Ground busier still ([`MIN_UNPAVED_TEXTURE`]: gravel, dirt, a park's avenue under fallen
//! leaves) with no vehicle on it is a path ([`StreetKind::Path`]): the label map calls it road,
//! but no car drives there; people walk all of it. (Its leaves' edges may read as painted lines,
//! and its verges as sidewalk: neither makes it a road.)
//!
//! Paving the photo's own people stand all over, [`MIN_CROWD_GROUPS`] groups of them where the
//! label map says road, with no motor vehicle anywhere in view and no more than
//! [`MAX_PEDESTRIAN_LINES`] painted line, is a pedestrian place ([`StreetKind::Pedestrian`]: a
//! piazza, a pedestrian zone, a street closed for a market): people walk all of it and no car
//! drives, whatever its smoothness (a wet square is as smooth as asphalt) or its sidewalks say.
//! One couple or one group crossing a road is one group; a road's traffic, near or far, keeps it
//! a road.

use serde::{Deserialize, Serialize};

use super::bev::{BevGrid, CROSSWALK, DRIVABLE, VISIBLE, WALKABLE};

/// The street the camera looks along.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StreetKind {
    /// Road for cars, sidewalks (or nothing) for people.
    #[default]
    Road,
    /// One paving for both: people walk on all of it and cars go at walking pace.
    Shared,
    /// Unpaved ground (gravel, dirt, a park's path): people walk on all of it, no car drives.
    Path,
    /// Paving for people alone (a piazza, a pedestrian zone): the photo's people stand all over
    /// it and no vehicle is in view; people walk on all of it, no car drives.
    Pedestrian,
}

impl StreetKind {
    /// The cruise speed of the street's lanes, m/s.
    pub fn speed_limit(self) -> f32 {
        match self {
            StreetKind::Road => super::limits::DEFAULT_SPEED_LIMIT,
            StreetKind::Shared | StreetKind::Path | StreetKind::Pedestrian => SHARED_SPEED_LIMIT,
        }
    }

    /// Whether no car drives there and people walk on all of its ground.
    pub fn car_free(self) -> bool {
        matches!(self, StreetKind::Path | StreetKind::Pedestrian)
    }
}

/// Cars' speed on a shared street, m/s (walking pace, as German and Dutch rules for such
/// streets ask: 7 km/h).
pub const SHARED_SPEED_LIMIT: f32 = 2.0;
/// The most cars on a shared street at once: a car now and then, not traffic.
pub const SHARED_MAX_CARS: usize = 1;
/// On a shared street people stop this far from a lane's centreline, and are uneasy nearer,
/// metres: half a car's width and a step (a narrow lane's paving is all within a road's
/// clearance of its two lanes).
pub const SHARED_CLEARANCE: f32 = 1.5;
/// The ground measured, metres from the camera (beyond it a sidewalk is a few pixels wide).
pub const NEAR: f32 = 30.0;
/// Walkable ground at least this share of the drivable ground's area is a sidewalk (the test
/// photos: streets with sidewalks 0.4-5, lanes without 0.0-0.1).
pub const MIN_SIDEWALK_SHARE: f32 = 0.25;

/// A photo with this many cars, buses or lorries on its ground near the camera shows a road.
pub const MAX_SHARED_VEHICLES: usize = 2;
/// The least share of busy pixels on a shared street's near paving (the test photos' lanes and
/// squares 0.22-0.57; Cityscapes val's unmarked roads: 16 of 18 under 0.2, IDD's 49 of 52).
pub const MIN_SHARED_TEXTURE: f32 = 0.2;

/// The least share of busy pixels on the near ground that is unpaved: no street's paving is
/// so busy. Measured: Arezzo's park avenue of gravel and fallen leaves 0.82, a park's gravel
/// square 0.85, a hillside 0.72; the test photos' setts, cobbles and asphalt 0.04-0.52, and
/// no photo of Cityscapes val, IDD Lite val or CamVid test over 0.61 (IDD's, three vehicles
/// on it).
pub const MIN_UNPAVED_TEXTURE: f32 = 0.65;

/// The least groups of the photo's people (`reconstruct::evidence::GROUP_M` apart) standing
/// on its road for a pedestrian place: more than a couple, a crowd crossing at the lights and
/// a few waiting at the far kerb. Measured: two Piazza San Marco photos 6 and 4 (no vehicle in
/// view); a guards' parade in a London street 3 (a van in view); the test photos' roads and
/// lanes 0-2; of Cityscapes val's 500 and CamVid test's 233 roads none over 3, and one with 3
/// and no vehicle the detector saw (a Frankfurt crossing, people waiting across it, a tram cut
/// by the frame's edge).
pub const MIN_CROWD_GROUPS: usize = 4;
/// The most lines painted along a pedestrian place's paving: one may be a glare's streak or a
/// square's stripe of stone; two make a marked road (`reconstruct::evidence::MARKED_ROAD_LINES`).
pub const MAX_PEDESTRIAN_LINES: usize = 1;

/// What the street's kind was decided from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StreetEvidence {
    /// Painted lines found along the paving.
    pub lane_lines: usize,
    /// The photo's cars, buses and lorries on the ground within [`NEAR`].
    pub vehicles: usize,
    /// Share of the near road's pixels that are busy (setts, cobbles; asphalt is smooth).
    pub paving_texture: f32,
    /// Walkable and drivable ground seen within [`NEAR`] of the camera, square metres.
    pub walkable: f32,
    pub drivable: f32,
    /// Groups of the photo's people standing where the label map says road.
    pub people_on_road: usize,
    /// The photo's cars, buses, lorries and motorcycles, at any distance.
    pub vehicles_in_view: usize,
}

impl StreetEvidence {
    /// The areas from a BEV grid (`lane_lines` and `vehicles` from the photo).
    pub fn measure(bev: &BevGrid, lane_lines: usize, vehicles: usize) -> Self {
        let (mut walkable, mut drivable) = (0usize, 0usize);
        for j in 0..bev.size.y {
            for i in 0..bev.size.x {
                let f = bev.cells[(j * bev.size.x + i) as usize];
                if f & VISIBLE == 0 || bev.center(i, j).length() > NEAR {
                    continue;
                }
                if f & (DRIVABLE | CROSSWALK) != 0 {
                    drivable += 1;
                } else if f & WALKABLE != 0 {
                    walkable += 1;
                }
            }
        }
        let cell = bev.cell * bev.cell;
        Self {
            lane_lines,
            vehicles,
            paving_texture: 0.0,
            walkable: walkable as f32 * cell,
            drivable: drivable as f32 * cell,
            people_on_road: 0,
            vehicles_in_view: 0,
        }
    }

    /// Whether the photo's own vehicles stand on the road near the camera and none of its
    /// people do: it is a road in use, however little of it is seen. (A sidewalk the label map
    /// calls road has the photo's people on it, a bus at its kerb or not.)
    pub fn traffic_on_road(&self) -> bool {
        self.vehicles > 0 && self.people_on_road == 0
    }

    /// The street's kind, and why (for the provenance).
    pub fn decide(&self) -> (StreetKind, String) {
        let share = self.walkable / self.drivable.max(1e-3);
        let seen = format!(
            "{} painted lines along the paving; walkable ground {:.0} m2 beside {:.0} m2 of road within {NEAR:.0} m ({share:.2}); {} vehicles on it, {} in view; {} groups of people on it; paving {:.2} busy",
            self.lane_lines,
            self.walkable,
            self.drivable,
            self.vehicles,
            self.vehicles_in_view,
            self.people_on_road,
            self.paving_texture
        );
        if self.drivable <= 0.0 {
            return (StreetKind::Road, format!("no road ({seen})"));
        }
        if self.paving_texture >= MIN_UNPAVED_TEXTURE && self.vehicles == 0 {
            return (
                StreetKind::Path,
                format!(
                    "a path: unpaved, busier than any paving, and no vehicle on it ({seen}); people walk on all of it, no car drives"
                ),
            );
        }
        if self.people_on_road >= MIN_CROWD_GROUPS
            && self.vehicles_in_view == 0
            && self.lane_lines <= MAX_PEDESTRIAN_LINES
        {
            return (
                StreetKind::Pedestrian,
                format!(
                    "a pedestrian place: the photo's people stand all over its paving and no vehicle is in view ({seen}); people walk on all of it, no car drives"
                ),
            );
        }
        if self.lane_lines == 0
            && share < MIN_SIDEWALK_SHARE
            && self.vehicles < MAX_SHARED_VEHICLES
            && self.paving_texture >= MIN_SHARED_TEXTURE
        {
            (
                StreetKind::Shared,
                format!(
                    "a shared street: no painted lines, no sidewalk, no traffic, paved ({seen}); people walk on the paving, cars at {SHARED_SPEED_LIMIT} m/s"
                ),
            )
        } else {
            (StreetKind::Road, format!("a road ({seen})"))
        }
    }
}

/// How much a person on a shared street dislikes standing `distance` metres from a lane's
/// centreline, 0..1: most on it, none from `clearance` off (people keep to the edges and cross
/// the middle when they need to).
pub fn lane_discomfort(distance: f32, clearance: f32) -> f32 {
    (1.0 - distance / clearance).clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use glam::Vec2;

    use super::*;

    fn evidence(lane_lines: usize, walkable: f32, drivable: f32) -> StreetEvidence {
        StreetEvidence {
            lane_lines,
            vehicles: 0,
            paving_texture: 0.5,
            walkable,
            drivable,
            people_on_road: 0,
            vehicles_in_view: 0,
        }
    }

    #[test]
    fn unmarked_paving_without_sidewalks_is_shared_and_a_marked_road_is_not() {
        assert_eq!(evidence(0, 10.0, 200.0).decide().0, StreetKind::Shared);
        // Lines painted along it: a road, sidewalk or not.
        assert_eq!(evidence(3, 10.0, 200.0).decide().0, StreetKind::Road);
        // Unmarked, with sidewalks: a road (a quiet residential street).
        assert_eq!(evidence(0, 120.0, 200.0).decide().0, StreetKind::Road);
        // Traffic on it: a road.
        let busy = StreetEvidence {
            vehicles: 3,
            ..evidence(0, 10.0, 200.0)
        };
        assert_eq!(busy.decide().0, StreetKind::Road);
        // Smooth asphalt: a road, if a quiet one.
        let asphalt = StreetEvidence {
            paving_texture: 0.05,
            ..evidence(0, 10.0, 200.0)
        };
        assert_eq!(asphalt.decide().0, StreetKind::Road);
        // Gravel or dirt busier than any paving, nobody's car on it: a path, whatever its
        // leaves' edges and verges read as; with a car on it, what it was.
        let gravel = |lines, vehicles| StreetEvidence {
            paving_texture: 0.82,
            vehicles,
            ..evidence(lines, 54.0, 186.0)
        };
        assert_eq!(gravel(6, 0).decide().0, StreetKind::Path);
        assert!(gravel(6, 0).decide().1.contains("no car drives"));
        assert_eq!(gravel(6, 1).decide().0, StreetKind::Road);
        let lane = StreetEvidence {
            vehicles: 1,
            paving_texture: 0.82,
            ..evidence(0, 10.0, 200.0)
        };
        assert_eq!(lane.decide().0, StreetKind::Shared);
        // No paving at all: nothing to share.
        assert_eq!(evidence(0, 120.0, 0.0).decide().0, StreetKind::Road);
        assert!(
            evidence(0, 10.0, 200.0)
                .decide()
                .1
                .contains("shared street")
        );
    }

    #[test]
    fn a_road_the_photos_cars_stand_on_and_none_of_its_people_is_in_use() {
        let with = |vehicles, people_on_road| StreetEvidence {
            vehicles,
            people_on_road,
            ..evidence(0, 1.0, 14.0)
        };
        assert!(with(1, 0).traffic_on_road());
        // A bus at the kerb of a sidewalk the label map calls road, its people on it.
        assert!(!with(1, 1).traffic_on_road());
        assert!(!with(0, 0).traffic_on_road());
    }

    #[test]
    fn a_crowd_on_paving_with_no_vehicle_in_view_is_a_pedestrian_place() {
        let square = |people_on_road, vehicles_in_view, lines| StreetEvidence {
            people_on_road,
            vehicles_in_view,
            // Smooth and wet, with patches of sidewalk: alone, a road.
            paving_texture: 0.18,
            ..evidence(lines, 45.0, 214.0)
        };
        assert_eq!(square(0, 0, 1).decide().0, StreetKind::Road);
        let (kind, why) = square(6, 0, 1).decide();
        assert_eq!(kind, StreetKind::Pedestrian, "{why}");
        assert!(
            why.contains("no car drives") && why.contains("6 groups"),
            "{why}"
        );
        assert!(kind.car_free());
        // A couple, a crowd crossing at the lights and a few waiting across the road are
        // three groups: still a road.
        assert_eq!(square(3, 0, 1).decide().0, StreetKind::Road);
        // A parade down a street with a van in view, however far: a road.
        assert_eq!(square(6, 1, 0).decide().0, StreetKind::Road);
        // Lines painted along it: a road whose people are crossing it.
        assert_eq!(square(6, 0, 2).decide().0, StreetKind::Road);
        // A lane's shared paving with its walkers on it and no car: no car drives it either.
        let lane = StreetEvidence {
            people_on_road: 4,
            ..evidence(0, 10.0, 200.0)
        };
        assert_eq!(lane.decide().0, StreetKind::Pedestrian);
        assert!(!StreetKind::Shared.car_free() && !StreetKind::Road.car_free());
    }

    #[test]
    fn the_middle_of_a_lane_is_least_comfortable() {
        assert_eq!(lane_discomfort(0.0, 3.0), 1.0);
        assert!((lane_discomfort(1.5, 3.0) - 0.5).abs() < 1e-6);
        assert_eq!(lane_discomfort(3.5, 3.0), 0.0);
    }

    #[test]
    fn areas_are_measured_within_reach_of_the_camera() {
        use glam::UVec2;
        // 0.5 m cells, x -20..20, z -40..0: road |x| < 3, sidewalk 3..5 on the right.
        let mut g = BevGrid::empty(Vec2::new(-20.0, -40.0), 0.5, UVec2::new(80, 80));
        for j in 0..80 {
            for i in 0..80 {
                let c = g.center(i, j);
                let flag = if c.x.abs() < 3.0 {
                    DRIVABLE
                } else if (3.0..5.0).contains(&c.x) {
                    WALKABLE
                } else {
                    0
                };
                g.cells[(j * 80 + i) as usize] = VISIBLE | flag;
            }
        }
        let e = StreetEvidence::measure(&g, 0, 0);
        // About 6 x 30 m of road and 2 x 30 of sidewalk within 30 m.
        assert!((e.drivable - 180.0).abs() < 12.0, "{e:?}");
        assert!((e.walkable - 60.0).abs() < 6.0, "{e:?}");
        assert_eq!(e.decide().0, StreetKind::Road);
    }
}
