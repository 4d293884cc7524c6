//! The simulation's [`Ground`]: what the scene's reconstruction says about where people may walk
//! and cars drive, in the ground frame's (x, z).

use std::sync::Arc;

use bevy::prelude::*;

use super::components::SimSettings;
use super::crowd::{CrowdMap, CrowdParams, crossings, point_in_polygon};
use super::eikonal::Grid;
use super::movers::Path2;
use super::plaza::{
    LANE_CLEARANCE, SQUARE_DRIVABLE, SQUARE_RADIUS, open_shared_street, square_pool, square_share,
};
use super::walk_in::{WALK_OUT_OF_FRAME, out_of_view, person_in_view, walk_out_of_frame};
use crate::scene::bev::{BevConfig, BevGrid, CROSSWALK, DRIVABLE, VISIBLE, WALKABLE, to_sim};
use crate::scene::lanes::street_lanes;
pub use crate::scene::limits::{
    DEFAULT_SPEED_LIMIT, MAX_OD_DISTANCE, MAX_REACH, MIN_DRIVABLE_AREA,
};
use crate::scene::street::{SHARED_CLEARANCE, SHARED_MAX_CARS, StreetKind, lane_discomfort};
use crate::scene::{Rig, RigView, Scene};

/// Side of the crowd's grid cells, metres.
pub const CROWD_CELL: f32 = 0.5;
/// Shortest trip worth walking, metres.
pub const MIN_TRIP: f32 = 4.0;
/// Shorter than this no trip is a walk, however small its ground, metres: a person would
/// arrive where they appear (a further-trained model's KITTI 100: three goals half a metre
/// apart where its one sliver of footpath leaves the view, its one walker gone at once).
pub const MIN_WALK: f32 = 2.0;
/// A panorama's BEV grid reaches this far each way from the camera, metres.
pub const PANORAMA_HALF_WIDTH: f32 = 60.0;
/// The most a lane is carried on past an end to take its cars out of the photo's view, metres
/// (an end that stays in view further, towards the horizon or a building, is left as it is).
pub const MAX_LANE_EXTENSION: f32 = 15.0;
/// How far a car reaches from its centre along the lane (half the longest built-in, a van's,
/// and a margin), and how high (a van's roof), metres: a car is out of view when its box is.
const CAR_REACH: f32 = 3.0;
const CAR_TOP: f32 = 2.2;
/// A lane is not carried on past the camera nearer than this, metres: a car's half width, the
/// half width of the car a street camera is often on, and a margin (cars would drive through
/// it, or out from under its bonnet).
const CAMERA_CLEARANCE: f32 = 2.5;
/// The length of a lane's end whose direction it is carried on in, metres.
const END_SPAN: f32 = 10.0;
/// The start-up places no car in view nearer the camera than this on a lane that starts in
/// view, metres (nearer, in the camera's own lane, it would stand big before the camera).
pub const NEAR_ENTRY: f32 = 15.0;
/// New cars do not appear in view nearer the camera than this, metres: farther, a car
/// appearing is a few dozen pixels tall (at 15 m, ~100 px at 720p, a car popping up in the
/// camera's own lane caught the eye).
pub const FAR_ENTRY: f32 = 40.0;

/// Whether a point of a single photo's rig world (y up) shows in the photo.
pub fn photo_shows(rig: &Rig) -> impl Fn(Vec3) -> bool + '_ {
    let (view, scene) = (&rig.views[0], rig.primary());
    let (k, frame) = (scene.meta.intrinsics, scene.frame());
    let (w, h) = (scene.width() as f32, scene.height() as f32);
    move |p: Vec3| {
        crate::scene::geometry::world_to_pixel(&k, &frame, view.from_world(p))
            .is_some_and(|px| px.x >= -0.5 && px.y >= -0.5 && px.x < w && px.y < h)
    }
}

/// Whether a car centred at `at`, heading along `along`, shows in the photo.
pub fn car_in_view(at: Vec2, along: Vec2, visible: &dyn Fn(Vec3) -> bool) -> bool {
    [at, at + along * CAR_REACH, at - along * CAR_REACH]
        .iter()
        .any(|p| {
            [0.0, CAR_TOP]
                .iter()
                .any(|&y| visible(Vec3::new(p.x, y, p.y)))
        })
}

/// Where along `path` a car may first be placed: its beginning where a car there is out of view
/// or at least `near` from the camera, else the first point that far, if the lane runs on for
/// a car's spacing after it.
pub fn entry_of(path: &Path2, visible: &dyn Fn(Vec3) -> bool, near: f32) -> Option<f32> {
    let (start, along) = path.at(0.0);
    if start.length() >= near || !car_in_view(start, along, visible) {
        return Some(0.0);
    }
    let len = path.length();
    let mut s = 0.0;
    while s + super::spawn::CAR_SPACING < len {
        if path.at(s).0.length() >= near {
            return Some(s);
        }
        s += 1.0;
    }
    None
}

/// `lane` carried on straight past each end until a car there is wholly out of view (`visible`
/// says whether a point of the rig's world, y up, shows in the photo), where that takes at most
/// [`MAX_LANE_EXTENSION`] over ground that is road or unseen (`road`) and keeps clear of the
/// camera: cars then drive into the photo from outside it and out of it again, instead of
/// appearing and vanishing where the photo's road begins (at its bottom edge).
pub fn extend_out_of_view(
    lane: &[Vec2],
    visible: &dyn Fn(Vec3) -> bool,
    road: &dyn Fn(Vec2) -> bool,
    camera: Vec2,
) -> Vec<Vec2> {
    if lane.len() < 2 {
        return lane.to_vec();
    }
    // How far past `end` (heading out along `out`) a car's centre must be to be out of view.
    let reach = |end: Vec2, out: Vec2| {
        let mut d = 0.0;
        while car_in_view(end + out * d, out, visible) {
            // Not over ground the photo shows as something else than road (every quarter
            // metre: a BEV cell).
            let over_road = (1..=4).all(|q| road(end + out * (d + 0.25 * q as f32)));
            d += 1.0;
            if d > MAX_LANE_EXTENSION || !over_road {
                return 0.0;
            }
        }
        // Not through the camera: the distance from it to the added piece.
        let t = (camera - end).dot(out).clamp(0.0, d + CAR_REACH);
        if (end + out * t).distance(camera) < CAMERA_CLEARANCE {
            return 0.0;
        }
        d
    };
    let n = lane.len();
    let (out_start, out_end) = (outward(lane.iter()), outward(lane.iter().rev()));
    let (before, after) = (reach(lane[0], out_start), reach(lane[n - 1], out_end));
    let mut out = Vec::with_capacity(n + 2);
    if before > 0.0 {
        out.push(lane[0] + out_start * before);
    }
    out.extend_from_slice(lane);
    if after > 0.0 {
        out.push(lane[n - 1] + out_end * after);
    }
    out
}

/// `lane` without the points at either end that lie on ground the photo shows as sidewalk
/// (`sidewalk`): a lane fit to a road that widens into a junction can run its last metres over
/// the kerb's corner, and its cars drove over it. At least two points are kept.
pub fn trim_off_road(lane: &[Vec2], sidewalk: &dyn Fn(Vec2) -> bool) -> Vec<Vec2> {
    let (mut a, mut b) = (0, lane.len());
    while b - a > 2 && sidewalk(lane[a]) {
        a += 1;
    }
    while b - a > 2 && sidewalk(lane[b - 1]) {
        b -= 1;
    }
    lane[a..b].to_vec()
}

/// The way out past a lane's end, given its points from that end: along its first
/// [`END_SPAN`] (a lane's points near the camera are the least sure, and its first segment
/// alone can be turned far off its line).
fn outward<'a>(mut points: impl Iterator<Item = &'a Vec2>) -> Vec2 {
    let Some(&end) = points.next() else {
        return Vec2::ZERO;
    };
    let mut far = end;
    for &p in points {
        far = p;
        if p.distance(end) >= END_SPAN {
            break;
        }
    }
    (end - far).normalize_or_zero()
}

/// A lane and the crosswalks on it.
#[derive(Clone, Debug, PartialEq)]
pub struct Lane {
    pub path: Path2,
    pub speed_limit: f32,
    pub crossings: Vec<Crossing>,
    /// Past where the start-up places its cars (arc length), if anywhere: its beginning,
    /// unless a car would stand there in plain view near the camera (the lane the camera
    /// itself stands in, which cannot be carried on behind it); then the first point
    /// [`NEAR_ENTRY`] away.
    pub entry: Option<f32>,
    /// Where new cars enter it, if anywhere: its beginning where a car there is out of view
    /// (or far), else the first point [`FAR_ENTRY`] away: in the camera's own lane, cars
    /// ahead drive off and new ones appear only far down the road, as behind a stopped car.
    pub inflow: Option<f32>,
}

/// Where a lane runs over crosswalk `light` (arc lengths).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Crossing {
    pub light: usize,
    pub start: f32,
    pub end: f32,
}

#[derive(Resource, Clone, Debug)]
pub struct Ground {
    pub bev: BevGrid,
    pub crowd: CrowdMap,
    /// Origins and destinations of pedestrians (centres of walkable crowd cells).
    pub goals: Vec<Vec2>,
    /// (origin, destination) goal indices joined by walkable ground.
    pub trips: Vec<(usize, usize)>,
    /// Goals where a person is wholly out of the photo's view (past its frame's edge), where
    /// people come from and go to; the others are stops on their way where their ground has
    /// such a goal. None in a panorama (it sees all round) or a hand-made ground.
    pub hidden: Vec<bool>,
    /// Whether people whose ground has no goal out of view stay on it for a few stops
    /// ([`Stops`](super::components::Stops)) rather than vanish at the first goal they reach:
    /// a photo's or a panorama's ground, where a person vanishing is seen. Hand-made grounds
    /// keep the paper's people, who appear and vanish at their origins and destinations.
    pub linger: bool,
    /// Each goal's field on the empty ground, for placing people along their way at start-up.
    pub static_potentials: Vec<Vec<f32>>,
    pub lanes: Vec<Lane>,
    /// Crosswalk polygons; each has a traffic light.
    pub crosswalks: Vec<Vec<Vec2>>,
    /// The most people its walkable ground holds at once
    /// ([`SimSettings::space_per_person`] each); unlimited on a hand-made ground.
    pub room: usize,
    /// The most cars on its lanes at once (one on a shared street; unlimited elsewhere, where
    /// [`SimSettings::cars`] alone says).
    pub traffic: usize,
}

impl Ground {
    /// Build from a crowd map, origin/destination points, lanes with their speed limits and
    /// crosswalk polygons (all in (x, z)).
    pub fn new(
        bev: BevGrid,
        crowd: CrowdMap,
        od_points: &[Vec2],
        lanes: Vec<(Vec<Vec2>, f32)>,
        crosswalks: Vec<Vec<Vec2>>,
        params: &CrowdParams,
    ) -> Self {
        let mut goals: Vec<Vec2> = Vec::new();
        for p in od_points {
            if let Some(q) = crowd.snap(*p, 1.5)
                && !goals.contains(&q)
            {
                goals.push(q);
            }
        }
        let static_potentials = crowd.static_potentials(&goals, params);
        let reachable = |o: usize, g: usize| {
            o != g
                && crowd
                    .grid
                    .index_of(goals[o])
                    .is_some_and(|k| static_potentials[g][k].is_finite())
        };
        // A trip is at least MIN_TRIP long, or half the extent of its piece of ground (the
        // farthest goal reachable from its origin) where that piece is smaller, but never
        // under MIN_WALK.
        let mut trips = Vec::new();
        for (o, &origin) in goals.iter().enumerate() {
            let extent = (0..goals.len())
                .filter(|&g| reachable(o, g))
                .map(|g| origin.distance(goals[g]))
                .fold(0.0, f32::max);
            let min_trip = MIN_TRIP.min(0.5 * extent).max(MIN_WALK);
            for (g, &goal) in goals.iter().enumerate() {
                if reachable(o, g) && origin.distance(goal) >= min_trip {
                    trips.push((o, g));
                }
            }
        }
        let lanes = lanes
            .into_iter()
            .filter(|(pts, _)| pts.len() >= 2)
            .map(|(pts, speed_limit)| {
                let path = Path2::new(pts);
                let crossings = crossings_of(&path, &crosswalks);
                Lane {
                    path,
                    speed_limit,
                    crossings,
                    entry: Some(0.0),
                    inflow: Some(0.0),
                }
            })
            .collect();
        let hidden = vec![false; goals.len()];
        Self {
            bev,
            crowd,
            goals,
            trips,
            hidden,
            linger: false,
            static_potentials,
            lanes,
            crosswalks,
            room: usize::MAX,
            traffic: usize::MAX,
        }
    }

    /// The walkable ground people can reach from their goals, square metres.
    pub fn walkable_area(&self) -> f32 {
        let cells = (0..self.crowd.grid.len())
            .filter(|&k| {
                self.crowd.walkable[k] && self.static_potentials.iter().any(|p| p[k].is_finite())
            })
            .count();
        cells as f32 * self.crowd.grid.cell * self.crowd.grid.cell
    }
}

/// How many people `area` square metres of walkable ground hold at `space_per_person` each (at
/// least one; unlimited where `space_per_person` is not positive).
pub fn room_for(area: f32, space_per_person: f32) -> usize {
    if space_per_person > 0.0 {
        ((area / space_per_person).round() as usize).max(1)
    } else {
        usize::MAX
    }
}

impl Ground {
    /// Trips from goal `g` to a goal out of view.
    pub fn exits_from(&self, g: usize) -> impl Iterator<Item = usize> + '_ {
        self.trips
            .iter()
            .filter(move |&&(o, d)| o == g && self.hidden[d])
            .map(|&(_, d)| d)
    }

    /// Where a person lingering at goal `g` walks on to: its trips' other ends (all in view:
    /// a lingering person's ground has no goal out of view).
    pub fn stops_from(&self, g: usize) -> impl Iterator<Item = usize> + '_ {
        self.trips
            .iter()
            .filter(move |&&(o, d)| o == g && d != g)
            .map(|&(_, d)| d)
    }

    /// Whether people come from and go to goal `g` (appear and vanish there): where it is out
    /// of view, or its ground has no goal out of view to walk to (people then come and go in
    /// view, as there is nowhere else); else it is a stop on their way.
    pub fn comes_and_goes(&self, g: usize) -> bool {
        self.hidden[g] || self.exits_from(g).next().is_none()
    }

    /// A hand-made ground (tests, benchmarks, scripted scenes): `grid` walkable where
    /// `walkable` says, crosswalk cells where a polygon of `crosswalks` contains them.
    pub fn from_mask(
        grid: Grid,
        walkable: impl Fn(Vec2) -> bool,
        goals: &[Vec2],
        lanes: Vec<(Vec<Vec2>, f32)>,
        crosswalks: Vec<Vec<Vec2>>,
        params: &CrowdParams,
    ) -> Self {
        let mask: Vec<bool> = (0..grid.len())
            .map(|k| walkable(grid.center_of(k)))
            .collect();
        let crowd = CrowdMap::new(grid, mask, crossings(&grid, &crosswalks), params);
        let bev = BevGrid::empty(grid.origin, grid.cell, UVec2::ONE);
        Self::new(bev, crowd, goals, lanes, crosswalks, params)
    }
}

/// The stretches of `path` inside each crosswalk, sampled every 10 cm.
pub fn crossings_of(path: &Path2, crosswalks: &[Vec<Vec2>]) -> Vec<Crossing> {
    let mut out = Vec::new();
    for (light, poly) in crosswalks.iter().enumerate() {
        let n = (path.length() / 0.1).ceil() as usize;
        let inside: Vec<f32> = (0..=n)
            .map(|i| i as f32 * 0.1)
            .filter(|&s| point_in_polygon(path.at(s).0, poly))
            .collect();
        if let (Some(&start), Some(&end)) = (inside.first(), inside.last()) {
            out.push(Crossing { light, start, end });
        }
    }
    out.sort_by(|a, b| a.start.total_cmp(&b.start));
    out
}

/// The ground of a scene: the BEV grid, the crowd's map within reach of the origins and
/// destinations, and lanes (the scene's own, else found in its drivable region). A scene with
/// too little drivable ground is pedestrian-only and its road is walkable, as in the paper.
pub fn ground_from_scene(scene: &Scene, settings: &SimSettings) -> Ground {
    ground_from_rig(&Rig::single(Arc::new(scene.clone())), settings)
}

/// The ground of a rig: [`ground_from_scene`] over every view at once. A panorama's BEV grid is
/// a square around the camera, its origins, destinations and crosswalks those of all its faces,
/// and its lanes are found in the whole drivable region, so that the road runs on through the
/// faces' seams (the faces' own lanes end at them).
pub fn ground_from_rig(rig: &Rig, settings: &SimSettings) -> Ground {
    let params = &settings.crowd;
    let config = if rig.is_panorama() {
        BevConfig {
            half_width: PANORAMA_HALF_WIDTH,
            ..BevConfig::default()
        }
    } else {
        BevConfig::default()
    };
    let mut bev = BevGrid::from_rig(rig, config);
    let in_world = |v: &RigView, p: Vec3| v.xz_to_world(to_sim(&v.scene.frame(), p));
    let mut pool: Vec<_> = rig
        .views
        .iter()
        .flat_map(|v| v.scene.meta.od_pool.iter().map(|&p| in_world(v, p)))
        .collect();
    // A square paved like road all round the camera is walked on, not driven across.
    let square = square_share(&bev);
    let on_square = square.is_some_and(|s| s >= SQUARE_DRIVABLE);
    if let Some(share) = square {
        tracing::debug!(
            "road: {:.0}% of the ground seen within {SQUARE_RADIUS} m",
            100.0 * share
        );
    }
    // A path (gravel, dirt) or a pedestrian place (a piazza its people stand all over) the
    // label map calls road: no car drives it, people walk all of it.
    let street_kind = rig.primary().meta.street;
    let path = street_kind.car_free();
    if path {
        tracing::info!(
            "the ground is {}: pedestrians only, on all of it",
            if street_kind == StreetKind::Path {
                "an unpaved path"
            } else {
                "a pedestrian place"
            }
        );
    }
    let drivable = !on_square && !path && bev.area(DRIVABLE) >= MIN_DRIVABLE_AREA;
    // Too little road to drive is walked (a sidewalk the model calls road), unless the photo's
    // own cars stand on it and none of its people: the road in front of a parked taxi, its far
    // sidewalk a sliver behind it, is still a road.
    let in_use = !drivable && !on_square && !path && rig.primary().meta.traffic_on_road;
    if in_use {
        tracing::info!(
            "too little drivable ground to drive, but the photo's own vehicles stand on it and \
             none of its people: a road, neither driven nor walked"
        );
    }
    // A shared street (no painted lines, no sidewalk): people walk all of its paving.
    let street = if drivable {
        rig.primary().meta.street
    } else {
        StreetKind::Road
    };
    let shared = street == StreetKind::Shared;
    if on_square {
        tracing::info!(
            "the camera stands on a square paved like road ({:.0}% of the ground seen within \
             {SQUARE_RADIUS} m is road): pedestrians only, on all of it",
            100.0 * square.unwrap_or(1.0)
        );
    }
    if !drivable && !in_use {
        for c in &mut bev.cells {
            if *c & DRIVABLE != 0 {
                *c |= WALKABLE;
            }
        }
        // The scene's pool was drawn on its walkable ground alone: where that had no room
        // (a sidewalk the model calls road, too small to drive), the ground now walked gets
        // goals of its own.
        if pool.len() < 2 {
            pool = crate::scene::od_pool::scene_od_pool(&bev);
        }
    }
    if on_square || path {
        // Origins and destinations across the square or the path, not only on its sidewalk
        // patches (a park's avenue has a verge's scraps, where its crowd would gather).
        pool = square_pool(&mut bev, 12);
    }
    let crosswalks: Vec<Vec<Vec2>> = if drivable {
        rig.views
            .iter()
            .flat_map(|v| {
                v.scene
                    .meta
                    .crosswalks
                    .iter()
                    .map(|c| c.polygon.iter().map(|&p| in_world(v, p)).collect())
            })
            .collect()
    } else {
        Vec::new()
    };
    let scene = rig.primary();
    let lanes: Vec<(Vec<Vec2>, f32)> = if !drivable {
        Vec::new()
    } else if rig.is_panorama() || scene.meta.lanes.is_empty() {
        street_lanes(&bev, settings.traffic_side, street)
            .into_iter()
            .map(|l| (l, street.speed_limit()))
            .collect()
    } else {
        scene
            .meta
            .lanes
            .iter()
            .map(|l| {
                (
                    l.points
                        .iter()
                        .map(|&p| in_world(&rig.views[0], p))
                        .collect(),
                    l.speed_limit,
                )
            })
            .collect()
    };
    // A photo's lanes and sidewalks run on out of its view, and new cars start only where they
    // are not seen appearing (a panorama sees all round: its lanes end at the BEV grid's edge,
    // 60 m away).
    let shows = (!rig.is_panorama()).then(|| photo_shows(rig));
    // Road, or ground the photo does not show.
    let road = |p: Vec2| {
        let f = bev.flags_at(p);
        f & VISIBLE == 0 || f & (DRIVABLE | CROSSWALK) != 0
    };
    let lanes: Vec<(Vec<Vec2>, f32)> = match &shows {
        Some(visible) => lanes
            .into_iter()
            .map(|(l, v)| {
                let l = trim_off_road(&l, &|p| {
                    let f = bev.flags_at(p);
                    f & VISIBLE != 0 && f & WALKABLE != 0 && f & (DRIVABLE | CROSSWALK) == 0
                });
                let carried = extend_out_of_view(&l, visible, &road, Vec2::ZERO);
                if carried.len() > l.len() {
                    tracing::debug!(
                        "lane from {} to {} carried on: from {} to {}",
                        l[0],
                        l[l.len() - 1],
                        carried[0],
                        carried[carried.len() - 1]
                    );
                }
                (carried, v)
            })
            .collect(),
        None => lanes,
    };
    let paths: Vec<Path2> = (lanes.iter())
        .filter(|(l, _)| l.len() >= 2)
        .map(|(l, _)| Path2::new(l.clone()))
        .collect();
    // People keep this far from lanes' centrelines where they walk off the sidewalks.
    let clearance = if shared {
        SHARED_CLEARANCE
    } else {
        LANE_CLEARANCE
    };
    let near_lane = |p: Vec2| paths.iter().any(|l| l.project(p).1 <= clearance);
    // A shared street (a lane, a piazza, a pedestrian street paved like road): people walk on
    // its paving, between origins and destinations off its lanes. A road with painted lines
    // and no sidewalk in reach gets nobody on it (KITTI's, beside a tram's track bed).
    if shared {
        let opened = open_shared_street(&mut bev, &near_lane, &mut pool);
        tracing::info!(
            "a shared street: people walk on its paving ({:.0} m2 opened), keeping to its edges",
            opened as f32 * bev.cell * bev.cell
        );
    }
    if let Some(visible) = &shows {
        // Not onto a lane carried on out of view: its cars would stop there for people.
        let added = walk_out_of_frame(&mut bev, visible, &near_lane, WALK_OUT_OF_FRAME);
        tracing::debug!("walkable ground carried on out of the frame: {added} cells");
    }
    // The ground walked between a pool's origins and destinations, and the room it leaves.
    let walk_between = |mut pool: Vec<Vec2>, bev: &BevGrid, lanes| {
        if let Some(visible) = &shows {
            let hidden = |pool: &[Vec2]| {
                pool.iter()
                    .filter(|&&p| !person_in_view(p, visible))
                    .count()
            };
            let before = hidden(&pool);
            // Out of view wherever the goal's crowd cell and its arrival radius put a person.
            let margin = params.goal_radius + CROWD_CELL * std::f32::consts::FRAC_1_SQRT_2;
            for p in &mut pool {
                *p = out_of_view(*p, bev, visible, WALK_OUT_OF_FRAME, margin);
            }
            tracing::debug!(
                "origins out of view: {before} -> {} of {}",
                hidden(&pool),
                pool.len()
            );
        }
        // People walk within reach of their origins and destinations; beyond 60 m the BEV
        // grid is too coarse in the photo to walk on.
        let reach = pool
            .iter()
            .map(|p| p.length())
            .fold(0.0, f32::max)
            .min(MAX_REACH)
            + 2.0;
        let mut crowd = CrowdMap::from_bev(bev, CROWD_CELL, reach, &crosswalks, params);
        if shared {
            // The middle of the paving is the cars': people keep to its edges when they can.
            for k in 0..crowd.grid.len() {
                let c = crowd.grid.center_of(k);
                let d = paths
                    .iter()
                    .map(|l| l.project(c).1)
                    .fold(f32::INFINITY, f32::min);
                crowd.edge[k] = crowd.edge[k].max(lane_discomfort(d, SHARED_CLEARANCE));
            }
        }
        let mut ground = Ground::new(bev.clone(), crowd, &pool, lanes, crosswalks.clone(), params);
        ground.linger = true;
        // No trip to walk (no walkable ground in reach): room for nobody.
        ground.room = if ground.trips.is_empty() {
            0
        } else {
            room_for(ground.walkable_area(), settings.space_per_person)
        };
        if shared {
            ground.traffic = SHARED_MAX_CARS;
        }
        ground
    };
    let mut ground = walk_between(pool.clone(), &bev, lanes.clone());
    // Too little ground near the camera for the crowd asked (KITTI 100: a traffic island, its
    // footpath 48 m off): more origins and destinations, out to the farthest walkable ground
    // (the near ones kept, with their ways in and out of view).
    if ground.room < settings.pedestrians && !on_square {
        let far: Vec<Vec2> = crate::scene::od_pool::od_pool(&bev, 12, MAX_REACH)
            .into_iter()
            .filter(|p| p.length() > MAX_OD_DISTANCE)
            .collect();
        if !far.is_empty() {
            let farther = walk_between([pool, far].concat(), &bev, lanes);
            if farther.room > ground.room {
                tracing::info!(
                    "little walkable ground within {MAX_OD_DISTANCE} m: people walk out to \
                     {MAX_REACH} m ({} people's room instead of {})",
                    farther.room,
                    ground.room
                );
                ground = farther;
            }
        }
    }
    let area = ground.walkable_area();
    if ground.room < settings.pedestrians {
        tracing::info!(
            "{area:.0} m2 of walkable ground holds {} people at {} m2 each ({} asked for; \
             --space-per-person sets the space)",
            ground.room,
            settings.space_per_person,
            settings.pedestrians
        );
    }
    if let Some(visible) = &shows {
        ground.hidden = ground
            .goals
            .iter()
            .map(|&g| !person_in_view(g, visible))
            .collect();
        for lane in &mut ground.lanes {
            lane.entry = entry_of(&lane.path, visible, NEAR_ENTRY);
            lane.inflow = entry_of(&lane.path, visible, FAR_ENTRY);
            tracing::debug!(
                "lane from {} ({:.0} m long): cars from {:?} m at start, new cars at {:?} m",
                lane.path.at(0.0).0,
                lane.path.length(),
                lane.entry,
                lane.inflow
            );
        }
    }
    if ground.trips.is_empty() {
        tracing::warn!(
            "no walkable way between the scene's origins and destinations: no pedestrians"
        );
    }
    if !drivable && !in_use {
        tracing::info!("too little drivable ground: a pedestrian-only scene");
    }
    ground
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A camera at the origin, 1.6 m up, looking along -z with a 60-degree cone: a point shows
    /// when it is ahead and within the cone.
    fn cone(p: Vec3) -> bool {
        let d = Vec3::new(p.x, p.y - 1.6, p.z);
        -d.z > 0.5 && d.x.abs() < -d.z * 0.6 && d.y.abs() < -d.z * 0.45
    }

    #[test]
    fn a_lane_starting_in_view_is_carried_back_until_a_car_there_is_out_of_view() {
        // Heading away from the camera from 6 m ahead to 50 m, a lane to its right.
        let lane = [Vec2::new(3.0, -6.0), Vec2::new(3.0, -50.0)];
        let out = extend_out_of_view(&lane, &cone, &|_| true, Vec2::ZERO);
        let start = out[0];
        assert!(start.y > -6.0, "carried back towards the camera: {start}");
        // A car's whole box there is out of view, and a step further in it would not be.
        for y in [0.0, CAR_TOP] {
            for dz in [-CAR_REACH, 0.0, CAR_REACH] {
                assert!(!cone(Vec3::new(start.x, y, start.y + dz)));
            }
        }
        let nearer = start - Vec2::new(0.0, 1.0);
        assert!(
            [0.0, CAR_TOP].iter().any(|&y| {
                [-CAR_REACH, 0.0, CAR_REACH]
                    .iter()
                    .any(|dz| cone(Vec3::new(nearer.x, y, nearer.y + dz)))
            }),
            "no further than needed"
        );
        // The far end stays in view for more than MAX_LANE_EXTENSION: left where it was.
        assert_eq!(*out.last().unwrap(), lane[1]);
        assert_eq!(&out[1..], &lane);
    }

    #[test]
    fn an_oncoming_lane_is_carried_on_past_its_near_end_but_not_through_the_camera() {
        let lane = [Vec2::new(-3.0, -50.0), Vec2::new(-3.0, -6.0)];
        let out = extend_out_of_view(&lane, &cone, &|_| true, Vec2::ZERO);
        assert_eq!(out.len(), 3);
        assert_eq!(out[0], lane[0]);
        assert!(out[2].y > -6.0 && out[2].x == -3.0);
        // Nor over ground the photo shows as something else than road (pavement from 5 m in).
        let pavement_near = |p: Vec2| p.y < -5.0;
        assert_eq!(
            extend_out_of_view(&lane, &cone, &pavement_near, Vec2::ZERO),
            lane.to_vec()
        );
        // The lane the camera stands in is not carried on through it.
        let own = [Vec2::new(0.5, -6.0), Vec2::new(0.5, -50.0)];
        assert_eq!(
            extend_out_of_view(&own, &cone, &|_| true, Vec2::ZERO),
            own.to_vec()
        );
        // Nor is it where its first metres turn across the camera's way (a lane's points near
        // the camera are the least sure): it is carried on along its line, not its first step.
        let kinked = [
            Vec2::new(1.5, -5.0),
            Vec2::new(0.6, -7.0),
            Vec2::new(0.5, -20.0),
            Vec2::new(0.4, -50.0),
        ];
        assert_eq!(
            extend_out_of_view(&kinked, &cone, &|_| true, Vec2::ZERO),
            kinked.to_vec()
        );
        // Wholly out of view already: nothing to add.
        let behind = [Vec2::new(0.0, 5.0), Vec2::new(0.0, 20.0)];
        assert_eq!(
            extend_out_of_view(&behind, &cone, &|_| true, Vec2::ZERO),
            behind.to_vec()
        );
    }

    #[test]
    fn a_lane_end_over_the_kerb_is_trimmed() {
        // A lane from 3 m to 40 m ahead whose near two points are over a sidewalk corner.
        let lane: Vec<Vec2> = (0..=10)
            .map(|i| Vec2::new(4.0, -3.0 - 3.7 * i as f32))
            .collect();
        let corner = |p: Vec2| p.y > -8.0;
        let trimmed = trim_off_road(&lane, &corner);
        assert_eq!(trimmed, lane[2..].to_vec());
        // All over the sidewalk: two points stay (the caller keeps the lane).
        assert_eq!(trim_off_road(&lane, &|_| true).len(), 2);
        assert_eq!(trim_off_road(&lane, &|_| false), lane);
    }

    #[test]
    fn new_cars_start_out_of_view_or_far_from_the_camera() {
        // The camera's own lane, from 4 m ahead: cars placed 15 m away, new ones 40 m away.
        let own = Path2::new(vec![Vec2::new(0.5, -4.0), Vec2::new(0.5, -70.0)]);
        for near in [NEAR_ENTRY, FAR_ENTRY] {
            let s = entry_of(&own, &cone, near).unwrap();
            assert!((own.at(s).0.length() - near).abs() < 1.0, "{s}");
        }
        // A lane carried on out of view: at its beginning.
        let side = extend_out_of_view(
            &[Vec2::new(3.0, -6.0), Vec2::new(3.0, -50.0)],
            &cone,
            &|_| true,
            Vec2::ZERO,
        );
        assert_eq!(entry_of(&Path2::new(side), &cone, FAR_ENTRY), Some(0.0));
        // Too short past 15 m for a car's spacing: none.
        let short = Path2::new(vec![Vec2::new(0.5, -4.0), Vec2::new(0.5, -20.0)]);
        assert_eq!(entry_of(&short, &cone, NEAR_ENTRY), None);
    }
}
