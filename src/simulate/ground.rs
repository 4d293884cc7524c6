//! The simulation's [`Ground`]: what the scene's reconstruction says about where people may walk
//! and cars drive, in the ground frame's (x, z).

use std::sync::Arc;

use bevy::prelude::*;

use super::components::SimSettings;
use super::crowd::{CrowdMap, CrowdParams, crossings, point_in_polygon};
use super::eikonal::Grid;
use super::movers::Path2;
use crate::scene::bev::{BevConfig, BevGrid, DRIVABLE, WALKABLE, to_sim};
use crate::scene::lanes::{LaneParams, lanes_from_drivable};
use crate::scene::{Rig, RigView, Scene};

/// Below this drivable area (m^2) a scene is pedestrian-only, as in the paper.
pub const MIN_DRIVABLE_AREA: f32 = 40.0;
/// Side of the crowd's grid cells, metres.
pub const CROWD_CELL: f32 = 0.5;
/// Shortest trip worth walking, metres.
pub const MIN_TRIP: f32 = 4.0;
/// Farthest origin or destination from the camera the crowd walks to, metres.
pub const MAX_REACH: f32 = 60.0;
/// A panorama's BEV grid reaches this far each way from the camera, metres.
pub const PANORAMA_HALF_WIDTH: f32 = 60.0;
/// Cruise speed of lanes found from the drivable region, m/s (30 km/h, a city street).
pub const DEFAULT_SPEED_LIMIT: f32 = 8.3;

/// A lane and the crosswalks on it.
#[derive(Clone, Debug, PartialEq)]
pub struct Lane {
    pub path: Path2,
    pub speed_limit: f32,
    pub crossings: Vec<Crossing>,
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
    /// Each goal's field on the empty ground, for placing people along their way at start-up.
    pub static_potentials: Vec<Vec<f32>>,
    pub lanes: Vec<Lane>,
    /// Crosswalk polygons; each has a traffic light.
    pub crosswalks: Vec<Vec<Vec2>>,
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
        // farthest goal reachable from its origin) where that piece is smaller.
        let mut trips = Vec::new();
        for (o, &origin) in goals.iter().enumerate() {
            let extent = (0..goals.len())
                .filter(|&g| reachable(o, g))
                .map(|g| origin.distance(goals[g]))
                .fold(0.0, f32::max);
            let min_trip = MIN_TRIP.min(0.5 * extent);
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
                }
            })
            .collect();
        Self {
            bev,
            crowd,
            goals,
            trips,
            static_potentials,
            lanes,
            crosswalks,
        }
    }
}

impl Ground {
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
    let pool: Vec<_> = rig
        .views
        .iter()
        .flat_map(|v| v.scene.meta.od_pool.iter().map(|&p| in_world(v, p)))
        .collect();
    let drivable = bev.area(DRIVABLE) >= MIN_DRIVABLE_AREA;
    if !drivable {
        for c in &mut bev.cells {
            if *c & DRIVABLE != 0 {
                *c |= WALKABLE;
            }
        }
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
        lanes_from_drivable(&bev, settings.traffic_side, &LaneParams::default())
            .into_iter()
            .map(|l| (l, DEFAULT_SPEED_LIMIT))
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
    // People walk within reach of their origins and destinations; beyond 60 m the BEV grid is
    // too coarse in the photo to walk on.
    let reach = pool
        .iter()
        .map(|p| p.length())
        .fold(0.0, f32::max)
        .min(MAX_REACH)
        + 2.0;
    let crowd = CrowdMap::from_bev(&bev, CROWD_CELL, reach, &crosswalks, params);
    let ground = Ground::new(bev, crowd, &pool, lanes, crosswalks, params);
    if ground.trips.is_empty() {
        tracing::warn!(
            "no walkable way between the scene's origins and destinations: no pedestrians"
        );
    }
    if !drivable {
        tracing::info!("too little drivable ground: a pedestrian-only scene");
    }
    ground
}
