// The photo backdrop and shadow catcher, in one opaque full-screen pass.
//
// Every output pixel shows the clean plate, darkened where the agents' shadows fall on the
// photo's own geometry: the pixel is unprojected with the scene's metric depth, shadow-tested
// against the sun's shadow map, and multiplied by 1 - m (1 - k) per channel, where m is the new shadow
// without the photo's existing shadows (the paper's final = photo * (1 - m (1 - k))). The pixel's
// depth is written to the depth buffer (pushed back by a small tolerance), so agents behind a
// nearer wall or pole in the photo fail the depth test and stay hidden.
//
// Only agents' shadows darken the photo. The shadow map also holds the occluder sheet (the
// photo's own shadows lifted to a sheet above every agent, so that they fall on agents), which
// must never darken the photo: a second lookup from the point where the pixel's sun ray reaches
// `agent_top` sees only what lies above that height, the sheet; a pixel is in an agent's shadow
// when the first lookup says shadow and the second says lit.
//
// Only where agents can reach: the backdrop is drawn in two parts that tile the screen
// (src/render/tiles.rs). The plate part (PLATE_ONLY) covers the tiles that no agent's shadow
// or contact shadow can reach and only copies the clean plate and writes its depth; this full
// part covers the rest. (A per-pixel branch would not do: the CPU renderer shades blocks of
// pixels together and runs both sides of a branch that divides them.)
//
// Contact shadows: the ground under and around each agent loses the part of the sky it hides
// (ambient occlusion), whatever the sun: a soft darkening that falls off with the distance to
// the agent's footprint (a rounded box). It takes the ambient share of the pixel's light: all
// of it in shadow or under a diffuse sky, the shadow ratio k in sunlight.

#import bevy_pbr::mesh_view_bindings::{view, lights, directional_shadow_textures}
#import bevy_pbr::shadows::{get_cascade_index, world_to_directional_light_local}
#import bevy_pbr::shadow_sampling::sample_shadow_map_hardware

struct BackdropParams {
    // x: scale, yz: offset (output px = photo px * scale + offset)
    mapping: vec4<f32>,
    // xy: photo size, zw: 1 / photo size
    photo_size: vec4<f32>,
    // fx, fy, cx, cy of the photo
    intrinsics: vec4<f32>,
    // world up (xyz)
    up: vec4<f32>,
    // the shadow factor per channel (rgb): the photo's shadowed over lit ground
    shadow_rgb: vec4<f32>,
    shadow_ratio: f32,
    // bit 0: agent shadows on, bit 1: occlusion on, bit 2: contact shadows, bit 3: alpha 0
    // (the agents' edge pass is on)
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

#ifndef PLATE_ONLY

const MAX_CONTACTS: u32 = 64u;
struct ContactShadows {
    count: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
    // x, z of the footprint's centre; sin, cos of the heading
    at: array<vec4<f32>, 64>,
    // half length, half width, falloff, strength
    size: array<vec4<f32>, 64>,
    // the agent's box: half width, height, half length
    caster: array<vec4<f32>, 64>,
}
@group(#{MATERIAL_BIND_GROUP}) @binding(5) var<uniform> contacts: ContactShadows;

// How much of the sky the agents hide at a ground point (0 none, 1 all).
fn contact_occlusion(p: vec2<f32>) -> f32 {
    var open = 1.0;
    let n = min(contacts.count, MAX_CONTACTS);
    for (var i = 0u; i < n; i++) {
        let a = contacts.at[i];
        let s = contacts.size[i];
        let d = p - a.xy;
        // Into the footprint's frame: forward (sin h, cos h), side (cos h, -sin h).
        let local = vec2<f32>(dot(d, vec2<f32>(a.w, -a.z)), dot(d, a.zw));
        let q = abs(local) - vec2<f32>(s.y, s.x);
        let outside = length(max(q, vec2<f32>(0.0))) + min(max(q.x, q.y), 0.0);
        let t = clamp(outside / s.z, 0.0, 1.0);
        open *= 1.0 - s.w * (1.0 - t) * (1.0 - t);
    }
    return 1.0 - open;
}

// Whether the sun's ray from p passes through an agent's box: only there can the shadow map's
// darkness be an agent's (elsewhere it is the occluder's, a filter's bleed or a far cascade's
// coarse texel; none of them may darken the photo). With more agents than the list holds,
// every point may be.
fn in_an_agents_shadow(p: vec3<f32>, to_sun: vec3<f32>) -> bool {
    if (contacts.count >= MAX_CONTACTS) {
        return true;
    }
    var hit = false;
    for (var i = 0u; i < contacts.count; i++) {
        let a = contacts.at[i];
        let b = contacts.caster[i];
        let d = p.xz - a.xy;
        // Into the agent's frame (side, up, forward), as for the contact shadows.
        let side = vec2<f32>(a.w, -a.z);
        let o = vec3<f32>(dot(d, side), p.y, dot(d, a.zw));
        var r = vec3<f32>(dot(to_sun.xz, side), to_sun.y, dot(to_sun.xz, a.zw));
        r = select(r, vec3<f32>(1e-6), abs(r) < vec3<f32>(1e-6));
        let lo = (vec3<f32>(-b.x, -1.0, -b.z) - o) / r;
        let hi = (vec3<f32>(b.x, b.y, b.z) - o) / r;
        let t_in = max(max(min(lo.x, hi.x), min(lo.y, hi.y)), min(lo.z, hi.z));
        let t_out = min(min(max(lo.x, hi.x), max(lo.y, hi.y)), max(lo.z, hi.z));
        hit = hit || t_out >= max(t_in, 0.0);
    }
    return hit;
}

// How lit `p` is by the sun (1 lit, 0 in shadow): the cascade its view depth falls in, with
// Bevy's normal and depth biases, filtered by `taps` 2x2 comparisons (1, or 4 half a texel
// apart: a tent over 3x3 texels). Bevy's own lookup takes 9 comparisons in each of two
// cascades where they overlap; on the CPU renderer, which runs both sides of a branch, that
// is 36 for the backdrop's two lookups against 5 here. One cascade is enough on the photo: its
// texels are 1-5 cm where agents stand, about a real penumbra's width (the sun's half degree
// over the metre or two from a head to its shadow), so no blend between cascades is needed.
fn sun_lit(p: vec3<f32>, normal: vec3<f32>, view_z: f32, taps: u32) -> f32 {
    let light = &lights.directional_lights[0];
    let cascade = get_cascade_index(0u, view_z);
    if (cascade >= (*light).num_cascades) {
        return 1.0;
    }
    let texel = (*light).cascades[cascade].texel_size;
    let offset = (*light).shadow_normal_bias * texel * normal
        + (*light).shadow_depth_bias * (*light).direction_to_light;
    let local = world_to_directional_light_local(0u, cascade, vec4<f32>(p + offset, 1.0));
    if (local.w == 0.0) {
        return 1.0;
    }
    let layer = i32((*light).depth_texture_base_index + cascade);
    if (taps == 1u) {
        return sample_shadow_map_hardware(local.xy, local.z, layer);
    }
    let h = 0.5 / vec2<f32>(textureDimensions(directional_shadow_textures));
    var sum = 0.0;
    sum += sample_shadow_map_hardware(local.xy + vec2<f32>(-h.x, -h.y), local.z, layer);
    sum += sample_shadow_map_hardware(local.xy + vec2<f32>(h.x, -h.y), local.z, layer);
    sum += sample_shadow_map_hardware(local.xy + vec2<f32>(-h.x, h.y), local.z, layer);
    sum += sample_shadow_map_hardware(local.xy + vec2<f32>(h.x, h.y), local.z, layer);
    return sum * 0.25;
}

#endif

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
    let has_depth = d > 0.0;
    var m = 0.0;
    var ao = 0.0;
    var alpha = 1.0;
#ifndef PLATE_ONLY
    // Alpha 0 marks the photo for the agents' edge pass (src/render/edge_aa.rs).
    alpha = select(1.0, 0.0, (params.flags & 8u) != 0u);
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

    let lit = sun_lit(world.xyz, n, -dd, 4u);
    // The same sun ray at agent_top: what shadows it there is the occluder, not an agent.
    let up = params.up.xyz;
    let to_sun = normalize(lights.directional_lights[0].direction_to_light);
    let sin_el = dot(to_sun, up);
    let rise = max(params.agent_top - dot(world.xyz, up), 0.0);
    let lifted = vec4<f32>(world.xyz + to_sun * (rise / max(sin_el, 0.05)), 1.0);
    let lifted_z = (view.view_from_world * lifted).z;
    let above = sun_lit(lifted.xyz, up, lifted_z, 1u);
    let by_agent = select(1.0 - lit, (1.0 - lit) * above, rise > 0.0 && sin_el > 0.05)
        * select(0.0, 1.0, in_an_agents_shadow(world.xyz, to_sun));
    let shadows_on = (params.flags & 1u) != 0u;
    m = select(0.0, by_agent * (1.0 - m_photo), has_depth && shadows_on);

    // Contact shadows on what lies near the ground plane. Not also by the normal: on a depth
    // map in steps (a depth model's coarse output), shown larger than the photo, the
    // derivatives' normal turns at every step, and such a test left the shadow in stripes.
    let height = dot(world.xyz, up);
    let on_ground = has_depth && abs(height) < 0.4;
    let contact_on = (params.flags & 4u) != 0u && contacts.count > 0u;
    if (on_ground && contact_on) {
        let directional = (params.flags & 1u) != 0u;
        let shade = max(m, m_photo);
        let ambient_share = select(1.0, mix(params.shadow_ratio, 1.0, shade), directional);
        let p = world.xyz - up * height;
        ao = contact_occlusion(vec2<f32>(p.x, p.z)) * ambient_share;
    }

#endif

    var out: FragmentOut;
    let k_rgb = params.shadow_rgb.rgb;
    out.color = vec4<f32>(colour * (vec3<f32>(1.0) - m * (vec3<f32>(1.0) - k_rgb)) * (1.0 - ao), alpha);
    // Reverse-Z depth of the photo's surface, pushed back by the tolerance; 0 = infinitely far.
    let occlusion_on = (params.flags & 2u) != 0u;
    let pushed = d + max(params.tolerance_abs, params.tolerance_rel * d);
    out.depth = select(0.0, params.near / pushed, has_depth && occlusion_on);
    return out;
}
