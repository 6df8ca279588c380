//! The `isolate` binary: parse arguments, run, print the whole error chain once.

use std::process::ExitCode;

use clap::Parser;

mod cli;

fn main() -> ExitCode {
    // Before any thread exists: keep the Vulkan loader's XDG_RUNTIME_DIR noise off stderr.
    isolate::gpu::quiet_vulkan_loader();
    // Before any thread exists: lavapipe's per-frame buffers stay in the heap.
    isolate::gpu::keep_freed_memory();
    // Before any output: a closed stdout (`isolate ... | head`) ends the program quietly by
    // SIGPIPE, as it ends `cat` or `grep`, instead of a panic in the middle of a line.
    cli::default_sigpipe();
    let cli = cli::Cli::parse();
    match cli::run(cli) {
        Ok(code) => code,
        Err(err) => {
            // anyhow's alternate form: the error, then each cause, joined by ": ".
            eprintln!("error: {err:#}");
            ExitCode::from(2)
        }
    }
}
