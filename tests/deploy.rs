//! The deployment files: Kubernetes manifests valid against the API schemas and ordered
//! (the merge waits for every shard), the Containerfile they name, the CI example, and the
//! SLURM scripts' syntax. The SLURM array itself runs in `slurm.rs`.

use crate::dataset::python_with;
use crate::util::{root, text};

#[test]
fn kubernetes_manifests_validate_offline_and_the_merge_waits_for_every_shard() {
    let Some(python) = python_with("kubernetes_validate, yaml", "ISOLATE_KUBERNETES_VALIDATE")
    else {
        return;
    };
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
