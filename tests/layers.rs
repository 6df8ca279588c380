//! The crate's layers, read from ARCHITECTURE.md: no module uses one of a higher layer or
//! another module of its own layer (outside test modules), no two files of a module folder
//! import each other through any chain, no file passes 700 lines, and the public modules are
//! the ones it lists.

use std::collections::{BTreeMap, BTreeSet};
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

/// The sibling modules a file names through `super::` (its code before its test module):
/// `super::NAME` and the names in `super::{...}`, kept where they are one of `siblings`.
fn sibling_uses(text: &str, siblings: &BTreeSet<String>) -> BTreeSet<String> {
    let mut code = String::new();
    for line in text.lines() {
        let t = line.trim_start();
        if t.starts_with("#[cfg(test)]") {
            break;
        }
        if !t.starts_with("//") {
            code.push_str(line);
            code.push('\n');
        }
    }
    let mut out = BTreeSet::new();
    let mut rest = code.as_str();
    while let Some(at) = rest.find("super::") {
        let after = &rest[at + "super::".len()..];
        let names: Vec<String> = if let Some(group) = after.strip_prefix('{') {
            let end = group.find('}').unwrap_or(group.len());
            group[..end]
                .split(',')
                .map(|n| {
                    n.trim()
                        .chars()
                        .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                        .collect()
                })
                .collect()
        } else {
            vec![after
                .chars()
                .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                .collect()]
        };
        out.extend(names.into_iter().filter(|n| siblings.contains(n)));
        rest = after;
    }
    out
}

/// No two files of one module folder name each other, through any chain (`report/files.rs`
/// and `report/html.rs` once did): each sibling file is a room with a door one way.
#[test]
fn no_sibling_modules_import_each_other_in_a_circle() {
    let mut files = Vec::new();
    rust_files(&root().join("src"), &mut files);
    let mut folders: BTreeMap<std::path::PathBuf, Vec<std::path::PathBuf>> = BTreeMap::new();
    for f in files {
        let stem = f.file_stem().unwrap().to_string_lossy();
        if stem != "mod" && stem != "lib" && stem != "main" {
            folders
                .entry(f.parent().unwrap().to_path_buf())
                .or_default()
                .push(f);
        }
    }
    let mut circles = Vec::new();
    for (folder, files) in &folders {
        let stem = |f: &std::path::PathBuf| f.file_stem().unwrap().to_string_lossy().to_string();
        let siblings: BTreeSet<String> = files.iter().map(stem).collect();
        let edges: BTreeMap<String, BTreeSet<String>> = files
            .iter()
            .map(|f| {
                let mut used = sibling_uses(&std::fs::read_to_string(f).unwrap(), &siblings);
                used.remove(&stem(f));
                (stem(f), used)
            })
            .collect();
        // From each file, every file its chain reaches; a circle is a file that reaches itself.
        for start in edges.keys() {
            let mut seen = BTreeSet::new();
            let mut todo: Vec<&String> = edges[start].iter().collect();
            while let Some(n) = todo.pop() {
                if seen.insert(n.clone()) {
                    todo.extend(edges.get(n).into_iter().flatten());
                }
            }
            if seen.contains(start) {
                let rel = folder.strip_prefix(root()).unwrap_or(folder);
                circles.push(format!("{}/{start}.rs", rel.display()));
            }
        }
    }
    assert!(
        circles.is_empty(),
        "files in an import circle with a sibling:\n{}",
        circles.join("\n")
    );
}

/// The public module paths declared from `file` down (`pub mod name;`, followed into
/// `name.rs` or `name/mod.rs`), each as `a::b` under `prefix`.
fn public_modules(file: &Path, prefix: &str, out: &mut BTreeSet<String>) {
    let text = std::fs::read_to_string(file).unwrap();
    let dir = if file.ends_with("mod.rs") || file.ends_with("lib.rs") {
        file.parent().unwrap().to_path_buf()
    } else {
        file.with_extension("")
    };
    for line in text.lines() {
        let Some(name) = line
            .strip_prefix("pub mod ")
            .and_then(|rest| rest.strip_suffix(';'))
        else {
            continue;
        };
        let path = if prefix.is_empty() {
            name.to_string()
        } else {
            format!("{prefix}::{name}")
        };
        out.insert(path.clone());
        let child = [
            dir.join(format!("{name}.rs")),
            dir.join(name).join("mod.rs"),
        ]
        .into_iter()
        .find(|f| f.exists())
        .unwrap_or_else(|| panic!("{}: no file for `pub mod {name}`", file.display()));
        public_modules(&child, &path, out);
    }
}

/// The public modules are the ones ARCHITECTURE.md lists under "Public modules": a module
/// made public, or private, is said there.
#[test]
fn the_public_modules_are_the_ones_architecture_md_lists() {
    let text = std::fs::read_to_string(root().join("ARCHITECTURE.md")).unwrap();
    let section = text
        .split("### Public modules")
        .nth(1)
        .expect("ARCHITECTURE.md has a Public modules section");
    let listed: BTreeSet<String> = section
        .split("```text")
        .nth(1)
        .and_then(|rest| rest.split("```").next())
        .expect("its list, in a text block")
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .map(String::from)
        .collect();
    let mut declared = BTreeSet::new();
    public_modules(&root().join("src/lib.rs"), "", &mut declared);
    assert!(declared.len() > 20, "{declared:?}");
    let unlisted: Vec<&String> = declared.difference(&listed).collect();
    let gone: Vec<&String> = listed.difference(&declared).collect();
    assert!(
        unlisted.is_empty() && gone.is_empty(),
        "public but not in ARCHITECTURE.md: {unlisted:?}; listed but not public: {gone:?}"
    );
}
