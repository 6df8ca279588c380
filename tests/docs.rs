//! Every relative link of the README, ARCHITECTURE.md and docs/ resolves: the file exists,
//! and an anchor names a heading of it.

use std::path::{Path, PathBuf};

use crate::util::root;

/// GitHub's anchor of a heading.
fn slug(heading: &str) -> String {
    heading
        .trim_start_matches('#')
        .trim()
        .to_lowercase()
        .chars()
        .filter(|c| c.is_ascii_alphanumeric() || *c == ' ' || *c == '-' || *c == '_')
        .map(|c| if c == ' ' { '-' } else { c })
        .collect()
}

fn anchors(path: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let mut fenced = false;
    let mut out = Vec::new();
    for l in text.lines() {
        if l.starts_with("```") {
            fenced = !fenced;
        } else if !fenced && l.starts_with('#') {
            out.push(slug(l));
        }
    }
    out
}

/// The `](target)` links of a Markdown text.
fn links(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = text;
    while let Some(at) = rest.find("](") {
        let after = &rest[at + 2..];
        let end = after.find(')').unwrap_or(after.len());
        out.push(after[..end].to_string());
        rest = &after[end..];
    }
    out
}

#[test]
fn every_relative_link_in_the_docs_resolves() {
    let mut docs: Vec<PathBuf> = vec![root().join("README.md"), root().join("ARCHITECTURE.md")];
    for e in std::fs::read_dir(root().join("docs")).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "md") {
            docs.push(p);
        }
    }
    let mut bad = Vec::new();
    let mut checked = 0;
    for doc in &docs {
        let text = std::fs::read_to_string(doc).unwrap();
        for link in links(&text) {
            if link.starts_with("http://") || link.starts_with("https://") || link.contains(' ') {
                continue;
            }
            let (file, anchor) = match link.split_once('#') {
                Some((f, a)) => (f, Some(a)),
                None => (link.as_str(), None),
            };
            let target = if file.is_empty() {
                doc.clone()
            } else {
                doc.parent().unwrap().join(file)
            };
            checked += 1;
            if !target.exists() {
                bad.push(format!("{}: {link}: no such file", doc.display()));
            } else if let Some(a) = anchor {
                if !anchors(&target).iter().any(|s| s == a) {
                    bad.push(format!("{}: {link}: no heading #{a}", doc.display()));
                }
            }
        }
    }
    assert!(checked > 20, "{checked} links checked");
    assert!(bad.is_empty(), "broken links:\n{}", bad.join("\n"));
}

/// The `<!-- figures:NAME ... -->` blocks of a Markdown text, by name: what lies between
/// that marker's line and `<!-- /figures:NAME -->`.
fn figure_blocks(text: &str) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut rest = text;
    while let Some(at) = rest.find("<!-- figures:") {
        let after = &rest[at + "<!-- figures:".len()..];
        let name: String = after
            .chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '-')
            .collect();
        let body_at = after.find("-->\n").map_or(after.len(), |i| i + 4);
        let end_marker = format!("<!-- /figures:{name} -->");
        let Some(end) = after.find(&end_marker) else {
            panic!("the figure block {name} has no {end_marker}");
        };
        out.push((name, after[body_at..end].to_string()));
        rest = &after[end + end_marker.len()..];
    }
    out
}

#[test]
fn the_readmes_figures_are_those_of_the_benchmarks_page() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let page = std::fs::read_to_string(root().join("docs/benchmarks.md")).unwrap();
    let source = figure_blocks(&page);
    let copies = figure_blocks(&readme);
    assert!(
        !copies.is_empty(),
        "the README includes no figure block of docs/benchmarks.md"
    );
    for (name, copy) in &copies {
        let Some((_, original)) = source.iter().find(|(n, _)| n == name) else {
            panic!("README.md includes the figure block {name}, which docs/benchmarks.md lacks");
        };
        assert!(
            copy == original,
            "README.md's figure block {name} differs from docs/benchmarks.md's: edit the \
             figures there and run scripts/readme-figures.py"
        );
        // Each block is a table of the lookahead's figures, not an empty pair of markers.
        assert!(
            original.lines().any(|l| l.starts_with("|---")) && original.contains("lookahead"),
            "{name} holds no table of the lookahead's figures: {original}"
        );
    }
}
