//! The scene-file fuzzer for long runs (the suite runs a few thousand cases of the same
//! mutator in `tests/fuzz.rs`; `cargo fuzz` needs a nightly toolchain, this does not):
//!
//! ```text
//! cargo run --release --example fuzz_scenes -- [CASES] [SEED]
//! ```
//!
//! It mutates the committed scene files and the test fixtures, and stops at the first case
//! that panics, takes more than two seconds, or is refused without the file's name,
//! writing that case to `fuzz-failure.json` and printing its seed and index.

#![allow(clippy::unwrap_used)]

#[path = "../tests/fuzz_mutator.rs"]
mod fuzz_mutator;

use std::path::PathBuf;
use std::time::{Duration, Instant};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn main() -> std::process::ExitCode {
    let mut args = std::env::args().skip(1);
    let cases: u64 = args
        .next()
        .and_then(|a| a.parse().ok())
        .unwrap_or(1_000_000);
    let seed: u64 = args.next().and_then(|a| a.parse().ok()).unwrap_or(1);
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let mut seeds = Vec::new();
    for dir in ["assets/scenes", "tests/data", "tests/data/bad"] {
        for e in std::fs::read_dir(root.join(dir)).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|x| x == "json") {
                seeds.push(std::fs::read(&p).unwrap());
            }
        }
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let origin = PathBuf::from("fuzz-case.json");
    let t0 = Instant::now();
    let mut accepted = 0u64;
    for k in 0..cases {
        let original = &seeds[(k as usize) % seeds.len()];
        let bytes = fuzz_mutator::mutate(original, &mut rng);
        let start = Instant::now();
        let result =
            std::panic::catch_unwind(|| isolate::scene::format::from_json_bytes(&bytes, &origin));
        let failure = match &result {
            Err(_) => Some("panicked".to_string()),
            Ok(_) if start.elapsed() > Duration::from_secs(2) => {
                Some(format!("took {:?}", start.elapsed()))
            }
            Ok(Err(e)) if !e.to_string().contains("fuzz-case.json") => {
                Some(format!("message without the file's name: {e}"))
            }
            Ok(Ok(_)) => {
                accepted += 1;
                None
            }
            Ok(Err(_)) => None,
        };
        if let Some(why) = failure {
            std::fs::write("fuzz-failure.json", &bytes).unwrap();
            eprintln!("case {k} of seed {seed} {why}; written to fuzz-failure.json");
            return std::process::ExitCode::FAILURE;
        }
        if k > 0 && k % 100_000 == 0 {
            eprintln!(
                "{k} cases, {accepted} accepted, {:.0} s",
                t0.elapsed().as_secs_f64()
            );
        }
    }
    println!(
        "{cases} cases of seed {seed}: no panic, none slow, every refusal named the file ({accepted} accepted), {:.1} s",
        t0.elapsed().as_secs_f64()
    );
    std::process::ExitCode::SUCCESS
}
