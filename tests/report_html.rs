//! `report.html`: every file it references is in the run's folder, it names no address
//! outside it, and in headless Chromium (Debian's `chromium`, driven over the DevTools
//! protocol by `tests/html_check.py`) it loads with no console error and no outside
//! request, every image loads and the episode table sorts. Screenshots of its first screen
//! and of an episode are kept in `target/test-artefacts/`.

use std::path::Path;

use crate::util::{isolate, root, text};

/// Every `src="..."` and `href="..."` of the page, in order.
fn references(html: &str) -> Vec<String> {
    let mut out = Vec::new();
    for attr in ["src=\"", "href=\""] {
        let mut rest = html;
        while let Some(i) = rest.find(attr) {
            rest = &rest[i + attr.len()..];
            let end = rest.find('"').unwrap();
            out.push(rest[..end].to_string());
            rest = &rest[end..];
        }
    }
    out
}

fn percent_decoded(s: &str) -> String {
    let bytes = s.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' && i + 2 < bytes.len() {
            out.push(u8::from_str_radix(&s[i + 1..i + 3], 16).unwrap());
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    String::from_utf8(out).unwrap()
}

#[test]
#[cfg_attr(
    any(isolate_skip_gpu, isolate_skip_chromium),
    ignore = "needs the GPU and Chromium"
)]
fn the_html_report_is_whole_and_works_in_a_real_browser() {
    let dir = tempfile::tempdir().unwrap();
    let s1 = root().join("assets/scenes/paper-01.json");
    let s3 = root().join("assets/scenes/paper-03.json");
    let out = isolate(
        dir.path(),
        &[
            "run",
            "--scene",
            s1.to_str().unwrap(),
            "--scene",
            s3.to_str().unwrap(),
            "--planner",
            "paper",
            "--out",
            "rep",
        ],
    );
    assert!(out.status.success(), "{:?}", text(&out));
    let rep = dir.path().join("rep");
    let html = std::fs::read_to_string(rep.join("report.html")).unwrap();
    assert!(html.starts_with("<!DOCTYPE html>"));
    let refs = references(&html);
    let results: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(rep.join("results.json")).unwrap()).unwrap();
    let episodes = results["episodes"].as_array().unwrap();
    assert_eq!(episodes.len(), 2);
    // Each episode has its section, a picture per push and its final views.
    for e in episodes {
        let stem = format!(
            "{}-{}",
            e["scene"].as_str().unwrap(),
            e["planner"].as_str().unwrap()
        );
        let pushes = e["pushes"].as_array().unwrap().len();
        assert!(pushes > 0, "{stem}");
        let pictures = refs
            .iter()
            .filter(|r| r.starts_with(&format!("episodes/{stem}-push-")))
            .count();
        assert_eq!(pictures, pushes, "{stem}");
        assert!(
            refs.contains(&format!("episodes/{stem}-final.png")),
            "{stem}"
        );
        let id = format!(
            "ep-{}_-{}",
            e["scene"].as_str().unwrap(),
            e["planner"].as_str().unwrap()
        );
        assert!(html.contains(&format!("id=\"{id}\"")), "{stem}");
        for p in e["pushes"].as_array().unwrap() {
            let reason = p["reason"].as_str().unwrap();
            assert!(html.contains(&reason.replace('\'', "&#39;")), "{reason}");
        }
    }
    // Every reference is a file in the folder, or an anchor of the page.
    for r in &refs {
        if let Some(id) = r.strip_prefix('#') {
            assert!(html.contains(&format!("id=\"{id}\"")), "{r}");
            continue;
        }
        assert!(!r.contains("://") && !r.starts_with('/'), "{r}");
        let path = rep.join(percent_decoded(r));
        assert!(path.is_file(), "{r} is referenced but not written");
    }
    assert!(!html.contains("http://") && !html.contains("https://"));
    let chromium = crate::gate::chromium();
    let python = crate::gate::python_with("websocket", "ISOLATE_CHROMIUM");
    let artefacts = root().join("target/test-artefacts");
    std::fs::create_dir_all(&artefacts).unwrap();
    let first = artefacts.join("report-first-screen.png");
    let episode = artefacts.join("report-episode.png");
    // `timeout`: a browser that hangs fails the test instead of stalling the suite.
    let out = std::process::Command::new("timeout")
        .args(["600", &python])
        .arg(root().join("tests/html_check.py"))
        .args([
            Path::new(&chromium),
            &rep.join("report.html"),
            &first,
            &episode,
        ])
        .output()
        .unwrap();
    let (v, stdout) = crate::util::checker_json(&out);
    assert_eq!(v["rows"], 2, "{stdout}");
    let images = refs.iter().filter(|r| r.ends_with(".png")).count();
    assert_eq!(v["images"].as_u64().unwrap() as usize, images, "{stdout}");
    let shot = image::open(&first).unwrap();
    assert!(shot.width() >= 1000 && shot.height() >= 600);
}
