//! The scene-file mutator shared by the fuzz test (`tests/fuzz.rs`) and the long-running
//! fuzzer (`examples/fuzz_scenes.rs`): seeded, so a failing case is found again by its seed.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde_json::Value;

/// Every key path of a JSON value, as (parent pointer, key or index).
fn paths(v: &Value, at: String, out: &mut Vec<String>) {
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                let p = format!("{at}/{k}");
                out.push(p.clone());
                paths(x, p, out);
            }
        }
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                let p = format!("{at}/{i}");
                out.push(p.clone());
                paths(x, p, out);
            }
        }
        _ => {}
    }
}

/// Replacement values of every JSON type and the numbers that break arithmetic.
fn odd_value(rng: &mut ChaCha8Rng) -> Value {
    let numbers = [
        "1e308",
        "-1e308",
        "5e-324",
        "1e30",
        "3e38",
        "-0.0",
        "0",
        "1e-6",
        "100",
        "-100",
        "18446744073709551616",
        "1.0000000000000002",
        "360.0000001",
    ];
    match rng.gen_range(0..8) {
        0 => serde_json::from_str(numbers[rng.gen_range(0..numbers.len())]).unwrap(),
        1 => Value::Null,
        2 => Value::Bool(rng.gen()),
        3 => Value::String("x".repeat(rng.gen_range(0..5000))),
        4 => Value::Array(vec![Value::Null; rng.gen_range(0..4)]),
        5 => serde_json::json!({"x": 1}),
        6 => Value::String("interest".into()),
        _ => serde_json::json!([0.032, 0.032]),
    }
}

pub fn mutate(original: &[u8], rng: &mut ChaCha8Rng) -> Vec<u8> {
    let value: Option<Value> = serde_json::from_slice(original).ok();
    match rng.gen_range(0..7) {
        // Byte flips.
        0 => {
            let mut b = original.to_vec();
            for _ in 0..rng.gen_range(1..6) {
                let i = rng.gen_range(0..b.len());
                b[i] ^= 1 << rng.gen_range(0..8);
            }
            b
        }
        // Truncation.
        1 => original[..rng.gen_range(0..original.len())].to_vec(),
        // Deep nesting, inside a key or alone.
        2 => {
            let depth = rng.gen_range(100..3000);
            let mut s = "[".repeat(depth);
            s.push_str(&"]".repeat(if rng.gen() { depth } else { depth / 2 }));
            if rng.gen() {
                let text = String::from_utf8_lossy(original);
                text.replacen("\"bricks\"", &format!("\"deep\": {s}, \"bricks\""), 1)
                    .into_bytes()
            } else {
                s.into_bytes()
            }
        }
        // A value of another type (or an odd number) at a random key.
        3 | 4 => {
            let Some(mut v) = value else {
                return original.to_vec();
            };
            let mut all = Vec::new();
            paths(&v, String::new(), &mut all);
            if all.is_empty() {
                return original.to_vec();
            }
            for _ in 0..rng.gen_range(1..4) {
                let p = &all[rng.gen_range(0..all.len())];
                if let Some(slot) = v.pointer_mut(p) {
                    *slot = odd_value(rng);
                }
            }
            serde_json::to_vec(&v).unwrap()
        }
        // A key given twice.
        5 => {
            let text = String::from_utf8_lossy(original);
            text.replacen("\"name\"", "\"name\": \"again\", \"name\"", 1)
                .into_bytes()
        }
        // Random bytes, not UTF-8 either.
        _ => (0..rng.gen_range(0..400)).map(|_| rng.gen()).collect(),
    }
}
