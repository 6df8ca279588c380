//! The crate's layers, read from ARCHITECTURE.md: no module uses one of a higher layer or
//! another module of its own layer (outside test modules).

use std::collections::BTreeMap;
use std::path::Path;

use crate::util::root;

/// Module -> layer, from the `layer N: a b c` lines of ARCHITECTURE.md.
fn layers() -> BTreeMap<String, u32> {
    let text = std::fs::read_to_string(root().join("ARCHITECTURE.md")).unwrap();
    let mut out = BTreeMap::new();
    for line in text.lines() {
        let Some(rest) = line.strip_prefix("layer ") else {
            continue;
        };
        let (n, modules) = rest.split_once(':').unwrap();
        for m in modules.split_whitespace() {
            out.insert(m.to_string(), n.trim().parse().unwrap());
        }
    }
    assert!(out.len() > 10, "ARCHITECTURE.md lists the layers: {out:?}");
    out
}

fn rust_files(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The `crate::NAME` paths of a file's code, before its test module, by line.
fn uses(text: &str) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let code = line.trim_start();
        if code.starts_with("#[cfg(test)]") {
            break;
        }
        if code.starts_with("//") {
            continue;
        }
        let mut rest = code;
        while let Some(at) = rest.find("crate::") {
            let after = &rest[at + "crate::".len()..];
            let name: String = after
                .chars()
                .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                .collect();
            out.push((i + 1, name));
            rest = after;
        }
    }
    out
}

#[test]
fn no_module_uses_a_higher_layer_or_a_neighbour() {
    let layer = layers();
    let src = root().join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    let mut bad = Vec::new();
    for f in &files {
        let rel = f.strip_prefix(&src).unwrap();
        let first = rel
            .components()
            .next()
            .unwrap()
            .as_os_str()
            .to_string_lossy();
        let module = first.trim_end_matches(".rs").to_string();
        if module == "lib" || module == "main" {
            continue;
        }
        let own = *layer
            .get(&module)
            .unwrap_or_else(|| panic!("src/{} is in no layer of ARCHITECTURE.md", rel.display()));
        let text = std::fs::read_to_string(f).unwrap();
        for (line, used) in uses(&text) {
            if used == module {
                continue;
            }
            // Items of the crate root (lib.rs) sit with the scenes they embed.
            let theirs = layer.get(&used).copied().unwrap_or(layer["scene"]);
            if theirs >= own {
                bad.push(format!(
                    "src/{}:{line}: {module} (layer {own}) uses {used} (layer {theirs})",
                    rel.display()
                ));
            }
        }
    }
    assert!(
        bad.is_empty(),
        "imports against the layers:\n{}",
        bad.join("\n")
    );
}

/// A file past 700 lines usually holds more than one job: every Rust source of the crate,
/// the Python crate and the tests stays under it.
#[test]
fn no_source_file_passes_700_lines() {
    let mut files = Vec::new();
    for dir in ["src", "tests", "python/src", "examples"] {
        rust_files(&root().join(dir), &mut files);
    }
    assert!(files.len() > 50, "{} files", files.len());
    let long: Vec<String> = files
        .iter()
        .filter_map(|f| {
            let n = std::fs::read_to_string(f).unwrap().lines().count();
            (n > 700).then(|| format!("{} ({n} lines)", f.display()))
        })
        .collect();
    assert!(long.is_empty(), "split along their seams: {long:?}");
}
