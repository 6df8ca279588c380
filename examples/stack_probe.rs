//! Prints how far a stack of three sinks under different contact and step settings: the
//! probe behind the choice of `PhysicsConfig::default`.
use isolate::physics::{PhysicsConfig, World};
use isolate::scene::{Brick, Role, Scene};

fn main() {
    let mut bricks = vec![Brick::new(Role::Interest, 0.0, 0.0)];
    for level in 1..=2 {
        bricks.push(Brick {
            level,
            ..Brick::new(Role::Noise, 0.0, 0.0)
        });
    }
    let scene = Scene::new("stack", bricks);
    println!(
        "{:>8} {:>5} {:>6} {:>10} {:>10} {:>10} {:>8}",
        "dt", "iters", "freq", "z0 err mm", "z1 err mm", "z2 err mm", "settle s"
    );
    for dt in [1.0 / 60.0, 1.0 / 120.0, 1.0 / 240.0] {
        for iters in [4, 8] {
            for freq in [30.0, 60.0, 120.0, 240.0] {
                let config = PhysicsConfig {
                    dt_s: dt,
                    solver_iterations: iters,
                    contact_natural_frequency: freq,
                    ..PhysicsConfig::default()
                };
                let (mut w, r) = World::settled(&scene, config);
                w.wait(1.0);
                let s = w.snapshot();
                let err = |i: usize| {
                    (s.brick(i).map_or(f32::NAN, |b| b.p_in_world.z) - (i as f32 + 0.5) * 0.019)
                        * 1e3
                };
                println!(
                    "{:>8.5} {:>5} {:>6} {:>10.3} {:>10.3} {:>10.3} {:>8.3}",
                    dt,
                    iters,
                    freq,
                    err(0),
                    err(1),
                    err(2),
                    r.sim_time_s
                );
            }
        }
    }
}
