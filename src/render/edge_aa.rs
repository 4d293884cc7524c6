//! [`EdgeAaPlugin`]: anti-aliasing of the agents' edges as a post-process, on the screen tiles
//! round the agents only (`shaders/edge_aa.wgsl` says how).
//!
//! Why not MSAA: on the CPU renderer four samples cost more than the agents themselves (the
//! multisampled agents' fragments are shaded dearly); smoothing the few pixels by an agent's
//! edge after the main pass costs a copy of the frame and a pass over the agents' tiles.
//!
//! Steps, in the render app's `Core3d` schedule, in `Core3dSystems::PostProcess`, for each photo
//! camera with [`AgentEdges`] (extracted from the main world, where [`super::tiles`] keeps them):
//! 1. Nothing when no tile holds an agent (the frame is the photo; its alpha is 1 everywhere).
//! 2. Copy the frame to a scratch texture (its alpha marks the agents' pixels).
//! 3. One render pass onto the frame: `smooth_edges` over the agents' tiles, `fill_alpha` over
//!    the rest of the backdrop's full tiles (whose alpha was 0).

use bevy::core_pipeline::{Core3dSystems, schedule::Core3d};
use bevy::prelude::*;
use bevy::render::diagnostic::RecordDiagnostics;
use bevy::render::extract_component::{ExtractComponent, ExtractComponentPlugin};
use bevy::render::render_resource::binding_types::{sampler, texture_2d};
use bevy::render::render_resource::*;
use bevy::render::renderer::{RenderContext, RenderDevice, ViewQuery};
use bevy::render::view::ViewTarget;
use bevy::render::{RenderApp, RenderStartup};
use std::collections::HashMap;

use super::tiles::TileMask;

pub const SHADER_PATH: &str = "embedded://streetlife/edge_aa.wgsl";

/// On a photo camera whose agents' edges are smoothed: the tiles that hold agents, and the
/// backdrop's full tiles (a tile wider all round, so an agent tile's pixels have only agents
/// and the full backdrop round them, whose alpha is 0).
#[derive(Component, Clone, Debug, ExtractComponent)]
pub struct AgentEdges {
    pub agents: TileMask,
    pub full: TileMask,
}

pub struct EdgeAaPlugin;

impl Plugin for EdgeAaPlugin {
    fn build(&self, app: &mut App) {
        super::embed_shader(
            app,
            "edge_aa.wgsl",
            include_bytes!("../../shaders/edge_aa.wgsl"),
        );
        app.add_plugins(ExtractComponentPlugin::<AgentEdges>::default());
        let Some(render_app) = app.get_sub_app_mut(RenderApp) else {
            return;
        };
        render_app
            .add_systems(RenderStartup, init_pipelines)
            .add_systems(
                Core3d,
                smooth_agent_edges.in_set(Core3dSystems::PostProcess),
            );
    }
}

#[derive(Resource)]
struct EdgeAaPipelines {
    layout: BindGroupLayoutDescriptor,
    sampler: Sampler,
    shader: Handle<Shader>,
}

fn init_pipelines(mut commands: Commands, device: Res<RenderDevice>, assets: Res<AssetServer>) {
    let layout = BindGroupLayoutDescriptor::new(
        "edge_aa_layout",
        &BindGroupLayoutEntries::sequential(
            ShaderStages::FRAGMENT,
            (
                texture_2d(TextureSampleType::Float { filterable: true }),
                sampler(SamplerBindingType::Filtering),
            ),
        ),
    );
    let sampler = device.create_sampler(&SamplerDescriptor {
        label: Some("edge_aa_sampler"),
        mag_filter: FilterMode::Linear,
        min_filter: FilterMode::Linear,
        ..default()
    });
    commands.insert_resource(EdgeAaPipelines {
        layout,
        sampler,
        shader: assets.load(SHADER_PATH),
    });
}

/// The two pipelines (smooth, fill alpha) for a frame format.
fn pipelines_for(
    p: &EdgeAaPipelines,
    cache: &PipelineCache,
    format: TextureFormat,
) -> [CachedRenderPipelineId; 2] {
    let make = |entry: &'static str, write_mask: ColorWrites| {
        cache.queue_render_pipeline(RenderPipelineDescriptor {
            label: Some(format!("edge_aa_{entry}").into()),
            layout: vec![p.layout.clone()],
            vertex: VertexState {
                shader: p.shader.clone(),
                entry_point: Some("vertex".into()),
                buffers: vec![bevy::mesh::VertexBufferLayout::from_vertex_formats(
                    VertexStepMode::Vertex,
                    [VertexFormat::Float32x2],
                )],
                ..default()
            },
            fragment: Some(FragmentState {
                shader: p.shader.clone(),
                entry_point: Some(entry.into()),
                targets: vec![Some(ColorTargetState {
                    format,
                    blend: None,
                    write_mask,
                })],
                ..default()
            }),
            ..default()
        })
    };
    [
        make("smooth_edges", ColorWrites::ALL),
        make("fill_alpha", ColorWrites::ALPHA),
    ]
}

#[allow(clippy::too_many_arguments)]
fn smooth_agent_edges(
    view: ViewQuery<(&ViewTarget, &AgentEdges)>,
    pipelines: Option<Res<EdgeAaPipelines>>,
    cache: Res<PipelineCache>,
    mut by_format: Local<HashMap<TextureFormat, [CachedRenderPipelineId; 2]>>,
    // The frame's copy, kept while the frame's size and format stay.
    mut scratch: Local<Option<(Texture, TextureView)>>,
    mut ctx: RenderContext,
) {
    let Some(pipelines) = pipelines else {
        return;
    };
    let (target, edges) = view.into_inner();
    let smooth: Vec<[f32; 2]> = edges.agents.tile_quads(true);
    if smooth.is_empty() {
        return;
    }
    let fill = quads_where(&edges.full, &edges.agents);
    let format = target.main_texture_format();
    let ids = *by_format
        .entry(format)
        .or_insert_with(|| pipelines_for(&pipelines, &cache, format));
    let (Some(smooth_pipeline), Some(fill_pipeline)) = (
        cache.get_render_pipeline(ids[0]),
        cache.get_render_pipeline(ids[1]),
    ) else {
        return;
    };
    let frame = target.main_texture();
    let size = frame.size();
    let device = ctx.render_device().clone();
    let fits = scratch
        .as_ref()
        .is_some_and(|(t, _)| t.size() == size && t.format() == frame.format());
    if !fits {
        let texture = device.create_texture(&TextureDescriptor {
            label: Some("edge_aa_scratch"),
            size,
            mip_level_count: 1,
            sample_count: 1,
            dimension: TextureDimension::D2,
            format: frame.format(),
            usage: TextureUsages::TEXTURE_BINDING | TextureUsages::COPY_DST,
            view_formats: &[],
        });
        let view = texture.create_view(&TextureViewDescriptor::default());
        *scratch = Some((texture, view));
    }
    let Some((copy, copy_view)) = scratch.as_ref() else {
        return;
    };
    ctx.command_encoder().copy_texture_to_texture(
        frame.as_image_copy(),
        copy.as_image_copy(),
        size,
    );
    let bind_group = device.create_bind_group(
        "edge_aa_bind_group",
        &cache.get_bind_group_layout(&pipelines.layout),
        &BindGroupEntries::sequential((copy_view, &pipelines.sampler)),
    );
    let buffer = |name: &'static str, quads: &[[f32; 2]]| {
        let bytes: Vec<u8> = quads
            .iter()
            .flat_map(|v| v.iter().flat_map(|c| c.to_le_bytes()))
            .collect();
        device.create_buffer_with_data(&BufferInitDescriptor {
            label: Some(name),
            contents: &bytes,
            usage: BufferUsages::VERTEX,
        })
    };
    let smooth_buffer = buffer("edge_aa_smooth", &smooth);
    let fill_buffer = (!fill.is_empty()).then(|| buffer("edge_aa_fill", &fill));
    let diagnostics = ctx.diagnostic_recorder();
    let diagnostics = diagnostics.as_deref();
    let mut pass = ctx
        .command_encoder()
        .begin_render_pass(&RenderPassDescriptor {
            label: Some("edge_aa_pass"),
            color_attachments: &[Some(RenderPassColorAttachment {
                view: target.main_texture_view(),
                depth_slice: None,
                resolve_target: None,
                ops: Operations {
                    load: LoadOp::Load,
                    store: StoreOp::Store,
                },
            })],
            depth_stencil_attachment: None,
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
    let span = diagnostics.pass_span(&mut pass, "agent_edges");
    pass.set_bind_group(0, &*bind_group, &[]);
    pass.set_pipeline(smooth_pipeline);
    pass.set_vertex_buffer(0, *smooth_buffer.slice(..));
    pass.draw(0..smooth.len() as u32, 0..1);
    if let Some(fill_buffer) = fill_buffer {
        pass.set_pipeline(fill_pipeline);
        pass.set_vertex_buffer(0, *fill_buffer.slice(..));
        pass.draw(0..fill.len() as u32, 0..1);
    }
    span.end(&mut pass);
}

/// The triangles of the tiles marked in `full` but not in `agents`.
fn quads_where(full: &TileMask, agents: &TileMask) -> Vec<[f32; 2]> {
    let mut rest = full.clone();
    for (w, a) in rest.bits.iter_mut().zip(agents.bits) {
        *w &= !a;
    }
    rest.tile_quads(true)
}
