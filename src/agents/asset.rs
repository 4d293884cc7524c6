//! Inspecting an agent's glTF before it is used: its files, its rest-pose size, its clips.
//!
//! Bevy loads the model; this reads it once with the `gltf` crate to know how to scale it to a
//! realistic height, where its feet are, and which clip is its walk cycle.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use glam::{Mat4, Vec3};

/// What kind of agent an asset is for (the checks differ).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AgentKind {
    Pedestrian,
    Car,
}

/// A glTF asset ready to hand to Bevy.
#[derive(Clone, Debug)]
pub struct AgentAsset {
    /// File name the main file is registered under (the extension matters to Bevy's loader).
    pub name: String,
    /// The main file and every external file it references, relative to the main file's folder.
    pub files: Vec<(PathBuf, Vec<u8>)>,
    /// Rest-pose bounds in the asset's units (Y up).
    pub min: Vec3,
    pub max: Vec3,
    /// The clip to play and its length, seconds.
    pub clip: Option<(usize, String, f32)>,
    /// Distance (asset units) the walk clip's body covers per cycle, where the file says so
    /// (`extras.cycle_distance` on the animation, as the built-in people have).
    pub stride: Option<f32>,
    /// Wheel radius (asset units) a car's clip turns its wheels for, once per cycle, where the
    /// file says so (`extras.wheel_radius`, as the built-in cars have).
    pub wheel_radius: Option<f32>,
    /// A standing clip (named idle or stand), blended in as a pedestrian slows to a stop.
    pub idle: Option<(usize, String, f32)>,
    /// Whether a mesh of it is a far level of detail (named `*.lod1`, as the built-in people's).
    pub has_far_level: bool,
    /// Whether the model's front is -Z rather than glTF's +Z (many exporters do that).
    pub faces_negative_z: bool,
}

impl AgentAsset {
    pub fn height(&self) -> f32 {
        self.max.y - self.min.y
    }

    /// Scale that makes this asset `target` metres tall (pedestrians) or long (cars; a car is
    /// also kept at most half its length wide, mirrors included, so toy-proportioned models do not become giants).
    pub fn scale_to(&self, kind: AgentKind, target: f32) -> f32 {
        let size = self.max - self.min;
        match kind {
            AgentKind::Pedestrian => target / size.y,
            AgentKind::Car => {
                let (length, width) = (size.z.max(size.x), size.z.min(size.x));
                (target / length).min(0.5 * target / width)
            }
        }
    }

    /// Inspect GLB or glTF bytes; `dir` resolves external buffers of a .gltf file.
    pub fn from_bytes(
        name: &str,
        bytes: Vec<u8>,
        dir: Option<&Path>,
        kind: AgentKind,
        clip_hint: Option<&str>,
    ) -> anyhow::Result<Self> {
        let gltf = gltf::Gltf::from_slice(&bytes)
            .with_context(|| format!("{name}: is not a valid glTF/GLB file"))?;
        let mut files = vec![(PathBuf::from(name), bytes.clone())];
        let mut buffers: Vec<Vec<u8>> = Vec::new();
        for buffer in gltf.buffers() {
            match buffer.source() {
                gltf::buffer::Source::Bin => buffers.push(
                    gltf.blob
                        .clone()
                        .with_context(|| format!("{name}: its GLB has no binary chunk"))?,
                ),
                gltf::buffer::Source::Uri(uri) if uri.starts_with("data:") => {
                    buffers.push(super::validate::decode_data_uri(uri).with_context(|| {
                        format!("{name}: buffer {} is embedded as", buffer.index())
                    })?)
                }
                gltf::buffer::Source::Uri(uri) => {
                    let dir = dir.with_context(|| {
                        format!("{name}: references {uri}, but no folder to find it in")
                    })?;
                    let path = dir.join(uri);
                    let data = std::fs::read(&path).with_context(|| {
                        format!("{name}: its buffer {} cannot be read", path.display())
                    })?;
                    files.push((PathBuf::from(uri), data.clone()));
                    buffers.push(data);
                }
            }
        }
        for image in gltf.images() {
            if let gltf::image::Source::Uri { uri, .. } = image.source()
                && !uri.starts_with("data:")
                && let Some(dir) = dir
            {
                let path = dir.join(uri);
                let data = std::fs::read(&path).with_context(|| {
                    format!("{name}: its texture {} cannot be read", path.display())
                })?;
                files.push((PathBuf::from(uri), data));
            }
        }
        super::validate::check(&gltf, &buffers).with_context(|| {
            format!("{name}: is a broken glTF: fix or re-export it (a glTF validator names the same problem)")
        })?;
        let scene = gltf
            .default_scene()
            .or_else(|| gltf.scenes().next())
            .with_context(|| format!("{name}: has no scene"))?;
        let has_skin = gltf.skins().next().is_some();
        if kind == AgentKind::Pedestrian && !has_skin {
            bail!(
                "{name}: has no skin (no skeleton): a pedestrian must be a skinned, animated glTF"
            );
        }
        let clips: Vec<(usize, String, f32)> = gltf
            .animations()
            .map(|a| {
                let duration = a
                    .channels()
                    .filter_map(|c| {
                        c.sampler().input().max().and_then(|v| {
                            v.as_array()
                                .and_then(|a| a.first().and_then(|x| x.as_f64()))
                        })
                    })
                    .fold(0.0f64, f64::max) as f32;
                (a.index(), a.name().unwrap_or("").to_string(), duration)
            })
            .collect();
        if kind == AgentKind::Pedestrian && clips.is_empty() {
            bail!("{name}: has no animation: a pedestrian needs a walk clip");
        }
        let clip =
            choose_clip(&clips, clip_hint, kind).map_err(|e| anyhow::anyhow!("{name}: {e}"))?;
        let clip_extra = |key: &str| {
            let c = clip.as_ref()?;
            let extras = gltf
                .animations()
                .nth(c.0)?
                .extras()
                .as_ref()?
                .get()
                .to_string();
            let v: serde_json::Value = serde_json::from_str(&extras).ok()?;
            v.get(key)?
                .as_f64()
                .map(|d| d as f32)
                .filter(|d| d.is_finite() && *d > 0.0)
        };
        let stride = clip_extra("cycle_distance");
        let wheel_radius = clip_extra("wheel_radius");
        let idle = clips
            .iter()
            .filter(|c| c.2 > 0.0 && clip.as_ref().is_none_or(|w| w.0 != c.0))
            .find(|c| {
                let n = c.1.to_ascii_lowercase();
                n.contains("idle") || n.contains("stand")
            })
            .cloned();

        // Rest-pose bounds: world transforms of the node tree; skinned vertices through their joints.
        // The hierarchy is a checked forest, walked without recursion (however deep it is).
        let mut world = vec![Mat4::IDENTITY; gltf.nodes().len()];
        let mut stack: Vec<(gltf::Node, Mat4)> =
            scene.nodes().map(|n| (n, Mat4::IDENTITY)).collect();
        while let Some((n, parent)) = stack.pop() {
            let m = parent * Mat4::from_cols_array_2d(&n.transform().matrix());
            world[n.index()] = m;
            stack.extend(n.children().map(|c| (c, m)));
        }
        let (mut min, mut max) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
        let mut visit_nodes: Vec<gltf::Node> = scene.nodes().collect();
        while let Some(node) = visit_nodes.pop() {
            visit_nodes.extend(node.children());
            let Some(mesh) = node.mesh() else { continue };
            let joint_mats: Option<Vec<Mat4>> = node.skin().map(|skin| {
                let reader = skin.reader(|b| buffers.get(b.index()).map(|v| v.as_slice()));
                let ibms: Vec<Mat4> = reader
                    .read_inverse_bind_matrices()
                    .map(|it| it.map(|m| Mat4::from_cols_array_2d(&m)).collect())
                    .unwrap_or_else(|| vec![Mat4::IDENTITY; skin.joints().count()]);
                skin.joints()
                    .zip(ibms)
                    .map(|(j, ibm)| world[j.index()] * ibm)
                    .collect()
            });
            for prim in mesh.primitives() {
                let reader = prim.reader(|b| buffers.get(b.index()).map(|v| v.as_slice()));
                let Some(positions) = reader.read_positions() else {
                    continue;
                };
                let positions: Vec<Vec3> = positions.map(Vec3::from).collect();
                let transformed: Vec<Vec3> =
                    match (&joint_mats, reader.read_joints(0), reader.read_weights(0)) {
                        (Some(mats), Some(joints), Some(weights)) => positions
                            .iter()
                            .zip(joints.into_u16().zip(weights.into_f32()))
                            .map(|(&p, (j, w))| {
                                (0..4)
                                    .map(|i| {
                                        mats.get(j[i] as usize)
                                            .map_or(Vec3::ZERO, |m| m.transform_point3(p) * w[i])
                                    })
                                    .sum::<Vec3>()
                            })
                            .collect(),
                        _ => positions
                            .iter()
                            .map(|&p| world[node.index()].transform_point3(p))
                            .collect(),
                    };
                for p in transformed.into_iter().filter(|p| p.is_finite()) {
                    min = min.min(p);
                    max = max.max(p);
                }
            }
        }
        if !(min.is_finite() && max.is_finite()) || max.y - min.y <= 1e-6 {
            bail!("{name}: has no visible geometry in its default scene");
        }
        Ok(Self {
            name: name.into(),
            files,
            min,
            max,
            clip,
            stride,
            wheel_radius,
            idle,
            has_far_level: gltf.meshes().any(|m| {
                m.name()
                    .is_some_and(|n| n.ends_with(crate::agents::people::LOD1_SUFFIX))
            }),
            faces_negative_z: false,
        })
    }

    /// Inspect a glTF or GLB file on disk.
    pub fn from_file(
        path: &Path,
        kind: AgentKind,
        clip_hint: Option<&str>,
    ) -> anyhow::Result<Self> {
        let bytes =
            std::fs::read(path).with_context(|| format!("{}: cannot be read", path.display()))?;
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        if !matches!(ext.as_deref(), Some("glb") | Some("gltf")) {
            bail!("{}: is not a .glb or .gltf file", path.display());
        }
        let name = path
            .file_name()
            .and_then(|n| n.to_str())
            .unwrap_or("agent.glb")
            .to_string();
        Self::from_bytes(&name, bytes, path.parent(), kind, clip_hint)
            .map_err(|e| anyhow::anyhow!("{} ({})", e, path.display()))
    }
}

/// The clip to play: the one named by the hint, else the first whose name says walk, then move
/// or run, else (for cars, or a pedestrian with one clip that is not a standing one) the first.
/// A pedestrian with no such clip is refused: it would slide about frozen.
fn choose_clip(
    clips: &[(usize, String, f32)],
    hint: Option<&str>,
    kind: AgentKind,
) -> anyhow::Result<Option<(usize, String, f32)>> {
    let names = || clips.iter().map(|c| c.1.as_str()).collect::<Vec<_>>();
    if let Some(h) = hint {
        return clips
            .iter()
            .find(|c| c.1.eq_ignore_ascii_case(h))
            .cloned()
            .map(Some)
            .with_context(|| format!("has no clip named {h:?} (it has {:?})", names()));
    }
    let by = |word: &str| {
        clips
            .iter()
            .find(|c| c.1.to_ascii_lowercase().contains(word))
            .cloned()
    };
    let named = by("walk").or_else(|| by("move")).or_else(|| by("run"));
    let chosen = match (named, kind) {
        (Some(c), _) => Some(c),
        (None, AgentKind::Car) => clips.first().cloned(),
        (None, AgentKind::Pedestrian) => {
            let standing = |n: &str| {
                let n = n.to_ascii_lowercase();
                ["idle", "stand", "pose", "rest"]
                    .iter()
                    .any(|w| n.contains(w))
            };
            let moving: Vec<_> = clips.iter().filter(|c| !standing(&c.1)).collect();
            match moving.as_slice() {
                [one] => Some((*one).clone()),
                [] => bail!(
                    "has no walk clip (its clips: {:?}): a pedestrian needs one, or name the clip to use with --pedestrian-clip",
                    names()
                ),
                _ => bail!(
                    "has several clips and none is named walk (its clips: {:?}): name the walk with --pedestrian-clip",
                    names()
                ),
            }
        }
    };
    match chosen {
        Some(c) if c.2 <= 0.0 && kind == AgentKind::Pedestrian => bail!(
            "its clip {:?} has no length (a single pose): a pedestrian needs a walk cycle",
            c.1
        ),
        c => Ok(c.filter(|c| c.2 > 0.0)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn built_in_pedestrian_is_measured_right() {
        let a = crate::agents::builtin_pedestrian();
        assert!(
            (a.height() - crate::agents::pedestrian_model::HEIGHT).abs() < 0.01,
            "{}",
            a.height()
        );
        assert!(a.min.y.abs() < 1e-4);
        let (_, name, dur) = a.clip.clone().unwrap();
        assert_eq!(name, "Walk");
        assert!((dur - 1.0).abs() < 1e-5);
        assert!((a.scale_to(AgentKind::Pedestrian, 1.77) - 1.0).abs() < 0.01);
    }

    #[test]
    fn built_in_car_is_measured_right() {
        for (a, shape) in crate::agents::builtin_cars()
            .iter()
            .zip(&crate::agents::car_model::SHAPES)
        {
            let size = a.max - a.min;
            // The front plate's characters stand 3.6 cm proud, the rear diffuser 3 cm; mirrors
            // 8 cm at each side.
            assert!(
                (size.z - shape.length - 0.066).abs() < 0.005,
                "{}: {size}",
                shape.name
            );
            assert!(
                (size.x - shape.width - 0.16).abs() < 0.01,
                "{}: {size}",
                shape.name
            );
            assert!(a.min.y.abs() < 1e-3, "wheels touch y = 0: {}", a.min.y);
            assert!((a.scale_to(AgentKind::Car, size.z) - 1.0).abs() < 1e-4);
            assert_eq!(a.wheel_radius, Some(shape.wheel_radius));
        }
    }

    #[test]
    fn toy_proportioned_cars_are_scaled_by_width_too() {
        let toy = AgentAsset {
            name: "toy.glb".into(),
            files: vec![],
            min: Vec3::ZERO,
            max: Vec3::new(1.5, 1.3, 2.55),
            clip: None,
            stride: None,
            wheel_radius: None,
            idle: None,
            has_far_level: false,
            faces_negative_z: false,
        };
        let s = toy.scale_to(AgentKind::Car, 4.3);
        assert!((s * 1.5 - 0.5 * 4.3).abs() < 1e-4, "width limited: {s}");
    }

    #[test]
    fn a_pedestrian_without_a_clip_is_refused() {
        let still = crate::agents::pedestrian_model::build(false);
        let e = AgentAsset::from_bytes("still.glb", still, None, AgentKind::Pedestrian, None)
            .unwrap_err();
        assert!(e.to_string().contains("no animation"), "{e}");
    }

    #[test]
    fn a_pedestrian_needs_a_walk_clip() {
        let clip = |i: usize, n: &str, d: f32| (i, n.to_string(), d);
        let walkless = [clip(0, "Idle", 2.0), clip(1, "T-Pose", 0.0)];
        let e = choose_clip(&walkless, None, AgentKind::Pedestrian).unwrap_err();
        assert!(e.to_string().contains("no walk clip"), "{e}");
        assert!(e.to_string().contains("--pedestrian-clip"), "{e}");
        let two = [clip(0, "Jump", 1.0), clip(1, "Wave", 1.0)];
        let e = choose_clip(&two, None, AgentKind::Pedestrian).unwrap_err();
        assert!(e.to_string().contains("several clips"), "{e}");
        // One clip that is not a standing one is taken (exporters name clips oddly).
        let one = [clip(0, "Idle", 2.0), clip(3, "mixamo.com", 1.1)];
        let c = choose_clip(&one, None, AgentKind::Pedestrian).unwrap();
        assert_eq!(c.unwrap().0, 3);
        let frozen = [clip(0, "Walk", 0.0)];
        assert!(choose_clip(&frozen, None, AgentKind::Pedestrian).is_err());
        // A hint wins; a car takes its first clip.
        let c = choose_clip(&two, Some("wave"), AgentKind::Pedestrian).unwrap();
        assert_eq!(c.unwrap().0, 1);
        assert_eq!(
            choose_clip(&two, None, AgentKind::Car).unwrap().unwrap().0,
            0
        );
    }

    #[test]
    fn a_car_is_not_a_pedestrian() {
        let e = AgentAsset::from_bytes(
            "c.glb",
            crate::agents::car_model::generate(),
            None,
            AgentKind::Pedestrian,
            None,
        )
        .unwrap_err();
        assert!(e.to_string().contains("no skin"), "{e}");
        let e =
            AgentAsset::from_bytes("x.glb", b"not a model".to_vec(), None, AgentKind::Car, None)
                .unwrap_err();
        assert!(e.to_string().contains("not a valid glTF"), "{e}");
    }
}
