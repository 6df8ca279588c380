// The scene: bricks and table, lit by ambient plus one directional light with a shadow map.
// One pipeline writes three targets per camera: colour (RGBA8, gamma 2.0), the
// instance ID (u32: 0 background, 1 table, 2 + brick index) and depth along the optical
// axis in metres (0 where nothing was drawn).

struct Frame {
    clip_from_world: mat4x4<f32>,
    // Rows of camera_from_world (OpenCV frame: z forward); depth is row 2.
    camera_from_world: mat4x4<f32>,
    light_clip_from_world: mat4x4<f32>,
    // xyz: unit direction from the surface towards the light.
    to_light_in_world: vec4<f32>,
    // x: ambient, y: diffuse, z: shadow depth bias, w: unused.
    light: vec4<f32>,
};

struct Instance {
    world_from_model: mat4x4<f32>,
    colour: vec4<f32>,
    // The scale inside world_from_model, for transforming normals.
    scale: vec4<f32>,
    instance_id: u32,
};

@group(0) @binding(0) var<uniform> frame: Frame;
// One entry per drawn object, read by instance index (lavapipe fetches instance-rate
// vertex attributes on a slow path; a storage buffer read is a plain load).
@group(0) @binding(1) var<storage, read> instances: array<Instance>;
@group(1) @binding(0) var shadow_map: texture_depth_2d;
@group(1) @binding(1) var shadow_sampler: sampler_comparison;

struct VertexIn {
    @location(0) p_in_model: vec3<f32>,
    @location(1) n_in_model: vec3<f32>,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) p_in_world: vec3<f32>,
    @location(1) n_in_world: vec3<f32>,
    @location(2) colour: vec3<f32>,
    @location(3) depth_m: f32,
    @location(4) @interpolate(flat) instance_id: u32,
};

@vertex
fn vs_main(v: VertexIn, @builtin(instance_index) instance: u32) -> VertexOut {
    let inst = instances[instance];
    let m = inst.world_from_model;
    let p_in_world = (m * vec4<f32>(v.p_in_model, 1.0)).xyz;
    // Inverse transpose of rotation * scale is rotation * scale^-1 = m * scale^-2.
    let s = inst.scale.xyz;
    let n_in_world = normalize((m * vec4<f32>(v.n_in_model / (s * s), 0.0)).xyz);
    var out: VertexOut;
    out.clip = frame.clip_from_world * vec4<f32>(p_in_world, 1.0);
    out.p_in_world = p_in_world;
    out.n_in_world = n_in_world;
    out.colour = inst.colour.rgb;
    out.depth_m = (frame.camera_from_world * vec4<f32>(p_in_world, 1.0)).z;
    out.instance_id = inst.instance_id;
    return out;
}

@vertex
fn vs_shadow(v: VertexIn, @builtin(instance_index) instance: u32) -> @builtin(position) vec4<f32> {
    let p_in_world = instances[instance].world_from_model * vec4<f32>(v.p_in_model, 1.0);
    return frame.clip_from_world * p_in_world;
}

fn shadow_factor(p_in_world: vec3<f32>) -> f32 {
    let clip = frame.light_clip_from_world * vec4<f32>(p_in_world, 1.0);
    let ndc = clip.xyz / clip.w;
    if (ndc.x < -1.0 || ndc.x > 1.0 || ndc.y < -1.0 || ndc.y > 1.0 || ndc.z > 1.0) {
        return 1.0;
    }
    let uv = ndc.xy * vec2<f32>(0.5, -0.5) + vec2<f32>(0.5, 0.5);
    // One comparison tap with linear filtering: the sampler blends the 2 x 2 nearest
    // comparisons (hardware PCF). A 3 x 3 tap loop cost lavapipe about 1 ms a frame.
    return textureSampleCompareLevel(shadow_map, shadow_sampler, uv, ndc.z - frame.light.z);
}

struct FragmentOut {
    @location(0) colour: vec4<f32>,
    @location(1) instance_id: u32,
    @location(2) depth_m: f32,
};

@fragment
fn fs_main(in: VertexOut) -> FragmentOut {
    let n = normalize(in.n_in_world);
    let ndl = max(dot(n, frame.to_light_in_world.xyz), 0.0);
    let shadow = shadow_factor(in.p_in_world);
    let shade = frame.light.x + frame.light.y * ndl * shadow;
    let linear = clamp(in.colour * shade, vec3<f32>(0.0), vec3<f32>(1.0));
    var out: FragmentOut;
    // Gamma 2.0 encoding (a square root): on lavapipe a pow() per channel cost about
    // 1 ms of a 4 ms four-view set; gamma 2.0 instead of 2.2 only brightens midtones a little.
    out.colour = vec4<f32>(sqrt(linear), 1.0);
    out.instance_id = in.instance_id;
    out.depth_m = in.depth_m;
    return out;
}
