//! The built-in cars: low-poly bodies of real proportions (hatchback, sedan, van, taxi), each a
//! side profile extruded across its width, its sides bulged (drawn in at the sill and at the
//! shoulder, smooth-shaded, so they shade and reflect in a gradient) and wheel arches cut out
//! of them, a greenhouse whose windows are glass panes in painted frames (pillars, the roof's
//! edge, the sill) under a painted roof, body-coloured bumpers, a grille, number
//! plates, lights, mirrors and
//! four wheels whose clip `Drive` turns them once per cycle. Facing +Z, wheels on y = 0.
//!
//! The body colour is the material `paint`, so each spawned car can be given its own (a taxi's
//! is `livery`: it keeps its yellow); the
//! animation's `extras.wheel_radius` tells the player how fast to turn the wheels.

use std::f32::consts::TAU;

use serde_json::json;

use super::glb::{GlbBuilder, MeshData, quat_x};

/// Duration of the wheel clip (one full turn), seconds.
pub const CYCLE_SECONDS: f32 = 1.0;

/// A car's dimensions (metres) and look.
#[derive(Clone, Copy, Debug)]
pub struct CarShape {
    pub name: &'static str,
    pub length: f32,
    pub width: f32,
    pub height: f32,
    /// Height of the belt line (where the glass starts).
    pub belt: f32,
    pub wheelbase: f32,
    pub wheel_radius: f32,
    /// Lower body side profile (z from the front bumper back, y), clockwise from the front
    /// bottom, as fractions of the length and of the belt height.
    pub body: &'static [[f32; 2]],
    /// Greenhouse profile over the belt: windscreen base, roof front, roof rear, rear glass
    /// base, as fractions of the length (z from the front).
    pub glass: [f32; 4],
    /// Default paint (linear RGB).
    pub paint: [f32; 3],
    /// A roof sign (taxi).
    pub sign: bool,
}

const HATCH_BODY: &[[f32; 2]] = &[
    [0.0, 0.25],
    [0.0, 0.72],
    [0.04, 0.85],
    [0.22, 1.0],
    [0.97, 1.0],
    [1.0, 0.9],
    [1.0, 0.25],
];
const SEDAN_BODY: &[[f32; 2]] = &[
    [0.0, 0.25],
    [0.0, 0.7],
    [0.03, 0.82],
    [0.25, 1.0],
    [0.8, 1.0],
    [0.99, 0.96],
    [1.0, 0.85],
    [1.0, 0.25],
];
const VAN_BODY: &[[f32; 2]] = &[
    [0.0, 0.22],
    [0.0, 0.8],
    [0.05, 0.95],
    [0.14, 1.0],
    [1.0, 1.0],
    [1.0, 0.22],
];

const SEDAN: CarShape = CarShape {
    name: "sedan",
    length: 4.7,
    width: 1.82,
    height: 1.44,
    belt: 0.88,
    wheelbase: 2.8,
    wheel_radius: 0.32,
    body: SEDAN_BODY,
    glass: [0.3, 0.45, 0.68, 0.8],
    paint: [0.03, 0.06, 0.16],
    sign: false,
};

/// The built-in cars, in the order agents draw them.
pub const SHAPES: [CarShape; 4] = [
    CarShape {
        name: "hatchback",
        length: 4.05,
        width: 1.76,
        height: 1.46,
        belt: 0.9,
        wheelbase: 2.55,
        wheel_radius: 0.31,
        body: HATCH_BODY,
        glass: [0.3, 0.5, 0.9, 0.98],
        paint: [0.45, 0.03, 0.025],
        sign: false,
    },
    SEDAN,
    CarShape {
        name: "van",
        length: 5.0,
        width: 1.95,
        height: 1.98,
        belt: 1.05,
        wheelbase: 3.1,
        wheel_radius: 0.34,
        body: VAN_BODY,
        glass: [0.14, 0.27, 0.99, 0.995],
        paint: [0.75, 0.75, 0.75],
        sign: false,
    },
    // A sedan in taxi yellow with a roof sign.
    CarShape {
        name: "taxi",
        paint: [0.8, 0.55, 0.02],
        sign: true,
        ..SEDAN
    },
];

/// The first built-in car (the hatchback), for tests and as the simplest example.
pub fn generate() -> Vec<u8> {
    build(&SHAPES[0])
}

/// A wheel arch cut out of the body's sides: a circle about the wheel's centre (z, y), of
/// radius `r` (the tyre's and a gap).
#[derive(Clone, Copy, Debug)]
struct Arch {
    z: f32,
    y: f32,
    r: f32,
}

impl Arch {
    /// The arch's top at `z`, where it is over the wheel.
    fn top(&self, z: f32) -> Option<f32> {
        let d = z - self.z;
        (d.abs() < self.r).then(|| self.y + (self.r * self.r - d * d).sqrt())
    }
}

/// Where a vertical line at `z` crosses a convex profile: its lowest and highest y.
fn span_at(profile: &[[f32; 2]], z: f32) -> Option<(f32, f32)> {
    let n = profile.len();
    let mut ys = Vec::new();
    for i in 0..n {
        let (p, q) = (profile[i], profile[(i + 1) % n]);
        let (lo, hi) = order(p[0], q[0]);
        if z < lo || z > hi {
            continue;
        }
        if hi - lo < 1e-6 {
            // A vertical edge: both its ends.
            ys.extend([p[1], q[1]]);
        } else {
            ys.push(p[1] + (q[1] - p[1]) * (z - p[0]) / (q[0] - p[0]));
        }
    }
    let lo = ys.iter().copied().reduce(f32::min)?;
    let hi = ys.iter().copied().reduce(f32::max)?;
    Some((lo, hi))
}

/// A body's cross-section: its half width by height. The sides bulge out at `widest` (a
/// fraction of the height) and are drawn in by `tuck` at the bottom and `tumble` at the top
/// (metres), so they catch the light and the photo's horizon in a gradient as a car's do.
#[derive(Clone, Copy, Debug)]
struct Section {
    half_width: f32,
    y_lo: f32,
    y_hi: f32,
    widest: f32,
    tuck: f32,
    tumble: f32,
}

impl Section {
    fn t(&self, y: f32) -> f32 {
        ((y - self.y_lo) / (self.y_hi - self.y_lo).max(1e-6)).clamp(0.0, 1.0)
    }

    /// Half width at height `y`.
    fn half(&self, y: f32) -> f32 {
        let t = self.t(y);
        if t < self.widest {
            self.half_width - self.tuck * ((self.widest - t) / self.widest).powi(2)
        } else {
            self.half_width - self.tumble * ((t - self.widest) / (1.0 - self.widest)).powi(2)
        }
    }

    /// d half / d y at `y`.
    fn slope(&self, y: f32) -> f32 {
        let (t, dt) = (self.t(y), 1.0 / (self.y_hi - self.y_lo).max(1e-6));
        if t < self.widest {
            2.0 * self.tuck * (self.widest - t) / (self.widest * self.widest) * dt
        } else {
            -2.0 * self.tumble * (t - self.widest) / ((1.0 - self.widest).powi(2)) * dt
        }
    }

    /// The outward normal of the side `side` (+1 or -1 in x) at height `y`.
    fn normal(&self, y: f32, side: f32) -> [f32; 3] {
        let (nx, ny) = (side, -self.slope(y));
        let len = (nx * nx + ny * ny).sqrt();
        [nx / len, ny / len, 0.0]
    }
}

/// Rows a side's strip is cut into, bottom to top, so its bulge is curved.
const SIDE_ROWS: usize = 5;

/// A body's corners seen from above: quarter circles of `radius` where the sides turn into the
/// front (at z = `front`) and the rear (z = `rear`).
#[derive(Clone, Copy, Debug)]
struct Plan {
    front: f32,
    rear: f32,
    radius: f32,
}

/// Steps of a plan corner's quarter circle.
const CORNER_STEPS: usize = 4;

impl Plan {
    #[cfg(test)]
    const SQUARE: Plan = Plan {
        front: 0.0,
        rear: 0.0,
        radius: 0.0,
    };

    /// How far into a corner `z` is (0 at its start, `radius` at the end), with the end's
    /// sign: + toward the front, - toward the rear.
    fn depth_in_corner(&self, z: f32) -> (f32, f32) {
        if self.radius <= 0.0 {
            return (0.0, 1.0);
        }
        let f = z - (self.front - self.radius);
        let r = (self.rear + self.radius) - z;
        if f > 0.0 {
            (f.min(self.radius), 1.0)
        } else if r > 0.0 {
            (r.min(self.radius), -1.0)
        } else {
            (0.0, 1.0)
        }
    }

    /// How far the sides are drawn in at `z`.
    fn inset(&self, z: f32) -> f32 {
        let (u, _) = self.depth_in_corner(z);
        if u <= 0.0 {
            return 0.0;
        }
        self.radius - (self.radius * self.radius - u * u).max(0.0).sqrt()
    }

    /// A side's outward normal `n` (facing +-x) turned toward the end at `z`.
    fn turn(&self, n: [f32; 3], z: f32) -> [f32; 3] {
        let (u, end) = self.depth_in_corner(z);
        if u <= 0.0 {
            return n;
        }
        let sin = (u / self.radius).min(1.0);
        let cos = (1.0 - sin * sin).max(0.0).sqrt();
        let v = [n[0] * cos, n[1], end * n[0].abs() * sin];
        let len = dot(v, v).sqrt().max(1e-6);
        v.map(|c| c / len)
    }

    /// Where the corners' quarter circles are sampled.
    fn samples(&self) -> Vec<f32> {
        if self.radius <= 0.0 {
            return vec![];
        }
        (0..=CORNER_STEPS)
            .flat_map(|k| {
                let u = self.radius
                    * (std::f32::consts::FRAC_PI_2 * k as f32 / CORNER_STEPS as f32).sin();
                [self.front - self.radius + u, self.rear + self.radius - u]
            })
            .collect()
    }
}

/// Extrude a convex side profile (points (z, y), in order) across the width `w`, its cross
/// section bulged and drawn in as `Section` says (`tuck`, `tumble`, metres), its corners
/// rounded in plan as `plan` says, its sides cut by `arches`. The band around the profile is
/// smooth across gentle joints.
fn extrude(
    mesh: &mut MeshData,
    profile: &[[f32; 2]],
    w: f32,
    tuck_tumble: (f32, f32),
    plan: Plan,
    arches: &[Arch],
) -> Section {
    let y_lo = profile.iter().map(|p| p[1]).fold(f32::INFINITY, f32::min);
    let y_hi = profile
        .iter()
        .map(|p| p[1])
        .fold(f32::NEG_INFINITY, f32::max);
    extrude_over(mesh, profile, w, tuck_tumble, plan, arches, (y_lo, y_hi))
}

/// [`extrude`] with the cross-section's curve running over the heights `y_lo..y_hi` rather
/// than the profile's own: a pane cut from a larger profile then follows that profile's sides.
fn extrude_over(
    mesh: &mut MeshData,
    profile: &[[f32; 2]],
    w: f32,
    (tuck, tumble): (f32, f32),
    plan: Plan,
    arches: &[Arch],
    (y_lo, y_hi): (f32, f32),
) -> Section {
    let section = Section {
        half_width: 0.5 * w,
        y_lo,
        y_hi,
        widest: if tuck > 0.0 { 0.45 } else { 1e-3 },
        tuck,
        tumble,
    };
    let at = |p: [f32; 2], side: f32| [side * (section.half(p[1]) - plan.inset(p[0])), p[1], p[0]];
    let n_points = profile.len();
    let (z_min, z_max) = profile
        .iter()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |m, p| {
            (m.0.min(p[0]), m.1.max(p[0]))
        });
    // Vertical strips from the profile's bottom (or an arch's top) to its top, at the profile's
    // corners, along each arch and round the plan's corners, each cut into rows.
    let mut zs: Vec<f32> = profile.iter().map(|p| p[0]).collect();
    zs.extend(
        plan.samples()
            .into_iter()
            .filter(|z| *z > z_min && *z < z_max),
    );
    for a in arches {
        zs.extend((0..=ARCH_STEPS).map(|i| a.z - a.r + 2.0 * a.r * i as f32 / ARCH_STEPS as f32));
    }
    zs.sort_by(f32::total_cmp);
    zs.dedup_by(|a, b| (*a - *b).abs() < 1e-4);
    let column = |z: f32| {
        span_at(profile, z).map(|(lo, hi)| {
            let cut = arches.iter().filter_map(|a| a.top(z)).fold(lo, f32::max);
            (cut.min(hi), hi)
        })
    };
    for pair in zs.windows(2) {
        let (Some((lo0, hi0)), Some((lo1, hi1))) = (column(pair[0]), column(pair[1])) else {
            continue;
        };
        for side in [1.0f32, -1.0] {
            for r in 0..SIDE_ROWS {
                let (f0, f1) = (
                    r as f32 / SIDE_ROWS as f32,
                    (r + 1) as f32 / SIDE_ROWS as f32,
                );
                let y = |lo: f32, hi: f32, f: f32| lo + (hi - lo) * f;
                let ys = [
                    y(lo0, hi0, f0),
                    y(lo1, hi1, f0),
                    y(lo1, hi1, f1),
                    y(lo0, hi0, f1),
                ];
                let zq = [pair[0], pair[1], pair[1], pair[0]];
                let q: [[f32; 3]; 4] = std::array::from_fn(|i| at([zq[i], ys[i]], side));
                let n: [[f32; 3]; 4] =
                    std::array::from_fn(|i| plan.turn(section.normal(ys[i], side), zq[i]));
                add_facing_smooth(mesh, q, n, [side, 0.0, 0.0]);
            }
        }
    }
    // The band around the profile; outward is away from the profile's centre. Where two
    // segments meet at less than SMOOTH_DEG the band is shaded smooth across the joint (a
    // bonnet rounding into the front), else the edge stays sharp.
    let centre = profile
        .iter()
        .fold([0.0, 0.0], |c, p| [c[0] + p[0], c[1] + p[1]])
        .map(|v| v / n_points as f32);
    let normals: Vec<[f32; 2]> = (0..n_points)
        .map(|i| {
            let (p, q) = (profile[i], profile[(i + 1) % n_points]);
            let (dz, dy) = (q[0] - p[0], q[1] - p[1]);
            let (mut nz, mut ny) = (dy, -dz);
            let mid = [
                0.5 * (p[0] + q[0]) - centre[0],
                0.5 * (p[1] + q[1]) - centre[1],
            ];
            if nz * mid[0] + ny * mid[1] < 0.0 {
                (nz, ny) = (-nz, -ny);
            }
            let len = (nz * nz + ny * ny).sqrt().max(1e-6);
            [nz / len, ny / len]
        })
        .collect();
    let cos_smooth = SMOOTH_DEG.to_radians().cos();
    // The normal of segment `i` at its end `at_start` (its first point) or its last.
    let corner = |i: usize, at_start: bool| -> [f32; 3] {
        let j = if at_start {
            (i + n_points - 1) % n_points
        } else {
            (i + 1) % n_points
        };
        let (a, b) = (normals[i], normals[j]);
        let n = if a[0] * b[0] + a[1] * b[1] >= cos_smooth {
            let (z, y) = (a[0] + b[0], a[1] + b[1]);
            let len = (z * z + y * y).sqrt().max(1e-6);
            [z / len, y / len]
        } else {
            a
        };
        [0.0, n[1], n[0]]
    };
    for i in 0..n_points {
        let (p, q) = (profile[i], profile[(i + 1) % n_points]);
        let flat = [0.0, normals[i][1], normals[i][0]];
        let (np, nq) = (corner(i, true), corner(i, false));
        // Cut where the side strips are, so the band's edge follows the sides' top and bottom.
        let mut ts = vec![0.0f32, 1.0];
        if (q[0] - p[0]).abs() > 1e-6 {
            ts.extend(
                zs.iter()
                    .map(|z| (z - p[0]) / (q[0] - p[0]))
                    .filter(|t| *t > 1e-4 && *t < 1.0 - 1e-4),
            );
        }
        ts.sort_by(f32::total_cmp);
        let point = |t: f32| [p[0] + (q[0] - p[0]) * t, p[1] + (q[1] - p[1]) * t];
        let normal = |t: f32| {
            let v: [f32; 3] = std::array::from_fn(|c| np[c] + (nq[c] - np[c]) * t);
            let len = dot(v, v).sqrt().max(1e-6);
            v.map(|c| c / len)
        };
        for pair in ts.windows(2) {
            let (a, b) = (point(pair[0]), point(pair[1]));
            let quad = [at(a, -1.0), at(a, 1.0), at(b, 1.0), at(b, -1.0)];
            let (na, nb) = (normal(pair[0]), normal(pair[1]));
            if dot(cross(sub(quad[1], quad[0]), sub(quad[2], quad[0])), flat) >= 0.0 {
                mesh.add_quad_smooth(quad, [na, na, nb, nb], 0);
            } else {
                mesh.add_quad_smooth([quad[0], quad[3], quad[2], quad[1]], [na, nb, nb, na], 0);
            }
        }
    }
    section
}

/// How far the body's sides are drawn in at the sill and at the shoulder (the belt line),
/// metres; the shoulder no more than the greenhouse is inset (5 cm), or the glass would stand
/// proud of it.
const BODY_TUCK: f32 = 0.08;
const BODY_TUMBLE: f32 = 0.05;
/// Radius of the body's corners seen from above, metres.
const PLAN_CORNER: f32 = 0.24;

/// Segments of a wheel arch's curve.
const ARCH_STEPS: usize = 10;
/// Spokes of a wheel's rim.
const SPOKES: usize = 5;

/// How far from a corner of the body's side profile its rounding starts, metres (at most a
/// quarter of either edge): the bonnet, boot and bumpers' corners, cut twice.
const BODY_ROUNDING: f32 = 0.14;
/// The same for the greenhouse's two roof corners.
const GLASS_ROUNDING: f32 = 0.16;

/// A closed convex profile with every corner rounded: cut off at `cut` from the corner along
/// both edges (at most a quarter of an edge), then the new corners at half that (Chaikin's
/// corner cutting, capped).
fn rounded(profile: &[[f32; 2]], cut: f32) -> Vec<[f32; 2]> {
    let once = rounded_where(profile, cut, |_| true);
    rounded_where(&once, 0.5 * cut, |_| true)
}

/// `profile` (closed) with the corners `at` says cut off at `cut` from the corner along both
/// edges (at most a quarter of an edge).
fn rounded_where(profile: &[[f32; 2]], cut: f32, at: impl Fn(usize) -> bool) -> Vec<[f32; 2]> {
    let n = profile.len();
    let toward = |p: [f32; 2], q: [f32; 2]| {
        let (dz, dy) = (q[0] - p[0], q[1] - p[1]);
        let len = (dz * dz + dy * dy).sqrt();
        let t = if len > 0.0 {
            (cut / len).min(0.25)
        } else {
            0.0
        };
        [p[0] + dz * t, p[1] + dy * t]
    };
    let mut out = Vec::with_capacity(2 * n);
    for i in 0..n {
        let p = profile[i];
        if at(i) {
            out.push(toward(p, profile[(i + n - 1) % n]));
            out.push(toward(p, profile[(i + 1) % n]));
        } else {
            out.push(p);
        }
    }
    out
}

/// Band segments meeting at less than this are shaded smooth across their joint, degrees.
const SMOOTH_DEG: f32 = 40.0;

/// The gap between a tyre and its arch, metres.
const ARCH_GAP: f32 = 0.05;

/// The inside of a wheel arch, across the body (just inside its `section`'s sides): the arch's
/// curve above the body's `bottom`, facing in, so that the arch shows a dark well, not the
/// car's far side.
fn arch_liner(mesh: &mut MeshData, a: &Arch, section: &Section, bottom: f32) {
    let half = |y: f32| section.half(y) - 0.01;
    let point = |t: f32| [a.z + a.r * t.cos(), a.y + a.r * t.sin()];
    // The arch's angles above the bottom: from where it leaves the bottom to where it returns.
    let t0 = ((bottom - a.y) / a.r).clamp(-1.0, 1.0).asin();
    let (from, to) = (t0, std::f32::consts::PI - t0);
    for i in 0..ARCH_STEPS {
        let ta = from + (to - from) * i as f32 / ARCH_STEPS as f32;
        let tb = from + (to - from) * (i + 1) as f32 / ARCH_STEPS as f32;
        let (p, q) = (point(ta), point(tb));
        let mid = 0.5 * (ta + tb);
        add_facing(
            mesh,
            [
                [-half(p[1]), p[1], p[0]],
                [half(p[1]), p[1], p[0]],
                [half(q[1]), q[1], q[0]],
                [-half(q[1]), q[1], q[0]],
            ],
            [0.0, -mid.sin(), -mid.cos()],
        );
    }
}

/// A quad with its own vertex normals, wound counter-clockwise as seen from where `n` points.
fn add_facing_smooth(mesh: &mut MeshData, q: [[f32; 3]; 4], normals: [[f32; 3]; 4], n: [f32; 3]) {
    if dot(cross(sub(q[1], q[0]), sub(q[2], q[0])), n) >= 0.0 {
        mesh.add_quad_smooth(q, normals, 0);
    } else {
        mesh.add_quad_smooth(
            [q[0], q[3], q[2], q[1]],
            [normals[0], normals[3], normals[2], normals[1]],
            0,
        );
    }
}

/// A quad wound counter-clockwise as seen from where `n` points.
fn add_facing(mesh: &mut MeshData, q: [[f32; 3]; 4], n: [f32; 3]) {
    if dot(cross(sub(q[1], q[0]), sub(q[2], q[0])), n) >= 0.0 {
        mesh.add_quad(q, n, 0);
    } else {
        mesh.add_quad([q[0], q[3], q[2], q[1]], n, 0);
    }
}

fn sub(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn cross(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Generate one car's GLB.
pub fn build(s: &CarShape) -> Vec<u8> {
    let mut b = GlbBuilder::default();
    // A taxi keeps its livery; other cars' `paint` is tinted per car by the renderer.
    // Paint: a satin base coat under a glossy clear coat, which mirrors the photo's horizon.
    let paint = b.material(if s.sign { "livery" } else { "paint" }, s.paint, 0.45, 0.1);
    b.clearcoat(paint, 1.0, 0.06);
    let glass = b.material("glass", [0.03, 0.045, 0.06], 0.08, 0.6);
    let trim = b.material("trim", [0.025, 0.025, 0.025], 0.7, 0.0);
    // Lamps behind clear glass: a silvered reflector that shows the surroundings.
    let lights = b.material("lights", [0.62, 0.63, 0.65], 0.12, 0.9);
    let tail = b.material("taillights", [0.5, 0.02, 0.015], 0.15, 0.0);
    let tyre = b.material("tyre", [0.02, 0.02, 0.02], 0.9, 0.0);
    let hub = b.material("hub", [0.5, 0.5, 0.52], 0.4, 0.8);
    let sign_mat = b.material("sign", [0.9, 0.85, 0.6], 0.4, 0.0);
    let plate_mat = b.material("plate", [0.72, 0.72, 0.68], 0.45, 0.0);

    let (l, w, hl) = (s.length, s.width, 0.5 * s.length);
    // Profiles are z from the front; the model's front is +Z.
    let to_model = |f: [f32; 2], y_scale: f32| [hl - f[0] * l, f[1] * y_scale];
    let mut parts: Vec<(usize, MeshData)> = [paint, glass, trim, lights, tail, sign_mat, plate_mat]
        .iter()
        .map(|&m| (m, MeshData::default()))
        .collect();
    let body: Vec<[f32; 2]> = s.body.iter().map(|&f| to_model(f, s.belt)).collect();
    let idx = |m: usize| parts.iter().position(|(x, _)| *x == m).expect("material");
    let (i_paint, i_glass, i_trim, i_lights, i_tail, i_sign, i_plate) = (
        idx(paint),
        idx(glass),
        idx(trim),
        idx(lights),
        idx(tail),
        idx(sign_mat),
        idx(plate_mat),
    );
    // Wheel arches over the wheels, a few centimetres clear of the tyres, lined in black.
    let axle = 0.5 * s.wheelbase;
    let arches = [axle, -axle].map(|z| Arch {
        z,
        y: s.wheel_radius,
        r: s.wheel_radius + ARCH_GAP,
    });
    let plan = Plan {
        front: hl,
        rear: -hl,
        radius: PLAN_CORNER,
    };
    let section = extrude(
        &mut parts[i_paint].1,
        &rounded(&body, BODY_ROUNDING),
        w,
        (BODY_TUCK, BODY_TUMBLE),
        plan,
        &arches,
    );
    let body_bottom = body.iter().map(|p| p[1]).fold(f32::INFINITY, f32::min);
    for a in &arches {
        arch_liner(&mut parts[i_trim].1, a, &section, body_bottom);
    }
    let roof = s.height - 0.05;
    let g = s.glass;
    let (paint_mesh, glass_mesh) = two_parts(&mut parts, i_paint, i_glass);
    greenhouse(paint_mesh, glass_mesh, s, plan);
    // Roof panel in paint, over the greenhouse's flat top only (not its rounded corners, where
    // the windscreen's and the rear window's glass runs up into the roof).
    let roof_cut = GLASS_ROUNDING.min(0.25 * (g[2] - g[1]) * l);
    let (rz0, rz1) = (
        hl - g[2] * l + roof_cut - 0.02,
        hl - g[1] * l - roof_cut + 0.02,
    );
    let rw = 0.5 * (w - 0.1) - 0.12;
    parts[i_paint].1.add_box(
        [-rw - 0.01, roof - 0.01, rz0],
        [rw + 0.01, s.height, rz1],
        0,
    );
    // Bumpers across the flat of the front and rear, ending in the plan's rounded corners:
    // body-coloured, as a car's are (black ones read as a plinth), a black air intake low in
    // the front one and a black diffuser under the rear one.
    let bw = 0.5 * w - 0.5 * PLAN_CORNER;
    let bumper_top = 0.25 * s.belt + 0.2;
    parts[i_paint].1.add_box(
        [-bw, 0.2, hl - 0.08],
        [bw, bumper_top, hl + BUMPER_PROUD],
        0,
    );
    parts[i_paint].1.add_box(
        [-bw, 0.2, -hl - BUMPER_PROUD],
        [bw, bumper_top, -hl + 0.08],
        0,
    );
    parts[i_trim].1.add_box(
        [-0.7 * bw, 0.21, hl],
        [0.7 * bw, 0.3, hl + BUMPER_PROUD + 0.01],
        0,
    );
    parts[i_trim].1.add_box(
        [-0.85 * bw, 0.17, -hl - BUMPER_PROUD - 0.01],
        [0.85 * bw, 0.24, -hl + 0.07],
        0,
    );
    // The shut lines over them, dark (the bumpers' top ledges caught the sky as a bright,
    // broken seam).
    for z in [hl + BUMPER_PROUD, -hl - BUMPER_PROUD] {
        let (z0, z1) = order(z + 0.002 * z.signum(), -0.06 * z.signum() + z);
        parts[i_trim].1.add_box(
            [-bw, bumper_top - 0.005, z0],
            [bw, bumper_top + 0.012, z1],
            0,
        );
    }
    // Number plates: on the front bumper, and on the rear between the lamps.
    let plate_y = 0.5 * (0.3 + bumper_top);
    plate(
        &mut parts,
        (i_plate, i_trim),
        plate_y,
        hl + BUMPER_PROUD,
        1.0,
    );
    plate(
        &mut parts,
        (i_plate, i_trim),
        bumper_top + 0.09,
        -hl - 0.01,
        -1.0,
    );
    let light_y = 0.7 * s.belt;
    for side in [1.0f32, -1.0] {
        let outer = 0.5 * w - PLAN_CORNER - 0.02;
        let (x0, x1) = order(side * (outer - 0.26), side * outer);
        parts[i_lights].1.add_box(
            [x0, light_y - 0.06, hl - 0.01],
            [x1, light_y + 0.06, hl + 0.015],
            0,
        );
        parts[i_tail].1.add_box(
            [x0, light_y - 0.05, -hl - 0.015],
            [x1, light_y + 0.08, -hl + 0.01],
            0,
        );
        let mx = side * (0.5 * w + 0.08);
        let (m0, m1) = order(side * (section.half(s.belt) - 0.02), mx);
        let mz = hl - g[0] * l - 0.1;
        parts[i_trim].1.add_box(
            [m0, s.belt + 0.02, mz - 0.06],
            [m1, s.belt + 0.14, mz + 0.06],
            0,
        );
    }
    // The grille between the headlamps.
    let grille = 0.5 * w - PLAN_CORNER - 0.32;
    parts[i_trim].1.add_box(
        [-grille, light_y - 0.08, hl - 0.01],
        [grille, light_y + 0.04, hl + 0.012],
        0,
    );
    if s.sign {
        let z = 0.5 * (rz0 + rz1);
        parts[i_sign].1.add_box(
            [-0.3, s.height, z - 0.12],
            [0.3, s.height + 0.16, z + 0.12],
            0,
        );
    }
    let prims: Vec<_> = parts
        .iter()
        .filter(|(_, d)| !d.is_empty())
        .map(|(m, d)| d.primitive(&mut b, *m, false))
        .collect();
    b.meshes
        .push(json!({ "name": format!("{}Body", s.name), "primitives": prims }));

    // A wheel: a twelve-sided tyre about X with a hub on each side.
    let mut tyre_mesh = MeshData::default();
    let (tw, r) = (0.11 + 0.02 * (s.width - 1.76) / 0.2, s.wheel_radius);
    const SIDES: usize = 12;
    for i in 0..SIDES {
        let a0 = TAU * i as f32 / SIDES as f32;
        let a1 = TAU * (i + 1) as f32 / SIDES as f32;
        let p = |a: f32, x: f32| [x, r * a.cos(), r * a.sin()];
        let mid = 0.5 * (a0 + a1);
        tyre_mesh.add_quad(
            [p(a0, -tw), p(a1, -tw), p(a1, tw), p(a0, tw)],
            [0.0, mid.cos(), mid.sin()],
            0,
        );
        tyre_mesh.add_quad(
            [p(a0, tw), p(a1, tw), [tw, 0.0, 0.0], [tw, 0.0, 0.0]],
            [1.0, 0.0, 0.0],
            0,
        );
        tyre_mesh.add_quad(
            [p(a1, -tw), p(a0, -tw), [-tw, 0.0, 0.0], [-tw, 0.0, 0.0]],
            [-1.0, 0.0, 0.0],
            0,
        );
    }
    // On each face a silver rim with five dark slots between its spokes (they show the wheel
    // turning; a cross read as an X painted on the tyre).
    let (mut hub_mesh, mut slot_mesh) = (MeshData::default(), MeshData::default());
    let rim = 0.62 * r;
    for face in [1.0f32, -1.0] {
        let x = face * (tw + 0.005);
        let n = [face, 0.0, 0.0];
        for i in 0..SIDES {
            let a0 = TAU * i as f32 / SIDES as f32;
            let a1 = TAU * (i + 1) as f32 / SIDES as f32;
            let p = |a: f32, rr: f32| [x, rr * a.cos(), rr * a.sin()];
            add_facing(
                &mut hub_mesh,
                [[x, 0.0, 0.0], p(a0, rim), p(a1, rim), p(a1, rim)],
                n,
            );
        }
        let x = face * (tw + 0.008);
        for i in 0..SPOKES {
            // A slot: a wedge between two spokes, from the hub's cap to near the rim's edge.
            let mid = TAU * (i as f32 + 0.5) / SPOKES as f32;
            let half = 0.32 * TAU / SPOKES as f32;
            let p = |a: f32, rr: f32| [x, rr * a.cos(), rr * a.sin()];
            let (inner, outer) = (0.28 * rim, 0.86 * rim);
            add_facing(
                &mut slot_mesh,
                [
                    p(mid - half, inner),
                    p(mid - half, outer),
                    p(mid + half, outer),
                    p(mid + half, inner),
                ],
                n,
            );
        }
    }
    let wheel_prims = vec![
        tyre_mesh.primitive(&mut b, tyre, false),
        hub_mesh.primitive(&mut b, hub, false),
        slot_mesh.primitive(&mut b, tyre, false),
    ];
    b.meshes
        .push(json!({ "name": "Wheel", "primitives": wheel_prims }));

    let body_node = b.node(json!({ "name": "Body", "mesh": 0 }));
    let mut wheels = Vec::new();
    let wx = 0.5 * w - tw - 0.03;
    for (name, x, z) in [
        ("Wheel.FL", wx, axle),
        ("Wheel.FR", -wx, axle),
        ("Wheel.RL", wx, -axle),
        ("Wheel.RR", -wx, -axle),
    ] {
        wheels.push(b.node(json!({ "name": name, "mesh": 1, "translation": [x, r, z] })));
    }
    let mut children = vec![body_node];
    children.extend(&wheels);
    let root = b.node(json!({ "name": s.name, "children": children }));

    // Wheel spin: a full turn per cycle, keyed every eighth of a turn.
    let times: Vec<f32> = (0..=8).map(|i| CYCLE_SECONDS * i as f32 / 8.0).collect();
    let t_acc = b.floats(&times, "SCALAR", 1, false, true);
    let rot: Vec<f32> = times
        .iter()
        .flat_map(|&t| quat_x(TAU * t / CYCLE_SECONDS))
        .collect();
    let r_acc = b.floats(&rot, "VEC4", 4, false, false);
    let samplers = vec![json!({ "input": t_acc, "output": r_acc, "interpolation": "LINEAR" })];
    let channels: Vec<_> = wheels
        .iter()
        .map(|&n| json!({ "sampler": 0, "target": { "node": n, "path": "rotation" } }))
        .collect();
    b.animations.push(json!({
        "name": "Drive",
        "channels": channels,
        "samplers": samplers,
        "extras": { "wheel_radius": r }
    }));
    b.finish(&[root], "streetlife car generator")
}

/// How far the bumpers stand out of the body's front and rear (their top ledge catches the
/// sky: more reads as a bright seam).
const BUMPER_PROUD: f32 = 0.02;

/// Two of the parts' meshes at once.
fn two_parts(
    parts: &mut [(usize, MeshData)],
    a: usize,
    b: usize,
) -> (&mut MeshData, &mut MeshData) {
    assert_ne!(a, b);
    if a < b {
        let (x, y) = parts.split_at_mut(b);
        (&mut x[a].1, &mut y[0].1)
    } else {
        let (x, y) = parts.split_at_mut(a);
        (&mut y[0].1, &mut x[b].1)
    }
}

/// The greenhouse's tumblehome: its sides drawn in by this much at the roof, metres.
const GREENHOUSE_TUMBLE: f32 = 0.12;
/// How far the glass stands proud of the painted greenhouse, metres.
const PANE_PROUD: f32 = 0.008;
/// Paint left round a side window: under it (the belt's trim), over it (the roof's edge), and
/// at its front and rear (half a pillar), metres.
const FRAME_BELT: f32 = 0.025;
const FRAME_ROOF: f32 = 0.06;
const FRAME_PILLAR: f32 = 0.045;
/// The A and D pillars' width beside the windscreen and the rear window, metres.
const SCREEN_PILLAR: f32 = 0.1;
/// About how long a side window is; the greenhouse's length at the belt is split into as many.
const SIDE_WINDOW_LENGTH: f32 = 1.2;

/// The greenhouse from the belt to the roof: painted, narrower by the tumblehome, with glass
/// panes standing proud of it in paint frames, as a car's windows are: the side windows
/// between the pillars (two a side; a van's long sides three or four), the windscreen and the
/// rear window between the A and D pillars. (An all-glass greenhouse read as a dark box.)
fn greenhouse(paint: &mut MeshData, glass: &mut MeshData, s: &CarShape, plan: Plan) {
    let (l, hl) = (s.length, 0.5 * s.length);
    let roof = s.height - 0.05;
    let g = s.glass;
    let corners = [
        [hl - g[0] * l, s.belt],
        [hl - g[1] * l, roof],
        [hl - g[2] * l, roof],
        [hl - g[3] * l, s.belt],
    ];
    // Its roof corners rounded (not the belt's: the glass would pull away from the body).
    let house = rounded_where(&corners, GLASS_ROUNDING, |i| i == 1 || i == 2);
    let width = s.width - 0.1;
    let curve = (0.0, GREENHOUSE_TUMBLE);
    let heights = (s.belt, roof);
    extrude(paint, &house, width, curve, plan, &[]);
    // Side windows: the same sides 8 mm out, over pieces of the profile framed in paint.
    let (front, rear) = (corners[0][0], corners[3][0]);
    let (roof_front, roof_rear) = (corners[1][0], corners[2][0]);
    let n = side_windows(s);
    let mut cuts: Vec<f32> = (1..n)
        .map(|k| roof_front + (roof_rear - roof_front) * k as f32 / n as f32)
        .collect();
    cuts.insert(0, front + 1.0);
    cuts.push(rear - 1.0);
    for pair in cuts.windows(2) {
        let piece = clip_z(&house, pair[1], pair[0]);
        let pane = inset(&piece, |n| {
            if n[1] < -0.7 {
                FRAME_BELT
            } else if n[1] > 0.7 {
                FRAME_ROOF
            } else {
                FRAME_PILLAR
            }
        });
        if pane.len() >= 3 {
            extrude_over(
                glass,
                &pane,
                width + 2.0 * PANE_PROUD,
                curve,
                plan,
                &[],
                heights,
            );
        }
    }
    // Windscreen and rear window: the whole profile 8 mm out, narrower by the pillars, so it
    // shows only at the front and the rear (its top stays under the roof panel).
    let screens = inset(&house, |_| -PANE_PROUD);
    extrude_over(
        glass,
        &screens,
        width - 2.0 * SCREEN_PILLAR,
        curve,
        plan,
        &[],
        heights,
    );
}

/// How many windows a side of `s` has: its greenhouse's length at the belt in
/// [`SIDE_WINDOW_LENGTH`]s, two to four.
fn side_windows(s: &CarShape) -> usize {
    let g = s.glass;
    ((g[3] - g[0]) * s.length / SIDE_WINDOW_LENGTH)
        .round()
        .clamp(2.0, 4.0) as usize
}

/// A convex profile (points (z, y)) cut to `lo <= z <= hi`.
fn clip_z(profile: &[[f32; 2]], lo: f32, hi: f32) -> Vec<[f32; 2]> {
    let half = |poly: Vec<[f32; 2]>, keep: &dyn Fn(f32) -> f32| -> Vec<[f32; 2]> {
        let n = poly.len();
        let mut out = Vec::with_capacity(n + 2);
        for i in 0..n {
            let (p, q) = (poly[i], poly[(i + 1) % n]);
            let (dp, dq) = (keep(p[0]), keep(q[0]));
            if dp >= 0.0 {
                out.push(p);
            }
            if (dp >= 0.0) != (dq >= 0.0) {
                let t = dp / (dp - dq);
                out.push([p[0] + (q[0] - p[0]) * t, p[1] + (q[1] - p[1]) * t]);
            }
        }
        out.dedup_by(|a, b| (a[0] - b[0]).abs() < 1e-5 && (a[1] - b[1]).abs() < 1e-5);
        out
    };
    let above = half(profile.to_vec(), &|z| z - lo);
    half(above, &|z| hi - z)
}

/// A convex profile with each edge moved in by `by(its outward normal)` metres (out where
/// negative): each corner where its two edges' moved lines meet.
fn inset(profile: &[[f32; 2]], by: impl Fn([f32; 2]) -> f32) -> Vec<[f32; 2]> {
    let n = profile.len();
    let centre = profile
        .iter()
        .fold([0.0, 0.0], |c, p| [c[0] + p[0], c[1] + p[1]])
        .map(|v| v / n as f32);
    // Each edge as a point on its moved line and its direction.
    let lines: Vec<([f32; 2], [f32; 2])> = (0..n)
        .map(|i| {
            let (p, q) = (profile[i], profile[(i + 1) % n]);
            let d = [q[0] - p[0], q[1] - p[1]];
            let len = (d[0] * d[0] + d[1] * d[1]).sqrt().max(1e-9);
            let mut out = [d[1] / len, -d[0] / len];
            let mid = [
                0.5 * (p[0] + q[0]) - centre[0],
                0.5 * (p[1] + q[1]) - centre[1],
            ];
            if out[0] * mid[0] + out[1] * mid[1] < 0.0 {
                out = [-out[0], -out[1]];
            }
            let m = by(out);
            ([p[0] - out[0] * m, p[1] - out[1] * m], d)
        })
        .collect();
    (0..n)
        .map(|i| {
            let (a, da) = lines[(i + n - 1) % n];
            let (b, db) = lines[i];
            let det = da[0] * db[1] - da[1] * db[0];
            if det.abs() < 1e-9 {
                return b;
            }
            let t = ((b[0] - a[0]) * db[1] - (b[1] - a[1]) * db[0]) / det;
            [a[0] + da[0] * t, a[1] + da[1] * t]
        })
        .collect()
}

/// A number plate (520 x 110 mm, a European one) centred at height `y` on the face at `z`
/// facing `facing` (+1 the front, -1 the rear): a pale plate with seven dark characters in
/// three groups (`AB CD 123`), as wide and tall as a plate's, so that far off they read as a
/// dark band on white.
fn plate(
    parts: &mut [(usize, MeshData)],
    (i_plate, i_ink): (usize, usize),
    y: f32,
    z: f32,
    facing: f32,
) {
    let (hw, hh) = (0.26, 0.055);
    let (z0, z1) = order(z, z + facing * 0.012);
    parts[i_plate]
        .1
        .add_box([-hw, y - hh, z0], [hw, y + hh, z1], 0);
    let (c0, c1) = order(z + facing * 0.012, z + facing * 0.016);
    let (char_w, pitch, group_gap) = (0.045, 0.056, 0.03);
    let mut x = -0.5 * (7.0 * pitch + 2.0 * group_gap) + 0.5 * (pitch - char_w);
    for k in 0..7 {
        if k == 2 || k == 4 {
            x += group_gap;
        }
        parts[i_ink]
            .1
            .add_box([x, y - 0.037, c0], [x + char_w, y + 0.037, c1], 0);
        x += pitch;
    }
}

fn order(a: f32, b: f32) -> (f32, f32) {
    (a.min(b), a.max(b))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_number_plate_is_pale_with_dark_characters_in_three_groups() {
        let mut parts = vec![(0, MeshData::default()), (1, MeshData::default())];
        plate(&mut parts, (0, 1), 0.4, 2.0, 1.0);
        // The plate's extent, and the characters' boxes, seen from the front (x ranges).
        let extent = |m: &MeshData| {
            let xs: Vec<f32> = m.positions.chunks(3).map(|p| p[0]).collect();
            let ys: Vec<f32> = m.positions.chunks(3).map(|p| p[1]).collect();
            let zs: Vec<f32> = m.positions.chunks(3).map(|p| p[2]).collect();
            let range = |v: &[f32]| {
                (
                    v.iter().copied().fold(f32::INFINITY, f32::min),
                    v.iter().copied().fold(f32::NEG_INFINITY, f32::max),
                )
            };
            (range(&xs), range(&ys), range(&zs))
        };
        let ((x0, x1), (y0, y1), (_, plate_front)) = extent(&parts[0].1);
        assert!(((x1 - x0) - 0.52).abs() < 1e-4 && ((y1 - y0) - 0.11).abs() < 1e-4);
        let ink = &parts[1].1;
        // Seven boxes of 24 corners each, all in front of the plate and inside its border.
        assert_eq!(ink.positions.len() / 3, 7 * 24);
        let ((ix0, ix1), (iy0, iy1), (iz0, _)) = extent(ink);
        assert!(iz0 >= plate_front - 1e-6, "ink behind the plate");
        assert!(ix0 > x0 + 0.02 && ix1 < x1 - 0.02 && iy0 > y0 + 0.01 && iy1 < y1 - 0.01);
        // Centred, and in groups: the gaps between boxes are of two sizes, the wide ones two.
        assert!((ix0 + ix1).abs() < 1e-4);
        let mut starts: Vec<f32> = ink.positions.chunks(3).map(|p| p[0]).collect();
        starts.sort_by(f32::total_cmp);
        starts.dedup_by(|a, b| (*a - *b).abs() < 1e-5);
        let gaps: Vec<f32> = starts
            .chunks(2)
            .collect::<Vec<_>>()
            .windows(2)
            .map(|w| w[1][0] - w[0][1])
            .collect();
        assert_eq!(gaps.len(), 6);
        assert_eq!(gaps.iter().filter(|&&g| g > 0.02).count(), 2, "{gaps:?}");
        // Dark enough to read: the characters cover most of the band they sit in.
        let inked: f32 = starts.chunks(2).map(|c| c[1] - c[0]).sum();
        assert!(inked / (ix1 - ix0) > 0.7, "{inked}");
    }

    #[test]
    fn rounding_cuts_each_corner_within_its_edges_and_keeps_the_profile_convex() {
        // A 4 x 1 box: every corner is cut at 0.1 along both edges, then again at 0.05.
        let square = [[0.0, 0.0], [0.0, 1.0], [4.0, 1.0], [4.0, 0.0]];
        let once = rounded_where(&square, 0.1, |_| true);
        assert_eq!(once.len(), 8);
        // The first corner, (0, 0): toward the last point, then toward the next.
        assert_eq!(once[0], [0.1, 0.0]);
        assert_eq!(once[1], [0.0, 0.1]);
        assert_eq!(once[2], [0.0, 0.9]);
        let round = rounded(&square, 0.1);
        assert_eq!(round.len(), 16);
        // Convex, wound one way: every turn has the same sign.
        let n = round.len();
        let turns: Vec<f32> = (0..n)
            .map(|i| {
                let (a, b, c) = (round[i], round[(i + 1) % n], round[(i + 2) % n]);
                (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0])
            })
            .collect();
        assert!(turns.iter().all(|&t| t <= 1e-6) || turns.iter().all(|&t| t >= -1e-6));
        // A short edge is cut at a quarter of its length, not past its middle.
        let thin = [[0.0, 0.0], [0.0, 0.2], [4.0, 0.2], [4.0, 0.0]];
        assert_eq!(rounded_where(&thin, 0.1, |i| i == 1)[1], [0.0, 0.15]);
        // Only the corners asked for.
        assert_eq!(rounded_where(&square, 0.1, |i| i == 2).len(), 5);
    }

    /// Whether a triangle of `mesh` facing +X covers the point (z, y) of the side.
    fn side_covers(mesh: &MeshData, z: f32, y: f32) -> bool {
        let p = |i: u32| {
            let i = i as usize * 3;
            [mesh.positions[i + 2], mesh.positions[i + 1]]
        };
        mesh.indices.chunks(3).any(|t| {
            let n = t[0] as usize * 3;
            if mesh.normals[n] < 0.9 {
                return false;
            }
            let (a, b, c) = (p(t[0]), p(t[1]), p(t[2]));
            let edge =
                |u: [f32; 2], v: [f32; 2]| (v[0] - u[0]) * (y - u[1]) - (v[1] - u[1]) * (z - u[0]);
            let (e0, e1, e2) = (edge(a, b), edge(b, c), edge(c, a));
            (e0 >= 0.0 && e1 >= 0.0 && e2 >= 0.0) || (e0 <= 0.0 && e1 <= 0.0 && e2 <= 0.0)
        })
    }

    #[test]
    fn sides_bulge_and_corners_round_without_gaps_between_band_and_sides() {
        let body = rounded(&[[2.0, 0.2], [2.0, 0.9], [-2.0, 0.9], [-2.0, 0.2]], 0.1);
        let plan = Plan {
            front: 2.0,
            rear: -2.0,
            radius: 0.25,
        };
        let mut mesh = MeshData::default();
        let section = extrude(&mut mesh, &body, 1.8, (0.08, 0.05), plan, &[]);
        let vertices: Vec<([f32; 3], [f32; 3])> = mesh
            .positions
            .chunks(3)
            .zip(mesh.normals.chunks(3))
            .map(|(p, n)| ([p[0], p[1], p[2]], [n[0], n[1], n[2]]))
            .collect();
        let widest_at = |z: f32, within: f32| {
            vertices
                .iter()
                .filter(|(p, _)| (p[2] - z).abs() <= within)
                .map(|(p, _)| p[0].abs())
                .fold(0.0f32, f32::max)
        };
        // Full width mid-body, a corner's radius narrower at the front and rear faces.
        let mid = widest_at(0.0, 1.76);
        assert!((mid - 0.9).abs() < 0.01, "{mid}");
        for end in [2.0, -2.0] {
            let w = widest_at(end, 1e-4);
            assert!((w - (0.9 - 0.25)).abs() < 0.01, "{end}: {w}");
        }
        // Mid-body, a side's normals look down below its widest line and up above it.
        let side_normals = |lo: f32, hi: f32| {
            vertices
                .iter()
                .filter(|(p, n)| p[2].abs() < 1.76 && n[0] > 0.7 && p[1] > lo && p[1] < hi)
                .map(|(_, n)| n[1])
                .collect::<Vec<_>>()
        };
        let (low, high) = (side_normals(0.2, 0.4), side_normals(0.7, 0.9));
        assert!(!low.is_empty() && low.iter().all(|&ny| ny < 0.0), "{low:?}");
        assert!(
            !high.is_empty() && high.iter().all(|&ny| ny > 0.0),
            "{high:?}"
        );
        assert!(section.half(0.2) < section.half(0.5) && section.half(0.9) < section.half(0.5));
        // In the corners the sides turn toward the end they round into.
        assert!(
            vertices
                .iter()
                .filter(|(p, n)| p[2] > 1.95 && n[0] > 0.2 && n[1].abs() < 0.5)
                .all(|(_, n)| n[2] > 0.5)
        );
        // Every vertex of the band over the top and bottom has a side vertex where it is, so
        // no gap opens between them round the corners.
        let is_side = |n: &[f32; 3]| n[1].abs() < 0.9 && (n[0].abs() > 0.2 || n[2].abs() > 0.2);
        let mut checked = 0;
        for (p, n) in vertices.iter().filter(|(_, n)| n[1].abs() > 0.95) {
            let edge = (p[0].abs() - (section.half(p[1]) - plan.inset(p[2]))).abs() < 1e-4;
            if !edge {
                continue;
            }
            checked += 1;
            assert!(
                vertices
                    .iter()
                    .any(|(q, m)| is_side(m) && dot(sub(*p, *q), sub(*p, *q)) < 1e-8),
                "a band vertex at {p:?} ({n:?}) has no side vertex beside it"
            );
        }
        // Round both corners of the top and of the bottom, on both sides.
        assert!(checked >= 4 * 2 * CORNER_STEPS, "{checked}");
    }

    #[test]
    fn wheel_arches_open_the_sides_over_the_wheels_and_are_lined() {
        let body = [[0.0, 0.2], [0.0, 1.0], [4.0, 1.0], [4.0, 0.2]];
        let arch = Arch {
            z: 1.0,
            y: 0.3,
            r: 0.4,
        };
        let mut mesh = MeshData::default();
        let section = extrude(&mut mesh, &body, 1.8, (0.0, 0.0), Plan::SQUARE, &[arch]);
        // Open over the wheel's centre and under the arch's top (0.7 m); closed above it,
        // beside it and between the wheels.
        assert!(!side_covers(&mesh, 1.0, 0.3));
        assert!(!side_covers(&mesh, 1.0, 0.65));
        assert!(!side_covers(&mesh, 1.3, 0.4));
        assert!(side_covers(&mesh, 1.0, 0.8));
        assert!(side_covers(&mesh, 0.5, 0.4));
        assert!(side_covers(&mesh, 2.5, 0.3));
        // Without arches the side is whole.
        let mut plain = MeshData::default();
        extrude(&mut plain, &body, 1.8, (0.0, 0.0), Plan::SQUARE, &[]);
        assert!(side_covers(&plain, 1.0, 0.3));
        // The liner faces into the arch: at its top, down.
        let mut liner = MeshData::default();
        arch_liner(&mut liner, &arch, &section, 0.2);
        let top = liner
            .normals
            .chunks(3)
            .zip(liner.positions.chunks(3))
            .max_by(|a, b| a.1[1].total_cmp(&b.1[1]))
            .unwrap();
        assert!(top.0[1] < -0.9, "{:?}", top.0);
        assert!(liner.positions.chunks(3).all(|p| p[1] >= 0.2 - 1e-4));
    }

    /// What a ray from `origin` along `dir` meets first: the index into `meshes`.
    fn first_hit(meshes: &[&MeshData], origin: [f32; 3], dir: [f32; 3]) -> Option<usize> {
        let mut best: Option<(f32, usize)> = None;
        for (m, mesh) in meshes.iter().enumerate() {
            let v = |i: u32| {
                let i = i as usize * 3;
                [
                    mesh.positions[i],
                    mesh.positions[i + 1],
                    mesh.positions[i + 2],
                ]
            };
            for t in mesh.indices.chunks(3) {
                // Moller-Trumbore.
                let (a, b, c) = (v(t[0]), v(t[1]), v(t[2]));
                let (e1, e2) = (sub(b, a), sub(c, a));
                let p = cross(dir, e2);
                let det = dot(e1, p);
                if det.abs() < 1e-12 {
                    continue;
                }
                let s = sub(origin, a);
                let u = dot(s, p) / det;
                let q = cross(s, e1);
                let w = dot(dir, q) / det;
                let d = dot(e2, q) / det;
                if u >= 0.0 && w >= 0.0 && u + w <= 1.0 && d > 0.0 && best.is_none_or(|b| d < b.0) {
                    best = Some((d, m));
                }
            }
        }
        best.map(|b| b.1)
    }

    #[test]
    fn windows_are_glass_in_painted_frames() {
        for s in &SHAPES {
            let (mut paint, mut glass) = (MeshData::default(), MeshData::default());
            let plan = Plan {
                front: 0.5 * s.length,
                rear: -0.5 * s.length,
                radius: PLAN_CORNER,
            };
            greenhouse(&mut paint, &mut glass, s, plan);
            let (l, hl, g) = (s.length, 0.5 * s.length, s.glass);
            let roof = s.height - 0.05;
            let mid_y = 0.5 * (s.belt + roof);
            let (roof_front, roof_rear) = (hl - g[1] * l, hl - g[2] * l);
            let hit = |o: [f32; 3], d: [f32; 3]| first_hit(&[&paint, &glass], o, d);
            let from_side = |z: f32, y: f32| hit([5.0, y, z], [-1.0, 0.0, 0.0]);
            let n = side_windows(s);
            // Seen from the side: glass in the middle of each window, paint at each pillar
            // between them, under the roof's edge and just over the belt.
            for k in 0..n {
                let z = roof_front + (roof_rear - roof_front) * (k as f32 + 0.5) / n as f32;
                assert_eq!(from_side(z, mid_y), Some(1), "{}: window {k}", s.name);
                assert_eq!(from_side(z, roof - 0.02), Some(0), "{}: header {k}", s.name);
                assert_eq!(from_side(z, s.belt + 0.01), Some(0), "{}: sill {k}", s.name);
            }
            for k in 1..n {
                let z = roof_front + (roof_rear - roof_front) * k as f32 / n as f32;
                assert_eq!(from_side(z, mid_y), Some(0), "{}: pillar {k}", s.name);
            }
            // From the front and the rear: glass in the middle, paint at the A and D pillars
            // beside it (half way up, where the screens' faces are drawn in by the plan's
            // rounded corners as much as the paint is).
            for (z, d, face) in [
                (10.0, -1.0, hl - l * 0.5 * (g[0] + g[1])),
                (-10.0, 1.0, hl - l * 0.5 * (g[2] + g[3])),
            ] {
                assert_eq!(hit([0.0, mid_y, z], [0.0, 0.0, d]), Some(1), "{}", s.name);
                let half = 0.5 * (s.width - 0.1) - GREENHOUSE_TUMBLE * 0.25 - plan.inset(face);
                let pillar = hit([half - 0.5 * SCREEN_PILLAR, mid_y, z], [0.0, 0.0, d]);
                assert_eq!(pillar, Some(0), "{}: {z}", s.name);
            }
        }
    }
}
