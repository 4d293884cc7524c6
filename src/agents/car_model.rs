//! The built-in car: a low-poly hatchback (4.2 m long, 1.8 m wide, 1.45 m tall), facing +Z,
//! wheels at y = 0, with a clip that turns its four wheel nodes once per second.
//!
//! Its body colour is the material `paint`, so each spawned car can get its own.

use std::f32::consts::TAU;

use serde_json::json;

use super::glb::{GlbBuilder, MeshData, quat_x};

pub const LENGTH: f32 = 4.2;
pub const WHEEL_RADIUS: f32 = 0.32;
/// Duration of the wheel clip (one full turn), seconds.
pub const CYCLE_SECONDS: f32 = 1.0;

/// Generate the car GLB.
pub fn generate() -> Vec<u8> {
    let mut b = GlbBuilder::default();
    let paint = b.material("paint", [0.6, 0.08, 0.06], 0.35, 0.3);
    let glass = b.material("glass", [0.05, 0.07, 0.09], 0.1, 0.6);
    let trim = b.material("trim", [0.03, 0.03, 0.03], 0.7, 0.0);
    let lights = b.material("lights", [0.95, 0.92, 0.8], 0.3, 0.0);
    let tail = b.material("taillights", [0.6, 0.02, 0.02], 0.3, 0.0);
    let tyre = b.material("tyre", [0.02, 0.02, 0.02], 0.9, 0.0);
    let hub = b.material("hub", [0.55, 0.55, 0.58], 0.4, 0.8);

    let hl = LENGTH * 0.5;
    let mut body = [
        (paint, MeshData::default()),
        (glass, MeshData::default()),
        (trim, MeshData::default()),
        (lights, MeshData::default()),
        (tail, MeshData::default()),
    ];
    let mut add = |mat: usize, min: [f32; 3], max: [f32; 3]| {
        body.iter_mut()
            .find(|(m, _)| *m == mat)
            .expect("material")
            .1
            .add_box(min, max, 0);
    };
    add(paint, [-0.9, 0.3, -hl], [0.9, 0.88, hl]);
    add(glass, [-0.82, 0.88, -1.05], [0.82, 1.36, 0.75]);
    add(paint, [-0.84, 1.36, -1.1], [0.84, 1.45, 0.7]);
    add(paint, [-0.86, 0.88, 0.75], [0.86, 0.95, 1.2]);
    add(trim, [-0.92, 0.18, hl - 0.05], [0.92, 0.42, hl + 0.06]);
    add(trim, [-0.92, 0.18, -hl - 0.06], [0.92, 0.42, -hl + 0.05]);
    add(trim, [-0.91, 0.25, -1.55], [0.91, 0.32, 1.55]);
    add(lights, [0.5, 0.62, hl], [0.82, 0.74, hl + 0.02]);
    add(lights, [-0.82, 0.62, hl], [-0.5, 0.74, hl + 0.02]);
    add(tail, [0.55, 0.62, -hl - 0.02], [0.85, 0.76, -hl]);
    add(tail, [-0.85, 0.62, -hl - 0.02], [-0.55, 0.76, -hl]);
    let prims: Vec<_> = body
        .iter()
        .map(|(m, d)| d.primitive(&mut b, *m, false))
        .collect();
    b.meshes
        .push(json!({ "name": "CarBody", "primitives": prims }));

    // A wheel: an octagonal tyre about X with a hub box on each side.
    let mut tyre_mesh = MeshData::default();
    let (w, r) = (0.11, WHEEL_RADIUS);
    for i in 0..8 {
        let a0 = TAU * i as f32 / 8.0;
        let a1 = TAU * (i + 1) as f32 / 8.0;
        let p = |a: f32, x: f32| [x, r * a.cos(), r * a.sin()];
        let mid = 0.5 * (a0 + a1);
        tyre_mesh.add_quad(
            [p(a0, -w), p(a1, -w), p(a1, w), p(a0, w)],
            [0.0, mid.cos(), mid.sin()],
            0,
        );
        tyre_mesh.add_quad(
            [p(a0, w), p(a1, w), [w, 0.0, 0.0], [w, 0.0, 0.0]],
            [1.0, 0.0, 0.0],
            0,
        );
        tyre_mesh.add_quad(
            [p(a1, -w), p(a0, -w), [-w, 0.0, 0.0], [-w, 0.0, 0.0]],
            [-1.0, 0.0, 0.0],
            0,
        );
    }
    let mut hub_mesh = MeshData::default();
    hub_mesh.add_box([-w - 0.01, -0.16, -0.05], [w + 0.01, 0.16, 0.05], 0);
    hub_mesh.add_box([-w - 0.01, -0.05, -0.16], [w + 0.01, 0.05, 0.16], 0);
    let wheel_prims = vec![
        tyre_mesh.primitive(&mut b, tyre, false),
        hub_mesh.primitive(&mut b, hub, false),
    ];
    b.meshes
        .push(json!({ "name": "Wheel", "primitives": wheel_prims }));

    let body_node = b.node(json!({ "name": "Body", "mesh": 0 }));
    let mut wheels = Vec::new();
    for (name, x, z) in [
        ("Wheel.FL", 0.8, 1.35),
        ("Wheel.FR", -0.8, 1.35),
        ("Wheel.RL", 0.8, -1.35),
        ("Wheel.RR", -0.8, -1.35),
    ] {
        wheels.push(b.node(json!({ "name": name, "mesh": 1, "translation": [x, r, z] })));
    }
    let mut children = vec![body_node];
    children.extend(&wheels);
    let root = b.node(json!({ "name": "Car", "children": children }));

    // Wheel spin: a full turn per cycle, keyed every quarter turn.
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
    b.animations
        .push(json!({ "name": "Drive", "channels": channels, "samplers": samplers }));
    b.finish(&[root], "streetlife car generator")
}
