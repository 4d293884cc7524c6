//! The shadow occluder in the render world: a mesh on its own render layer, which the photo
//! camera does not draw but the sun's shadow map does, so agents walking into the photo's
//! shadows darken (see [`crate::scene::occluder`] for how the sheet is built).
//!
//! The backdrop also looks the sheet up in the shadow map, but multiplies by one minus the
//! photo's own shadow mask, and the sheet is built from that mask: ground shadows are not
//! doubled.

use bevy::asset::RenderAssetUsages;
use bevy::camera::visibility::RenderLayers;
use bevy::mesh::{Indices, PrimitiveTopology};
use bevy::prelude::*;

use crate::scene::occluder::Occluder;

/// The render layer of the occluder: seen by the sun's shadow map, not by the photo camera.
pub const OCCLUDER_LAYER: usize = 1;

/// Each view's shadow occluder (in the view's ground frame; empty for views without ground),
/// as a resource for systems and tools.
#[derive(Resource, Clone, Debug)]
pub struct ShadowOccluder(pub Vec<Occluder>);

/// Layers the sun sees: everything drawn (0) and the occluder.
pub fn sun_layers() -> RenderLayers {
    RenderLayers::from_layers(&[0, OCCLUDER_LAYER])
}

/// The occluder's triangle mesh (positions, up normals, indices), in the ground frame.
pub fn occluder_mesh(occluder: &Occluder) -> Mesh {
    let (positions, indices) = occluder.mesh();
    let normals = vec![[0.0f32, 1.0, 0.0]; positions.len()];
    Mesh::new(
        PrimitiveTopology::TriangleList,
        RenderAssetUsages::RENDER_WORLD,
    )
    .with_inserted_attribute(
        Mesh::ATTRIBUTE_POSITION,
        positions.iter().map(|p| p.to_array()).collect::<Vec<_>>(),
    )
    .with_inserted_attribute(Mesh::ATTRIBUTE_NORMAL, normals)
    .with_inserted_indices(Indices::U32(indices))
}

/// Spawn an occluder turned by `turn` into the world (nothing when it is empty).
pub fn spawn(
    commands: &mut Commands,
    occluder: &Occluder,
    turn: Quat,
    meshes: &mut Assets<Mesh>,
    materials: &mut Assets<StandardMaterial>,
) {
    if occluder.is_empty() {
        return;
    }
    commands.spawn((
        Name::new("shadow occluder"),
        Mesh3d(meshes.add(occluder_mesh(occluder))),
        MeshMaterial3d(materials.add(StandardMaterial {
            unlit: true,
            double_sided: true,
            cull_mode: None,
            ..default()
        })),
        Transform::from_rotation(turn),
        RenderLayers::layer(OCCLUDER_LAYER),
    ));
}
