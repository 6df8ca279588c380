//! The scene file format `isolate-scene/1`: reading (every broken rule reported with its
//! key path, all at once), checking, and writing.
//!
//! Loading parses the text into a [`serde_json::Value`] first (so syntax errors carry line
//! and column), then walks it by hand so that every broken rule is reported with the key
//! path that broke it (`bricks[3].x`). The format is documented in `docs/scene-format.md`.

use std::path::Path;

use serde_json::{Map, Value};

use super::{
    placement_at_table, Brick, BrickSpec, Rect, Role, Scene, SceneError, SceneProblem,
    DEFAULT_BRICK_MASS_KG, DEFAULT_BRICK_SIZE_M, FORMAT,
};
use crate::robot::Placement;

/// Parses and validates scene JSON. `origin` names the source in error messages.
pub fn from_json_str(text: &str, origin: &Path) -> Result<Scene, SceneError> {
    let invalid = |problems| SceneError::Invalid {
        path: origin.to_path_buf(),
        problems,
    };
    let value: Value = serde_json::from_str(text).map_err(|e| {
        let problem = if e.to_string().contains("number out of range") {
            SceneProblem::OutOfRange {
                line: e.line(),
                column: e.column(),
            }
        } else {
            SceneProblem::Syntax {
                line: e.line(),
                column: e.column(),
                message: syntax_message(&e),
            }
        };
        invalid(vec![problem])
    })?;
    let mut problems = Vec::new();
    let scene = parse_scene(&value, &mut problems);
    match scene {
        Some((scene, table_key)) if problems.is_empty() => {
            let more = check_scene(&scene, table_key);
            if more.is_empty() {
                Ok(scene)
            } else {
                Err(invalid(more))
            }
        }
        Some((scene, table_key)) => {
            // Report the semantic problems too, so one pass shows everything.
            problems.extend(check_scene(&scene, table_key));
            Err(invalid(problems))
        }
        None => Err(invalid(problems)),
    }
}

/// The scene as JSON text in the file format, pretty-printed, ending in a newline: the
/// robot, the table and the brick type always written out; `yaw`, `level` and `colour` only
/// where they differ from their defaults.
pub fn to_json_string(scene: &Scene) -> String {
    let mut root = Map::new();
    root.insert("format".into(), Value::from(FORMAT));
    root.insert("name".into(), Value::from(scene.name.clone()));
    let mut robot = Map::new();
    robot.insert("base".into(), num_array(&scene.robot.base_in_world_m));
    root.insert("robot".into(), Value::Object(robot));
    let mut table = Map::new();
    table.insert("x".into(), num_array(&scene.table.x_m));
    table.insert("y".into(), num_array(&scene.table.y_m));
    root.insert("table".into(), Value::Object(table));
    let mut brick = Map::new();
    brick.insert("size".into(), num_array(&scene.brick.size_m));
    brick.insert("mass".into(), Value::from(scene.brick.mass_kg));
    root.insert("brick".into(), Value::Object(brick));
    let bricks = scene
        .bricks
        .iter()
        .map(|b| {
            let mut m = Map::new();
            m.insert("role".into(), Value::from(b.role.as_str()));
            m.insert("x".into(), Value::from(b.x_m));
            m.insert("y".into(), Value::from(b.y_m));
            if b.yaw_deg != 0.0 {
                m.insert("yaw".into(), Value::from(b.yaw_deg));
            }
            if b.level != 0 {
                m.insert("level".into(), Value::from(b.level));
            }
            if let Some(c) = b.colour {
                m.insert("colour".into(), num_array(&c));
            }
            Value::Object(m)
        })
        .collect();
    root.insert("bricks".into(), Value::Array(bricks));
    let mut text = compact_brick_lines(&Value::Object(root));
    text.push('\n');
    text
}

/// Pretty JSON, but each brick on one line: scene files stay short and diffable.
fn compact_brick_lines(root: &Value) -> String {
    let Value::Object(map) = root else {
        return inline_json(root);
    };
    let mut out = String::from("{\n");
    let entries: Vec<String> = map
        .iter()
        .map(|(key, value)| {
            let value_text = match (key.as_str(), value) {
                ("bricks", Value::Array(items)) if !items.is_empty() => {
                    let lines: Vec<String> = items
                        .iter()
                        .map(|b| format!("    {}", inline_json(b)))
                        .collect();
                    format!("[\n{}\n  ]", lines.join(",\n"))
                }
                _ => inline_json(value),
            };
            format!("  {}: {value_text}", Value::from(key.as_str()))
        })
        .collect();
    out.push_str(&entries.join(",\n"));
    out.push_str("\n}");
    out
}

/// One-line JSON with a space after each `:` and `,`.
fn inline_json(value: &Value) -> String {
    match value {
        Value::Array(items) => {
            let parts: Vec<String> = items.iter().map(inline_json).collect();
            format!("[{}]", parts.join(", "))
        }
        Value::Object(map) => {
            let parts: Vec<String> = map
                .iter()
                .map(|(k, v)| format!("{}: {}", Value::from(k.as_str()), inline_json(v)))
                .collect();
            format!("{{{}}}", parts.join(", "))
        }
        other => other.to_string(),
    }
}

fn num_array(values: &[f64]) -> Value {
    Value::Array(values.iter().map(|&v| Value::from(v)).collect())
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
        Value::String(s) => format!("string {s:?}"),
        Value::Array(_) => "an array".into(),
        Value::Object(_) => "an object".into(),
    }
}

/// Walks one JSON object, checking types and unknown keys as it goes.
struct ObjectReader<'a> {
    map: &'a Map<String, Value>,
    prefix: String,
}

impl<'a> ObjectReader<'a> {
    fn new(
        value: &'a Value,
        prefix: &str,
        allowed: &[&str],
        problems: &mut Vec<SceneProblem>,
    ) -> Option<Self> {
        let Value::Object(map) = value else {
            problems.push(SceneProblem::WrongType {
                key: if prefix.is_empty() {
                    "(root)".into()
                } else {
                    prefix.into()
                },
                expected: "an object",
                found: type_name(value),
            });
            return None;
        };
        for key in map.keys() {
            if !allowed.contains(&key.as_str()) {
                problems.push(SceneProblem::UnknownKey {
                    key: join_key(prefix, key),
                });
            }
        }
        Some(Self {
            map,
            prefix: prefix.to_string(),
        })
    }

    fn key(&self, name: &str) -> String {
        join_key(&self.prefix, name)
    }

    fn get(
        &self,
        name: &str,
        required: bool,
        problems: &mut Vec<SceneProblem>,
    ) -> Option<&'a Value> {
        let v = self.map.get(name);
        if v.is_none() && required {
            problems.push(SceneProblem::Missing {
                key: self.key(name),
            });
        }
        v
    }

    fn number(&self, name: &str, required: bool, problems: &mut Vec<SceneProblem>) -> Option<f64> {
        let v = self.get(name, required, problems)?;
        read_number(v, &self.key(name), problems)
    }

    fn string(
        &self,
        name: &str,
        required: bool,
        problems: &mut Vec<SceneProblem>,
    ) -> Option<&'a str> {
        let v = self.get(name, required, problems)?;
        match v {
            Value::String(s) => Some(s),
            other => {
                problems.push(SceneProblem::WrongType {
                    key: self.key(name),
                    expected: "a string",
                    found: type_name(other),
                });
                None
            }
        }
    }

    fn numbers<const N: usize>(
        &self,
        name: &str,
        required: bool,
        problems: &mut Vec<SceneProblem>,
    ) -> Option<[f64; N]> {
        let v = self.get(name, required, problems)?;
        read_numbers::<N>(v, &self.key(name), problems)
    }
}

fn join_key(prefix: &str, name: &str) -> String {
    if prefix.is_empty() {
        name.to_string()
    } else {
        format!("{prefix}.{name}")
    }
}

fn read_number(v: &Value, key: &str, problems: &mut Vec<SceneProblem>) -> Option<f64> {
    match v.as_f64() {
        Some(x) if x.is_finite() => Some(x),
        Some(_) => {
            problems.push(SceneProblem::NonFinite { key: key.into() });
            None
        }
        None => {
            problems.push(SceneProblem::WrongType {
                key: key.into(),
                expected: "a number",
                found: type_name(v),
            });
            None
        }
    }
}

fn read_numbers<const N: usize>(
    v: &Value,
    key: &str,
    problems: &mut Vec<SceneProblem>,
) -> Option<[f64; N]> {
    let Value::Array(items) = v else {
        problems.push(SceneProblem::WrongType {
            key: key.into(),
            expected: "an array of numbers",
            found: type_name(v),
        });
        return None;
    };
    if items.len() != N {
        problems.push(SceneProblem::Length {
            key: key.into(),
            expected: N,
            found: items.len(),
        });
        return None;
    }
    let mut out = [0.0; N];
    let mut ok = true;
    for (i, item) in items.iter().enumerate() {
        match read_number(item, &format!("{key}[{i}]"), problems) {
            Some(x) => out[i] = x,
            None => ok = false,
        }
    }
    ok.then_some(out)
}

/// Parses the structure; returns a scene, and the key its table was given under, when every
/// required piece could be read. Type and key problems go to `problems`; semantic rules are
/// left to [`check_scene`].
fn parse_scene(value: &Value, problems: &mut Vec<SceneProblem>) -> Option<(Scene, &'static str)> {
    let root = ObjectReader::new(
        value,
        "",
        &[
            "format",
            "name",
            "table",
            "workspace",
            "robot",
            "brick",
            "bricks",
        ],
        problems,
    )?;
    let format = root.get("format", true, problems);
    if let Some(f) = format {
        if f.as_str() != Some(FORMAT) {
            problems.push(SceneProblem::Format {
                found: f.to_string(),
            });
        }
    }
    let name = root.string("name", true, problems);

    let mut complete = true;
    // The robot first: a table given without a robot puts the robot at its near edge, a
    // robot given without a table puts the default table in front of it.
    let robot = match root.get("robot", false, problems) {
        None => Some(None),
        Some(v) => ObjectReader::new(v, "robot", &["base"], problems).and_then(|r| {
            r.numbers::<2>("base", true, problems).map(|base| {
                Some(Placement {
                    base_in_world_m: base,
                    ..Placement::PAPER
                })
            })
        }),
    };
    complete &= robot.is_some();
    let robot = robot.flatten();

    // `workspace` is the name the table had before the robot ("the table top is exactly
    // the workspace").
    let table_key = match (
        root.map.contains_key("table"),
        root.map.contains_key("workspace"),
    ) {
        (true, true) => {
            problems.push(SceneProblem::TableTwice);
            complete = false;
            "table"
        }
        (false, true) => "workspace",
        _ => "table",
    };
    let table = match root.get(table_key, false, problems) {
        None => Some(None),
        Some(v) => ObjectReader::new(v, table_key, &["x", "y"], problems).and_then(|t| {
            let x = t.numbers::<2>("x", false, problems);
            let y = t.numbers::<2>("y", false, problems);
            let x_ok = x.is_some() || !t.map.contains_key("x");
            let y_ok = y.is_some() || !t.map.contains_key("y");
            (x_ok && y_ok).then_some(Some((x, y)))
        }),
    };
    complete &= table.is_some();
    let (robot, table) = match (robot, table.flatten()) {
        (Some(robot), None) => (robot, Rect::table_in_front_of(&robot)),
        (robot, Some((x, y))) => {
            // A missing range is the default table's.
            let fallback = Rect::table_in_front_of(&robot.unwrap_or(Placement::PAPER));
            let table = Rect {
                x_m: x.unwrap_or(fallback.x_m),
                y_m: y.unwrap_or(fallback.y_m),
            };
            (robot.unwrap_or_else(|| placement_at_table(&table)), table)
        }
        (None, None) => (Placement::PAPER, Rect::table_in_front_of(&Placement::PAPER)),
    };

    let brick = match root.get("brick", false, problems) {
        None => Some(BrickSpec::default()),
        Some(v) => ObjectReader::new(v, "brick", &["size", "mass"], problems).and_then(|b| {
            let size = b.numbers::<3>("size", false, problems);
            let mass = b.number("mass", false, problems);
            let size_ok = size.is_some() || !b.map.contains_key("size");
            let mass_ok = mass.is_some() || !b.map.contains_key("mass");
            (size_ok && mass_ok).then(|| BrickSpec {
                size_m: size.unwrap_or(DEFAULT_BRICK_SIZE_M),
                mass_kg: mass.unwrap_or(DEFAULT_BRICK_MASS_KG),
            })
        }),
    };
    complete &= brick.is_some();

    let mut bricks = Vec::new();
    match root.get("bricks", true, problems) {
        None => complete = false,
        Some(Value::Array(items)) => {
            for (i, item) in items.iter().enumerate() {
                match parse_brick(item, &format!("bricks[{i}]"), problems) {
                    Some(b) => bricks.push(b),
                    None => complete = false,
                }
            }
        }
        Some(other) => {
            problems.push(SceneProblem::WrongType {
                key: "bricks".into(),
                expected: "an array",
                found: type_name(other),
            });
            complete = false;
        }
    }

    let name = name?;
    if !complete {
        return None;
    }
    Some((
        Scene {
            name: name.to_string(),
            table,
            robot,
            brick: brick?,
            bricks,
        },
        table_key,
    ))
}

fn parse_brick(value: &Value, prefix: &str, problems: &mut Vec<SceneProblem>) -> Option<Brick> {
    let b = ObjectReader::new(
        value,
        prefix,
        &["role", "x", "y", "yaw", "level", "colour"],
        problems,
    )?;
    let role = b.string("role", true, problems).and_then(|s| match s {
        "interest" => Some(Role::Interest),
        "noise" => Some(Role::Noise),
        other => {
            problems.push(SceneProblem::Role {
                key: b.key("role"),
                found: format!("{other:?}"),
            });
            None
        }
    });
    let x = b.number("x", true, problems);
    let y = b.number("y", true, problems);
    let yaw_present = b.map.contains_key("yaw");
    let yaw = b.number("yaw", false, problems);
    let level = match b.get("level", false, problems) {
        None => Some(0),
        Some(v) => match v {
            Value::Number(n) => match n.as_u64() {
                Some(l) if l <= u32::MAX as u64 => Some(l as u32),
                _ => {
                    problems.push(SceneProblem::Level {
                        key: b.key("level"),
                        found: n.to_string(),
                    });
                    None
                }
            },
            other => {
                problems.push(SceneProblem::WrongType {
                    key: b.key("level"),
                    expected: "a whole number",
                    found: type_name(other),
                });
                None
            }
        },
    };
    let colour_present = b.map.contains_key("colour");
    let colour = b.numbers::<3>("colour", false, problems);
    if (yaw_present && yaw.is_none()) || (colour_present && colour.is_none()) {
        return None;
    }
    Some(Brick {
        role: role?,
        x_m: x?,
        y_m: y?,
        yaw_deg: yaw.unwrap_or(0.0),
        level: level?,
        colour,
    })
}

/// The semantic rules: everything that is not about JSON types and keys.
/// `table_key` is the name the table was given under (`table`, or `workspace` in files
/// written before the robot), for the messages.
pub fn check_scene(scene: &Scene, table_key: &str) -> Vec<SceneProblem> {
    let mut problems = Vec::new();
    let name_ok = (1..=64).contains(&scene.name.len())
        && scene
            .name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-'));
    if !name_ok {
        problems.push(SceneProblem::Name {
            found: scene.name.clone(),
        });
    }
    let finite = |key: String, v: f64, problems: &mut Vec<SceneProblem>| -> bool {
        if v.is_finite() {
            true
        } else {
            problems.push(SceneProblem::NonFinite { key });
            false
        }
    };
    let table = scene.table;
    let mut table_ok = true;
    for (axis, range) in [("x", table.x_m), ("y", table.y_m)] {
        let key = format!("{table_key}.{axis}");
        let ok = finite(format!("{key}[0]"), range[0], &mut problems)
            & finite(format!("{key}[1]"), range[1], &mut problems);
        if ok && range[0] >= range[1] {
            problems.push(SceneProblem::EmptyRange {
                key,
                min: range[0],
                max: range[1],
            });
            table_ok = false;
        }
        table_ok &= ok;
    }
    let [bx, by] = scene.robot.base_in_world_m;
    let base_ok = finite("robot.base[0]".into(), bx, &mut problems)
        & finite("robot.base[1]".into(), by, &mut problems);
    if table_ok && base_ok {
        let footprint = Rect::from_ranges(scene.youbot().base_footprint_m());
        if footprint.intersection(&table).is_some() {
            problems.push(SceneProblem::RobotOnTable { footprint });
        } else if scene.effective_workspace().is_none() {
            problems.push(SceneProblem::TableOutOfReach { base_m: [bx, by] });
        }
    }
    for (i, s) in scene.brick.size_m.iter().enumerate() {
        let key = format!("brick.size[{i}]");
        if finite(key.clone(), *s, &mut problems) && *s <= 0.0 {
            problems.push(SceneProblem::NotPositive { key, value: *s });
        }
    }
    let m = scene.brick.mass_kg;
    if finite("brick.mass".into(), m, &mut problems) && m <= 0.0 {
        problems.push(SceneProblem::NotPositive {
            key: "brick.mass".into(),
            value: m,
        });
    }
    let interest: Vec<usize> = scene
        .bricks
        .iter()
        .enumerate()
        .filter(|(_, b)| b.role == Role::Interest)
        .map(|(i, _)| i)
        .collect();
    if interest.len() != 1 {
        problems.push(SceneProblem::InterestCount {
            count: interest.len(),
            indices: if interest.len() > 1 { interest } else { vec![] },
        });
    }
    for (i, b) in scene.bricks.iter().enumerate() {
        let key = format!("bricks[{i}]");
        let xy_ok = finite(format!("{key}.x"), b.x_m, &mut problems)
            & finite(format!("{key}.y"), b.y_m, &mut problems);
        finite(format!("{key}.yaw"), b.yaw_deg, &mut problems);
        if xy_ok && table_ok && !table.contains(b.x_m, b.y_m) {
            problems.push(SceneProblem::OutsideTable {
                key,
                x_m: b.x_m,
                y_m: b.y_m,
                table,
            });
        }
        if let Some(c) = b.colour {
            for (j, v) in c.iter().enumerate() {
                let key = format!("bricks[{i}].colour[{j}]");
                if finite(key.clone(), *v, &mut problems) && !(0.0..=1.0).contains(v) {
                    problems.push(SceneProblem::Colour { key, value: *v });
                }
            }
        }
    }
    problems
}

#[cfg(test)]
mod tests {
    use super::*;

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
