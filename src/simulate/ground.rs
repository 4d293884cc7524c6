//! The simulation's [`Ground`] from a scene: BEV grid, lanes and walkable trips in (x, z).

use super::components::Ground;
use super::movers::{Path2, walkable_trips};
use crate::scene::Scene;
use crate::scene::bev::{BevConfig, BevGrid, DRIVABLE, to_sim};

/// Below this drivable area (m^2) a scene is pedestrian-only, as in the paper.
pub const MIN_DRIVABLE_AREA: f32 = 40.0;

pub fn ground_from_scene(scene: &Scene) -> Ground {
    let frame = scene.frame();
    let bev = BevGrid::from_scene(scene, BevConfig::default());
    let pool: Vec<_> = scene
        .meta
        .od_pool
        .iter()
        .map(|&p| to_sim(&frame, p))
        .collect();
    let trips = walkable_trips(&pool, &bev, 4.0);
    let drivable = bev.area(DRIVABLE) >= MIN_DRIVABLE_AREA;
    let (lanes, lane_speed) = if drivable {
        scene
            .meta
            .lanes
            .iter()
            .map(|l| {
                (
                    Path2::new(l.points.iter().map(|&p| to_sim(&frame, p)).collect()),
                    l.speed_limit,
                )
            })
            .unzip()
    } else {
        (Vec::new(), Vec::new())
    };
    if trips.is_empty() {
        tracing::warn!(
            "no straight walkable trip between the scene's origins and destinations: no pedestrians"
        );
    }
    Ground {
        bev,
        lanes,
        lane_speed,
        trips,
    }
}
