//! The deployment files: Kubernetes manifests valid against the API schemas and ordered
//! (the merge waits for every shard), the Containerfile they name, the CI example, and the
//! SLURM scripts' syntax, and `scripts/gpu-bench.sh`. The SLURM array itself runs in `slurm.rs`.

use crate::util::{root, text};

#[test]
#[cfg_attr(isolate_skip_kubernetes_validate, ignore = "needs kubernetes-validate")]
fn kubernetes_manifests_validate_offline_and_the_merge_waits_for_every_shard() {
    let python =
        crate::gate::python_with("kubernetes_validate, yaml", "ISOLATE_KUBERNETES_VALIDATE");
    let out = std::process::Command::new(python)
        .arg(root().join("tests/deploy_check.py"))
        .arg(root())
        .output()
        .unwrap();
    let (stdout, stderr) = text(&out);
    assert!(out.status.success(), "{stdout}{stderr}");
    assert!(
        stdout.lines().filter(|l| l.starts_with("ok ")).count() >= 40,
        "{stdout}"
    );
}

#[test]
fn the_slurm_scripts_parse_and_take_their_settings_from_the_environment() {
    for script in [
        "examples/deploy/slurm-array.sh",
        "examples/deploy/slurm-submit.sh",
        "scripts/slurm-cluster.sh",
    ] {
        let o = std::process::Command::new("bash")
            .arg("-n")
            .arg(root().join(script))
            .output()
            .unwrap();
        assert!(o.status.success(), "{script}: {:?}", text(&o));
    }
    let submit = std::fs::read_to_string(root().join("examples/deploy/slurm-submit.sh")).unwrap();
    assert!(
        submit.contains("--export=ALL,MERGE=1"),
        "the merge keeps the user's settings"
    );
    assert!(
        submit.contains("--dependency=\"afterok:$array\""),
        "the merge waits for the array"
    );
    // The array task refuses to run outside an array, naming how to submit it.
    let o = std::process::Command::new("bash")
        .arg(root().join("examples/deploy/slurm-array.sh"))
        .env_remove("SLURM_ARRAY_TASK_ID")
        .env("ISOLATE", "true")
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(text(&o).1.contains("slurm-submit.sh"), "{:?}", text(&o));
}

/// `scripts/gpu-bench.sh` gathers every benchmark into one JSON (here on the software
/// adapter, the smallest runs, the Python benchmark left out); an adapter that is not there
/// fails it with the doctor's message and writes nothing.
#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn the_gpu_bench_script_gathers_every_benchmark_into_one_json() {
    let dir = tempfile::tempdir().unwrap();
    let run = |adapter: &str, out: &str| {
        std::process::Command::new(root().join("scripts/gpu-bench.sh"))
            .arg(dir.path().join(out))
            .env("ADAPTER", adapter)
            .env("QUICK", "1")
            .env("PYTHON", "none")
            .env("ISOLATE_BIN", env!("CARGO_BIN_EXE_isolate"))
            .output()
            .unwrap()
    };
    let out = run("software", "sw.json");
    assert!(out.status.success(), "{:?}", text(&out));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("sw.json")).unwrap())
            .unwrap();
    assert_eq!(v["format"], "isolate-gpu-bench/1");
    assert_eq!(v["doctor"]["verdict"], "ok", "{v}");
    for (bench, key) in [
        ("render", "view_sets_per_s"),
        ("perceive", "perceptions_per_s"),
        ("episode", "episode_wall_s"),
    ] {
        assert_eq!(v[bench]["bench"], bench, "{v}");
        assert!(v[bench][key].as_f64().unwrap() > 0.0, "{bench}: {v}");
    }
    assert!(
        v["dataset"]["planners"][0]["images_per_s"]
            .as_f64()
            .unwrap()
            > 0.0
    );
    assert!(v.get("python").is_none());
    // No GPU here (or one: then it runs); either way no half-written file.
    let out = run("gpu", "gpu.json");
    let written = dir.path().join("gpu.json").exists();
    assert_eq!(out.status.success(), written, "{:?}", text(&out));
    if !written {
        assert_eq!(out.status.code(), Some(2));
        assert!(text(&out).1.contains("doctor failed"), "{:?}", text(&out));
    }
    let bad = run("quantum", "q.json");
    assert_eq!(bad.status.code(), Some(2));
    assert!(text(&bad).1.contains("ADAPTER=quantum"));
    let leftovers: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter(|n| n != "sw.json" && n != "gpu.json")
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}
