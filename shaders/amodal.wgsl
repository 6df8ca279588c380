// Amodal masks: every instance's whole silhouette, whatever hides it. The bricks and the
// robot are drawn once more per camera with no depth test and no colour target; each
// fragment sets its instance's bit in a per-pixel bit set (atomicOr), so one pass gives
// every instance's mask, overlaps included. Bit 0 is the robot (all its parts), bit 1 + i
// brick i. Positions are computed as scene.wgsl computes them (the same transform, marked
// invariant in both), so an instance's visible pixels are a subset of its bits.

struct Frame {
    clip_from_world: mat4x4<f32>,
    camera_from_world: mat4x4<f32>,
    light_clip_from_world: mat4x4<f32>,
    to_light_in_world: vec4<f32>,
    light: vec4<f32>,
    table_in_world: vec4<f32>,
    table_colour: vec4<f32>,
};

struct Params {
    // Width of the atlas the cameras draw into, pixels.
    atlas_width: u32,
    // u32 words per pixel.
    words: u32,
    // Instance ID of the first brick and of the robot's first part.
    first_brick: u32,
    robot_first: u32,
};

@group(0) @binding(0) var<uniform> frame: Frame;
@group(1) @binding(0) var<uniform> params: Params;
@group(1) @binding(1) var<storage, read_write> bits: array<atomic<u32>>;

struct VertexIn {
    @location(0) p_in_world: vec3<f32>,
    @location(1) n_in_world: vec3<f32>,
    @location(2) colour: vec3<f32>,
    @location(3) instance_id: u32,
};

struct VertexOut {
    @invariant @builtin(position) clip: vec4<f32>,
    @location(0) @interpolate(flat) instance_id: u32,
};

@vertex
fn vs_amodal(v: VertexIn) -> VertexOut {
    var out: VertexOut;
    out.clip = frame.clip_from_world * vec4<f32>(v.p_in_world, 1.0);
    out.instance_id = v.instance_id;
    return out;
}

@fragment
fn fs_amodal(in: VertexOut) {
    var bit = 0u;
    if in.instance_id < params.robot_first {
        bit = in.instance_id - params.first_brick + 1u;
    }
    let x = u32(in.clip.x);
    let y = u32(in.clip.y);
    let word = (y * params.atlas_width + x) * params.words + bit / 32u;
    atomicOr(&bits[word], 1u << (bit % 32u));
}
