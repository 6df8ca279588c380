//! The gates of the tests that need an optional client: the GPU (`crate::gpu`), a SLURM
//! cluster (`crate::slurm`), network namespaces (`crate::slurm_hosts`), Chromium and the
//! Python packages the checker scripts import.
//!
//! Whether such a test runs is decided when it is built (`build.rs`): `ISOLATE_<CLIENT>=skip`
//! (or, for every client but the GPU, leaving it unset) sets `cfg(isolate_skip_<client>)`,
//! and the test carries `#[cfg_attr(isolate_skip_<client>, ignore = "...")]`, so the summary
//! counts it as ignored (vello's route). A test that runs requires its client: the helpers
//! here return it or fail the test naming what is missing. No test returns early to pass.

/// The Python that imports `module` (`ISOLATE_PYTHON`, else `python3`); the test fails
/// when it cannot, naming `gate`, the variable that would skip it.
pub(crate) fn python_with(module: &str, gate: &str) -> String {
    let python = std::env::var("ISOLATE_PYTHON").unwrap_or_else(|_| "python3".into());
    let out = std::process::Command::new(&python)
        .args(["-c", &format!("import {module}")])
        .output();
    match out {
        Ok(o) if o.status.success() => python,
        other => panic!(
            "{python} cannot import {module} ({}): install it, or build the tests with {gate}=skip",
            match other {
                Ok(o) => String::from_utf8_lossy(&o.stderr).trim().to_string(),
                Err(e) => e.to_string(),
            }
        ),
    }
}

/// The Chromium to test with (`ISOLATE_CHROMIUM_BIN`, else `chromium`); the test fails when
/// it does not run.
pub(crate) fn chromium() -> String {
    let name = std::env::var("ISOLATE_CHROMIUM_BIN").unwrap_or_else(|_| "chromium".into());
    let found = std::process::Command::new(&name)
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    assert!(
        found,
        "{name} does not run: install Chromium (scripts/test.sh does), or build the tests with ISOLATE_CHROMIUM=skip"
    );
    name
}
