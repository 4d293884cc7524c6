// The photo backdrop and shadow catcher, in one opaque full-screen pass.
//
// Every output pixel shows the clean plate, darkened where the agents' shadows fall on the
// photo's own geometry: the pixel is unprojected with the scene's metric depth, shadow-tested
// against the sun's shadow map, and multiplied by 1 - m (1 - k), where m is the new shadow
// without the photo's existing shadows (the paper's final = photo * (1 - m (1 - k))). The pixel's
// depth is written to the depth buffer (pushed back by a small tolerance), so agents behind a
// nearer wall or pole in the photo fail the depth test and stay hidden.
//
// Only agents' shadows darken the photo. The shadow map also holds the occluder sheet (the
// photo's own shadows lifted to a sheet above every agent, so that they fall on agents), which
// must never darken the photo: a second lookup from the point where the pixel's sun ray reaches
// `agent_top` sees only what lies above that height, the sheet; a pixel is in an agent's shadow
// when the first lookup says shadow and the second says lit.

#import bevy_pbr::mesh_view_bindings::{view, lights}
#import bevy_pbr::shadows

struct BackdropParams {
    // x: scale, yz: offset (output px = photo px * scale + offset)
    mapping: vec4<f32>,
    // xy: photo size, zw: 1 / photo size
    photo_size: vec4<f32>,
    // fx, fy, cx, cy of the photo
    intrinsics: vec4<f32>,
    // world up (xyz)
    up: vec4<f32>,
    shadow_ratio: f32,
    // bit 0: agent shadows on, bit 1: occlusion on
    flags: u32,
    tolerance_abs: f32,
    tolerance_rel: f32,
    near: f32,
    // height above the ground below which shadow casters are agents (the occluder is above)
    agent_top: f32,
    _pad1: f32,
    _pad2: f32,
}

@group(#{MATERIAL_BIND_GROUP}) @binding(0) var<uniform> params: BackdropParams;
@group(#{MATERIAL_BIND_GROUP}) @binding(1) var plate: texture_2d<f32>;
@group(#{MATERIAL_BIND_GROUP}) @binding(2) var plate_sampler: sampler;
@group(#{MATERIAL_BIND_GROUP}) @binding(3) var depth_map: texture_2d<f32>;
@group(#{MATERIAL_BIND_GROUP}) @binding(4) var photo_shadow: texture_2d<f32>;

struct VertexOut {
    @builtin(position) position: vec4<f32>,
}

@vertex
fn vertex(@location(0) position: vec3<f32>) -> VertexOut {
    // The mesh is one triangle covering clip space.
    var out: VertexOut;
    out.position = vec4<f32>(position.xy, 0.0, 1.0);
    return out;
}

struct FragmentOut {
    @location(0) color: vec4<f32>,
    @builtin(frag_depth) depth: f32,
}

@fragment
fn fragment(in: VertexOut) -> FragmentOut {
    // Output and photo pixel coordinates, pixel centres at integers (OpenCV).
    let out_px = in.position.xy - vec2<f32>(0.5);
    let photo_px = (out_px - params.mapping.yz) / params.mapping.x;
    let uv = (photo_px + vec2<f32>(0.5)) * params.photo_size.zw;
    let colour = textureSampleLevel(plate, plate_sampler, uv, 0.0).rgb;
    let max_px = vec2<i32>(params.photo_size.xy) - vec2<i32>(1);
    let ip = clamp(vec2<i32>(round(photo_px)), vec2<i32>(0), max_px);
    let d = textureLoad(depth_map, ip, 0).r;
    let m_photo = textureLoad(photo_shadow, ip, 0).r;

    // The photo's 3D point: OpenCV camera coordinates to Bevy view space (y up, -z forward).
    let k = params.intrinsics;
    let dd = max(d, params.near);
    let p_view = vec4<f32>((photo_px.x - k.z) / k.x * dd, -(photo_px.y - k.w) / k.y * dd, -dd, 1.0);
    let world = view.world_from_view * p_view;

    // Surface normal from the depth's screen derivatives (for the shadow lookup's bias); ground
    // gets the exact up vector. Derivatives are taken before any branch (uniform control flow).
    var n = cross(dpdy(world.xyz), dpdx(world.xyz));
    let n_len = length(n);
    n = select(params.up.xyz, n / max(n_len, 1e-12), n_len > 1e-12);
    let to_eye = view.world_position - world.xyz;
    n = select(n, -n, dot(n, to_eye) < 0.0);
    n = select(n, params.up.xyz, dot(n, params.up.xyz) > 0.8);

    let lit = shadows::fetch_directional_shadow(0u, world, n, -dd, in.position.xy);
    // The same sun ray at agent_top: what shadows it there is the occluder, not an agent.
    let up = params.up.xyz;
    let to_sun = normalize(lights.directional_lights[0].direction_to_light);
    let sin_el = dot(to_sun, up);
    let rise = max(params.agent_top - dot(world.xyz, up), 0.0);
    let lifted = vec4<f32>(world.xyz + to_sun * (rise / max(sin_el, 0.05)), 1.0);
    let lifted_z = (view.view_from_world * lifted).z;
    let above = shadows::fetch_directional_shadow(0u, lifted, up, lifted_z, in.position.xy);
    let by_agent = select(1.0 - lit, (1.0 - lit) * above, rise > 0.0 && sin_el > 0.05);
    let has_depth = d > 0.0;
    let shadows_on = (params.flags & 1u) != 0u;
    let m = select(0.0, by_agent * (1.0 - m_photo), has_depth && shadows_on);

    var out: FragmentOut;
    out.color = vec4<f32>(colour * (1.0 - m * (1.0 - params.shadow_ratio)), 1.0);
    // Reverse-Z depth of the photo's surface, pushed back by the tolerance; 0 = infinitely far.
    let occlusion_on = (params.flags & 2u) != 0u;
    let pushed = d + max(params.tolerance_abs, params.tolerance_rel * d);
    out.depth = select(0.0, params.near / pushed, has_depth && occlusion_on);
    return out;
}
