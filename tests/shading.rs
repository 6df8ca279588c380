//! Lighting and shadows, the top-only renderer, the robot in the views, amodal masks.

use glam::Vec3;
use isolate::render::{is_robot_id, Lighting, Renderer, ViewSet, ID_TABLE};
use isolate::scene::camera::CameraRig;
use isolate::scene::generate::{paper_config, PAPER_SEED};
use isolate::scene::snapshot::Snapshot;
use isolate::scene::{Brick, BrickSpec, Rect, Role, Scene};

use crate::gpu::{gpu, render, settled_snapshot};

#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn lighting_casts_shadows_on_the_table() {
    let ctx = gpu();
    // One brick: table pixels on the side away from the light are darker than the rest.
    let scene = Scene::new(
        "one",
        vec![Brick {
            level: 2,
            ..Brick::new(Role::Interest, 0.0, 0.0)
        }],
    );
    let snap = settled_snapshot(&scene);
    let set = render(&ctx, &snap, 128);
    let top = set.get("top").unwrap();
    let lum = |x: u32, y: u32| {
        let i = ((y * 128 + x) * 4) as usize;
        top.colour_rgba8[i] as u32 + top.colour_rgba8[i + 1] as u32 + top.colour_rgba8[i + 2] as u32
    };
    let l = Lighting::default().to_light_in_world;
    // The 19 mm brick's shadow is its footprint moved 19 mm * (-lx/lz, -ly/lz): sample
    // there, and on the lit side opposite.
    let p = snap.brick(0).unwrap().p_in_world.with_z(0.0);
    let shadow = top
        .camera
        .project(p + Vec3::new(-l.x.signum() * 0.010, -l.y.signum() * 0.020, 0.0))
        .unwrap();
    let lit = top
        .camera
        .project(p + Vec3::new(l.x.signum() * 0.010, l.y.signum() * 0.025, 0.0))
        .unwrap();
    let (sx, sy, lx, ly) = (shadow.x as u32, shadow.y as u32, lit.x as u32, lit.y as u32);
    assert_eq!(top.id_at(sx, sy), ID_TABLE);
    assert_eq!(top.id_at(lx, ly), ID_TABLE);
    assert!(
        lum(sx, sy) * 10 < lum(lx, ly) * 8,
        "shadow {} vs lit {}",
        lum(sx, sy),
        lum(lx, ly)
    );
}

/// The paper's effective workspace.
fn paper_workspace() -> Rect {
    Scene::new("t", Vec::new()).effective_workspace().unwrap()
}

/// A snapshot of hand-placed bricks (no physics, no robot) on a table the size of the
/// effective workspace, whose edges the top camera sees: `(x, y, z)` centres in metres.
fn placed(centres: &[(f32, f32, f32)]) -> Snapshot {
    let ws = paper_workspace();
    let rect = [
        [ws.x_m[0] as f32, ws.x_m[1] as f32],
        [ws.y_m[0] as f32, ws.y_m[1] as f32],
    ];
    Snapshot {
        workspace: rect,
        table: rect,
        brick_size_m: BrickSpec::default().size_m.map(|s| s as f32),
        bricks: centres
            .iter()
            .enumerate()
            .map(|(index, &(x, y, z))| isolate::scene::snapshot::BrickPose {
                index,
                role: Role::Noise,
                colour: Role::Noise.default_colour().map(|c| c as f32),
                p_in_world: Vec3::new(x, y, z),
                world_from_brick: glam::Quat::IDENTITY,
                size_m: None,
            })
            .collect(),
        robot: None,
    }
}

#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn shadows_stay_on_the_table_and_bricks_below_it_cast_none() {
    let ctx = gpu();
    let ws = paper_workspace();
    let (x_min, y_mid) = (ws.x_m[0] as f32, 0.5 * (ws.y_m[0] + ws.y_m[1]) as f32);
    let h = BrickSpec::default().size_m[2] as f32;
    let l = Lighting::default().to_light_in_world.normalize();
    assert!(
        l.x > 0.0,
        "the test puts the brick on the table's -x edge, away from the light"
    );
    // A stack of two at the -x edge: its shadow reaches 2h * lx / lz past the edge, into
    // the air. A brick that fell past the +x edge hangs below the table top.
    let edge = placed(&[
        (x_min + 0.0165, y_mid, 0.5 * h),
        (x_min + 0.0165, y_mid, 1.5 * h),
    ]);
    let below = placed(&[(ws.x_m[1] as f32 + 0.03, y_mid, -0.06)]);
    let empty = placed(&[]);
    let [edge, below, empty] = [&edge, &below, &empty].map(|s| render(&ctx, s, 128));
    let top = |set: &ViewSet| set.get("top").unwrap().clone();
    let (edge, below, empty) = (top(&edge), top(&below), top(&empty));
    // Past the edge, where the shadow would fall: still background, in ID and colour. The
    // probe is where the light would throw the stack's outer bottom corner raised to 1.5
    // bricks: beside the bricks' own image (seen from the top camera's place, their tops
    // lean outwards).
    let corner = Vec3::new(x_min + 0.0005, y_mid - 0.016, 1.5 * h);
    let probe = corner.truncate() - l.truncate() * (corner.z / l.z);
    let past = edge.camera.project(probe.extend(0.0)).unwrap();
    let (px, py) = (past.x as u32, past.y as u32);
    let i = (py * 128 + px) as usize;
    assert_eq!(edge.id_at(px, py), 0, "no table past the edge");
    assert_eq!(
        edge.colour_rgba8[4 * i..4 * i + 4],
        empty.colour_rgba8[4 * i..4 * i + 4],
        "a shadow drawn into the air at ({px}, {py})"
    );
    // The fallen brick darkens none of the table.
    let mut table_px = 0;
    for i in 0..128 * 128 {
        if empty.ids[i] == ID_TABLE && below.ids[i] == ID_TABLE {
            table_px += 1;
            assert_eq!(
                below.colour_rgba8[4 * i..4 * i + 4],
                empty.colour_rgba8[4 * i..4 * i + 4],
                "table pixel {i} changed by a brick below the table"
            );
        }
    }
    // The workspace-sized table: about a third of the view.
    assert!(table_px > 128 * 128 / 4, "{table_px}");
}

#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn a_top_only_renderer_encodes_the_top_view_and_refuses_four_view_sets() {
    let ctx = gpu();
    let snap = settled_snapshot(&paper_config(1, PAPER_SEED).unwrap());
    let mut r = Renderer::top_only(&ctx, 128, Lighting::default()).unwrap();
    let err = r.render(&ctx, &snap).unwrap_err().to_string();
    assert!(
        err.contains("4 cameras") && err.contains("1 views"),
        "{err}"
    );
    // Wrong sizes are named by camera.
    let mut four = Renderer::new(&ctx, 128, Lighting::default()).unwrap();
    let mut cameras = four.cameras(&paper_workspace());
    cameras[2].width_px = 64;
    let err = four
        .set_rig(CameraRig::Fixed(cameras))
        .unwrap_err()
        .to_string();
    assert!(err.contains("eval-2") && err.contains("64 x 128"), "{err}");
    assert_eq!(
        four.rig(),
        &CameraRig::Standard,
        "a refused rig is not kept"
    );
}

#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn the_robot_shows_in_the_evaluation_views_and_not_in_the_top_view_at_home() {
    let ctx = gpu();
    let snap = settled_snapshot(&paper_config(1, PAPER_SEED).unwrap());
    assert_eq!(
        snap.robot.map(|r| r.joints),
        Some(Scene::new("t", Vec::new()).youbot().home_pose())
    );
    let set = render(&ctx, &snap, 128);
    let robot_px = |v: &isolate::render::View| v.ids.iter().filter(|&&id| is_robot_id(id)).count();
    assert_eq!(
        robot_px(set.get("top").unwrap()),
        0,
        "the arm at home is out of view"
    );
    let eval: Vec<usize> = set.views[1..].iter().map(robot_px).collect();
    assert!(
        eval.iter().all(|&n| n > 100),
        "robot pixels per evaluation view {eval:?}"
    );
    // Drawn without it, those pixels show something else, and the bricks are the same.
    let bare = render(&ctx, &snap.without_robot(), 128);
    assert!(bare.views.iter().all(|v| robot_px(v) == 0));
    assert_eq!(
        set.get("top").unwrap().ids,
        bare.get("top").unwrap().ids,
        "the top view does not change"
    );
}

/// Table pixels of the top view darker in `with` than in `without` (where both show the
/// table).
fn darkened_table_px(with: &isolate::render::View, without: &isolate::render::View) -> usize {
    let lum = |v: &isolate::render::View, i: usize| -> u32 {
        v.colour_rgba8[4 * i..4 * i + 3]
            .iter()
            .map(|&c| c as u32)
            .sum()
    };
    (0..with.ids.len())
        .filter(|&i| with.ids[i] == ID_TABLE && without.ids[i] == ID_TABLE)
        .filter(|&i| lum(with, i) + 30 < lum(without, i))
        .count()
}

#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn the_robot_throws_its_shadow_where_the_light_sends_it() {
    use isolate::scene::snapshot::RobotState;
    let ctx = gpu();
    let scene = Scene::new("empty", vec![Brick::new(Role::Interest, -0.15, 0.05)]);
    let robot = scene.youbot();
    let home = settled_snapshot(&scene);
    // The arm reaching over the table mid-push: its shadow falls on the table.
    let mut pushing = home.clone();
    let q = robot
        .ik_push(glam::DVec3::new(0.1, 0.0, 0.002), 0.0, None)
        .unwrap();
    pushing.robot = Some(RobotState {
        placement: robot.placement(),
        joints: q,
    });
    let top = |set: &ViewSet| set.get("top").unwrap().clone();
    let (with, without) = (
        top(&render(&ctx, &pushing, 128)),
        top(&render(&ctx, &pushing.without_robot(), 128)),
    );
    assert!(
        darkened_table_px(&with, &without) > 50,
        "no shadow of the arm"
    );
    // At home, under the default light from beyond the table, neither arm nor base darkens
    // any of it.
    let (with, without) = (
        top(&render(&ctx, &home, 128)),
        top(&render(&ctx, &home.without_robot(), 128)),
    );
    assert_eq!(darkened_table_px(&with, &without), 0);
    // Lit from behind the robot, low: the base's shadow reaches over the table's near edge.
    let lighting = Lighting {
        to_light_in_world: Vec3::new(0.0, -1.0, 0.5).normalize(),
        ..Lighting::default()
    };
    let mut r = Renderer::new(&ctx, 128, lighting).unwrap();
    let with = top(&r.render(&ctx, &home).unwrap());
    let without = top(&r.render(&ctx, &home.without_robot()).unwrap());
    assert!(
        darkened_table_px(&with, &without) > 100,
        "no shadow of the base"
    );
}

#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn amodal_masks_hold_every_visible_pixel_and_a_lone_brick_is_whole() {
    let ctx = gpu();
    let mut renderer = Renderer::new(&ctx, 128, Lighting::default()).unwrap();
    let scene = isolate::paper_scenes()[9].1.as_ref().unwrap().clone(); // stacks of 3
    let snap = settled_snapshot(&scene);
    let (views, bits) = renderer.render_with_amodal(&ctx, &snap).unwrap();
    assert_eq!(views, renderer.render(&ctx, &snap).unwrap());
    let mut occluded = 0;
    for (view, bits) in views.views.iter().zip(&bits) {
        for b in &snap.bricks {
            let id = isolate::render::ID_FIRST_BRICK + b.index as u32;
            let full = bits.brick_mask(b.index);
            for (p, &i) in view.ids.iter().enumerate() {
                assert!(
                    i != id || full[p],
                    "{}: brick {} visible outside its amodal mask",
                    view.camera.name,
                    b.index
                );
            }
            let visible = view.ids.iter().filter(|&&i| i == id).count();
            let amodal = full.iter().filter(|&&m| m).count();
            occluded += usize::from(visible < amodal);
        }
        let robot = bits.robot_mask();
        for (p, &i) in view.ids.iter().enumerate() {
            assert!(
                !isolate::render::is_robot_id(i) || robot[p],
                "{}: robot outside its mask",
                view.camera.name
            );
        }
    }
    assert!(occluded > 0, "the stacks hide some bricks");
    // One brick alone on the table: its amodal mask is exactly what is seen of it.
    let lone = Scene::new(
        "lone",
        vec![isolate::scene::Brick::new(
            isolate::scene::Role::Interest,
            0.0,
            0.0,
        )],
    );
    // Seen by the cameras of the stacks' workspace, held by the renderer.
    let cameras = renderer.cameras(&snap.workspace_m());
    renderer.set_rig(CameraRig::Fixed(cameras.clone())).unwrap();
    let snap = settled_snapshot(&lone).without_robot();
    let (views, bits) = renderer.render_with_amodal(&ctx, &snap).unwrap();
    let drawn_by: Vec<_> = views.views.iter().map(|v| v.camera.clone()).collect();
    assert_eq!(drawn_by, cameras, "the views are the held rig's");
    for (view, bits) in views.views.iter().zip(&bits) {
        let seen: Vec<bool> = view
            .ids
            .iter()
            .map(|&i| i == isolate::render::ID_FIRST_BRICK)
            .collect();
        let full = bits.brick_mask(0);
        let differ: Vec<(usize, u32)> = (0..seen.len())
            .filter(|&p| seen[p] != full[p])
            .map(|p| (p, view.ids[p]))
            .collect();
        assert!(
            differ.is_empty(),
            "{}: {} pixels differ: {differ:?}",
            view.camera.name,
            differ.len()
        );
        assert!(seen.iter().any(|&s| s));
    }
}
