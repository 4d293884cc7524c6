//! One built-in person from the MakeHuman base mesh: macro targets blended, scaled to the
//! persona's height, clothes as colour regions over the body's skin weights (slightly
//! inflated, so that they read as cloth), hair and skirt from MakeHuman's helper shells, every
//! part decimated, skinned to the `game_engine` skeleton, with walk and idle clips.

use anyhow::{Context, bail};
use glam::{Quat, Vec3};
use serde_json::json;

use super::gait::{self, Clip, Feet, Skeleton};
use super::mpfb2::Mpfb2;
use super::persona::{Bottoms, Persona, linear, macro_targets};
use crate::agents::CYCLE_DISTANCE_PER_HEIGHT;
use crate::agents::glb::GlbBuilder;

/// The most triangles a person may have.
pub const MAX_TRIANGLES: usize = 5000;
/// The far level of detail: this share of each part's triangles, drawn where a person shows
/// smaller than [`LOD1_MAX_PIXELS`] ([`lod1_distance`]). Its mesh's name ends in [`LOD1_SUFFIX`].
const LOD1_SCALE: f32 = 0.25;
pub const LOD1_SUFFIX: &str = ".lod1";
/// The tallest a person is drawn at the far level, output pixels: a quarter of the triangles
/// still give a smooth outline there (about 20 pixels a triangle), and on the CPU renderer a
/// person's near level costs about as much as a square metre of screen.
pub const LOD1_MAX_PIXELS: f32 = 320.0;
/// The height the switch is reckoned for, metres (an adult).
const LOD1_REFERENCE_HEIGHT: f32 = 1.75;

/// How far from a camera of `focal_px` (output pixels, vertical) a person shows
/// [`LOD1_MAX_PIXELS`] tall: beyond it the far level is drawn. By screen size rather than a
/// fixed distance, so that a 4K recording keeps the near level farther out and a panorama's
/// small cube faces draw nearly everyone at the far one.
pub fn lod1_distance(focal_px: f32) -> f32 {
    focal_px.max(0.0) * LOD1_REFERENCE_HEIGHT / LOD1_MAX_PIXELS
}
/// The hairline over the eyes' middle, metres for a 1.75 m person.
const HAIRLINE: f32 = 0.055;
/// Short hair is cut this share of the way from the neck's base to the crown behind the head
/// (and at [`SHORT_HAIR_FRONT`] in front, above the ears); the scalp behind is hair above it.
const NAPE_CUT: f32 = 0.2;
const SHORT_HAIR_FRONT: f32 = 0.5;
/// Bare leg drawn this far above a skirt's hem (rest pose, metres for a 1.75 m person).
const HEM_OVERLAP: f32 = 0.08;
/// Triangle budgets: the body (all its colour regions together), hair, skirt, each eye.
const BODY_TRIANGLES: usize = 4000;
const HAIR_TRIANGLES: usize = 400;
const SKIRT_TRIANGLES: usize = 420;
const EYE_TRIANGLES: usize = 24;

/// Materials, in the order they are written. `shirt` and `pants` are the names the renderer
/// tints per agent.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Part {
    Skin,
    Shirt,
    Pants,
    Shoes,
    Hair,
    Eyes,
}

const PARTS: [Part; 6] = [
    Part::Skin,
    Part::Shirt,
    Part::Pants,
    Part::Shoes,
    Part::Hair,
    Part::Eyes,
];

impl Part {
    fn name(self) -> &'static str {
        match self {
            Part::Skin => "skin",
            Part::Shirt => "shirt",
            Part::Pants => "pants",
            Part::Shoes => "shoes",
            Part::Hair => "hair",
            Part::Eyes => "eyes",
        }
    }

    /// How far the cloth stands off the skin, metres.
    fn offset(self) -> f32 {
        match self {
            Part::Shirt => 0.008,
            Part::Pants => 0.006,
            Part::Shoes => 0.01,
            Part::Hair => 0.006,
            Part::Skin | Part::Eyes => 0.0,
        }
    }

    fn roughness(self) -> f32 {
        match self {
            Part::Skin => 0.55,
            Part::Shoes => 0.5,
            Part::Eyes => 0.3,
            _ => 0.9,
        }
    }
}

/// What a built person is made of (for the asset notes and tests).
#[derive(Debug)]
pub struct Built {
    pub glb: Vec<u8>,
    /// Of the near level (the one the 5,000 limit is for) and of the far one.
    pub triangles: usize,
    pub far_triangles: usize,
}

/// Build one persona's GLB.
pub fn build(data: &Mpfb2, p: &Persona) -> anyhow::Result<Built> {
    // 1. The shape: macro targets on the base mesh, metres.
    let mut v = data.vertices.clone();
    for (target, w) in macro_targets(p) {
        for (i, d) in data
            .target(&format!("macrodetails/{target}"))
            .with_context(|| format!("{}: macro target {target}", p.name))?
        {
            v[i as usize] += d * w;
        }
    }
    let body: Vec<[u32; 4]> = quads_of(data, "body");
    let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
    for q in &body {
        for &i in q {
            lo = lo.min(v[i as usize].y);
            hi = hi.max(v[i as usize].y);
        }
    }
    let scale = p.height / (hi - lo);
    for x in &mut v {
        *x = (*x - Vec3::new(0.0, lo, 0.0)) * scale;
    }

    // 2. The skeleton: each bone's head at the mean of its joint vertices.
    let names: Vec<String> = data.bones.iter().map(|b| b.name.clone()).collect();
    let parents: Vec<Option<usize>> = data
        .bones
        .iter()
        .map(|b| {
            b.parent
                .as_ref()
                .map(|p| names.iter().position(|n| n == p).unwrap_or(0))
        })
        .collect();
    let mut rest: Vec<Vec3> = data
        .bones
        .iter()
        .map(|b| b.head.iter().map(|&i| v[i as usize]).sum::<Vec3>() / b.head.len() as f32)
        .collect();
    let idx = |n: &str| names.iter().position(|x| x == n).expect("bone");
    let ankles_z = 0.5 * (rest[idx("foot_l")].z + rest[idx("foot_r")].z);
    for x in v.iter_mut().chain(rest.iter_mut()) {
        x.z -= ankles_z;
    }
    let skeleton = Skeleton {
        names: names.clone(),
        parents,
        rest,
    };

    // 3. Skin weights: the four strongest bones of each vertex.
    let mut influences: Vec<Vec<(u16, f32)>> = vec![Vec::new(); v.len()];
    for (bone, list) in &data.weights {
        let Some(j) = names.iter().position(|n| n == bone) else {
            continue;
        };
        for &(i, w) in list {
            if let Some(inf) = influences.get_mut(i as usize) {
                inf.push((j as u16, w));
            }
        }
    }
    for inf in &mut influences {
        inf.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
        inf.truncate(4);
        let sum: f32 = inf.iter().map(|x| x.1).sum();
        if sum > 0.0 {
            for x in inf.iter_mut() {
                x.1 /= sum;
            }
        } else {
            inf.push((idx("pelvis") as u16, 1.0));
        }
    }

    // 4. Clothes: a part per vertex from its strongest bone and height, a part per quad by
    // majority, and the cloth inflated off the skin.
    let sk = &skeleton;
    let waist = 0.5 * (sk.rest[idx("pelvis")].y + sk.rest[idx("spine_01")].y);
    let ankle = 0.5 * (sk.rest[idx("foot_l")].y + sk.rest[idx("foot_r")].y);
    let neck = sk.rest[idx("neck_01")];
    // The neckline, cut by height so that it follows the neck's rings of quads: by the bones'
    // weights it zigzagged across them, a saw-toothed collar close up. A crew neck within
    // 9 cm of the neck's axis: 1.5 cm over the neck's base behind, 4 cm under it in front (+z
    // is forward); the shoulders beyond stay shirt.
    let body_scale = p.height / 1.75;
    let neckline = |at: Vec3| {
        let front = ((at.z - neck.z) / (0.05 * body_scale)).clamp(0.0, 1.0);
        neck.y + (0.015 - 0.055 * front) * body_scale
    };
    // Where short hair is cut: [`SHORT_HAIR_FRONT`] of the way from the neck's base to the crown
    // in front, [`NAPE_CUT`] behind.
    let short_cut = |at: Vec3| {
        let share = if at.z > neck.z {
            SHORT_HAIR_FRONT
        } else {
            NAPE_CUT
        };
        neck.y + share * (p.height - neck.y)
    };
    // A vertex's strongest bone, sides alike.
    let strongest = |i: usize| -> &str {
        let bone = influences[i]
            .first()
            .map_or("pelvis", |b| names[b.0 as usize].as_str());
        bone.trim_end_matches("_l").trim_end_matches("_r")
    };
    // The scalp under the hair is hair-coloured (a scalp texture's job): the decimated hair
    // shell has gaps, and skin showed through them as light dashes in dark hair. Above the
    // forehead ([`HAIRLINE`] over the eyes) and, behind the ears, above the short cut's nape
    // line.
    let eye = {
        let e: Vec<Vec3> = quads_of(data, "helper-l-eye")
            .iter()
            .flatten()
            .map(|&i| v[i as usize])
            .collect();
        e.iter().sum::<Vec3>() / e.len().max(1) as f32
    };
    let scalp = |at: Vec3| {
        p.hair.is_some()
            && (at.y > eye.y + HAIRLINE * body_scale
                || (at.z < neck.z - 0.03 * body_scale && at.y > short_cut(at)))
    };
    let part_of_vertex = |i: usize| -> Part {
        let y = v[i].y;
        let base = strongest(i);
        if base == "head" && scalp(v[i]) {
            return Part::Hair;
        }
        if matches!(base, "neck_01" | "spine_03" | "clavicle")
            && (v[i].x - neck.x).hypot(v[i].z - neck.z) < 0.09 * body_scale
        {
            return if y < neckline(v[i]) {
                Part::Shirt
            } else {
                Part::Skin
            };
        }
        match base {
            "head" | "neck_01" | "hand" => Part::Skin,
            b if ["index", "middle", "ring", "pinky", "thumb"]
                .iter()
                .any(|f| b.starts_with(f)) =>
            {
                Part::Skin
            }
            "foot" | "ball" => Part::Shoes,
            "lowerarm" if !p.long_sleeves => Part::Skin,
            "lowerarm" | "upperarm" | "clavicle" | "spine_01" | "spine_02" | "spine_03" => {
                Part::Shirt
            }
            _ if y > waist => Part::Shirt,
            "calf" if y < ankle + 0.02 * p.height => Part::Shoes,
            "calf" if p.bottoms != Bottoms::Trousers => Part::Skin,
            "thigh" if p.bottoms == Bottoms::Skirt => Part::Skin,
            _ => Part::Pants,
        }
    };
    let vertex_parts: Vec<Part> = (0..v.len()).map(part_of_vertex).collect();
    let quad_part = |q: &[u32; 4]| -> Part {
        let mut best = (0, Part::Skin);
        for part in PARTS {
            let n = q
                .iter()
                .filter(|&&i| vertex_parts[i as usize] == part)
                .count();
            if n > best.0 || (n == best.0 && n > 0 && part > best.1) {
                best = (n, part);
            }
        }
        best.1
    };
    let normals = vertex_normals(&v, &body);
    let mut offsets = vec![0.0f32; v.len()];
    let body_parts: Vec<Part> = body.iter().map(quad_part).collect();
    for (q, part) in body.iter().zip(&body_parts) {
        for &i in q {
            offsets[i as usize] = offsets[i as usize].max(part.offset());
        }
    }
    let mut positions = v.clone();
    for i in 0..v.len() {
        positions[i] += normals[i] * offsets[i];
    }
    // The legs under a skirt are not drawn: walking, the knees came through its shell as
    // patches of skin on the cloth. Bare leg from [`HEM_OVERLAP`] above the hem (at rest) down
    // stays, so that a swinging hem never shows a gap.
    let hem = (p.bottoms == Bottoms::Skirt).then(|| {
        quads_of(data, "helper-skirt")
            .iter()
            .flatten()
            .map(|&i| v[i as usize].y)
            .fold(f32::INFINITY, f32::min)
    });
    let under_skirt = |q: &[u32; 4]| {
        hem.is_some_and(|hem| {
            q.iter().all(|&i| {
                let i = i as usize;
                matches!(strongest(i), "thigh" | "calf") && v[i].y > hem + HEM_OVERLAP * body_scale
            })
        })
    };
    // Helper shells stand off along their own normals.
    let mut pieces: Vec<(Part, Vec<[u32; 4]>, usize)> = Vec::new();
    for part in [Part::Skin, Part::Shirt, Part::Pants, Part::Shoes] {
        let quads: Vec<[u32; 4]> = body
            .iter()
            .zip(&body_parts)
            .filter(|(q, bp)| **bp == part && !under_skirt(q))
            .map(|(q, _)| *q)
            .collect();
        let share = BODY_TRIANGLES * quads.len() / body.len().max(1);
        pieces.push((part, quads, share));
    }
    let shell = |group: &str, part: Part, budget: usize, positions: &mut Vec<Vec3>| {
        let quads = quads_of(data, group);
        let n = vertex_normals(&v, &quads);
        let mut seen = std::collections::BTreeSet::new();
        for &i in quads.iter().flatten() {
            if seen.insert(i) {
                positions[i as usize] = v[i as usize] + n[i as usize] * part.offset();
            }
        }
        (part, quads, budget)
    };
    if p.hair.is_some() {
        let mut hair = shell("helper-hair", Part::Hair, HAIR_TRIANGLES, &mut positions);
        if !p.long_hair {
            // Short hair: the helper cut above the ears in front, above the nape behind.
            hair.1.retain(|q| {
                q.iter().all(|&i| {
                    let at = v[i as usize];
                    at.y > short_cut(at)
                })
            });
        }
        pieces.push(hair);
    }
    if p.bottoms == Bottoms::Skirt {
        pieces.push(shell(
            "helper-skirt",
            Part::Pants,
            SKIRT_TRIANGLES,
            &mut positions,
        ));
    }
    for eye in ["helper-l-eye", "helper-r-eye"] {
        pieces.push(shell(eye, Part::Eyes, EYE_TRIANGLES, &mut positions));
    }
    let all_normals = {
        let all: Vec<[u32; 4]> = pieces.iter().flat_map(|p| p.1.iter().copied()).collect();
        vertex_normals(&positions, &all)
    };

    // 5. Decimation, part by part, with the borders between parts held so they still meet.
    let flat: Vec<f32> = positions.iter().flat_map(|p| p.to_array()).collect();
    let adapter = meshopt::VertexDataAdapter::new(bytemuck::cast_slice(&flat), 12, 0)
        .map_err(|e| anyhow::anyhow!("decimation: {e:?}"))?;
    let mut b = GlbBuilder::default();
    let colour = |part: Part| -> [f32; 3] {
        linear(match part {
            Part::Skin => p.skin,
            Part::Shirt => p.top,
            Part::Pants => p.bottoms_colour,
            Part::Shoes => p.shoes,
            Part::Hair => p.hair.unwrap_or([0.1; 3]),
            Part::Eyes => [0.12, 0.09, 0.07],
        })
    };
    let mut material_of = std::collections::BTreeMap::new();
    let mut triangles = [0usize; 2];
    for (lod, scale) in [(0usize, 1.0f32), (1, LOD1_SCALE)] {
        // The kept triangles by material: pieces of one material (the two eyes, trousers and
        // a skirt) become one primitive, one draw fewer each on the CPU renderer.
        let mut by_material: std::collections::BTreeMap<usize, Vec<u32>> = Default::default();
        for (part, quads, budget) in &pieces {
            let budget = (*budget as f32 * scale) as usize;
            // The far level drops what is too small to see (the eyes).
            if quads.is_empty() || budget < 12 {
                continue;
            }
            let tris: Vec<u32> = quads
                .iter()
                .flat_map(|q| [q[0], q[1], q[2], q[0], q[2], q[3]])
                .collect();
            let kept = meshopt::simplify(
                &tris,
                &adapter,
                (budget * 3).min(tris.len()),
                1.0,
                meshopt::SimplifyOptions::LockBorder,
                None,
            );
            if kept.is_empty() {
                continue;
            }
            triangles[lod] += kept.len() / 3;
            let material = *material_of.entry(*part).or_insert_with(|| {
                let m = b.material(part.name(), colour(*part), part.roughness(), 0.0);
                // Hair and skirt are open shells, seen from inside too.
                if matches!(part, Part::Hair | Part::Pants) {
                    b.materials[m]["doubleSided"] = json!(true);
                }
                m
            });
            by_material.entry(material).or_default().extend(&kept);
        }
        let primitives: Vec<_> = by_material
            .iter()
            .map(|(&material, kept)| {
                primitive(
                    &mut b,
                    kept,
                    &positions,
                    &all_normals,
                    &influences,
                    material,
                )
            })
            .collect();
        let name = if lod == 0 {
            p.name.to_string()
        } else {
            format!("{}{LOD1_SUFFIX}", p.name)
        };
        b.meshes
            .push(json!({ "name": name, "primitives": primitives }));
    }
    if triangles[0] > MAX_TRIANGLES {
        bail!(
            "{}: {} triangles after decimation (at most {MAX_TRIANGLES})",
            p.name,
            triangles[0]
        );
    }

    // 6. Skeleton nodes (rest rotations identity), skin, clips.
    let first_joint = b.nodes.len();
    for i in 0..names.len() {
        let parent_at = sk.parents[i].map_or(Vec3::ZERO, |p| sk.rest[p]);
        let t = sk.rest[i] - parent_at;
        let children: Vec<usize> = (0..names.len())
            .filter(|&c| sk.parents[c] == Some(i))
            .map(|c| first_joint + c)
            .collect();
        let mut node = json!({ "name": names[i], "translation": t.to_array() });
        if !children.is_empty() {
            node["children"] = json!(children);
        }
        b.node(node);
    }
    let ibm: Vec<f32> = sk
        .rest
        .iter()
        .flat_map(|r| glam::Mat4::from_translation(-*r).to_cols_array())
        .collect();
    let ibm_acc = b.floats(&ibm, "MAT4", 16, false, false);
    let root_joint = (0..names.len())
        .find(|&i| sk.parents[i].is_none())
        .context("the skeleton has no root")?;
    let joints: Vec<usize> = (0..names.len()).map(|i| first_joint + i).collect();
    b.skins.push(json!({ "name": "game_engine", "joints": joints, "skeleton": first_joint + root_joint, "inverseBindMatrices": ibm_acc }));
    let body_node = b.node(json!({ "name": "Body", "mesh": 0, "skin": 0 }));
    let far_node = b.node(json!({ "name": "Body.LOD1", "mesh": 1, "skin": 0 }));
    let root = b.node(
        json!({ "name": p.name, "children": [body_node, far_node, first_joint + root_joint] }),
    );

    let feet = Feet {
        heels: [
            heel(&v, &influences, &names, "l"),
            heel(&v, &influences, &names, "r"),
        ],
    };
    let out = gait::arm_out(p.weight);
    let walk = gait::walk(sk, feet, CYCLE_DISTANCE_PER_HEIGHT * p.height, out, 31);
    let idle = gait::idle(sk, out, 33);
    for clip in [&walk, &idle] {
        animation(&mut b, sk, clip, first_joint);
    }
    Ok(Built {
        glb: b.finish(
            &[root],
            "streetlife people generator (MakeHuman CC0 base mesh)",
        ),
        triangles: triangles[0],
        far_triangles: triangles[1],
    })
}

fn quads_of(data: &Mpfb2, group: &str) -> Vec<[u32; 4]> {
    data.quads
        .iter()
        .filter(|(_, g)| g == group)
        .map(|(q, _)| *q)
        .collect()
}

/// Area-weighted vertex normals of quads (zero for vertices they do not use).
fn vertex_normals(v: &[Vec3], quads: &[[u32; 4]]) -> Vec<Vec3> {
    let mut n = vec![Vec3::ZERO; v.len()];
    for q in quads {
        let [a, b, c, d] = q.map(|i| v[i as usize]);
        let face = (c - a).cross(d - b);
        for &i in q {
            n[i as usize] += face;
        }
    }
    n.iter().map(|x| x.normalize_or_zero()).collect()
}

/// The back of the heel on the ground: the rearmost vertex the foot bone leads.
fn heel(v: &[Vec3], influences: &[Vec<(u16, f32)>], names: &[String], side: &str) -> Vec3 {
    let foot = names.iter().position(|n| *n == format!("foot_{side}"));
    let mut best: Option<Vec3> = None;
    for (i, inf) in influences.iter().enumerate() {
        if inf.first().map(|b| b.0 as usize) == foot
            && best.is_none_or(|b| v[i].z < b.z)
            && v[i].y < 0.06
        {
            best = Some(v[i]);
        }
    }
    let h = best.unwrap_or(Vec3::ZERO);
    Vec3::new(h.x, 0.0, h.z)
}

/// One primitive from the kept triangles: compact vertices with normals and skin.
fn primitive(
    b: &mut GlbBuilder,
    tris: &[u32],
    positions: &[Vec3],
    normals: &[Vec3],
    influences: &[Vec<(u16, f32)>],
    material: usize,
) -> serde_json::Value {
    let mut remap = std::collections::BTreeMap::new();
    let mut order = Vec::new();
    let indices: Vec<u32> = tris
        .iter()
        .map(|&i| {
            *remap.entry(i).or_insert_with(|| {
                order.push(i as usize);
                (order.len() - 1) as u32
            })
        })
        .collect();
    let pos: Vec<f32> = order
        .iter()
        .flat_map(|&i| positions[i].to_array())
        .collect();
    let nrm: Vec<f32> = order.iter().flat_map(|&i| normals[i].to_array()).collect();
    let mut joints = Vec::with_capacity(order.len() * 4);
    let mut weights = Vec::with_capacity(order.len() * 4);
    for &i in &order {
        for k in 0..4 {
            let (j, w) = influences[i].get(k).copied().unwrap_or((0, 0.0));
            joints.push(j);
            weights.push(w);
        }
    }
    let pos = b.floats(&pos, "VEC3", 3, true, true);
    let nrm = b.floats(&nrm, "VEC3", 3, true, false);
    let j = b.joints(&joints);
    let w = b.floats(&weights, "VEC4", 4, true, false);
    let idx = b.indices(&indices);
    json!({
        "attributes": { "POSITION": pos, "NORMAL": nrm, "JOINTS_0": j, "WEIGHTS_0": w },
        "indices": idx,
        "material": material
    })
}

/// A clip as glTF: a rotation channel for every joint it moves, the pelvis translation.
fn animation(b: &mut GlbBuilder, sk: &Skeleton, clip: &Clip, first_joint: usize) {
    let times = b.floats(&clip.times(), "SCALAR", 1, false, true);
    let mut samplers = Vec::new();
    let mut channels = Vec::new();
    for j in 0..sk.names.len() {
        let moves = clip
            .poses
            .iter()
            .any(|p| p.rotations[j].dot(Quat::IDENTITY).abs() < 1.0 - 1e-7);
        if !moves {
            continue;
        }
        let mut prev = clip.poses[0].rotations[j];
        let values: Vec<f32> = clip
            .poses
            .iter()
            .flat_map(|p| {
                // Keep neighbouring keys in one hemisphere so interpolation takes the short way.
                let q = if prev.dot(p.rotations[j]) < 0.0 {
                    -p.rotations[j]
                } else {
                    p.rotations[j]
                };
                prev = q;
                q.to_array()
            })
            .collect();
        let out = b.floats(&values, "VEC4", 4, false, false);
        samplers.push(json!({ "input": times, "output": out, "interpolation": "LINEAR" }));
        channels.push(json!({ "sampler": samplers.len() - 1, "target": { "node": first_joint + j, "path": "rotation" } }));
    }
    let moved = clip.poses[0].moved;
    let parent_at = sk.parents[moved].map_or(Vec3::ZERO, |p| sk.rest[p]);
    let values: Vec<f32> = clip
        .poses
        .iter()
        .flat_map(|p| (sk.rest[moved] - parent_at + p.offset).to_array())
        .collect();
    let out = b.floats(&values, "VEC3", 3, false, false);
    samplers.push(json!({ "input": times, "output": out, "interpolation": "LINEAR" }));
    channels.push(json!({ "sampler": samplers.len() - 1, "target": { "node": first_joint + moved, "path": "translation" } }));
    let mut anim = json!({ "name": clip.name, "channels": channels, "samplers": samplers });
    if let Some(d) = clip.cycle_distance {
        // The distance the body covers per cycle, for players that match speed to stride.
        anim["extras"] = json!({ "cycle_distance": d });
    }
    b.animations.push(anim);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_far_level_starts_where_a_person_shows_lod1_max_pixels_tall() {
        // The demo's 1280x720 output: a person at the switch spans the limit.
        let fy = 1108.0;
        let d = lod1_distance(fy);
        assert!((fy * LOD1_REFERENCE_HEIGHT / d - LOD1_MAX_PIXELS).abs() < 1e-3);
        assert!((5.0..7.0).contains(&d), "{d}");
        // Twice the pixels keep the near level twice as far; a 256 px cube face almost nowhere.
        assert!((lod1_distance(2.0 * fy) - 2.0 * d).abs() < 1e-4);
        assert!(lod1_distance(128.0) < 1.0);
        assert_eq!(lod1_distance(-1.0), 0.0);
    }
}
