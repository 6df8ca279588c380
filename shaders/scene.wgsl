// The scene: bricks and table, lit by ambient plus one directional light with a shadow map
// (the plain look), or with the randomised appearance's coloured lights and highlights.
// The camera pipelines write three targets per camera: colour (RGBA8, gamma 2.0), the
// instance ID (u32: 0 background, 1 table, 2 + brick index) and depth along the optical
// axis in metres (0 where nothing was drawn).
//
// Bricks (and the table's sides) look their shadows up in the shadow map (vs_main,
// fs_main). The table top, most of every image, does not: it is drawn lit (vs_main,
// fs_unshadowed), and the bricks' shadows are then drawn onto it as geometry, each brick
// body projected along the light onto the plane z = 0 (vs_planar_shadow,
// fs_planar_shadow). Studs, two or three pixels across at 128 x 128, are lit and shadowed
// per vertex (vs_stud, fs_vertex_lit). On lavapipe the per-pixel shadow-map lookup on
// every surface was a third of the frame's cost.

struct Frame {
    clip_from_world: mat4x4<f32>,
    // Rows of camera_from_world (OpenCV frame: z forward); depth is row 2.
    camera_from_world: mat4x4<f32>,
    light_clip_from_world: mat4x4<f32>,
    // xyz: unit direction from the surface towards the light.
    to_light_in_world: vec4<f32>,
    // x: ambient, y: diffuse, z: shadow depth bias, w: the table grain's period, metres.
    light: vec4<f32>,
    // The table top in the world frame: x_min, x_max, y_min, y_max, metres.
    table_in_world: vec4<f32>,
    // rgb: the table's linear colour; w: the strength of its grain (0: plain).
    table_colour: vec4<f32>,
};

// Instance ID of the table, and of the robot's first part (src/render/view.rs).
const ID_TABLE: u32 = 1u;
const ID_ROBOT_FIRST: u32 = 0xFF00u;

@group(0) @binding(0) var<uniform> frame: Frame;
@group(1) @binding(0) var shadow_map: texture_depth_2d;
@group(1) @binding(1) var shadow_sampler: sampler_comparison;

// The randomised appearance (src/render/appearance.rs). With `mode.x` 0 every entry point
// takes the plain path, unchanged from before appearances existed.
struct Looks {
    // x: 1 randomised, 0 plain (the pipelines' RANDOMISED says which code runs); y: the
    // number of fill lights (0 to 2); z: the headroom,
    // what the colour is divided by before it is stored (the camera response pass, which
    // applies the white balance, multiplies it back: a channel the light's colour lifts
    // past 1 is then not clipped before the white balance brings it down).
    mode: vec4<f32>,
    // rgb: the ambient light, colour times intensity.
    ambient_rgb: vec4<f32>,
    // rgb: the key light (the shadowed one, towards frame.to_light_in_world).
    key_rgb: vec4<f32>,
    // xyz: unit direction towards each fill light; rgb: its colour times intensity.
    fill_dir: array<vec4<f32>, 2>,
    fill_rgb: array<vec4<f32>, 2>,
    // x: peak specular, y: Blinn-Phong exponent.
    table_material: vec4<f32>,
    robot_material: vec4<f32>,
    // Brick i's material is brick_materials[i % 256].
    brick_materials: array<vec4<f32>, 256>,
};

@group(2) @binding(0) var<uniform> looks: Looks;

// Set per pipeline (src/render/pipelines.rs, camera_pipelines): the plain look's pipelines
// compile without the randomised code, which lavapipe would otherwise pay for in every
// fragment even untaken.
override RANDOMISED: bool = false;

fn randomised() -> bool {
    return RANDOMISED;
}

// Where the camera is: camera_from_world is [R t], so the eye is -R^T t.
fn eye_in_world() -> vec3<f32> {
    let m = frame.camera_from_world;
    let r = mat3x3<f32>(m[0].xyz, m[1].xyz, m[2].xyz);
    return -(transpose(r) * m[3].xyz);
}

fn material_of(id: u32) -> vec2<f32> {
    if (id >= ID_ROBOT_FIRST) {
        return looks.robot_material.xy;
    }
    if (id <= ID_TABLE) {
        return looks.table_material.xy;
    }
    return looks.brick_materials[(id - 2u) % 256u].xy;
}

// A Blinn-Phong highlight from a light towards l, seen from v: peak m.x, exponent m.y.
fn highlight(n: vec3<f32>, v: vec3<f32>, l: vec3<f32>, m: vec2<f32>) -> f32 {
    if (dot(n, l) <= 0.0 || m.x <= 0.0) {
        return 0.0;
    }
    let h = normalize(l + v);
    return m.x * pow(max(dot(n, h), 0.0), m.y);
}

// The randomised look of a surface of colour `base` at p with unit normal n: ambient, the
// key light times `key` (its shadow: 1 lit, 0 in shadow) and the fill lights, each with
// its highlight, which takes the light's colour and not the surface's.
fn lit_colour(base: vec3<f32>, p_in_world: vec3<f32>, n: vec3<f32>, id: u32, key: f32) -> vec3<f32> {
    let v = normalize(eye_in_world() - p_in_world);
    let m = material_of(id);
    let l = frame.to_light_in_world.xyz;
    var diffuse = looks.ambient_rgb.rgb + looks.key_rgb.rgb * (max(dot(n, l), 0.0) * key);
    var sheen = looks.key_rgb.rgb * (highlight(n, v, l, m) * key);
    let fills = u32(looks.mode.y);
    for (var i = 0u; i < fills; i++) {
        let lf = looks.fill_dir[i].xyz;
        diffuse += looks.fill_rgb[i].rgb * max(dot(n, lf), 0.0);
        sheen += looks.fill_rgb[i].rgb * highlight(n, v, lf, m);
    }
    return base * diffuse + sheen;
}

// Vertices arrive in the world frame (src/render/geometry.rs transforms them).
struct VertexIn {
    @location(0) p_in_world: vec3<f32>,
    @location(1) n_in_world: vec3<f32>,
    @location(2) colour: vec3<f32>,
    @location(3) instance_id: u32,
};

struct VertexOut {
    @invariant @builtin(position) clip: vec4<f32>,
    @location(0) p_in_world: vec3<f32>,
    @location(1) n_in_world: vec3<f32>,
    @location(2) colour: vec3<f32>,
    @location(3) depth_m: f32,
    @location(4) @interpolate(flat) instance_id: u32,
};

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    return scene_vertex(v);
}

fn scene_vertex(v: VertexIn) -> VertexOut {
    var out: VertexOut;
    out.clip = frame.clip_from_world * vec4<f32>(v.p_in_world, 1.0);
    out.p_in_world = v.p_in_world;
    out.n_in_world = v.n_in_world;
    out.colour = v.colour;
    out.depth_m = (frame.camera_from_world * vec4<f32>(v.p_in_world, 1.0)).z;
    out.instance_id = v.instance_id;
    return out;
}

@vertex
fn vs_shadow(v: VertexIn) -> @builtin(position) vec4<f32> {
    return frame.clip_from_world * vec4<f32>(v.p_in_world, 1.0);
}

// Light at a point with unit normal n: ambient plus diffuse times the shadow map.
fn shade_at(p_in_world: vec3<f32>, n: vec3<f32>) -> f32 {
    let ndl = max(dot(n, frame.to_light_in_world.xyz), 0.0);
    return frame.light.x + frame.light.y * ndl * shadow_factor(p_in_world);
}

// A stud: lit per vertex; its colour carries the light.
@vertex
fn vs_stud(v: VertexIn) -> VertexOut {
    var out = scene_vertex(v);
    if (randomised()) {
        let key = shadow_factor(out.p_in_world);
        out.colour = lit_colour(out.colour, out.p_in_world, out.n_in_world, out.instance_id, key) / looks.mode.z;
    } else {
        out.colour = out.colour * shade_at(out.p_in_world, out.n_in_world);
    }
    return out;
}

// Planar shadows are drawn this far above the table top, so that they win the depth test
// against it (a twentieth of a pixel at 128 x 128); their depth is the table's.
const PLANAR_SHADOW_LIFT_M: f32 = 0.0005;

@vertex
fn vs_planar_shadow(v: VertexIn) -> VertexOut {
    let p_in_world = v.p_in_world;
    let l = frame.to_light_in_world.xyz;
    // Along -l onto z = 0; a vertex below the table top (a brick falling past the edge)
    // stays where it is and is discarded outside the table.
    let h = max(p_in_world.z, 0.0);
    let on_table = vec3<f32>(p_in_world.xy - l.xy * (h / l.z), 0.0);
    var out: VertexOut;
    out.clip = frame.clip_from_world * vec4<f32>(on_table + vec3<f32>(0.0, 0.0, PLANAR_SHADOW_LIFT_M), 1.0);
    out.p_in_world = on_table;
    out.n_in_world = vec3<f32>(0.0, 0.0, 1.0);
    out.colour = frame.table_colour.rgb;
    out.depth_m = (frame.camera_from_world * vec4<f32>(on_table, 1.0)).z;
    out.instance_id = ID_TABLE;
    return out;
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

fn shaded(in: VertexOut, shade: f32) -> FragmentOut {
    let linear = clamp(in.colour * shade, vec3<f32>(0.0), vec3<f32>(1.0));
    var out: FragmentOut;
    // Gamma 2.0 encoding (a square root): on lavapipe a pow() per channel cost about
    // 1 ms of a 4 ms four-view set; gamma 2.0 instead of 2.2 only brightens midtones a little.
    out.colour = vec4<f32>(sqrt(linear), 1.0);
    out.instance_id = in.instance_id;
    out.depth_m = in.depth_m;
    return out;
}

@fragment
fn fs_main(in: VertexOut) -> FragmentOut {
    let n = normalize(in.n_in_world);
    if (randomised()) {
        var out = in;
        out.colour = lit_colour(in.colour, in.p_in_world, n, in.instance_id, shadow_factor(in.p_in_world));
        return shaded(out, 1.0 / looks.mode.z);
    }
    return shaded(in, shade_at(in.p_in_world, n));
}

// A surface lit in the vertex stage.
@fragment
fn fs_vertex_lit(in: VertexOut) -> FragmentOut {
    return shaded(in, 1.0);
}

// A surface no brick shadows: the table top, whose shadows are drawn over it.
@fragment
fn fs_unshadowed(in: VertexOut) -> FragmentOut {
    if (randomised()) {
        var out = with_grain(in);
        out.colour = lit_colour(out.colour, in.p_in_world, in.n_in_world, in.instance_id, 1.0);
        return shaded(out, 1.0 / looks.mode.z);
    }
    let ndl = max(dot(in.n_in_world, frame.to_light_in_world.xyz), 0.0);
    return shaded(with_grain(in), frame.light.x + frame.light.y * ndl);
}

// The table top's grain: its brightness times 1 +- the strength, in stripes across y bent
// by a slower wave along x, like wood; a plain table when the strength is 0.
fn with_grain(in: VertexOut) -> VertexOut {
    var out = in;
    let a = frame.table_colour.w;
    if a > 0.0 {
        let f = 6.2831853 / frame.light.w;
        let p = in.p_in_world.xy;
        let g = 0.65 * sin(p.y * f + 2.0 * sin(p.x * f * 0.37)) + 0.35 * sin(p.x * f * 2.3 + p.y * f * 0.5);
        out.colour = in.colour * (1.0 + a * g);
    }
    return out;
}

// The table top in a brick's shadow: ambient light only, and only on the table.
@fragment
fn fs_planar_shadow(in: VertexOut) -> FragmentOut {
    let t = frame.table_in_world;
    if (in.p_in_world.x < t.x || in.p_in_world.x > t.y || in.p_in_world.y < t.z || in.p_in_world.y > t.w) {
        discard;
    }
    if (randomised()) {
        // Out of the key light; the ambient and the fill lights still reach it.
        var out = with_grain(in);
        out.colour = lit_colour(out.colour, in.p_in_world, in.n_in_world, in.instance_id, 0.0);
        return shaded(out, 1.0 / looks.mode.z);
    }
    return shaded(with_grain(in), frame.light.x);
}
