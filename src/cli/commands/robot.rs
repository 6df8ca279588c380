//! `isolate robot`: the youBot, its reach and effective workspace.

use std::io::Write;
use std::path::Path;
use std::process::ExitCode;

use anyhow::Context;

use crate::cli::RobotArgs;
use isolate::render::{self};
use isolate::scene::Scene;

use super::{check_output_file, open_out};

pub(in crate::cli) fn cmd_robot(args: &RobotArgs) -> anyhow::Result<ExitCode> {
    use isolate::scene::PUSH_HEIGHT_M;
    let scene = match &args.scene {
        Some(path) => Scene::load(path)?,
        None => Scene::new("paper", Vec::new()),
    };
    let names = ["reach.png", "robot.json"];
    if let (Some(urdf), Some(out)) = (&args.urdf, &args.out) {
        let urdf_abs =
            isolate::fsutil::resolve(urdf).with_context(|| format!("--urdf {}", urdf.display()))?;
        let out_abs =
            isolate::fsutil::resolve(out).with_context(|| format!("--out {}", out.display()))?;
        if urdf_abs.starts_with(&out_abs) {
            anyhow::bail!(
                "--urdf {} is inside --out {}, whose files this command writes and replaces; write the URDF outside the output folder (nothing was written)",
                urdf.display(),
                out.display()
            );
        }
    }
    let out = match &args.out {
        Some(out) => Some(open_out(out, "robot", args.force, &names)?),
        None => None,
    };
    if let Some(path) = &args.urdf {
        check_output_file(path, "--urdf", args.force)?;
        let urdf = isolate::robot::urdf::to_urdf(scene.youbot().placement());
        isolate::fsutil::write_atomic(path, urdf.as_bytes())
            .with_context(|| format!("writing {}", path.display()))?;
        eprintln!("wrote {}", path.display());
    }
    let robot = scene.youbot();
    let ws = scene
        .effective_workspace()
        .context("the arm reaches no part of the table")?;
    let [_, jy] = robot.joint1_axis_in_world();
    let (_, reach_y) = robot.effective_workspace(PUSH_HEIGHT_M);
    let reach_m = [reach_y[0] - jy, reach_y[1] - jy];
    let out_of_reach = corners_out_of_reach(&robot, &ws);
    let json = robot_json(&scene, &ws, reach_m, &out_of_reach);
    if let Some(out) = &out {
        isolate::report::register_font();
        let picture = isolate::report::reach::reach_picture(&robot, &scene.table, &ws)
            .map_err(|e| anyhow::anyhow!(e).context("drawing the reach"))?;
        let files = [
            (names[0], render::files::encode(picture)?),
            (
                names[1],
                (serde_json::to_string_pretty(&json)? + "\n").into_bytes(),
            ),
        ];
        for (name, bytes) in files {
            out.write(Path::new(name), &bytes)?;
        }
    }
    let mut stdout = std::io::stdout().lock();
    if args.json {
        writeln!(stdout, "{}", serde_json::to_string_pretty(&json)?)?;
        return Ok(ExitCode::SUCCESS);
    }
    write_text(&mut stdout, &scene, &ws, reach_m, &out_of_reach)?;
    if let Some(out) = &out {
        writeln!(
            stdout,
            "wrote {} and {}",
            out.path().join(names[0]).display(),
            out.path().join(names[1]).display()
        )?;
    }
    Ok(ExitCode::SUCCESS)
}

/// The effective workspace's corners (each 1 mm inside) the gripper cannot reach at the
/// push height.
fn corners_out_of_reach(
    robot: &isolate::robot::Youbot,
    ws: &isolate::scene::Rect,
) -> Vec<&'static str> {
    use isolate::scene::PUSH_HEIGHT_M;
    let corners = [
        ("near left", ws.x_m[0], ws.y_m[0]),
        ("near right", ws.x_m[1], ws.y_m[0]),
        ("far left", ws.x_m[0], ws.y_m[1]),
        ("far right", ws.x_m[1], ws.y_m[1]),
    ];
    let inset = 0.001;
    corners
        .iter()
        .filter(|(_, x, y)| {
            let px = x + inset * (-x).signum();
            let py = y + inset * (-y).signum();
            !robot.reachable([px, py], PUSH_HEIGHT_M)
        })
        .map(|(name, _, _)| *name)
        .collect()
}

/// `robot.json`: the placement, joints, parts, reach, table, effective workspace, the
/// corners out of reach, the home pose and the motion limits.
fn robot_json(
    scene: &Scene,
    ws: &isolate::scene::Rect,
    reach_m: [f64; 2],
    out_of_reach: &[&str],
) -> serde_json::Value {
    use isolate::robot::{motion::MotionLimits, Part, Shape, JOINTS, PARTS};
    use isolate::scene::PUSH_HEIGHT_M;
    let robot = scene.youbot();
    let placement = robot.placement();
    let [jx, jy] = robot.joint1_axis_in_world();
    let home = robot.home_pose();
    let limits = MotionLimits::default();
    let shape = |p: Part| match p.shape().0 {
        Shape::Box { half_m } => serde_json::json!({"box_m": half_m.map(|h| 2.0 * h)}),
        Shape::Cylinder {
            radius_m,
            half_length_m,
        } => {
            serde_json::json!({"cylinder_radius_m": radius_m, "cylinder_length_m": 2.0 * half_length_m})
        }
    };
    serde_json::json!({
        "format": "isolate-robot/1",
        "scene": scene.name,
        "placement": {
            "base_m": placement.base_in_world_m,
            "facing": "+y",
            "mount_height_m": placement.mount_height_m,
        },
        "joint_1_axis_m": [jx, jy],
        "joints": JOINTS.iter().map(|j| serde_json::json!({
            "name": j.name,
            "range_deg": j.limits_rad.map(f64::to_degrees),
            "max_speed_rad_per_s": j.max_speed_rad_per_s,
        })).collect::<Vec<_>>(),
        "parts": PARTS.iter().map(|p| serde_json::json!({"name": p.name(), "shape": shape(*p)})).collect::<Vec<_>>(),
        "push_height_m": PUSH_HEIGHT_M,
        "reach_from_joint_1_m": reach_m,
        "table": {"x": scene.table.x_m, "y": scene.table.y_m},
        "effective_workspace": {
            "x_border_min": ws.x_m[0],
            "x_border_max": ws.x_m[1],
            "y_border_min": ws.y_m[0],
            "y_border_max": ws.y_m[1],
        },
        "corners_out_of_reach": out_of_reach,
        "home_deg": home.degrees(),
        "motion_limits": {
            "joint_speed_rad_per_s": JOINTS[0].max_speed_rad_per_s,
            "joint_accel_rad_per_s2": limits.joint_accel_rad_per_s2,
            "tcp_accel_m_per_s2": limits.tcp_accel_m_per_s2,
        },
    })
}

/// The same as text, a line each.
fn write_text(
    stdout: &mut impl Write,
    scene: &Scene,
    ws: &isolate::scene::Rect,
    reach_m: [f64; 2],
    out_of_reach: &[&str],
) -> std::io::Result<()> {
    use isolate::robot::{motion::MotionLimits, JOINTS};
    use isolate::scene::PUSH_HEIGHT_M;
    let robot = scene.youbot();
    let placement = robot.placement();
    let [jx, jy] = robot.joint1_axis_in_world();
    let home = robot.home_pose();
    let limits = MotionLimits::default();
    let [bx, by] = placement.base_in_world_m;
    writeln!(
        stdout,
        "KUKA youBot ({}): base at ({bx:.4}, {by:.4}) m facing +y, arm mount {:.3} m above the table; joint 1's axis at ({jx:.4}, {jy:.4}) m",
        scene.name, placement.mount_height_m
    )?;
    writeln!(
        stdout,
        "{:<12} {:>22} {:>14}",
        "joint", "range (deg, its own q)", "speed rad/s"
    )?;
    for j in &JOINTS {
        let [lo, hi] = j.limits_rad.map(f64::to_degrees);
        writeln!(
            stdout,
            "{:<12} {:>22} {:>14.3}",
            j.name,
            format!("{lo:.1} .. {hi:.1}"),
            j.max_speed_rad_per_s
        )?;
    }
    writeln!(
        stdout,
        "reach at push height ({:.0} mm), gripper pointing down: {:.3} to {:.3} m straight ahead of joint 1",
        PUSH_HEIGHT_M * 1e3,
        reach_m[0],
        reach_m[1]
    )?;
    writeln!(
        stdout,
        "table: x [{:.3}, {:.3}], y [{:.3}, {:.3}] m",
        scene.table.x_m[0], scene.table.x_m[1], scene.table.y_m[0], scene.table.y_m[1]
    )?;
    let [w, d] = ws.size_m();
    writeln!(
        stdout,
        "effective workspace: x_border_min {:.4}, x_border_max {:.4}, y_border_min {:.4}, y_border_max {:.4} m ({w:.3} x {d:.3} m)",
        ws.x_m[0], ws.x_m[1], ws.y_m[0], ws.y_m[1]
    )?;
    writeln!(
        stdout,
        "corners out of the gripper's reach: {}",
        if out_of_reach.is_empty() {
            "none".to_string()
        } else {
            out_of_reach.join(", ")
        }
    )?;
    let h = home.degrees();
    writeln!(
        stdout,
        "home pose (out of the top camera's view): q = [{:.1}, {:.1}, {:.1}, {:.1}, {:.1}] deg",
        h[0], h[1], h[2], h[3], h[4]
    )?;
    writeln!(
        stdout,
        "motion: joint speed {:.3} rad/s (figures), joint acceleration {} rad/s^2 and gripper acceleration {} m/s^2 (ours)",
        JOINTS[0].max_speed_rad_per_s, limits.joint_accel_rad_per_s2, limits.tcp_accel_m_per_s2
    )?;
    Ok(())
}
