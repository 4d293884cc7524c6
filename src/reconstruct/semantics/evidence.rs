//! The photo's own people as evidence of where people walk: people standing or walking in the
//! photo stand on walkable ground (or a crossing), vehicles on drivable ground. Where the label
//! map calls a piece of paving road but several of the photo's people stand on it and no
//! vehicle does, it is walkable; and the reverse for vehicles.
//!
//! Steps ([`apply`]):
//! 1. Each detection whose foot (a person's) or wheels (a vehicle's, a bicycle's or its
//!    rider's: the bottom of its box) is
//!    seen on the ground, below the horizon and above the photo's bottom edge, seeds a piece of
//!    ground: the cells (4x4 pixels) of ground connected to its foot whose colour is the foot's
//!    ground's (chromaticity within [`CHROMA_TOLERANCE`], brightness within a factor of
//!    [`BRIGHTNESS_RANGE`], so that a shadow does not cut it off), no farther than
//!    [`REACH_M`] on the ground from the foot.
//! 2. A person's piece that meets a vehicle's is a road with people on it, and votes for
//!    nothing. People whose feet are within [`GROUP_M`] of each other (chained) walk together:
//!    a couple, or a crowd crossing a road at the lights, is one group, one piece of
//!    evidence. A drivable pixel in the voting pieces of at least [`MIN_GROUPS`] groups,
//!    within [`AROUND_M`] of one of their people, becomes walkable. One person or one group
//!    crossing a road changes nothing, nor do people on a road a vehicle stands on too (a road
//!    busy with both); a bus at the kerb keeps its road, whose colour is not the paving's.
//!    The pieces say the paving is one; the feet say where people walk on it: people walking
//!    along a road's edge (as on many of India's streets, whose traffic a small photo's
//!    detector misses) make that edge walkable, not the carriageway beside them.
//!
//! 3. Not on a marked road: where [`MARKED_ROAD_LINES`] or more lines are painted along the
//!    paving, people on it are crossing it or keeping to its edge, and it stays road
//!    (`reconstruct::regions` decides; [`groups_on_road`] says whether that cost anything).
//! 4. The reverse for vehicles ([`apply_vehicles`]): paving labelled sidewalk that cars, buses
//!    or trucks of two groups stand on, their wheels on it, and no person on foot's piece
//!    meets, is drivable within [`VEHICLE_AROUND_M`] of their wheels.
//!
//! The detector's boxes come at the working resolution; nothing here runs without a detector.

use glam::{Vec2, Vec3};
use image::{GrayImage, Luma, RgbImage};

use crate::infer::detector::{Class, Detection};
use crate::scene::{GroundPlane, Intrinsics, Label};

/// Side of a cell, pixels: colours are compared on cells, so that paving's texture and
/// joints do not cut a piece apart.
const CELL: u32 = 4;
/// Largest difference of chromaticity (r and g of r + g + b) from the foot's ground.
const CHROMA_TOLERANCE: f32 = 0.03;
/// Brightness within this factor of the foot's ground (cast shadows, sunlit patches).
const BRIGHTNESS_RANGE: f32 = 3.0;
/// How far from its foot a piece of ground reaches, metres on the ground.
pub const REACH_M: f32 = 8.0;
/// Groups of people whose pieces must meet at a pixel for it to be walkable.
pub const MIN_GROUPS: usize = 2;
/// People whose feet are this close on the ground (metres, chained) walk together: one group.
/// (Cityscapes' val photos: the pairs and the crowd at the lights that crossed a road
/// together stood 1.0-1.8 m apart; people on a square stand 3 m and more from the next.)
pub const GROUP_M: f32 = 2.0;
/// A road with this many lines painted along it is a road whatever stands on it: the
/// evidence is not used there (`reconstruct::regions`).
pub const MARKED_ROAD_LINES: usize = 2;
/// How far from a voting person's foot their paving becomes walkable, metres on the ground (a
/// few steps: where people are seen is where they walk; IDD Lite's val photos, with 8 m, had
/// 0.33 of their scenes' walkable pixels on roads people walked along the edge of).
pub const AROUND_M: f32 = 3.0;
/// How far from a voting vehicle's wheels (the bottom of its box) its ground becomes drivable,
/// metres: about its half-width, the ground seen under and round its wheels.
pub const VEHICLE_AROUND_M: f32 = 1.5;

/// What the evidence changed, for the provenance.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Evidence {
    /// People and vehicles whose feet or wheels were seen on the ground.
    pub people: usize,
    pub vehicles: usize,
    /// Groups of people on foot among them ([`GROUP_M`]), where the evidence ran.
    pub groups: usize,
    /// Drivable pixels made walkable.
    pub walkable: usize,
}

impl Evidence {
    /// The provenance's words ("" when nothing changed).
    pub fn describe(&self) -> String {
        if self.walkable == 0 {
            return String::new();
        }
        format!(
            "; {} pixels labelled road are walkable: {} of the photo's people, in {} groups, stand on that paving and none of its {} vehicles",
            self.walkable, self.people, self.groups, self.vehicles
        )
    }
}

/// Cell colours: mean linear-ish RGB of each cell, and whether most of it is ground.
struct Cells {
    w: u32,
    h: u32,
    colour: Vec<[f32; 3]>,
    ground: Vec<bool>,
}

impl Cells {
    fn new(img: &RgbImage, labels: &GrayImage) -> Self {
        let (w, h) = (img.width().div_ceil(CELL), img.height().div_ceil(CELL));
        let mut colour = vec![[0f32; 3]; (w * h) as usize];
        let mut ground = vec![false; (w * h) as usize];
        for cy in 0..h {
            for cx in 0..w {
                let (mut sum, mut n, mut g) = ([0f32; 3], 0u32, 0u32);
                for y in cy * CELL..((cy + 1) * CELL).min(img.height()) {
                    for x in cx * CELL..((cx + 1) * CELL).min(img.width()) {
                        let p = img.get_pixel(x, y).0;
                        for c in 0..3 {
                            sum[c] += p[c] as f32;
                        }
                        n += 1;
                        let l = Label::from_id(labels.get_pixel(x, y)[0]);
                        g += l.is_some_and(|l| l.is_ground()) as u32;
                    }
                }
                let i = (cy * w + cx) as usize;
                colour[i] = sum.map(|s| s / n.max(1) as f32);
                ground[i] = 2 * g > n;
            }
        }
        Self {
            w,
            h,
            colour,
            ground,
        }
    }

    /// Whether cell colour `c` is the ground of colour `seed` (in light or shadow).
    fn alike(seed: [f32; 3], c: [f32; 3]) -> bool {
        let (s, t) = (seed.iter().sum::<f32>() + 1.0, c.iter().sum::<f32>() + 1.0);
        let chroma = ((seed[0] / s - c[0] / t).abs()).max((seed[1] / s - c[1] / t).abs());
        let ratio = t / s;
        chroma <= CHROMA_TOLERANCE && (1.0 / BRIGHTNESS_RANGE..=BRIGHTNESS_RANGE).contains(&ratio)
    }

    /// The cells of the piece of ground at `foot` (pixels): flood fill from the ground cell
    /// nearest the foot, through ground cells alike in colour, within `REACH_M` of the foot.
    fn piece(&self, foot: Vec2, k: &Intrinsics, plane: &GroundPlane) -> Vec<usize> {
        let at = plane.intersect(k, foot);
        let Some(at) = at else { return Vec::new() };
        let (fx, fy) = ((foot.x / CELL as f32) as i64, (foot.y / CELL as f32) as i64);
        // The foot's own cell may be the person's shoes: the ground cell just below or beside.
        let seed = [(0, 1), (0, 2), (-1, 1), (1, 1), (0, 0)]
            .iter()
            .map(|(dx, dy)| (fx + dx, fy + dy))
            .filter(|&(x, y)| x >= 0 && y >= 0 && x < self.w as i64 && y < self.h as i64)
            .map(|(x, y)| (y as u32 * self.w + x as u32) as usize)
            .find(|&i| self.ground[i]);
        let Some(seed) = seed else { return Vec::new() };
        let colour = self.colour[seed];
        let mut seen = vec![false; self.colour.len()];
        let mut stack = vec![seed];
        let mut out = Vec::new();
        seen[seed] = true;
        while let Some(i) = stack.pop() {
            out.push(i);
            let (x, y) = ((i as u32 % self.w) as i64, (i as u32 / self.w) as i64);
            for (dx, dy) in [(1, 0), (-1, 0), (0, 1), (0, -1)] {
                let (nx, ny) = (x + dx, y + dy);
                if nx < 0 || ny < 0 || nx >= self.w as i64 || ny >= self.h as i64 {
                    continue;
                }
                let j = (ny as u32 * self.w + nx as u32) as usize;
                if seen[j] || !self.ground[j] || !Self::alike(colour, self.colour[j]) {
                    continue;
                }
                seen[j] = true;
                let centre = Vec2::new(
                    (nx as f32 + 0.5) * CELL as f32,
                    (ny as f32 + 0.5) * CELL as f32,
                );
                let near = plane
                    .intersect(k, centre)
                    .is_some_and(|p| (p - at).length() <= REACH_M);
                if near {
                    stack.push(j);
                }
            }
        }
        out
    }
}

/// Where a detection stands on the ground, if its foot is seen there: below the horizon, not
/// cut by the photo's bottom edge, on a ground pixel or just above one.
fn standing(
    d: &Detection,
    labels: &GrayImage,
    k: &Intrinsics,
    plane: &GroundPlane,
) -> Option<Vec2> {
    let (w, h) = labels.dimensions();
    let foot = d.foot();
    if foot.y >= h as f32 - 2.0 || foot.x < 0.0 || foot.x >= w as f32 {
        return None;
    }
    plane.depth_at(k, foot)?;
    foot_ground(labels, foot).map(|_| foot)
}

/// The label map's ground at a foot: the first ground pixel from the foot's row down, within
/// 4 rows.
fn foot_ground(labels: &GrayImage, foot: Vec2) -> Option<Label> {
    let h = labels.height();
    let (x, y) = (foot.x as u32, foot.y.max(0.0) as u32);
    (y..(y + 4).min(h))
        .filter_map(|yy| Label::from_id(labels.get_pixel(x, yy)[0]))
        .find(|l| l.is_ground())
}

/// Which group ([`GROUP_M`]) each of these feet on the ground belongs to (single linkage),
/// numbered from 0, and how many groups there are.
pub fn groups(feet: &[Vec3]) -> (Vec<usize>, usize) {
    let mut group: Vec<usize> = (0..feet.len()).collect();
    fn root(group: &mut [usize], mut i: usize) -> usize {
        while group[i] != i {
            group[i] = group[group[i]];
            i = group[i];
        }
        i
    }
    for i in 0..feet.len() {
        for j in 0..i {
            if feet[i].distance(feet[j]) <= GROUP_M {
                let (a, b) = (root(&mut group, i), root(&mut group, j));
                group[a] = b;
            }
        }
    }
    let mut ids: Vec<usize> = Vec::new();
    let of: Vec<usize> = (0..feet.len())
        .map(|i| {
            let r = root(&mut group, i);
            ids.iter().position(|&x| x == r).unwrap_or_else(|| {
                ids.push(r);
                ids.len() - 1
            })
        })
        .collect();
    (of, ids.len())
}

/// How many groups ([`GROUP_M`]) of the photo's people on foot stand where the label map
/// says road.
pub fn groups_on_road(
    labels: &GrayImage,
    k: &Intrinsics,
    plane: &GroundPlane,
    detections: &[Detection],
) -> usize {
    let on_road: Vec<Vec3> = detections
        .iter()
        .filter(|d| !d.on_wheels(detections))
        .filter_map(|d| standing(d, labels, k, plane))
        .filter(|&f| foot_ground(labels, f) == Some(Label::Drivable))
        .filter_map(|f| plane.intersect(k, f))
        .collect();
    groups(&on_road).1
}

/// Drivable ground where people of several groups stand and no vehicle does becomes
/// walkable (see the module docs). `img`: the photo at the labels' size.
pub fn apply(
    img: &RgbImage,
    labels: &mut GrayImage,
    k: &Intrinsics,
    plane: &GroundPlane,
    detections: &[Detection],
) -> Evidence {
    let mut ev = Evidence::default();
    let feet: Vec<(bool, Vec2)> = detections
        .iter()
        .filter_map(|d| standing(d, labels, k, plane).map(|f| (d.on_wheels(detections), f)))
        .collect();
    ev.people = feet.iter().filter(|(v, _)| !v).count();
    ev.vehicles = feet.len() - ev.people;
    if ev.people < MIN_GROUPS {
        return ev;
    }
    let cells = Cells::new(img, labels);
    let people: Vec<Vec2> = feet.iter().filter(|(v, _)| !v).map(|f| f.1).collect();
    let vehicles: Vec<Vec2> = feet.iter().filter(|(v, _)| *v).map(|f| f.1).collect();
    let vote = Vote {
        voters: &people,
        vetoes: &vehicles,
        from: Label::Drivable,
        to: Label::Walkable,
        around_m: AROUND_M,
    };
    (ev.groups, ev.walkable) = vote.cast(&cells, labels, k, plane);
    ev
}

/// The other way round: walkable ground where cars, buses or trucks of several groups stand,
/// their wheels on it, and no person on foot does, becomes drivable (a road the label map
/// called sidewalk, with its traffic on it). Only vehicles whose wheels the label map puts on
/// walkable ground vote (a car at the kerb has its wheels on the road, and its piece of grey
/// paving must not take the sidewalk beside it), and only within [`VEHICLE_AROUND_M`] of them.
/// Two-wheelers are left out: they park on sidewalks. The pixels changed.
pub fn apply_vehicles(
    img: &RgbImage,
    labels: &mut GrayImage,
    k: &Intrinsics,
    plane: &GroundPlane,
    detections: &[Detection],
) -> (usize, usize) {
    let vehicles: Vec<Vec2> = detections
        .iter()
        .filter(|d| matches!(d.class, Class::Car | Class::Bus | Class::Truck))
        .filter_map(|d| standing(d, labels, k, plane))
        .filter(|&f| foot_ground(labels, f) == Some(Label::Walkable))
        .collect();
    if vehicles.len() < MIN_GROUPS {
        return (0, 0);
    }
    let people: Vec<Vec2> = detections
        .iter()
        .filter(|d| !d.on_wheels(detections))
        .filter_map(|d| standing(d, labels, k, plane))
        .collect();
    let cells = Cells::new(img, labels);
    let vote = Vote {
        voters: &vehicles,
        vetoes: &people,
        from: Label::Walkable,
        to: Label::Drivable,
        around_m: VEHICLE_AROUND_M,
    };
    vote.cast(&cells, labels, k, plane)
}

/// A vote of one kind of the photo's things on the ground they stand on.
struct Vote<'a> {
    /// Their feet (or wheels), pixels.
    voters: &'a [Vec2],
    /// The other kind's: a voter's piece one of theirs meets votes for nothing.
    vetoes: &'a [Vec2],
    from: Label,
    to: Label,
    around_m: f32,
}

impl Vote<'_> {
    /// Relabel `from` pixels in the pieces of at least [`MIN_GROUPS`] groups of voters, within
    /// `around_m` of one of them, `to`; the groups that voted, and the pixels changed.
    fn cast(
        &self,
        cells: &Cells,
        labels: &mut GrayImage,
        k: &Intrinsics,
        plane: &GroundPlane,
    ) -> (usize, usize) {
        let mut vetoed = vec![false; cells.colour.len()];
        for &foot in self.vetoes {
            for i in cells.piece(foot, k, plane) {
                vetoed[i] = true;
            }
        }
        let (mut pieces, mut voters): (Vec<Vec<usize>>, Vec<Vec3>) = (Vec::new(), Vec::new());
        for &foot in self.voters {
            let piece = cells.piece(foot, k, plane);
            if let Some(at) = plane.intersect(k, foot)
                && piece.iter().all(|&i| !vetoed[i])
            {
                pieces.push(piece);
                voters.push(at);
            }
        }
        // Each group votes once for the union of its members' pieces.
        let (group_of, n_groups) = groups(&voters);
        let mut last_vote = vec![usize::MAX; cells.colour.len()];
        let mut votes = vec![0usize; cells.colour.len()];
        for g in 0..n_groups {
            for (piece, _) in pieces.iter().zip(&group_of).filter(|(_, of)| **of == g) {
                for &i in piece {
                    if last_vote[i] != g {
                        last_vote[i] = g;
                        votes[i] += 1;
                    }
                }
            }
        }
        let (w, h) = labels.dimensions();
        let near_a_voter = |x: u32, y: u32| {
            plane
                .intersect(k, Vec2::new(x as f32 + 0.5, y as f32 + 0.5))
                .is_some_and(|p| voters.iter().any(|v| (p - *v).length() <= self.around_m))
        };
        let mut changed = 0;
        for y in 0..h {
            for x in 0..w {
                let i = ((y / CELL) * cells.w + x / CELL) as usize;
                if votes[i] >= MIN_GROUPS
                    && labels.get_pixel(x, y)[0] == self.from.id()
                    && near_a_voter(x, y)
                {
                    labels.put_pixel(x, y, Luma([self.to.id()]));
                    changed += 1;
                }
            }
        }
        (n_groups, changed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A level camera 1.6 m up over ground the label map calls road everywhere: asphalt (dark
    /// grey) left of column 120, sandstone paving (warm, light) right of it.
    fn street() -> (RgbImage, GrayImage, Intrinsics, GroundPlane) {
        let (w, h) = (240u32, 160u32);
        let k = Intrinsics::from_hfov(w, h, 60.0);
        let plane = GroundPlane::from_pose(1.6, 0.0, 0.0);
        let mut img = RgbImage::new(w, h);
        let mut labels = GrayImage::new(w, h);
        for y in 0..h {
            for x in 0..w {
                let ground = plane.depth_at(&k, Vec2::new(x as f32, y as f32)).is_some();
                let c = if !ground {
                    [150, 170, 200]
                } else if x < 120 {
                    [70, 72, 75]
                } else {
                    // Joints every 6 px, a leaf shadow: the piece must hold through both.
                    let joint = x % 6 == 0 || y % 6 == 0;
                    let shade = (130..150).contains(&x) && y > 120;
                    let v = if joint { 0.8 } else { 1.0 } * if shade { 0.45 } else { 1.0 };
                    [(200.0 * v) as u8, (180.0 * v) as u8, (150.0 * v) as u8]
                };
                img.put_pixel(x, y, image::Rgb(c));
                let l = if ground { Label::Drivable } else { Label::Sky };
                labels.put_pixel(x, y, Luma([l.id()]));
            }
        }
        (img, labels, k, plane)
    }

    /// A detection `w` px wide and `h` tall standing at (x, foot_y).
    fn standing_box(class: Class, x: f32, foot_y: f32, w: f32, h: f32) -> Detection {
        Detection {
            class,
            score: 0.9,
            min: Vec2::new(x - w / 2.0, foot_y - h),
            max: Vec2::new(x + w / 2.0, foot_y),
        }
    }

    fn person(x: f32, foot_y: f32) -> Detection {
        standing_box(Class::Person, x, foot_y, 8.0, 30.0)
    }

    fn car(x: f32, foot_y: f32) -> Detection {
        standing_box(Class::Car, x, foot_y, 40.0, 20.0)
    }

    #[test]
    fn paving_several_people_stand_on_is_walkable_and_the_road_by_it_is_not() {
        let (img, mut labels, k, plane) = street();
        let found = [
            person(150.0, 110.0),
            person(170.0, 130.0),
            person(200.0, 120.0),
        ];
        let mut with_bus = found.to_vec();
        with_bus.push(car(60.0, 120.0));
        let ev = apply(&img, &mut labels, &k, &plane, &with_bus);
        assert_eq!((ev.people, ev.vehicles), (3, 1));
        let at = |x, y| Label::from_id(labels.get_pixel(x, y)[0]).unwrap();
        // The paving round the people, in the leaf shadow too.
        for (x, y) in [(160, 115), (190, 125), (140, 130), (135, 140)] {
            assert_eq!(at(x, y), Label::Walkable, "({x}, {y})");
        }
        // The asphalt stays road.
        for (x, y) in [(60, 130), (110, 125), (20, 150)] {
            assert_eq!(at(x, y), Label::Drivable, "({x}, {y})");
        }
        // So does the paving 3.8 m beyond the farthest of them: in their pieces, but not where
        // anyone walks.
        assert_eq!(at(189, 104), Label::Drivable);
        assert!(ev.describe().contains("3 of the photo's people"));
    }

    #[test]
    fn people_by_a_road_as_grey_as_their_sidewalk_change_it_only_within_a_few_steps() {
        // The right half a sidewalk of the asphalt's own grey, as the label map says: the
        // people's pieces run on into the road, but only the road by their feet changes (a
        // sidewalk's paving the label map cut short, or the kerb's edge of the road).
        let (mut img, mut labels, k, plane) = street();
        for (x, y, l) in labels.enumerate_pixels_mut() {
            if x >= 120 && l[0] == Label::Drivable.id() {
                *l = Luma([Label::Walkable.id()]);
                img.put_pixel(x, y, image::Rgb([70, 72, 75]));
            }
        }
        let found = [
            person(125.0, 120.0),
            person(132.0, 130.0),
            person(128.0, 110.0),
        ];
        let ev = apply(&img, &mut labels, &k, &plane, &found);
        assert_eq!(ev.people, 3);
        let at = |x, y| Label::from_id(labels.get_pixel(x, y)[0]).unwrap();
        // A metre from the nearest foot, and 3.3 m.
        assert_eq!(at(110, 125), Label::Walkable);
        assert_eq!(at(20, 150), Label::Drivable);
    }

    fn bicycle(x: f32, foot_y: f32) -> Detection {
        standing_box(Class::Bicycle, x, foot_y, 16.0, 14.0)
    }

    #[test]
    fn one_person_crossing_or_people_among_cars_change_nothing() {
        let (img, labels0, k, plane) = street();
        for found in [
            vec![person(60.0, 120.0)],
            vec![person(50.0, 120.0), person(70.0, 125.0), car(90.0, 130.0)],
            // Cyclists ride on the road: they and their bicycles are on wheels.
            vec![
                person(40.0, 118.0),
                bicycle(40.0, 120.0),
                person(70.0, 124.0),
                bicycle(70.0, 126.0),
                person(90.0, 120.0),
                bicycle(90.0, 122.0),
            ],
            // Feet cut by the bottom of the photo are not seen standing.
            vec![person(150.0, 159.5), person(170.0, 159.9)],
            // A crowd crossing the road together at the lights, 1.2 m apart (22 px at 11 m):
            // one group.
            (0..5)
                .map(|i| person(10.0 + 22.5 * i as f32, 110.0))
                .collect(),
        ] {
            let mut labels = labels0.clone();
            let ev = apply(&img, &mut labels, &k, &plane, &found);
            assert_eq!(ev.walkable, 0, "{found:?}");
            assert_eq!(labels, labels0);
        }
    }

    #[test]
    fn groups_on_the_road_count_people_on_foot_where_the_label_map_says_road() {
        let (_, labels, k, plane) = sidewalk_street();
        let on_road = |found: &[Detection]| groups_on_road(&labels, &k, &plane, found);
        // A pair 1 m apart (22 px at 11 m) and one alone on the road: two groups.
        assert_eq!(
            on_road(&[
                person(30.0, 110.0),
                person(52.0, 110.0),
                person(90.0, 130.0)
            ]),
            2
        );
        // On the sidewalk, cycling, or cut by the photo's bottom edge: none.
        assert_eq!(
            on_road(&[
                person(170.0, 120.0),
                person(200.0, 130.0),
                person(40.0, 118.0),
                bicycle(40.0, 120.0),
                person(60.0, 159.5)
            ]),
            0
        );
    }

    /// The street with its sandstone paving labelled sidewalk.
    fn sidewalk_street() -> (RgbImage, GrayImage, Intrinsics, GroundPlane) {
        let (img, mut labels, k, plane) = street();
        for (x, _, l) in labels.enumerate_pixels_mut() {
            if x >= 120 && l[0] == Label::Drivable.id() {
                *l = Luma([Label::Walkable.id()]);
            }
        }
        (img, labels, k, plane)
    }

    #[test]
    fn paving_labelled_sidewalk_that_two_cars_stand_on_is_drivable_near_them() {
        let (img, mut labels, k, plane) = sidewalk_street();
        let cars = [car(160.0, 120.0), car(205.0, 135.0)];
        let (groups, n) = apply_vehicles(&img, &mut labels, &k, &plane, &cars);
        assert_eq!(groups, 2);
        assert!(n > 0);
        let at = |x, y| Label::from_id(labels.get_pixel(x, y)[0]).unwrap();
        // Just below each car's wheels; the paving 4 m off stays sidewalk.
        assert_eq!(at(160, 122), Label::Drivable);
        assert_eq!(at(205, 137), Label::Drivable);
        assert_eq!(at(230, 105), Label::Walkable);
    }

    #[test]
    fn one_car_cars_among_people_or_cars_at_the_kerb_keep_the_sidewalk() {
        let (mut img, labels0, k, plane) = sidewalk_street();
        for found in [
            vec![car(160.0, 120.0)],
            vec![car(160.0, 120.0), car(205.0, 135.0), person(185.0, 126.0)],
            // Bicycles parked on the paving, and motorcycles.
            vec![
                standing_box(Class::Motorcycle, 160.0, 120.0, 16.0, 14.0),
                standing_box(Class::Motorcycle, 205.0, 135.0, 16.0, 14.0),
                bicycle(180.0, 128.0),
            ],
            // Cars parked along the kerb, their wheels on the road.
            vec![car(100.0, 120.0), car(95.0, 140.0)],
        ] {
            let mut labels = labels0.clone();
            let (_, n) = apply_vehicles(&img, &mut labels, &k, &plane, &found);
            assert_eq!(n, 0, "{found:?}");
            assert_eq!(labels, labels0);
        }
        // Nor where the sidewalk is the road's own grey: the kerb's cars' pieces run onto it,
        // but their wheels are not on it.
        for (x, y, p) in img.enumerate_pixels_mut() {
            if x >= 120 && y > 90 {
                *p = image::Rgb([70, 72, 75]);
            }
        }
        let mut labels = labels0.clone();
        let cars = [car(100.0, 120.0), car(95.0, 140.0)];
        assert_eq!(apply_vehicles(&img, &mut labels, &k, &plane, &cars).1, 0);
    }

    #[test]
    fn people_walking_together_are_one_group_and_a_chain_of_them_too() {
        let at = |x: f32, z: f32| Vec3::new(x, 1.6, z);
        // A pair, a chain of three 1.5 m apart (4 m end to end), and one alone.
        let feet = [
            at(0.0, 10.0),
            at(1.0, 10.0),
            at(6.0, 10.0),
            at(7.5, 10.0),
            at(9.0, 10.0),
            at(0.0, 20.0),
        ];
        let (of, n) = groups(&feet);
        assert_eq!(n, 3);
        assert_eq!(of[0], of[1]);
        assert!(of[2] == of[3] && of[3] == of[4]);
        assert!(of[0] != of[2] && of[5] != of[0] && of[5] != of[2]);
        assert_eq!(groups(&[]), (vec![], 0));
    }
}
