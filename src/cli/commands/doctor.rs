//! `isolate doctor`: what adapter the program finds and whether it can render.

use std::io::Write;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context;

use crate::cli::paper_01;
use isolate::gpu::{AdapterChoice, GpuContext};
use isolate::physics::{PhysicsConfig, World};
use isolate::render::{Lighting, Renderer};

/// The `format` of `isolate doctor --json`.
pub const DOCTOR_FORMAT: &str = "isolate-doctor/1";

pub(in crate::cli) fn cmd_doctor(json: bool, choice: AdapterChoice) -> anyhow::Result<ExitCode> {
    let mut report = serde_json::Map::new();
    report.insert("format".into(), DOCTOR_FORMAT.into());
    report.insert("version".into(), env!("CARGO_PKG_VERSION").into());
    let mut env = serde_json::Map::new();
    for var in [
        "WGPU_BACKEND",
        "WGPU_ADAPTER_NAME",
        "WGPU_POWER_PREF",
        "VK_ICD_FILENAMES",
        "VK_DRIVER_FILES",
        "LP_NUM_THREADS",
    ] {
        if let Ok(v) = std::env::var(var) {
            env.insert(var.into(), v.into());
        }
    }
    report.insert("environment".into(), env.into());
    let result = doctor_checks(choice, &mut report);
    let problem = result.as_ref().err().map(|e| format!("{e:#}"));
    let verdict_ok = matches!(result, Ok(true));
    report.insert(
        "verdict".into(),
        if verdict_ok { "ok" } else { "fail" }.into(),
    );
    report.insert("problem".into(), problem.clone().into());
    let mut stdout = std::io::stdout().lock();
    if json {
        serde_json::to_writer_pretty(&mut stdout, &report)?;
        writeln!(stdout)?;
    } else {
        write!(stdout, "{}", doctor_text(&report))?;
    }
    match result {
        Err(e) => Err(e),
        Ok(true) => Ok(ExitCode::SUCCESS),
        Ok(false) => Ok(ExitCode::from(1)),
    }
}

/// Fills `report` with the backends, adapters, the chosen one's limits and a timed smoke
/// render; `Ok(false)` when the render shows a problem, `Err` when there is no usable
/// adapter (what was found is in `report` either way).
fn doctor_checks(
    choice: AdapterChoice,
    report: &mut serde_json::Map<String, serde_json::Value>,
) -> anyhow::Result<bool> {
    let backends = isolate::gpu::backends_from_env()?;
    report.insert("backends".into(), format!("{backends:?}").into());
    let mut desc = wgpu::InstanceDescriptor::new_without_display_handle().with_env();
    desc.backends = backends;
    let instance = wgpu::Instance::new(desc);
    let adapters = pollster::block_on(instance.enumerate_adapters(backends));
    let listed: Vec<serde_json::Value> = adapters
        .iter()
        .map(|a| {
            let i = a.get_info();
            serde_json::json!({
                "name": i.name,
                "device_type": format!("{:?}", i.device_type),
                "backend": format!("{:?}", i.backend),
                "driver": i.driver,
                "driver_info": i.driver_info,
            })
        })
        .collect();
    report.insert("adapters".into(), listed.into());
    report.insert("adapter_choice".into(), serde_json::to_value(choice)?);
    let ctx = GpuContext::new(choice)?;
    report.insert("chosen".into(), serde_json::to_value(ctx.summary())?);
    let l = ctx.device.limits();
    report.insert(
        "limits".into(),
        serde_json::json!({
            "max_texture_dimension_2d": l.max_texture_dimension_2d,
            "max_texture_array_layers": l.max_texture_array_layers,
            "max_bind_groups": l.max_bind_groups,
            "max_storage_buffer_binding_size": l.max_storage_buffer_binding_size,
            "max_compute_workgroup_size": [l.max_compute_workgroup_size_x, l.max_compute_workgroup_size_y, l.max_compute_workgroup_size_z],
            "max_compute_invocations_per_workgroup": l.max_compute_invocations_per_workgroup,
        }),
    );
    let scene = paper_01()?;
    let (world, _) = World::settled(&scene, PhysicsConfig::default());
    let snap = world.snapshot();
    let t0 = Instant::now();
    let mut renderer = Renderer::new(&ctx, isolate::scene::DEFAULT_SIZE_PX, Lighting::default())?;
    let setup_ms = t0.elapsed().as_secs_f64() * 1e3;
    let mut times = Vec::new();
    let mut views = None;
    for _ in 0..20 {
        let t = Instant::now();
        views = Some(renderer.render(&ctx, &snap)?);
        times.push(t.elapsed().as_secs_f64() * 1e3);
    }
    let views = views.context("no frame rendered")?;
    let interest_px: Vec<usize> = views.views.iter().map(|v| v.brick_pixels(0)).collect();
    let errors = ctx.take_uncaptured_errors();
    report.insert(
        "smoke_render".into(),
        serde_json::json!({
            "scene": "paper-01",
            "size_px": isolate::scene::DEFAULT_SIZE_PX,
            "setup_ms": setup_ms,
            "first_frame_ms": times[0],
            "median_frame_ms": crate::cli::bench::median(&times),
            "frames": times.len(),
            "interest_pixels_per_camera": interest_px,
        }),
    );
    report.insert("uncaptured_errors".into(), errors.clone().into());
    Ok(interest_px.iter().all(|&n| n > 0) && errors.is_empty())
}

/// The report of `isolate doctor`, for people.
fn doctor_text(r: &serde_json::Map<String, serde_json::Value>) -> String {
    use std::fmt::Write as _;
    let mut t = String::new();
    let str_of = |v: &serde_json::Value| {
        v.as_str()
            .map(str::to_string)
            .unwrap_or_else(|| v.to_string())
    };
    let _ = writeln!(t, "isolate {} doctor", str_of(&r["version"]));
    if let Some(b) = r.get("backends") {
        let _ = writeln!(
            t,
            "backends searched: {} (WGPU_BACKEND to change)",
            str_of(b)
        );
    }
    if let Some(env) = r["environment"].as_object() {
        for (k, v) in env {
            let _ = writeln!(t, "  {k}={}", str_of(v));
        }
    }
    if let Some(list) = r.get("adapters").and_then(|a| a.as_array()) {
        let _ = writeln!(t, "adapters found: {}", list.len());
        for a in list {
            let _ = writeln!(
                t,
                "  - {} ({}, {}, driver {} {})",
                str_of(&a["name"]),
                str_of(&a["device_type"]),
                str_of(&a["backend"]),
                str_of(&a["driver"]),
                str_of(&a["driver_info"])
            );
        }
    }
    if let Some(c) = r.get("chosen") {
        let _ = writeln!(
            t,
            "chosen adapter ({}): {}",
            str_of(&r["adapter_choice"]),
            str_of(&c["name"])
        );
        let _ = writeln!(
            t,
            "  driver: {} {}",
            str_of(&c["driver"]),
            str_of(&c["driver_info"])
        );
        let _ = writeln!(
            t,
            "  backend: {}, device type: {}, vendor 0x{:04x}, device 0x{:04x}",
            str_of(&c["backend"]),
            str_of(&c["device_type"]),
            c["vendor"].as_u64().unwrap_or(0),
            c["device"].as_u64().unwrap_or(0)
        );
    }
    if let Some(l) = r.get("limits").and_then(|l| l.as_object()) {
        let parts: Vec<String> = l.iter().map(|(k, v)| format!("{k} {v}")).collect();
        let _ = writeln!(t, "  limits: {}", parts.join(", "));
    }
    if let Some(s) = r.get("smoke_render") {
        let _ = writeln!(
            t,
            "smoke render: paper-01, four 128x128 views: setup {:.1} ms, first frame {:.2} ms, median of {} {:.2} ms; object of interest pixels per camera {}",
            s["setup_ms"].as_f64().unwrap_or(0.0),
            s["first_frame_ms"].as_f64().unwrap_or(0.0),
            s["frames"],
            s["median_frame_ms"].as_f64().unwrap_or(0.0),
            s["interest_pixels_per_camera"]
        );
    }
    let errors: Vec<String> = r
        .get("uncaptured_errors")
        .and_then(|e| e.as_array())
        .map(|a| a.iter().map(str_of).collect())
        .unwrap_or_default();
    match (r["verdict"].as_str(), r["problem"].as_str()) {
        (Some("ok"), _) => {
            let _ = writeln!(t, "verdict: OK");
        }
        (_, Some(problem)) => {
            let _ = writeln!(t, "verdict: FAIL ({problem})");
        }
        _ => {
            let _ = writeln!(
                t,
                "verdict: FAIL ({} uncaptured GPU errors{})",
                errors.len(),
                if r["smoke_render"]["interest_pixels_per_camera"]
                    .as_array()
                    .is_some_and(|a| a.iter().any(|n| n.as_u64() == Some(0)))
                {
                    ", the object of interest is missing from a view"
                } else {
                    ""
                }
            );
            for e in errors {
                let _ = writeln!(t, "  {e}");
            }
        }
    }
    t
}
