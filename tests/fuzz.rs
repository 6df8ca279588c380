//! A seeded mutator over the scene files: byte flips, truncations, deep nesting, huge and
//! odd numbers, wrong types at every key, duplicated keys, long strings. Every case must
//! parse or be refused without a panic, within a bounded time, with a message that names
//! the file; an accepted scene must pass the format's rules again when written out.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use isolate::scene::Scene;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::fuzz_mutator::mutate;
use crate::util::{data, root};

/// Cases per seed file; the suite's budget is a few thousand cases.
const CASES_PER_FILE: usize = 150;
/// The most one case may take.
const CASE_LIMIT: Duration = Duration::from_secs(2);

fn seed_files() -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(root().join("assets/scenes"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.push(data("pile.json"));
    files.push(data("bom.json"));
    for e in std::fs::read_dir(data("bad")).unwrap() {
        files.push(e.unwrap().path());
    }
    files.sort();
    files
}

#[test]
fn thousands_of_mutated_scene_files_are_parsed_or_refused_naming_the_file() {
    let mut rng = ChaCha8Rng::seed_from_u64(2026);
    let t0 = Instant::now();
    let (mut cases, mut accepted) = (0usize, 0usize);
    for file in seed_files() {
        let original = std::fs::read(&file).unwrap();
        for k in 0..CASES_PER_FILE {
            let bytes = mutate(&original, &mut rng);
            let origin = PathBuf::from(format!("fuzz/{}-{k}.json", stem(&file)));
            let start = Instant::now();
            let result = std::panic::catch_unwind(|| {
                isolate::scene::format::from_json_bytes(&bytes, &origin)
            });
            let took = start.elapsed();
            let case = String::from_utf8_lossy(&bytes[..bytes.len().min(300)]).into_owned();
            let result = result.unwrap_or_else(|_| panic!("panicked on {origin:?}: {case}"));
            assert!(took < CASE_LIMIT, "{origin:?} took {took:?}: {case}");
            match result {
                Ok(scene) => {
                    accepted += 1;
                    // What was accepted is a scene the format accepts again.
                    let again = Scene::from_json_str(&scene.to_json_string(), &origin);
                    assert!(again.is_ok(), "{origin:?}: {:?}", again.err());
                }
                Err(e) => {
                    let text = e.to_string();
                    assert!(
                        text.contains(origin.to_str().unwrap()),
                        "{origin:?}: the message does not name the file: {text}"
                    );
                    assert!(
                        text.len() < 20_000,
                        "{origin:?}: {} bytes of message",
                        text.len()
                    );
                }
            }
            cases += 1;
        }
    }
    assert!(cases >= 3000, "{cases} cases");
    // Some mutations (a number changed within the limits) leave a valid scene.
    assert!(
        accepted > 0 && accepted < cases,
        "{accepted} of {cases} accepted"
    );
    eprintln!(
        "fuzz: {cases} cases, {accepted} accepted, {:.1} s",
        t0.elapsed().as_secs_f64()
    );
}

fn stem(p: &Path) -> String {
    p.file_stem().unwrap().to_string_lossy().into_owned()
}
