//! Agents on screen: each simulated pedestrian and car gets its glTF model as a child, scaled to
//! its height (or length), feet on the ground, facing its heading, its clip played at the rate
//! its speed asks for.

use std::path::Path;

use bevy::animation::{AnimationPlayer, graph::AnimationNodeIndex};
use bevy::asset::io::embedded::EmbeddedAssetRegistry;
use bevy::camera::visibility::VisibilityRange;
use bevy::gltf::{GltfAssetLabel, GltfMaterialName, GltfMeshName};
use bevy::prelude::*;
use bevy::world_serialization::{WorldAsset, WorldAssetRoot, WorldInstanceReady};

use crate::agents::{AgentAsset, AgentKind, CYCLE_DISTANCE_PER_HEIGHT};
use crate::simulate::{Car, Look, Motion, Pedestrian, PreviousMotion};

/// A model ready for spawning: its asset facts, scene handle and clip graph.
#[derive(Clone)]
pub struct AgentModel {
    pub asset: AgentAsset,
    pub path: String,
    /// Held so the model stays loaded between agents.
    pub scene: Handle<WorldAsset>,
    pub graph: Option<ClipGraph>,
    pub kind: AgentKind,
    /// Whether the model has a far level of detail (a mesh named `*.lod1`).
    pub has_far_level: bool,
}

/// The walk (or drive) clip's node and, where the model has one, the idle clip's.
#[derive(Clone)]
pub struct ClipGraph {
    pub graph: Handle<AnimationGraph>,
    pub walk: AnimationNodeIndex,
    pub idle: Option<AnimationNodeIndex>,
}

#[derive(Resource, Clone)]
pub struct AgentModels {
    /// Each agent draws one of the models of its kind (by its look's variant).
    pub pedestrians: Vec<AgentModel>,
    pub cars: Vec<AgentModel>,
}

impl AgentModels {
    pub fn pedestrian(&self, look: &Look) -> &AgentModel {
        &self.pedestrians[look.variant as usize % self.pedestrians.len()]
    }

    pub fn car(&self, look: &Look) -> &AgentModel {
        &self.cars[look.variant as usize % self.cars.len()]
    }

    /// The model an agent is drawn with.
    pub fn of(&self, look: &Look, is_pedestrian: bool) -> &AgentModel {
        if is_pedestrian {
            self.pedestrian(look)
        } else {
            self.car(look)
        }
    }

    pub fn all(&self) -> impl Iterator<Item = &AgentModel> {
        self.pedestrians.iter().chain(&self.cars)
    }
}

/// The assets to use (built-in unless the user gave others).
#[derive(Resource, Clone)]
pub struct AgentAssets {
    /// At least one.
    pub pedestrians: Vec<AgentAsset>,
    /// Whether the pedestrians are drawn at their own height (the built-in people, whose
    /// heights are part of who they are) rather than at the height the simulation gave.
    pub natural_height: bool,
    /// At least one.
    pub cars: Vec<AgentAsset>,
    /// Whether the cars keep their own length (the built-in ones) rather than the standard
    /// length the simulation spaces them for.
    pub natural_length: bool,
}

/// Register an asset's files in the embedded asset source under `streetlife/agents/<slot>/`.
pub fn register_asset(registry: &EmbeddedAssetRegistry, slot: &str, asset: &AgentAsset) -> String {
    for (rel, bytes) in &asset.files {
        let path = Path::new("streetlife/agents").join(slot).join(rel);
        registry.insert_asset(path.clone(), &path, bytes.clone());
    }
    format!("embedded://streetlife/agents/{slot}/{}", asset.name)
}

pub fn load_models(
    mut commands: Commands,
    server: Res<AssetServer>,
    registry: Res<EmbeddedAssetRegistry>,
    assets: Res<AgentAssets>,
    mut graphs: ResMut<Assets<AnimationGraph>>,
) {
    let mut load = |slot: &str, asset: &AgentAsset, kind| {
        let path = register_asset(&registry, slot, asset);
        let graph = asset.clip.as_ref().map(|(i, _, _)| {
            let mut clips =
                vec![server.load(GltfAssetLabel::Animation(*i).from_asset(path.clone()))];
            if let Some((j, _, _)) = &asset.idle {
                clips.push(server.load(GltfAssetLabel::Animation(*j).from_asset(path.clone())));
            }
            let (graph, nodes) = AnimationGraph::from_clips(clips);
            ClipGraph {
                graph: graphs.add(graph),
                walk: nodes[0],
                idle: nodes.get(1).copied(),
            }
        });
        let scene = server.load(GltfAssetLabel::Scene(0).from_asset(path.clone()));
        AgentModel {
            asset: asset.clone(),
            path,
            scene,
            graph,
            kind,
            has_far_level: asset.has_far_level,
        }
    };
    let pedestrians = assets
        .pedestrians
        .iter()
        .enumerate()
        .map(|(i, a)| load(&format!("pedestrian{i}"), a, AgentKind::Pedestrian))
        .collect();
    let cars = assets
        .cars
        .iter()
        .enumerate()
        .map(|(i, a)| load(&format!("car{i}"), a, AgentKind::Car))
        .collect();
    commands.insert_resource(AgentModels { pedestrians, cars });
}

/// On the model child: which agent it belongs to.
#[derive(Component)]
pub struct ModelOf(pub Entity);

/// On the agent: its animation player (once the model is spawned), its clip nodes and the walk
/// clip's rate factor (playback speed per m/s).
#[derive(Component)]
pub struct Animator {
    pub player: Option<Entity>,
    pub clips: Option<ClipGraph>,
    pub rate_per_speed: f32,
}

/// On the agent: the ground it hides from the sky (its contact shadow), in its own frame.
#[derive(Component, Clone, Copy, Debug)]
pub struct Footprint {
    /// Half length (along its heading) and half width, metres.
    pub half: Vec2,
    /// Distance over which the darkening fades out, metres.
    pub falloff: f32,
    /// Darkening at the footprint (0..1 of the ambient light).
    pub strength: f32,
}

impl Footprint {
    /// A person of height `h`: the feet and the body above them.
    pub fn pedestrian(h: f32) -> Self {
        Self {
            half: Vec2::new(0.08 * h, 0.1 * h),
            falloff: 0.3 * h,
            strength: 0.45,
        }
    }

    /// A car of this length and width: dark under the floor, fading out a little past it.
    pub fn car(length: f32, width: f32) -> Self {
        Self {
            half: Vec2::new(0.5 * length - 0.2, 0.5 * width - 0.12),
            falloff: 0.16 * length,
            strength: 0.9,
        }
    }
}

/// Below this speed (m/s) a person with an idle clip blends from walking to standing.
const STAND_SPEED: f32 = 0.35;

pub fn attach_models(
    mut commands: Commands,
    models: Res<AgentModels>,
    assets: Res<AgentAssets>,
    added: Query<(Entity, &Look, Option<&Pedestrian>), Or<(Added<Pedestrian>, Added<Car>)>>,
) {
    for (agent, look, pedestrian) in &added {
        let is_ped = pedestrian.is_some();
        let model = models.of(look, is_ped);
        let a = &model.asset;
        let (target, rate_per_speed) = if is_ped {
            // The person's own height, or the one the simulation gave.
            let h = if assets.natural_height {
                a.height()
            } else {
                pedestrian.map_or(crate::simulate::PEDESTRIAN_HEIGHT, |p| p.height)
            };
            let duration = a.clip.as_ref().map_or(1.0, |c| c.2);
            // The stride the clip was made for (scaled with the model), else a typical one.
            let stride = a.stride.map_or(CYCLE_DISTANCE_PER_HEIGHT * h, |d| {
                d * a.scale_to(AgentKind::Pedestrian, h)
            });
            (h, duration / stride)
        } else {
            let len = if assets.natural_length {
                let size = a.max - a.min;
                size.z.max(size.x)
            } else {
                crate::simulate::CAR_LENGTH * look.scale
            };
            let s = a.scale_to(AgentKind::Car, len);
            // Wheels the file describes (the built-in cars), else typical ~0.33 m ones.
            let radius = a.wheel_radius.map_or(0.33, |r| r * s);
            let duration = a.clip.as_ref().map_or(1.0, |c| c.2);
            (len, duration / (std::f32::consts::TAU * radius))
        };
        let s = a.scale_to(model.kind, target);
        let size = (a.max - a.min) * s;
        let footprint = if is_ped {
            Footprint::pedestrian(target)
        } else {
            Footprint::car(size.z.max(size.x), size.z.min(size.x))
        };
        let centre = 0.5 * (a.min + a.max);
        let offset = Vec3::new(-centre.x, -a.min.y, -centre.z) * s;
        let child = commands
            .spawn((WorldAssetRoot(model.scene.clone()), ModelOf(agent), {
                // Turn models whose front is -Z to face +Z, the way agents head.
                let turn = Quat::from_rotation_y(if a.faces_negative_z {
                    std::f32::consts::PI
                } else {
                    0.0
                });
                Transform::from_translation(turn * offset)
                    .with_rotation(turn)
                    .with_scale(Vec3::splat(s))
            }))
            .observe(on_model_ready)
            .id();
        // The box the agent's shadows and contact shadow stay within (the backdrop's tiles).
        let caster = super::tiles::CasterBox {
            half: Vec3::new(
                0.5 * size.x + super::tiles::MARGIN,
                size.y + super::tiles::MARGIN,
                0.5 * size.z + super::tiles::MARGIN,
            ),
            contact: Vec2::new(
                footprint.half.y + footprint.falloff,
                footprint.half.x + footprint.falloff,
            ),
        };
        commands.entity(agent).add_child(child).insert((
            Animator {
                player: None,
                clips: model.graph.clone(),
                rate_per_speed,
            },
            footprint,
            caster,
        ));
    }
}

/// The tinted copies of the models' materials, by base material and colour (a resource, since
/// each model's observer is a system of its own).
#[derive(Resource, Default)]
pub struct TintedMaterials(
    std::collections::HashMap<(AssetId<StandardMaterial>, [u8; 4]), Handle<StandardMaterial>>,
);

/// When a model's scene is spawned: start its clip (at the agent's own phase) and give it the
/// agent's colours.
fn on_model_ready(
    ready: On<WorldInstanceReady>,
    mut commands: Commands,
    models: Res<AgentModels>,
    model_of: Query<&ModelOf>,
    agents: Query<(&Look, Has<Pedestrian>, &Motion)>,
    children: Query<&Children>,
    mut players: Query<&mut AnimationPlayer>,
    mut animators: Query<&mut Animator>,
    named: Query<(&MeshMaterial3d<StandardMaterial>, &GltfMaterialName)>,
    meshes: Query<&GltfMeshName>,
    cameras: Query<&Projection, With<super::plugin::PhotoCamera>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
    mut tinted: ResMut<TintedMaterials>,
) {
    let Ok(&ModelOf(agent)) = model_of.get(ready.entity) else {
        return;
    };
    let Ok((look, is_ped, motion)) = agents.get(agent) else {
        return;
    };
    let model = models.of(look, is_ped);
    // Where the far level starts: one distance for the whole model.
    let far_from = crate::agents::people::lod1_distance(largest_focal(&cameras));
    for e in children.iter_descendants(ready.entity) {
        if let (Ok(mut player), Some(clips)) = (players.get_mut(e), model.graph.as_ref()) {
            let duration = model.asset.clip.as_ref().map_or(1.0, |c| c.2);
            // A phase from the agent's start, so people do not walk in lockstep.
            let offset = (motion.position.x * 0.37 + motion.position.y * 0.61).rem_euclid(1.0);
            player.play(clips.walk).repeat().seek_to(offset * duration);
            if let (Some(idle), Some((_, _, idle_len))) = (clips.idle, &model.asset.idle) {
                player
                    .play(idle)
                    .repeat()
                    .seek_to(offset * idle_len)
                    .set_weight(0.0);
            }
            commands
                .entity(e)
                .insert(AnimationGraphHandle(clips.graph.clone()));
            if let Ok(mut a) = animators.get_mut(agent) {
                a.player = Some(e);
            }
        }
        // Levels of detail: a mesh named `*.lod1` is drawn far away, its sibling near.
        if let Ok(mesh) = meshes.get(e)
            && model.has_far_level
        {
            let d = far_from;
            let range = if mesh.0.ends_with(crate::agents::people::LOD1_SUFFIX) {
                VisibilityRange::abrupt(d, f32::MAX)
            } else {
                VisibilityRange::abrupt(0.0, d)
            };
            commands.entity(e).insert(range);
        }
        if let Ok((mat, name)) = named.get(e) {
            let tint = match name.0.as_str() {
                "shirt" | "paint" => Some(look.tint[0]),
                "pants" => Some(look.tint[1]),
                _ => None,
            };
            let Some(tint) = tint else {
                continue;
            };
            // Agents of one model and colours share their materials: the colours come from
            // palettes, so the materials' number follows them, not the crowd's size.
            let key = (mat.0.id(), tint.to_srgba().to_u8_array());
            let handle = match tinted.0.get(&key) {
                Some(handle) => handle.clone(),
                None => {
                    let Some(mut m) = materials.get(&mat.0).cloned() else {
                        continue;
                    };
                    m.base_color = tint;
                    let handle = materials.add(m);
                    tinted.0.insert(key, handle.clone());
                    handle
                }
            };
            commands.entity(e).insert(MeshMaterial3d(handle));
        }
    }
}

/// The photo cameras' largest vertical focal length, output pixels (the view that shows an
/// agent biggest decides its level of detail).
fn largest_focal(cameras: &Query<&Projection, With<super::plugin::PhotoCamera>>) -> f32 {
    cameras
        .iter()
        .filter_map(super::projection::PhotoProjection::of)
        .map(|p| p.output_intrinsics().fy)
        .fold(0.0, f32::max)
}

fn smoothstep(x: f32) -> f32 {
    let x = x.clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

/// Whether agents are drawn between simulation steps (the live window) or exactly at the last
/// step (recording, where every frame falls on a step).
#[derive(Resource, Clone, Copy, Debug, PartialEq, Eq)]
pub struct Interpolate(pub bool);

/// Agents' transforms from their simulated motion, blended between the last two steps by how
/// far the frame is into the next one; clips at the rate of their speed.
pub fn sync_agents(
    mut agents: Query<(
        &Motion,
        Option<&PreviousMotion>,
        &mut Transform,
        Option<&Animator>,
    )>,
    mut players: Query<&mut AnimationPlayer>,
    fixed: Res<Time<Fixed>>,
    interpolate: Option<Res<Interpolate>>,
) {
    let alpha = if interpolate.is_none_or(|i| i.0) {
        fixed.overstep_fraction()
    } else {
        1.0
    };
    for (m, prev, mut t, anim) in &mut agents {
        let (position, heading) = match prev {
            Some(p) => {
                use std::f32::consts::{PI, TAU};
                let turn = (m.heading - p.0.heading + PI).rem_euclid(TAU) - PI;
                (
                    p.0.position.lerp(m.position, alpha),
                    p.0.heading + alpha * turn,
                )
            }
            None => (m.position, m.heading),
        };
        t.translation = Vec3::new(position.x, 0.0, position.y);
        t.rotation = Quat::from_rotation_y(heading);
        if let Some(Animator {
            player: Some(p),
            clips: Some(clips),
            rate_per_speed,
        }) = anim
            && let Ok(mut player) = players.get_mut(*p)
        {
            let speed = m.speed();
            // Walking fades into standing as a person stops (where the model can stand).
            let walking = match clips.idle {
                Some(_) => smoothstep(speed / STAND_SPEED),
                None => 1.0,
            };
            if let Some(walk) = player.animation_mut(clips.walk) {
                walk.set_speed(speed * rate_per_speed).set_weight(walking);
            }
            if let Some(idle) = clips.idle.and_then(|i| player.animation_mut(i)) {
                idle.set_weight(1.0 - walking);
            }
        }
    }
}

/// Each backdrop's contact shadows from the agents' footprints, the nearest to its camera first.
pub fn sync_contact_shadows(
    agents: Query<(&Transform, &Footprint, &super::tiles::CasterBox)>,
    cameras: Query<&Transform, With<super::plugin::PhotoCamera>>,
    backdrops: Query<(
        &MeshMaterial3d<super::backdrop::BackdropMaterial>,
        &super::backdrop::Backdrop,
    )>,
    mut materials: ResMut<Assets<super::backdrop::BackdropMaterial>>,
) {
    use super::backdrop::{ContactShadows, MAX_CONTACTS};
    let eye = cameras.iter().next().map_or(Vec3::ZERO, |t| t.translation);
    let mut list: Vec<(f32, Vec4, Vec4, Vec4)> = agents
        .iter()
        .map(|(t, f, caster)| {
            let forward = t.rotation * Vec3::Z;
            let heading = Vec2::new(forward.x, forward.z).normalize_or(Vec2::Y);
            (
                t.translation.distance_squared(eye),
                Vec4::new(t.translation.x, t.translation.z, heading.x, heading.y),
                Vec4::new(f.half.x, f.half.y, f.falloff, f.strength),
                caster.half.extend(0.0),
            )
        })
        .collect();
    list.sort_by(|a, b| a.0.total_cmp(&b.0));
    list.truncate(MAX_CONTACTS);
    let mut contacts = ContactShadows {
        count: list.len() as u32,
        ..Default::default()
    };
    for (i, (_, at, size, caster)) in list.into_iter().enumerate() {
        contacts.at[i] = at;
        contacts.size[i] = size;
        contacts.caster[i] = caster;
    }
    for (handle, part) in &backdrops {
        if !part.plate_only
            && materials
                .get(&handle.0)
                .is_some_and(|m| m.contacts.count != 0 || contacts.count != 0)
            && let Some(mut m) = materials.get_mut(&handle.0)
        {
            m.contacts = contacts;
        }
    }
}
