//! The committed GLB files in assets/ are exactly what the generators produce, and both are
//! valid glTF with the skin and clips the renderer expects.

use std::path::Path;

use streetlife::agents::{AgentAsset, AgentKind, car_model, pedestrian_model};

#[test]
fn committed_models_match_their_generators() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets");
    let mut files = vec![("pedestrian.glb".to_string(), pedestrian_model::generate())];
    for shape in &car_model::SHAPES {
        files.push((format!("cars/{}.glb", shape.name), car_model::build(shape)));
    }
    for (name, bytes) in files {
        let on_disk = std::fs::read(dir.join(&name)).unwrap();
        assert!(
            on_disk == bytes,
            "assets/{name} is stale: run `streetlife assets -o assets`"
        );
    }
}

#[test]
fn generated_models_parse_with_skin_and_clips() {
    let ped = gltf::Gltf::from_slice(&pedestrian_model::generate()).unwrap();
    assert_eq!(ped.skins().count(), 1);
    assert_eq!(ped.skins().next().unwrap().joints().count(), 12);
    assert_eq!(ped.animations().next().unwrap().name(), Some("Walk"));
    let car = gltf::Gltf::from_slice(&car_model::generate()).unwrap();
    assert_eq!(car.animations().next().unwrap().channels().count(), 4);
    // Both inspect cleanly as agents of their kind.
    AgentAsset::from_bytes(
        "p.glb",
        pedestrian_model::generate(),
        None,
        AgentKind::Pedestrian,
        None,
    )
    .unwrap();
    AgentAsset::from_bytes("c.glb", car_model::generate(), None, AgentKind::Car, None).unwrap();
}

/// MakeHuman's data (scripts/fetch_mpfb2.sh puts it in place; scripts/test runs that first).
fn mpfb2() -> streetlife::agents::people::mpfb2::Mpfb2 {
    use streetlife::agents::people::mpfb2;
    let dir = mpfb2::default_dir().expect("a home folder");
    mpfb2::Mpfb2::load(&dir).unwrap_or_else(|e| panic!("{e:#}"))
}

#[test]
fn committed_people_are_what_the_generator_makes() {
    use streetlife::agents::people::{self, PEOPLE};
    let data = mpfb2();
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/people");
    for (p, (name, embedded)) in PEOPLE.iter().zip(people::BUILTIN.iter()) {
        assert_eq!(p.name, *name);
        let built = people::build(&data, p).unwrap();
        assert!(
            built.triangles <= people::MAX_TRIANGLES,
            "{name}: {}",
            built.triangles
        );
        let on_disk = std::fs::read(dir.join(format!("{name}.glb"))).unwrap();
        assert!(
            on_disk == built.glb && *embedded == on_disk.as_slice(),
            "assets/people/{name}.glb is stale: run `streetlife assets -o assets`"
        );
    }
}

/// Sample a LINEAR glTF channel at `t`.
fn sample(times: &[f32], values: &[[f32; 4]], t: f32) -> [f32; 4] {
    let k = times.partition_point(|&x| x <= t).clamp(1, times.len() - 1);
    let (t0, t1) = (times[k - 1], times[k]);
    let a = ((t - t0) / (t1 - t0)).clamp(0.0, 1.0);
    let (q0, q1) = (
        glam::Quat::from_array(values[k - 1]),
        glam::Quat::from_array(values[k]),
    );
    q0.slerp(q1, a).to_array()
}

/// Joint world positions of a skinned GLB's skeleton with its clip `clip` at time `t`.
fn joints_at(
    doc: &gltf::Gltf,
    clip: &str,
    t: f32,
) -> std::collections::HashMap<String, glam::Vec3> {
    use glam::{Mat4, Quat, Vec3};
    let blob = doc.blob.as_deref().unwrap();
    let mut local: Vec<(Vec3, Quat)> = doc
        .nodes()
        .map(|n| {
            let (tr, r, _) = n.transform().decomposed();
            (Vec3::from(tr), Quat::from_array(r))
        })
        .collect();
    let anim = doc.animations().find(|a| a.name() == Some(clip)).unwrap();
    for ch in anim.channels() {
        let reader = ch.reader(|_| Some(blob));
        let times: Vec<f32> = reader.read_inputs().unwrap().collect();
        let node = ch.target().node().index();
        match reader.read_outputs().unwrap() {
            gltf::animation::util::ReadOutputs::Rotations(r) => {
                let values: Vec<[f32; 4]> = r.into_f32().collect();
                local[node].1 = Quat::from_array(sample(&times, &values, t));
            }
            gltf::animation::util::ReadOutputs::Translations(tr) => {
                let values: Vec<[f32; 4]> = tr.map(|v| [v[0], v[1], v[2], 0.0]).collect();
                let k = times.partition_point(|&x| x <= t).clamp(1, times.len() - 1);
                let a = ((t - times[k - 1]) / (times[k] - times[k - 1])).clamp(0.0, 1.0);
                let v0 = Vec3::from_slice(&values[k - 1][..3]);
                let v1 = Vec3::from_slice(&values[k][..3]);
                local[node].0 = v0.lerp(v1, a);
            }
            _ => {}
        }
    }
    let mut out = std::collections::HashMap::new();
    let mut stack: Vec<(gltf::Node, Mat4)> = doc
        .default_scene()
        .unwrap()
        .nodes()
        .map(|n| (n, Mat4::IDENTITY))
        .collect();
    while let Some((n, parent)) = stack.pop() {
        let (tr, r) = local[n.index()];
        let m = parent * Mat4::from_rotation_translation(r, tr);
        out.insert(
            n.name().unwrap_or("").to_string(),
            m.transform_point3(Vec3::ZERO),
        );
        stack.extend(n.children().map(|c| (c, m)));
    }
    out
}

#[test]
fn built_in_people_stand_still_on_their_stance_foot() {
    use streetlife::agents::{CYCLE_DISTANCE_PER_HEIGHT, people};
    for (name, bytes) in people::BUILTIN.iter() {
        let doc = gltf::Gltf::from_slice(bytes).unwrap();
        let skin = doc.skins().next().unwrap();
        assert_eq!(
            skin.joints().count(),
            53,
            "{name}: the game_engine skeleton"
        );
        let clips: Vec<_> = doc
            .animations()
            .filter_map(|a| a.name().map(String::from))
            .collect();
        assert_eq!(clips, ["Walk", "Idle"], "{name}");
        let meshes: Vec<_> = doc
            .meshes()
            .filter_map(|m| m.name().map(String::from))
            .collect();
        assert_eq!(meshes, [name.to_string(), format!("{name}.lod1")]);
        let asset = streetlife::agents::AgentAsset::from_bytes(
            "p.glb",
            bytes.to_vec(),
            None,
            streetlife::agents::AgentKind::Pedestrian,
            None,
        )
        .unwrap();
        assert!(
            asset.height() > 1.48 && asset.height() < 1.99,
            "{name}: {}",
            asset.height()
        );
        // Walk: the body moves one cycle distance per second; the left foot strikes at 0 and
        // is flat from 0.06 s to 0.33 s (stance fractions 0.1-0.55 of 0.6), then rolls over the
        // ball until toe-off at 0.6 s.
        let d = asset.stride.expect("the walk says its stride");
        // The stride is a typical one for the person's height.
        assert!(
            (d / asset.height() - CYCLE_DISTANCE_PER_HEIGHT).abs() < 0.05,
            "{name}: {d}"
        );
        let world = |t: f32, joint: &str| joints_at(&doc, "Walk", t)[joint] + glam::Vec3::Z * d * t;
        // A joint that stays put in the world for a quarter second from `from`.
        let stays = |joint: &str, what: &str, from: f32| {
            let p0 = world(from, joint);
            for i in 0..=10 {
                let t = from + 0.25 * i as f32 / 10.0;
                let p = world(t, joint);
                assert!(
                    (p - p0).length() < 0.01,
                    "{name}: the {what} slides at {t}: {p} vs {p0}"
                );
            }
        };
        stays("foot_l", "ankle", 0.07);
        stays("ball_l", "ball", 0.34);
        let ankle0 = world(0.07, "foot_l");
        // The swing foot lifts off the ground and lands a cycle distance further on.
        let rest_ankle = joints_at(&doc, "Idle", 0.0)["foot_l"].y;
        assert!(
            world(0.8, "foot_l").y > rest_ankle + 0.03,
            "{name}: no lift"
        );
        // Flat on the ground in stance: the ankle at its standing height.
        assert!(
            (ankle0.y - rest_ankle).abs() < 0.02,
            "{name}: stance ankle {}",
            ankle0.y
        );
        // Idle: both feet stay where they are.
        let i0 = joints_at(&doc, "Idle", 0.0);
        for t in [0.5, 1.3, 2.2, 3.1] {
            let i = joints_at(&doc, "Idle", t);
            for foot in ["foot_l", "foot_r", "ball_l", "ball_r"] {
                assert!(
                    (i[foot] - i0[foot]).length() < 0.01,
                    "{name}: {foot} moves in idle at {t}"
                );
            }
        }
    }
}

/// The rest-pose positions of each material's vertices in a built-in person's near mesh.
fn positions_by_material(bytes: &[u8]) -> std::collections::BTreeMap<String, Vec<glam::Vec3>> {
    let glb = gltf::Gltf::from_slice(bytes).unwrap();
    let blob = glb.blob.as_deref().expect("a GLB's binary chunk");
    let mut out: std::collections::BTreeMap<String, Vec<glam::Vec3>> = Default::default();
    let mesh = glb.document.meshes().next().unwrap();
    for prim in mesh.primitives() {
        let name = prim.material().name().unwrap_or("").to_string();
        let reader = prim.reader(|_| Some(blob));
        out.entry(name)
            .or_default()
            .extend(reader.read_positions().unwrap().map(glam::Vec3::from));
    }
    out
}

/// A skirted person's legs under the skirt are not drawn: walking, the knees came through it
/// as patches of skin on the cloth (the rest pose's skin between 12 cm over the hem and the
/// hips, within 12 cm of the middle: 163-188 vertices before, 30-32 now).
#[test]
fn the_legs_under_a_skirt_are_not_drawn() {
    use streetlife::agents::people::{self, PEOPLE, persona::Bottoms};
    let mut skirted = 0;
    for (p, (name, bytes)) in PEOPLE.iter().zip(people::BUILTIN.iter()) {
        if p.bottoms != Bottoms::Skirt {
            continue;
        }
        skirted += 1;
        let parts = positions_by_material(bytes);
        let (skin, skirt) = (&parts["skin"], &parts["pants"]);
        let hem = skirt.iter().map(|q| q.y).fold(f32::MAX, f32::min);
        let hips = 0.5 * p.height;
        assert!(hem < hips - 0.2, "{name}: hem {hem}");
        let legs = skin
            .iter()
            .filter(|q| q.y > hem + 0.12 && q.y < hips && q.x.abs() < 0.12)
            .count();
        assert!(
            legs < 50,
            "{name}: {legs} skin vertices of the legs under the skirt"
        );
        // Below a hem above the ankles the legs are drawn (girl_15's skirt reaches the
        // floor).
        assert!(
            hem < 0.25 || skin.iter().any(|q| q.y < hem && q.y > 0.2),
            "{name}: no shins"
        );
    }
    assert_eq!(skirted, 3);
}

/// A haired person's scalp is hair-coloured (the decimated hair shell has gaps, through which
/// a scalp of skin showed as light dashes in dark hair), and the face stays skin. Skin
/// vertices on the back of the crown (its top 5%, behind the head's middle): 40-55 before,
/// 12-29 now, the bald man's 54; on the face
/// between the chin and the brows, in front of the eyes and within their width: 151-237 before
/// and now.
#[test]
fn the_scalp_under_the_hair_is_hair_and_the_face_skin() {
    use streetlife::agents::people::{self, PEOPLE};
    let face_of = |parts: &std::collections::BTreeMap<String, Vec<glam::Vec3>>| {
        let eyes = &parts["eyes"];
        let eye = eyes.iter().sum::<glam::Vec3>() / eyes.len() as f32;
        parts["skin"]
            .iter()
            .filter(|q| {
                q.x.abs() < 0.045 && q.z > eye.z - 0.015 && q.y < eye.y + 0.02 && q.y > eye.y - 0.09
            })
            .count()
    };
    for (p, (name, bytes)) in PEOPLE.iter().zip(people::BUILTIN.iter()) {
        let parts = positions_by_material(bytes);
        let skin = &parts["skin"];
        let top = skin
            .iter()
            .chain(parts.get("hair").into_iter().flatten())
            .map(|q| q.y)
            .fold(f32::MIN, f32::max);
        let head: Vec<_> = skin
            .iter()
            .filter(|q| q.y > top - 0.12 * p.height)
            .collect();
        let middle = head.iter().map(|q| q.z).sum::<f32>() / head.len().max(1) as f32;
        let crown = head
            .iter()
            .filter(|q| q.y > top - 0.05 * p.height && q.z < middle)
            .count();
        let face = face_of(&parts);
        if p.hair.is_some() {
            assert!(crown <= 30, "{name}: {crown} skin vertices on the crown");
        }
        assert!(face > 120, "{name}: {face} skin vertices on the face");
    }
}
