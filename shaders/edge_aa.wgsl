// Anti-aliasing of the agents' edges after the main pass (src/render/edge_aa.rs).
//
// The frame's alpha tells agents from the photo: agents write 1, the backdrop 0 where agents
// can be. `smooth_edges` runs on the screen tiles round the agents only, on a copy of the frame: a
// pixel with no agent in its 3x3 neighbourhood is the photo and stays as it is; the others are
// smoothed the way FXAA does it (find the edge's direction and its ends along the luma, then
// resample across the edge by how far the pixel is from the nearer end). `fill_alpha` sets the
// alpha of the rest of the backdrop's tiles back to 1.

@group(0) @binding(0) var frame: texture_2d<f32>;
@group(0) @binding(1) var frame_sampler: sampler;

struct VertexOut {
    @builtin(position) position: vec4<f32>,
}

@vertex
fn vertex(@location(0) clip: vec2<f32>) -> VertexOut {
    var out: VertexOut;
    out.position = vec4<f32>(clip, 0.0, 1.0);
    return out;
}

@fragment
fn fill_alpha(in: VertexOut) -> @location(0) vec4<f32> {
    // Only the alpha is written (the pipeline's write mask).
    return vec4<f32>(0.0, 0.0, 0.0, 1.0);
}

// Edge detection: contrast below max(EDGE_MIN, EDGE_REL * the brightest) is no edge.
const EDGE_MIN: f32 = 0.0312;
const EDGE_REL: f32 = 0.125;
// How much of a lone bright or dark pixel is blended away.
const SUBPIXEL: f32 = 0.75;
const SEARCH_STEPS: i32 = 10;

fn luma(c: vec3<f32>) -> f32 {
    // Perceptual (about gamma 2) from the linear colour the sRGB texture gives.
    return sqrt(dot(c, vec3<f32>(0.299, 0.587, 0.114)));
}

fn load(p: vec2<i32>, d: vec2<i32>) -> vec4<f32> {
    let last = vec2<i32>(textureDimensions(frame)) - vec2<i32>(1);
    return textureLoad(frame, clamp(p + d, vec2<i32>(0), last), 0);
}

fn luma_at(uv: vec2<f32>) -> f32 {
    return luma(textureSampleLevel(frame, frame_sampler, uv, 0.0).rgb);
}

@fragment
fn smooth_edges(in: VertexOut) -> @location(0) vec4<f32> {
    let p = vec2<i32>(in.position.xy);
    let texel = 1.0 / vec2<f32>(textureDimensions(frame));
    let uv = in.position.xy * texel;
    let c = load(p, vec2<i32>(0, 0));
    let n = load(p, vec2<i32>(0, -1));
    let s = load(p, vec2<i32>(0, 1));
    let e = load(p, vec2<i32>(1, 0));
    let w = load(p, vec2<i32>(-1, 0));
    let nw = load(p, vec2<i32>(-1, -1));
    let ne = load(p, vec2<i32>(1, -1));
    let sw = load(p, vec2<i32>(-1, 1));
    let se = load(p, vec2<i32>(1, 1));
    let agent = max(max(max(c.a, n.a), max(s.a, e.a)), max(max(w.a, nw.a), max(ne.a, max(sw.a, se.a))));

    let lm = luma(c.rgb);
    let ln = luma(n.rgb);
    let ls = luma(s.rgb);
    let le = luma(e.rgb);
    let lw = luma(w.rgb);
    let lo = min(lm, min(min(ln, ls), min(le, lw)));
    let hi = max(lm, max(max(ln, ls), max(le, lw)));
    let range = hi - lo;
    if (agent < 0.5 || range < max(EDGE_MIN, hi * EDGE_REL)) {
        return vec4<f32>(c.rgb, 1.0);
    }
    let lnw = luma(nw.rgb);
    let lne = luma(ne.rgb);
    let lsw = luma(sw.rgb);
    let lse = luma(se.rgb);

    // A pixel standing out from all round it (a thin limb, a lone sample) blends towards them.
    let average = (2.0 * (ln + ls + le + lw) + lnw + lne + lsw + lse) / 12.0;
    let stand_out = smoothstep(0.0, 1.0, clamp(abs(average - lm) / range, 0.0, 1.0));
    let sub = stand_out * stand_out * SUBPIXEL;

    // Does the edge run along the rows (step across it vertically) or the columns?
    let across_rows = abs(ln + ls - 2.0 * lm) * 2.0 + abs(lne + lse - 2.0 * le) + abs(lnw + lsw - 2.0 * lw);
    let across_cols = abs(le + lw - 2.0 * lm) * 2.0 + abs(lne + lnw - 2.0 * ln) + abs(lse + lsw - 2.0 * ls);
    let horizontal = across_rows >= across_cols;
    let l_neg = select(lw, ln, horizontal);
    let l_pos = select(le, ls, horizontal);
    let g_neg = abs(l_neg - lm);
    let g_pos = abs(l_pos - lm);
    let to_neg = g_neg >= g_pos;
    // One texel across the edge, towards its steeper side.
    let texel_across = select(texel.x, texel.y, horizontal);
    let across = select(texel_across, -texel_across, to_neg);
    let edge_luma = 0.5 * (lm + select(l_pos, l_neg, to_neg));
    let gradient = 0.25 * max(g_neg, g_pos);

    // Walk both ways along the edge, on the line between the pixel and that side, until the
    // luma leaves the edge's.
    let along = select(vec2<f32>(0.0, texel.y), vec2<f32>(texel.x, 0.0), horizontal);
    let start = uv + select(vec2<f32>(0.5 * across, 0.0), vec2<f32>(0.0, 0.5 * across), horizontal);
    var steps = array<f32, 10>(1.0, 1.0, 1.0, 1.0, 1.5, 2.0, 2.0, 2.0, 4.0, 8.0);
    var uv_neg = start - along;
    var uv_pos = start + along;
    var d_neg = luma_at(uv_neg) - edge_luma;
    var d_pos = luma_at(uv_pos) - edge_luma;
    var end_neg = abs(d_neg) >= gradient;
    var end_pos = abs(d_pos) >= gradient;
    for (var i = 1; i < SEARCH_STEPS; i++) {
        if (end_neg && end_pos) {
            break;
        }
        if (!end_neg) {
            uv_neg -= along * steps[i];
            d_neg = luma_at(uv_neg) - edge_luma;
            end_neg = abs(d_neg) >= gradient;
        }
        if (!end_pos) {
            uv_pos += along * steps[i];
            d_pos = luma_at(uv_pos) - edge_luma;
            end_pos = abs(d_pos) >= gradient;
        }
    }
    let dist_neg = select(uv.y - uv_neg.y, uv.x - uv_neg.x, horizontal);
    let dist_pos = select(uv_pos.y - uv.y, uv_pos.x - uv.x, horizontal);
    let nearer_neg = dist_neg < dist_pos;
    let dist = min(dist_neg, dist_pos);
    // Blend only towards an end the pixel's own side of the edge leads to.
    let end_delta = select(d_pos, d_neg, nearer_neg);
    let good = (end_delta < 0.0) != (lm - edge_luma < 0.0);
    let edge_offset = select(0.0, 0.5 - dist / (dist_neg + dist_pos), good);
    let offset = max(edge_offset, sub) * across;
    let final_uv = uv + select(vec2<f32>(offset, 0.0), vec2<f32>(0.0, offset), horizontal);
    return vec4<f32>(textureSampleLevel(frame, frame_sampler, final_uv, 0.0).rgb, 1.0);
}
