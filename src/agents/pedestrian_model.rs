//! The built-in pedestrian: a low-poly rigged human (12 joints, one box per body part, each bound
//! to its joint) with a one-second walk cycle, facing +Z, 1.77 m tall, feet at y = 0.
//!
//! Materials are named `shirt`, `pants`, `skin`, `shoes` and `hair` so that each spawned person
//! can be given its own colours.

use std::f32::consts::TAU;

use serde_json::json;

use super::glb::{GlbBuilder, MeshData, quat_x};

/// Height of the model, metres.
pub const HEIGHT: f32 = 1.77;
/// Duration of the walk clip, seconds.
pub const CYCLE_SECONDS: f32 = 1.0;

struct Joint {
    name: &'static str,
    parent: Option<usize>,
    /// Rest position in model space (all rest rotations are identity).
    at: [f32; 3],
}

const JOINTS: [Joint; 12] = [
    Joint {
        name: "Hips",
        parent: None,
        at: [0.0, 0.95, 0.0],
    },
    Joint {
        name: "Spine",
        parent: Some(0),
        at: [0.0, 1.02, 0.0],
    },
    Joint {
        name: "Head",
        parent: Some(1),
        at: [0.0, 1.52, 0.0],
    },
    Joint {
        name: "UpperArm.L",
        parent: Some(1),
        at: [0.24, 1.46, 0.0],
    },
    Joint {
        name: "LowerArm.L",
        parent: Some(3),
        at: [0.24, 1.17, 0.0],
    },
    Joint {
        name: "UpperArm.R",
        parent: Some(1),
        at: [-0.24, 1.46, 0.0],
    },
    Joint {
        name: "LowerArm.R",
        parent: Some(5),
        at: [-0.24, 1.17, 0.0],
    },
    Joint {
        name: "UpperLeg.L",
        parent: Some(0),
        at: [0.095, 0.9, 0.0],
    },
    Joint {
        name: "LowerLeg.L",
        parent: Some(7),
        at: [0.095, 0.48, 0.0],
    },
    Joint {
        name: "UpperLeg.R",
        parent: Some(0),
        at: [-0.095, 0.9, 0.0],
    },
    Joint {
        name: "LowerLeg.R",
        parent: Some(9),
        at: [-0.095, 0.48, 0.0],
    },
    Joint {
        name: "Neck",
        parent: Some(1),
        at: [0.0, 1.47, 0.0],
    },
];

/// Generate the pedestrian GLB.
pub fn generate() -> Vec<u8> {
    build(true)
}

/// The pedestrian, with or without its walk clip (without: for tests of bad input).
pub fn build(with_walk: bool) -> Vec<u8> {
    let mut b = GlbBuilder::default();
    let shirt = b.material("shirt", [0.25, 0.35, 0.6], 0.8, 0.0);
    let pants = b.material("pants", [0.12, 0.12, 0.15], 0.85, 0.0);
    let skin = b.material("skin", [0.72, 0.52, 0.40], 0.6, 0.0);
    let shoes = b.material("shoes", [0.05, 0.05, 0.05], 0.5, 0.0);
    let hair = b.material("hair", [0.08, 0.06, 0.04], 0.9, 0.0);

    let mut parts: Vec<(usize, MeshData)> = [shirt, pants, skin, shoes, hair]
        .iter()
        .map(|&m| (m, MeshData::default()))
        .collect();
    let mut add = |mat: usize, min: [f32; 3], max: [f32; 3], joint: u16| {
        parts
            .iter_mut()
            .find(|(m, _)| *m == mat)
            .expect("material")
            .1
            .add_box(min, max, joint);
    };
    // Torso, pelvis, neck, head (with hair and a nose so the facing reads).
    add(shirt, [-0.19, 1.0, -0.11], [0.19, 1.5, 0.11], 1);
    add(pants, [-0.18, 0.86, -0.1], [0.18, 1.02, 0.1], 0);
    add(skin, [-0.05, 1.48, -0.05], [0.05, 1.56, 0.05], 11);
    add(skin, [-0.095, 1.55, -0.11], [0.095, 1.75, 0.1], 2);
    add(hair, [-0.1, 1.7, -0.12], [0.1, 1.77, 0.1], 2);
    add(hair, [-0.1, 1.57, -0.12], [0.1, 1.72, -0.08], 2);
    add(skin, [-0.02, 1.62, 0.1], [0.02, 1.66, 0.13], 2);
    for (side, ua, la) in [(1.0f32, 3u16, 4u16), (-1.0, 5, 6)] {
        let (x0, x1) = order(side * 0.195, side * 0.285);
        add(shirt, [x0, 1.16, -0.05], [x1, 1.49, 0.05], ua);
        add(
            skin,
            [x0 + 0.005, 0.88, -0.045],
            [x1 - 0.005, 1.17, 0.045],
            la,
        );
    }
    for (side, ul, ll) in [(1.0f32, 7u16, 8u16), (-1.0, 9, 10)] {
        let (x0, x1) = order(side * 0.025, side * 0.165);
        add(pants, [x0, 0.47, -0.075], [x1, 0.91, 0.075], ul);
        add(
            pants,
            [x0 + 0.01, 0.07, -0.065],
            [x1 - 0.01, 0.48, 0.065],
            ll,
        );
        add(
            shoes,
            [x0 + 0.005, 0.0, -0.07],
            [x1 - 0.005, 0.08, 0.17],
            ll,
        );
    }

    let primitives: Vec<_> = parts
        .iter()
        .filter(|(_, d)| !d.is_empty())
        .map(|(m, d)| d.primitive(&mut b, *m, true))
        .collect();
    b.meshes
        .push(json!({ "name": "Pedestrian", "primitives": primitives }));

    // Joint nodes with rest translations relative to their parents.
    let first_joint = b.nodes.len();
    for (i, j) in JOINTS.iter().enumerate() {
        let p = j.parent.map_or([0.0; 3], |p| JOINTS[p].at);
        let children: Vec<usize> = JOINTS
            .iter()
            .enumerate()
            .filter(|(_, c)| c.parent == Some(i))
            .map(|(ci, _)| first_joint + ci)
            .collect();
        let mut node = json!({ "name": j.name, "translation": [j.at[0] - p[0], j.at[1] - p[1], j.at[2] - p[2]] });
        if !children.is_empty() {
            node["children"] = json!(children);
        }
        b.node(node);
    }
    let ibm: Vec<f32> = JOINTS
        .iter()
        .flat_map(|j| {
            [
                1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, -j.at[0], -j.at[1],
                -j.at[2], 1.0,
            ]
        })
        .collect();
    let ibm_acc = b.floats(&ibm, "MAT4", 16, false, false);
    let joints: Vec<usize> = (0..JOINTS.len()).map(|i| first_joint + i).collect();
    b.skins.push(json!({ "name": "Rig", "joints": joints, "skeleton": first_joint, "inverseBindMatrices": ibm_acc }));
    let body = b.node(json!({ "name": "Body", "mesh": 0, "skin": 0 }));
    let root = b.node(json!({ "name": "Pedestrian", "children": [body, first_joint] }));

    if with_walk {
        walk_animation(&mut b, first_joint);
    }
    b.finish(&[root], "streetlife pedestrian generator")
}

fn order(a: f32, b: f32) -> (f32, f32) {
    (a.min(b), a.max(b))
}

/// The walk cycle: legs swing +-24 degrees, knees bend in the swing, arms swing opposite, the
/// hips bob twice per cycle.
fn walk_animation(b: &mut GlbBuilder, first_joint: usize) {
    const SAMPLES: usize = 17;
    let times: Vec<f32> = (0..SAMPLES)
        .map(|i| CYCLE_SECONDS * i as f32 / (SAMPLES - 1) as f32)
        .collect();
    let phase = |t: f32| TAU * t / CYCLE_SECONDS;
    let time_acc = b.floats(&times, "SCALAR", 1, false, true);
    let mut channels = Vec::new();
    let mut samplers = Vec::new();
    let mut rotation_track = |b: &mut GlbBuilder, joint: usize, angle: &dyn Fn(f32) -> f32| {
        let values: Vec<f32> = times.iter().flat_map(|&t| quat_x(angle(t))).collect();
        let out = b.floats(&values, "VEC4", 4, false, false);
        samplers.push(json!({ "input": time_acc, "output": out, "interpolation": "LINEAR" }));
        channels.push(json!({ "sampler": samplers.len() - 1, "target": { "node": first_joint + joint, "path": "rotation" } }));
    };
    let hip = 24f32.to_radians();
    let arm = 18f32.to_radians();
    // Positive X rotation swings a limb backward (its far end toward -Z).
    rotation_track(b, 7, &|t| -hip * phase(t).sin());
    rotation_track(b, 9, &|t| hip * phase(t).sin());
    rotation_track(b, 8, &|t| {
        (5.0 + 45.0 * phase(t).cos().max(0.0)).to_radians()
    });
    rotation_track(b, 10, &|t| {
        (5.0 + 45.0 * (-phase(t).cos()).max(0.0)).to_radians()
    });
    rotation_track(b, 3, &|t| arm * phase(t).sin());
    rotation_track(b, 5, &|t| -arm * phase(t).sin());
    rotation_track(b, 4, &|t| (-12.0 - 8.0 * phase(t).sin()).to_radians());
    rotation_track(b, 6, &|t| (-12.0 + 8.0 * phase(t).sin()).to_radians());
    // Hip bob: lowest when both feet are down (twice per cycle).
    let bob: Vec<f32> = times
        .iter()
        .flat_map(|&t| {
            [
                0.0,
                0.95 + 0.018 * (2.0 * phase(t)).cos().abs() - 0.009,
                0.0,
            ]
        })
        .collect();
    let bob_acc = b.floats(&bob, "VEC3", 3, false, false);
    samplers.push(json!({ "input": time_acc, "output": bob_acc, "interpolation": "LINEAR" }));
    channels.push(json!({ "sampler": samplers.len() - 1, "target": { "node": first_joint, "path": "translation" } }));
    b.animations
        .push(json!({ "name": "Walk", "channels": channels, "samplers": samplers }));
}
