// Looking around a panorama: each window pixel's ray, from the look camera's view, is followed
// to the cube face it meets first, and that face's rendered image (the photo with its agents)
// is sampled there. The faces are 90-degree pinhole views: pixel = f * (x, -y) / -z + c in a
// face camera's axes (Bevy's: x right, y up, looking along -z), pixel centres at integers.

#import bevy_pbr::mesh_view_bindings::view

struct LookParams {
    face_from_world: array<mat4x4<f32>, 6>,
    // f, cx (= cy), size, 1 / size of the faces, pixels
    face: vec4<f32>,
}

@group(#{MATERIAL_BIND_GROUP}) @binding(0) var<uniform> params: LookParams;
@group(#{MATERIAL_BIND_GROUP}) @binding(1) var face0: texture_2d<f32>;
@group(#{MATERIAL_BIND_GROUP}) @binding(2) var face_sampler: sampler;
@group(#{MATERIAL_BIND_GROUP}) @binding(3) var face1: texture_2d<f32>;
@group(#{MATERIAL_BIND_GROUP}) @binding(4) var face2: texture_2d<f32>;
@group(#{MATERIAL_BIND_GROUP}) @binding(5) var face3: texture_2d<f32>;
@group(#{MATERIAL_BIND_GROUP}) @binding(6) var face4: texture_2d<f32>;
@group(#{MATERIAL_BIND_GROUP}) @binding(7) var face5: texture_2d<f32>;

struct VertexOut {
    @builtin(position) position: vec4<f32>,
}

@vertex
fn vertex(@location(0) position: vec3<f32>) -> VertexOut {
    var out: VertexOut;
    // Depth 0 is infinitely far (reversed z): the view is the scene's far layer.
    out.position = vec4<f32>(position.xy, 0.0, 1.0);
    return out;
}

@fragment
fn fragment(in: VertexOut) -> @location(0) vec4<f32> {
    let uv = (in.position.xy - view.viewport.xy) / view.viewport.zw;
    let ndc = vec2<f32>(uv.x * 2.0 - 1.0, 1.0 - uv.y * 2.0);
    // A point on the near plane (z = 1 in reversed z) gives the ray's direction.
    let near = view.world_from_clip * vec4<f32>(ndc, 1.0, 1.0);
    let d = normalize(near.xyz / near.w - view.world_position);
    var best = 0u;
    var best_z = -2.0;
    for (var i = 0u; i < 6u; i++) {
        let c = (params.face_from_world[i] * vec4<f32>(d, 0.0)).xyz;
        if (-c.z > best_z) {
            best_z = -c.z;
            best = i;
        }
    }
    let c = (params.face_from_world[best] * vec4<f32>(d, 0.0)).xyz;
    let px = params.face.x * vec2<f32>(c.x, -c.y) / -c.z + vec2<f32>(params.face.y);
    let t = (px + vec2<f32>(0.5)) * params.face.w;
    var colour: vec4<f32>;
    switch best {
        case 0u: { colour = textureSampleLevel(face0, face_sampler, t, 0.0); }
        case 1u: { colour = textureSampleLevel(face1, face_sampler, t, 0.0); }
        case 2u: { colour = textureSampleLevel(face2, face_sampler, t, 0.0); }
        case 3u: { colour = textureSampleLevel(face3, face_sampler, t, 0.0); }
        case 4u: { colour = textureSampleLevel(face4, face_sampler, t, 0.0); }
        default: { colour = textureSampleLevel(face5, face_sampler, t, 0.0); }
    }
    return vec4<f32>(colour.rgb, 1.0);
}
