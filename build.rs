//! The test gates (`tests/gate.rs`): a test that needs an optional client (the GPU, a SLURM
//! cluster, network namespaces, Chromium, a Python package) is `#[ignore]`d, and counted as
//! ignored in the test summary, where the build's environment says to skip that client:
//! `cfg(isolate_skip_<client>)`, set here from `ISOLATE_<CLIENT>`. `require` runs the test,
//! which then fails when the client is missing; `skip` ignores it. Unset, the GPU tests run
//! (the software adapter is one `apt-get install` away) and the others are ignored;
//! `scripts/test.sh` sets every gate it can satisfy to `require`. The library's code never
//! reads these cfgs.

/// Each gate: its variable, its cfg, and whether it is skipped when the variable is unset.
const GATES: [(&str, &str, bool); 10] = [
    ("ISOLATE_GPU_TESTS", "isolate_skip_gpu", false),
    ("ISOLATE_SLURM_TESTS", "isolate_skip_slurm", true),
    ("ISOLATE_NETNS_TESTS", "isolate_skip_netns", true),
    ("ISOLATE_CHROMIUM", "isolate_skip_chromium", true),
    ("ISOLATE_PYCOCOTOOLS", "isolate_skip_pycocotools", true),
    ("ISOLATE_WEBDATASET", "isolate_skip_webdataset", true),
    (
        "ISOLATE_KUBERNETES_VALIDATE",
        "isolate_skip_kubernetes_validate",
        true,
    ),
    ("ISOLATE_PYBULLET", "isolate_skip_pybullet", true),
    ("ISOLATE_RERUN", "isolate_skip_rerun", true),
    ("ISOLATE_ULTRALYTICS", "isolate_skip_ultralytics", true),
];

fn main() {
    println!("cargo::rerun-if-changed=build.rs");
    for (var, cfg, skipped_when_unset) in GATES {
        println!("cargo::rerun-if-env-changed={var}");
        println!("cargo::rustc-check-cfg=cfg({cfg})");
        let skip = match std::env::var(var).as_deref() {
            Ok("require") => false,
            Ok("skip") => true,
            Ok(other) => {
                // A typo must not quietly skip tests: the tests run (and require the client).
                println!(
                    "cargo::warning={var}={other:?} is neither require nor skip: read as require"
                );
                false
            }
            Err(_) => skipped_when_unset,
        };
        if skip {
            println!("cargo::rustc-cfg={cfg}");
        }
    }
}
