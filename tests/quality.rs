//! Image quality from the evaluation views.

use isolate::physics::{PhysicsConfig, World};
use isolate::quality::score;
use isolate::render::{Lighting, Renderer};
use isolate::scene::{Brick, Role, Scene};

use crate::gpu::gpu;

fn scene(bricks: Vec<Brick>) -> Scene {
    Scene::new("q", bricks)
}

fn quality_of(s: &Scene) -> isolate::quality::Quality {
    let ctx = gpu();
    let snap = World::settled(s, PhysicsConfig::default()).0.snapshot();
    let mut r = Renderer::new(&ctx, 128, Lighting::default()).unwrap();
    let views = r.render(&ctx, &snap).unwrap();
    score(&ctx, &mut r, &snap, &views, 0).unwrap()
}

#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn a_lone_brick_scores_one() {
    let q = quality_of(&scene(vec![Brick::new(Role::Interest, 0.0, 0.0)]));
    for c in &q.cameras {
        assert_eq!(
            (c.visibility, c.clutter, c.in_view, c.score),
            (1.0, 0.0, true, 1.0),
            "{c:?}"
        );
    }
    assert_eq!(q.score, 1.0);
}

#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn a_brick_hidden_under_others_scores_zero_from_the_top() {
    let q = quality_of(&scene(vec![
        Brick::new(Role::Interest, 0.0, 0.0),
        Brick {
            level: 1,
            ..Brick::new(Role::Noise, 0.0, 0.0)
        },
    ]));
    let top = &q.cameras[0];
    assert_eq!(top.camera, "top");
    assert_eq!(top.visibility, 0.0);
    assert_eq!(top.score, 0.0);
    assert!(
        q.cameras[1..].iter().all(|c| c.visibility > 0.3),
        "the sides still show: {q:?}"
    );
}

#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn a_wall_hides_the_brick_from_the_camera_behind_it_only() {
    // A wall of 3 x 3 bricks between the object of interest and eval-1.
    let az = (isolate::scene::camera::EVAL_AZIMUTHS_DEG[0] as f64).to_radians();
    let (dir, side) = ((az.cos(), az.sin()), (-az.sin(), az.cos()));
    let mut bricks = vec![Brick::new(Role::Interest, 0.0, 0.0)];
    for k in [-1.0, 0.0, 1.0] {
        let (x, y) = (
            0.045 * dir.0 + 0.034 * k * side.0,
            0.045 * dir.1 + 0.034 * k * side.1,
        );
        for level in 0..3 {
            bricks.push(Brick {
                level,
                yaw_deg: 30.0,
                ..Brick::new(Role::Noise, x, y)
            });
        }
    }
    let q = quality_of(&scene(bricks));
    let vis = |name: &str| {
        q.cameras
            .iter()
            .find(|c| c.camera == name)
            .unwrap()
            .visibility
    };
    assert!(vis("eval-1") < 0.5, "eval-1 looks through the wall: {q:?}");
    assert!(vis("eval-2") > 0.95 && vis("eval-3") > 0.95, "{q:?}");
    assert!(vis("top") > 0.95, "{q:?}");
}
