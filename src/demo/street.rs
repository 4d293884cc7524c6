//! The demo street's layout (demo world: Y up, X across the street, -Z down the street) and its
//! surfaces' procedural materials.

use glam::{Vec2, Vec3};

use super::raytrace::Shape;
use crate::scene::Label;

/// Street dimensions, metres.
pub const ROAD_HALF_WIDTH: f32 = 4.0;
pub const SIDEWALK_OUTER: f32 = 8.0;
pub const CURB_HEIGHT: f32 = 0.04;
pub const STREET_START: f32 = 12.0;
pub const STREET_END: f32 = -135.0;
pub const CROSSWALK_Z: (f32, f32) = (-17.0, -13.0);
pub const LANE_OFFSET: f32 = 2.0;

/// What a primitive is made of.
#[derive(Clone, Copy, Debug)]
pub enum Surface {
    Road,
    Sidewalk,
    Facade { colour: Vec3, seed: u32 },
    Pole,
    Trunk,
    Foliage,
}

impl Surface {
    pub fn label(self, p: Vec3) -> Label {
        match self {
            Surface::Road if in_crosswalk(p.x, p.z) => Label::Crosswalk,
            Surface::Road => Label::Drivable,
            Surface::Sidewalk => Label::Walkable,
            Surface::Facade { .. } => Label::Building,
            Surface::Pole | Surface::Trunk | Surface::Foliage => Label::Obstacle,
        }
    }

    /// Albedo (linear RGB) at a point.
    pub fn albedo(self, p: Vec3, n: Vec3) -> Vec3 {
        match self {
            Surface::Road => road_albedo(p.x, p.z),
            Surface::Sidewalk => sidewalk_albedo(p, n),
            Surface::Facade { colour, seed } => facade_albedo(p, n, colour, seed),
            Surface::Pole => Vec3::splat(0.06),
            Surface::Trunk => Vec3::new(0.12, 0.08, 0.05),
            Surface::Foliage => Vec3::new(0.07, 0.16, 0.04) * (0.75 + 0.5 * noise(p * 3.0)),
        }
    }
}

pub fn in_crosswalk(x: f32, z: f32) -> bool {
    x.abs() < ROAD_HALF_WIDTH && z > CROSSWALK_Z.0 && z < CROSSWALK_Z.1
}

fn road_albedo(x: f32, z: f32) -> Vec3 {
    let grain = 0.85
        + 0.3 * noise(Vec3::new(x * 7.0, 0.0, z * 7.0))
        + 0.08 * noise(Vec3::new(x * 0.3, 1.0, z * 0.3));
    let asphalt = Vec3::new(0.085, 0.085, 0.09) * grain;
    let paint = Vec3::splat(0.62) * (0.9 + 0.1 * noise(Vec3::new(x * 20.0, 2.0, z * 20.0)));
    let stripe = in_crosswalk(x, z)
        && ((x + ROAD_HALF_WIDTH) / 0.5).floor() as i32 % 2 == 0
        && x.abs() < ROAD_HALF_WIDTH - 0.25;
    let centre_dash = x.abs() < 0.07 && z.rem_euclid(9.0) < 3.0 && !in_crosswalk(x, z);
    let edge_line = (x.abs() - (ROAD_HALF_WIDTH - 0.3)).abs() < 0.06;
    let stop_line =
        x > 0.0 && (z - (CROSSWALK_Z.1 + 1.5)).abs() < 0.2 && x < ROAD_HALF_WIDTH - 0.25;
    if stripe || centre_dash || edge_line || stop_line {
        paint
    } else {
        asphalt
    }
}

fn sidewalk_albedo(p: Vec3, n: Vec3) -> Vec3 {
    let curb = p.x.abs() < ROAD_HALF_WIDTH + 0.3 || n.y < 0.5;
    if curb {
        return Vec3::splat(0.32) * (0.9 + 0.2 * noise(p * 9.0));
    }
    // 0.6 m paving slabs with darker joints.
    let (u, v) = (p.x.rem_euclid(0.6), p.z.rem_euclid(0.6));
    let joint = u < 0.02 || v < 0.02;
    let slab = hash2(Vec2::new((p.x / 0.6).floor(), (p.z / 0.6).floor()));
    let base = Vec3::new(0.30, 0.28, 0.26) * (0.88 + 0.2 * slab + 0.08 * noise(p * 12.0));
    if joint { base * 0.6 } else { base }
}

fn facade_albedo(p: Vec3, n: Vec3, colour: Vec3, seed: u32) -> Vec3 {
    // Horizontal coordinate along the facade.
    let along = if n.x.abs() > 0.5 { p.z } else { p.x };
    let wall = colour * (0.9 + 0.15 * noise(p * 4.0 + seed as f32));
    if n.y.abs() > 0.5 {
        return wall * 0.7; // roofs and ledges
    }
    let floor_h = 3.2;
    let bay = 2.6 + (seed % 3) as f32 * 0.3;
    let (fu, fv) = (
        along.rem_euclid(bay) / bay,
        p.y.rem_euclid(floor_h) / floor_h,
    );
    let ground_floor = p.y < floor_h;
    let window = if ground_floor {
        fu > 0.12 && fu < 0.88 && p.y > 0.4 && p.y < 2.6 // shop windows
    } else {
        fu > 0.3 && fu < 0.7 && fv > 0.3 && fv < 0.8
    };
    if window {
        let lit = hash2(Vec2::new(
            (along / bay).floor(),
            (p.y / floor_h).floor() + seed as f32,
        )) > 0.85;
        if lit {
            Vec3::new(0.5, 0.42, 0.25)
        } else {
            Vec3::new(0.04, 0.05, 0.06) * (1.0 + fv)
        }
    } else if p.y < 0.4 {
        wall * 0.55 // plinth
    } else {
        wall
    }
}

/// The street's primitives and their surfaces.
pub fn build() -> (Vec<Shape>, Vec<Surface>) {
    let mut shapes = vec![Shape::Ground];
    let mut surfaces = vec![Surface::Road];
    let mut add = |s: Shape, m: Surface| {
        shapes.push(s);
        surfaces.push(m);
    };
    for side in [-1.0f32, 1.0] {
        let (x0, x1) = ordered(side * ROAD_HALF_WIDTH, side * SIDEWALK_OUTER);
        add(
            Shape::Cuboid {
                min: Vec3::new(x0, -1.0, STREET_END - 20.0),
                max: Vec3::new(x1, CURB_HEIGHT, STREET_START + 20.0),
            },
            Surface::Sidewalk,
        );
        // Buildings: blocks of varied length, height and colour.
        let mut z = STREET_START + 10.0;
        let mut i = 0u32;
        while z > STREET_END {
            let h = hash2(Vec2::new(side, i as f32));
            let len = 9.0 + 12.0 * hash2(Vec2::new(i as f32, side * 3.0));
            let height = 10.0 + 13.0 * h;
            let setback = 0.4 * hash2(Vec2::new(i as f32 * 1.7, side));
            let (bx0, bx1) = ordered(side * (SIDEWALK_OUTER + setback), side * 30.0);
            let palette = [
                Vec3::new(0.55, 0.45, 0.35),
                Vec3::new(0.62, 0.58, 0.50),
                Vec3::new(0.45, 0.25, 0.18),
                Vec3::new(0.70, 0.66, 0.55),
                Vec3::new(0.40, 0.42, 0.45),
            ];
            let colour = palette[((h * 97.0) as usize + i as usize) % palette.len()];
            add(
                Shape::Cuboid {
                    min: Vec3::new(bx0, 0.0, z - len),
                    max: Vec3::new(bx1, height, z),
                },
                Surface::Facade {
                    colour,
                    seed: i * 7 + (side > 0.0) as u32,
                },
            );
            z -= len;
            i += 1;
        }
        // Street lamps along the curb.
        let mut z = -8.0;
        while z > -100.0 {
            let x = side * (ROAD_HALF_WIDTH + 0.6);
            add(
                Shape::Cuboid {
                    min: Vec3::new(x - 0.07, 0.0, z - 0.07),
                    max: Vec3::new(x + 0.07, 5.5, z + 0.07),
                },
                Surface::Pole,
            );
            z -= 20.0;
        }
    }
    // Trees on the left sidewalk.
    for z in [-24.0f32, -44.0, -64.0, -84.0] {
        let x = -6.5;
        add(
            Shape::Cuboid {
                min: Vec3::new(x - 0.15, 0.0, z - 0.15),
                max: Vec3::new(x + 0.15, 3.2, z + 0.15),
            },
            Surface::Trunk,
        );
        add(
            Shape::Sphere {
                centre: Vec3::new(x, 4.6, z),
                radius: 1.8,
            },
            Surface::Foliage,
        );
    }
    // A building closing the street.
    add(
        Shape::Cuboid {
            min: Vec3::new(-40.0, 0.0, STREET_END - 15.0),
            max: Vec3::new(40.0, 19.0, STREET_END),
        },
        Surface::Facade {
            colour: Vec3::new(0.6, 0.52, 0.42),
            seed: 99,
        },
    );
    (shapes, surfaces)
}

fn ordered(a: f32, b: f32) -> (f32, f32) {
    (a.min(b), a.max(b))
}

/// Sky radiance (linear) in a direction.
pub fn sky(d: Vec3) -> Vec3 {
    let t = d.y.clamp(0.0, 1.0).powf(0.6);
    Vec3::new(0.75, 0.82, 0.92).lerp(Vec3::new(0.22, 0.42, 0.78), t)
}

fn hash2(p: Vec2) -> f32 {
    let h = (p.dot(Vec2::new(127.1, 311.7))).sin() * 43758.547;
    h - h.floor()
}

fn hash3(p: Vec3) -> f32 {
    let h = (p.dot(Vec3::new(127.1, 311.7, 74.7))).sin() * 43758.547;
    h - h.floor()
}

/// Smooth value noise in [0, 1).
pub fn noise(p: Vec3) -> f32 {
    let i = p.floor();
    let f = p - i;
    let u = f * f * (Vec3::splat(3.0) - 2.0 * f);
    let c = |dx: f32, dy: f32, dz: f32| hash3(i + Vec3::new(dx, dy, dz));
    let x00 = c(0.0, 0.0, 0.0) + (c(1.0, 0.0, 0.0) - c(0.0, 0.0, 0.0)) * u.x;
    let x10 = c(0.0, 1.0, 0.0) + (c(1.0, 1.0, 0.0) - c(0.0, 1.0, 0.0)) * u.x;
    let x01 = c(0.0, 0.0, 1.0) + (c(1.0, 0.0, 1.0) - c(0.0, 0.0, 1.0)) * u.x;
    let x11 = c(0.0, 1.0, 1.0) + (c(1.0, 1.0, 1.0) - c(0.0, 1.0, 1.0)) * u.x;
    let y0 = x00 + (x10 - x00) * u.y;
    let y1 = x01 + (x11 - x01) * u.y;
    y0 + (y1 - y0) * u.z
}
