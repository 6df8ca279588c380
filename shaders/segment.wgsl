// Colour segmentation of the top view, where it lies on the GPU (the renderer's colour
// atlas, same submission). Every pixel gets a label from hue, saturation and value in
// integer arithmetic (so the CPU reference in src/vision gives identical labels):
// 0 background or table, 1 interest (green), 2 noise (blue). Per-label pixel counts and
// coordinate sums are accumulated with atomics.

struct Params {
    // Hue ranges in whole degrees; lo > hi wraps through 0.
    interest_hue_lo: u32,
    interest_hue_hi: u32,
    noise_hue_lo: u32,
    noise_hue_hi: u32,
    // Minimum saturation and value, 0-255.
    saturation_min: u32,
    value_min: u32,
    size_px: u32,
    // Top-left of the top camera's quadrant in the atlas.
    origin_x: u32,
    origin_y: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
};

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var colour: texture_2d<f32>;
@group(0) @binding(2) var<storage, read_write> labels: array<u32>;
// [count, sum_x, sum_y] for labels 0, 1, 2.
@group(0) @binding(3) var<storage, read_write> stats: array<atomic<u32>, 9>;

fn hue_in(h: i32, lo: u32, hi: u32) -> bool {
    let l = i32(lo);
    let u = i32(hi);
    if (l <= u) {
        return h >= l && h <= u;
    }
    return h >= l || h <= u;
}

fn classify(rgb: vec3<i32>) -> u32 {
    let mx = max(rgb.r, max(rgb.g, rgb.b));
    let mn = min(rgb.r, min(rgb.g, rgb.b));
    let d = mx - mn;
    if (d == 0 || mx < i32(params.value_min) || d * 255 < i32(params.saturation_min) * mx) {
        return 0u;
    }
    var h: i32;
    if (mx == rgb.r) {
        h = (60 * (rgb.g - rgb.b)) / d;
        if (h < 0) {
            h += 360;
        }
    } else if (mx == rgb.g) {
        h = 120 + (60 * (rgb.b - rgb.r)) / d;
    } else {
        h = 240 + (60 * (rgb.r - rgb.g)) / d;
    }
    if (hue_in(h, params.interest_hue_lo, params.interest_hue_hi)) {
        return 1u;
    }
    if (hue_in(h, params.noise_hue_lo, params.noise_hue_hi)) {
        return 2u;
    }
    return 0u;
}

// Pixels each invocation labels, in a horizontal run: sums are kept in registers over
// the run and added to the global totals once per label, which cuts the atomics eightfold
// (on lavapipe they were half the cost of a perception).
const RUN_PX: u32 = 8u;

@compute @workgroup_size(8, 8)
fn cs_segment(@builtin(global_invocation_id) gid: vec3<u32>) {
    let y = gid.y;
    let x0 = gid.x * RUN_PX;
    if (y >= params.size_px || x0 >= params.size_px) {
        return;
    }
    var count = array<u32, 3>(0u, 0u, 0u);
    var sum_x = array<u32, 3>(0u, 0u, 0u);
    for (var x = x0; x < min(x0 + RUN_PX, params.size_px); x += 1u) {
        let texel = textureLoad(colour, vec2<u32>(params.origin_x + x, params.origin_y + y), 0);
        // Back to the stored bytes: Rgba8Unorm loads as byte / 255.
        let rgb = vec3<i32>(round(texel.rgb * 255.0));
        let label = classify(rgb);
        labels[y * params.size_px + x] = label;
        count[label] += 1u;
        sum_x[label] += x;
    }
    for (var l = 0u; l < 3u; l += 1u) {
        if (count[l] > 0u) {
            atomicAdd(&stats[l * 3u], count[l]);
            atomicAdd(&stats[l * 3u + 1u], sum_x[l]);
            atomicAdd(&stats[l * 3u + 2u], y * count[l]);
        }
    }
}
