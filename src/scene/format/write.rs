//! Writing a scene in the file format: pretty JSON with each brick on one line.

use serde_json::{Map, Value};

use crate::scene::{Scene, FORMAT};

/// The scene as JSON text in the file format, pretty-printed, ending in a newline: the
/// robot, the table and the brick type always written out; `yaw`, `level` and `colour` only
/// where they differ from their defaults.
pub(crate) fn to_json_string(scene: &Scene) -> String {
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
            if let Some(size) = b.size_m {
                m.insert("size".into(), num_array(&size));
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
