// A camera's response (src/render/appearance.rs, CameraResponse), applied to the colour
// atlas after the scene is drawn: each pixel of each view is decoded to linear (the colour
// images are gamma 2.0), blurred (Gaussian defocus or a motion streak, within its view),
// exposed and white balanced, given shot and read noise, and encoded again. The result goes to
// `dst`, which the renderer copies back over the colour atlas in the same submission.

struct ViewResponse {
    // rgb: the white balance gains times 2^exposure times the headroom the scene was drawn
    // with (its colour divided by it, src/render/appearance.rs).
    gains: vec4<f32>,
    // x: shot noise (variance per unit value), y: read noise (standard deviation).
    noise: vec4<f32>,
    // x: defocus sigma px (0: none); y: motion streak length px (0: none); zw: its unit
    // direction in the image.
    blur: vec4<f32>,
    // xy: the view's top-left in the atlas; z: its size, pixels; w: this frame's seed.
    origin: vec4<u32>,
};

struct Response {
    views: array<ViewResponse, 4>,
    // x: how many views the atlas holds.
    count: vec4<u32>,
};

@group(0) @binding(0) var<uniform> response: Response;
@group(0) @binding(1) var src: texture_2d<f32>;
@group(0) @binding(2) var dst: texture_storage_2d<rgba8unorm, write>;

fn linear_at(p: vec2<i32>, lo: vec2<i32>, hi: vec2<i32>) -> vec3<f32> {
    let c = textureLoad(src, clamp(p, lo, hi), 0).rgb;
    return c * c;
}

// Bilinear between the four pixels around q (pixel centres at integers).
fn linear_bilinear(q: vec2<f32>, lo: vec2<i32>, hi: vec2<i32>) -> vec3<f32> {
    let f = floor(q);
    let t = q - f;
    let p = vec2<i32>(f);
    let a = mix(linear_at(p, lo, hi), linear_at(p + vec2<i32>(1, 0), lo, hi), t.x);
    let b = mix(linear_at(p + vec2<i32>(0, 1), lo, hi), linear_at(p + vec2<i32>(1, 1), lo, hi), t.x);
    return mix(a, b, t.y);
}

// PCG hash (Jarzynski and Olano, 2020).
fn pcg(v: u32) -> u32 {
    let state = v * 747796405u + 2891336453u;
    let word = ((state >> ((state >> 28u) + 4u)) ^ state) * 277803737u;
    return (word >> 22u) ^ word;
}

// A draw of mean 0 and standard deviation 1 from one hash: the sum of its four bytes
// (Irwin-Hall, four uniforms), centred and scaled. Within 0.01 of a normal's spread, tails
// cut at 3.5 standard deviations, and no transcendental function (which lavapipe pays for
// per pixel).
fn normalish(h: u32) -> f32 {
    let sum = f32((h & 0xFFu) + ((h >> 8u) & 0xFFu) + ((h >> 16u) & 0xFFu) + (h >> 24u));
    // Four uniforms on 0..255 sum to mean 510 and variance 4 * (256^2 - 1) / 12.
    return (sum - 510.0) / 147.8;
}

// Pixels each invocation does, along x (lavapipe's cost is per invocation as much as per
// pixel).
const RUN_PX: u32 = 8u;

@compute @workgroup_size(8, 8)
fn cs_response(@builtin(global_invocation_id) gid: vec3<u32>) {
    let x0 = gid.x * RUN_PX;
    var k = 4u;
    for (var i = 0u; i < response.count.x; i++) {
        let o = response.views[i].origin;
        if (x0 >= o.x && x0 < o.x + o.z && gid.y >= o.y && gid.y < o.y + o.z) {
            k = i;
        }
    }
    if (k >= 4u) {
        return;
    }
    let r = response.views[k];
    let lo = vec2<i32>(r.origin.xy);
    let hi = lo + vec2<i32>(i32(r.origin.z) - 1);
    let end = min(x0 + RUN_PX, r.origin.x + r.origin.z);
    for (var x = x0; x < end; x++) {
        respond(vec2<u32>(x, gid.y), r, lo, hi);
    }
}

fn respond(q: vec2<u32>, r: ViewResponse, lo: vec2<i32>, hi: vec2<i32>) {
    let p = vec2<i32>(q);
    var c: vec3<f32>;
    if (r.blur.x > 0.0) {
        // A 5 x 5 Gaussian.
        let s2 = 2.0 * r.blur.x * r.blur.x;
        var sum = vec3<f32>(0.0);
        var w_sum = 0.0;
        for (var dy = -2; dy <= 2; dy++) {
            for (var dx = -2; dx <= 2; dx++) {
                let w = exp(-f32(dx * dx + dy * dy) / s2);
                sum += w * linear_at(p + vec2<i32>(dx, dy), lo, hi);
                w_sum += w;
            }
        }
        c = sum / w_sum;
    } else if (r.blur.y > 0.0) {
        // A streak: seven taps spread evenly along its length, centred on the pixel.
        var sum = vec3<f32>(0.0);
        for (var i = 0; i < 7; i++) {
            let s = (f32(i) / 6.0 - 0.5) * r.blur.y;
            sum += linear_bilinear(vec2<f32>(p) + s * r.blur.zw, lo, hi);
        }
        c = sum / 7.0;
    } else {
        c = linear_at(p, lo, hi);
    }
    // Exposure and white balance, folded into `gains`, then the noise on the result.
    let exposed = c * r.gains.rgb;
    let sd = sqrt(max(r.noise.x * exposed + r.noise.y * r.noise.y, vec3<f32>(0.0)));
    // One hash of the frame's seed and the pixel (x and y are under 65536), one more per
    // further channel.
    let h = pcg(r.origin.w ^ (q.y * 65536u + q.x));
    let g = vec3<f32>(normalish(h), normalish(pcg(h + 1u)), normalish(pcg(h + 2u)));
    let noisy = clamp(exposed + sd * g, vec3<f32>(0.0), vec3<f32>(1.0));
    textureStore(dst, p, vec4<f32>(sqrt(noisy), 1.0));
}
