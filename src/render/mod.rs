//! Rendering: the photo camera, the backdrop with the photo's depth and shadow catching, the
//! photo's light, the shadow occluder, and the agents' models.

/// `impl Material` for a material drawn in screen space by its own WGSL file (vertex and
/// fragment; the mesh is clip-space geometry: one full-screen triangle, or the backdrop's
/// screen tiles): no prepass, casts no shadows, no face culling (the geometry covers the
/// screen whichever way it faces). An optional `|descriptor, key| { .. }` block specialises
/// the pipeline further.
macro_rules! full_screen_material {
    ($ty:ty, $shader:expr) => {
        $crate::render::full_screen_material!($ty, $shader, |_descriptor, _key| {});
    };
    ($ty:ty, $shader:expr, |$descriptor:ident, $key:ident| $extra:block) => {
        impl bevy::pbr::Material for $ty {
            fn vertex_shader() -> bevy::shader::ShaderRef {
                $shader.into()
            }

            fn fragment_shader() -> bevy::shader::ShaderRef {
                $shader.into()
            }

            fn enable_prepass() -> bool {
                false
            }

            fn enable_shadows() -> bool {
                false
            }

            fn specialize(
                _pipeline: &bevy::pbr::MaterialPipeline,
                $descriptor: &mut bevy::render::render_resource::RenderPipelineDescriptor,
                _layout: &bevy::mesh::MeshVertexBufferLayoutRef,
                $key: bevy::pbr::MaterialPipelineKey<Self>,
            ) -> Result<(), bevy::render::render_resource::SpecializedMeshPipelineError> {
                $descriptor.primitive.cull_mode = None;
                $extra
                Ok(())
            }
        }
    };
}
pub(crate) use full_screen_material;

pub mod agents;
pub mod backdrop;
pub mod edge_aa;
pub mod environment;
pub mod lighting;
pub mod look;
pub mod occluder;
pub mod plugin;
pub mod projection;
pub mod tiles;

pub use plugin::{
    CompositePlugin, CompositeSystems, OutputTarget, PhotoCamera, SceneRig, ViewIndex,
    backdrop_layer,
};

/// Register a WGSL file under `embedded://streetlife/NAME` (the binary carries its shaders).
pub fn embed_shader(app: &mut bevy::prelude::App, name: &str, wgsl: &'static [u8]) {
    let registry = app
        .world_mut()
        .resource_mut::<bevy::asset::io::embedded::EmbeddedAssetRegistry>();
    let path = std::path::Path::new("streetlife").join(name);
    registry.insert_asset(path.clone(), &path, wgsl);
}
