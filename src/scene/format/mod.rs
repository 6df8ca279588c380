//! The scene file format `isolate-scene/1`: reading (every broken rule reported with its
//! key path, all at once), checking, and writing.
//!
//! Loading parses the text into a [`serde_json::Value`] first (so syntax errors carry line
//! and column), then walks it by hand so that every broken rule is reported with the key
//! path that broke it (`bricks[3].x`). The format is documented in `docs/scene-format.md`.

mod read;
mod unique_keys;
mod write;

use std::path::Path;

use serde_json::Value;

use super::{Scene, SceneError, SceneProblem};

pub use super::rules::limits;
pub(crate) use super::rules::{check_scene, shorten};
pub(crate) use write::to_json_string;

use read::parse_scene;
use unique_keys::{Unique, DUPLICATE_KEY};

/// Parses and validates scene JSON. `origin` names the source in error messages. A leading
/// byte-order mark is skipped; a key given twice in one object is an error.
pub(crate) fn from_json_str(text: &str, origin: &Path) -> Result<Scene, SceneError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let invalid = |problems| SceneError::Invalid {
        path: origin.to_path_buf(),
        problems,
    };
    let value: Value = serde_json::from_str::<Unique>(text)
        .map(|u| u.0)
        .map_err(|e| {
            let (line, column) = (e.line(), e.column());
            let message = syntax_message(&e);
            let problem = if message.contains("number out of range") {
                SceneProblem::OutOfRange { line, column }
            } else if let Some(key) = message.strip_prefix(DUPLICATE_KEY) {
                SceneProblem::DuplicateKey {
                    key: key.to_string(),
                    line,
                    column,
                }
            } else {
                SceneProblem::Syntax {
                    line,
                    column,
                    message: shorten(&message),
                }
            };
            invalid(vec![problem])
        })?;
    let mut problems = Vec::new();
    let parsed = parse_scene(&value, &mut problems);
    match parsed {
        Some(p) if problems.is_empty() && !p.bricks_incomplete => {
            let more = p.check();
            if more.is_empty() {
                Ok(p.scene)
            } else {
                Err(invalid(more))
            }
        }
        Some(p) => {
            // Report the semantic problems too, so one pass shows everything.
            problems.extend(p.check());
            Err(invalid(problems))
        }
        None => Err(invalid(problems)),
    }
}

/// Parses and validates scene JSON given as bytes: text that is not UTF-8 is an error at
/// the byte (and line and column) where it stops being so.
pub fn from_json_bytes(bytes: &[u8], origin: &Path) -> Result<Scene, SceneError> {
    let bytes = bytes.strip_prefix(b"\xef\xbb\xbf").unwrap_or(bytes);
    match std::str::from_utf8(bytes) {
        Ok(text) => from_json_str(text, origin),
        Err(e) => {
            let valid = &bytes[..e.valid_up_to()];
            let line = 1 + valid.iter().filter(|&&b| b == b'\n').count();
            let line_start = valid.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
            let column = 1 + String::from_utf8_lossy(&valid[line_start..])
                .chars()
                .count();
            Err(SceneError::Invalid {
                path: origin.to_path_buf(),
                problems: vec![SceneProblem::InvalidUtf8 {
                    byte: e.valid_up_to(),
                    line,
                    column,
                }],
            })
        }
    }
}

fn syntax_message(e: &serde_json::Error) -> String {
    // serde_json appends " at line L column C"; we print those ourselves.
    let s = e.to_string();
    match s.rfind(" at line ") {
        Some(i) => s[..i].to_string(),
        None => s,
    }
}

fn type_name(v: &Value) -> String {
    match v {
        Value::Null => "null".into(),
        Value::Bool(b) => format!("boolean {b}"),
        Value::Number(n) => format!("number {n}"),
        Value::String(s) => format!("string {:?}", shorten(s)),
        Value::Array(_) => "an array".into(),
        Value::Object(_) => "an object".into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::Placement;
    use crate::scene::{Brick, BrickSpec, Rect, Role};

    fn problems_of(text: &str) -> Vec<SceneProblem> {
        match from_json_str(text, Path::new("t.json")) {
            Err(SceneError::Invalid { problems, .. }) => problems,
            other => panic!("expected invalid, got {other:?}"),
        }
    }

    #[test]
    fn minimal_scene_gets_defaults() {
        let s = from_json_str(
            r#"{"format":"isolate-scene/1","name":"a","bricks":[{"role":"interest","x":0,"y":0}]}"#,
            Path::new("t.json"),
        )
        .unwrap();
        assert_eq!(s.robot, Placement::PAPER);
        assert_eq!(s.table, Rect::table_in_front_of(&Placement::PAPER));
        assert_eq!(s.brick, BrickSpec::default());
        assert_eq!(s.bricks[0].level, 0);
    }

    #[test]
    fn round_trip_is_exact() {
        let mut s = Scene::new("rt", vec![Brick::new(Role::Interest, 0.0123456789, 0.05)]);
        s.table = Rect {
            x_m: [-0.2, 0.1],
            y_m: [-0.1, 0.15],
        };
        s.bricks.push(Brick {
            role: Role::Noise,
            x_m: 0.05,
            y_m: 0.01,
            yaw_deg: 33.3,
            level: 2,
            colour: Some([0.1, 0.2, 0.3]),
            size_m: None,
        });
        let text = s.to_json_string();
        let back = from_json_str(&text, Path::new("t.json")).unwrap();
        assert_eq!(s, back);
        assert_eq!(text, back.to_json_string());
    }

    #[test]
    fn every_problem_is_reported_at_once() {
        let p = problems_of(
            r#"{"format":"isolate-scene/1","name":"a","bricks":[{"role":"noise","x":1,"y":0.2,"colr":1}]}"#,
        );
        // unknown key, and (after the parse fails on it? no: unknown keys do not stop parsing)
        assert!(p
            .iter()
            .any(|p| matches!(p, SceneProblem::UnknownKey { key } if key == "bricks[0].colr")));
        assert!(p
            .iter()
            .any(|p| matches!(p, SceneProblem::InterestCount { count: 0, .. })));
        assert!(p
            .iter()
            .any(|p| matches!(p, SceneProblem::OutsideTable { key, .. } if key == "bricks[0]")));
    }

    #[test]
    fn syntax_error_has_line_and_column() {
        let p = problems_of("{\n  \"format\": \"isolate-scene/1\",\n  \"name\": oops\n}");
        assert!(
            matches!(p[0], SceneProblem::Syntax { line: 3, .. }),
            "{p:?}"
        );
    }
}
