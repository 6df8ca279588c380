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

/// Parses and validates scene JSON. `origin` names the source in error messages. A leading
/// byte-order mark is skipped; a key given twice in one object is an error.
pub fn from_json_str(text: &str, origin: &Path) -> Result<Scene, SceneError> {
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

/// The start of the message [`Unique`] gives for a repeated key.
const DUPLICATE_KEY: &str = "duplicate key ";

/// A JSON value whose objects have each key once: deserializing one with a key twice is an
/// error (serde_json would keep the last silently), at the position of the second.
struct Unique(Value);

impl<'de> serde::Deserialize<'de> for Unique {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(UniqueVisitor).map(Unique)
    }
}

struct UniqueVisitor;

impl<'de> serde::de::Visitor<'de> for UniqueVisitor {
    type Value = Value;

    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("any JSON value")
    }

    fn visit_bool<E>(self, v: bool) -> Result<Value, E> {
        Ok(Value::Bool(v))
    }

    fn visit_i64<E>(self, v: i64) -> Result<Value, E> {
        Ok(Value::from(v))
    }

    fn visit_u64<E>(self, v: u64) -> Result<Value, E> {
        Ok(Value::from(v))
    }

    fn visit_f64<E>(self, v: f64) -> Result<Value, E> {
        Ok(serde_json::Number::from_f64(v).map_or(Value::Null, Value::Number))
    }

    fn visit_str<E>(self, v: &str) -> Result<Value, E> {
        Ok(Value::String(v.to_string()))
    }

    fn visit_string<E>(self, v: String) -> Result<Value, E> {
        Ok(Value::String(v))
    }

    fn visit_unit<E>(self) -> Result<Value, E> {
        Ok(Value::Null)
    }

    fn visit_none<E>(self) -> Result<Value, E> {
        Ok(Value::Null)
    }

    fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut seq: A) -> Result<Value, A::Error> {
        let mut items = Vec::new();
        while let Some(Unique(v)) = seq.next_element()? {
            items.push(v);
        }
        Ok(Value::Array(items))
    }

    fn visit_map<A: serde::de::MapAccess<'de>>(self, mut map: A) -> Result<Value, A::Error> {
        let mut out = Map::new();
        while let Some(key) = map.next_key::<String>()? {
            if out.contains_key(&key) {
                return Err(serde::de::Error::custom(format!(
                    "{DUPLICATE_KEY}`{}`",
                    shorten(&key)
                )));
            }
            let Unique(v) = map.next_value()?;
            out.insert(key, v);
        }
        Ok(Value::Object(out))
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
                    key: shorten(&join_key(prefix, key)),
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

/// Parses the structure; returns the scene as far as it could be read (bricks that could not
/// be are left out and said so) when every other required piece could be. Type and key
/// problems go to `problems`; semantic rules are left to [`check_scene_keys`].
fn parse_scene(value: &Value, problems: &mut Vec<SceneProblem>) -> Option<Parsed> {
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
                found: shorten(&f.to_string()),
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
    let mut brick_keys = Vec::new();
    let mut bricks_incomplete = false;
    match root.get("bricks", true, problems) {
        None => complete = false,
        Some(Value::Array(items)) => {
            // A brick that cannot be read is left out, and the others still checked.
            for (i, item) in items.iter().enumerate() {
                match parse_brick(item, &format!("bricks[{i}]"), problems) {
                    Some(b) => {
                        bricks.push(b);
                        brick_keys.push(i);
                    }
                    None => bricks_incomplete = true,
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
    Some(Parsed {
        scene: Scene {
            name: name.to_string(),
            table,
            robot,
            brick: brick?,
            bricks,
        },
        table_key,
        brick_keys,
        bricks_incomplete,
    })
}

/// A scene as far as it could be read, and what the checks need to know of that.
struct Parsed {
    scene: Scene,
    /// `table`, or `workspace` in files written before the robot.
    table_key: &'static str,
    /// The file's index of each brick read.
    brick_keys: Vec<usize>,
    /// Whether some brick could not be read.
    bricks_incomplete: bool,
}

impl Parsed {
    fn check(&self) -> Vec<SceneProblem> {
        check_scene_keys(
            &self.scene,
            self.table_key,
            &self.brick_keys,
            self.bricks_incomplete,
        )
    }
}

fn parse_brick(value: &Value, prefix: &str, problems: &mut Vec<SceneProblem>) -> Option<Brick> {
    let b = ObjectReader::new(
        value,
        prefix,
        &["role", "x", "y", "yaw", "level", "colour", "size"],
        problems,
    )?;
    let role = b.string("role", true, problems).and_then(|s| match s {
        "interest" => Some(Role::Interest),
        "noise" => Some(Role::Noise),
        "distractor" => Some(Role::Distractor),
        other => {
            problems.push(SceneProblem::Role {
                key: b.key("role"),
                found: format!("{:?}", shorten(other)),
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
    let size_present = b.map.contains_key("size");
    let size = b.numbers::<3>("size", false, problems);
    if (yaw_present && yaw.is_none())
        || (colour_present && colour.is_none())
        || (size_present && size.is_none())
    {
        return None;
    }
    Some(Brick {
        role: role?,
        x_m: x?,
        y_m: y?,
        yaw_deg: yaw.unwrap_or(0.0),
        level: level?,
        colour,
        size_m: size,
    })
}

/// The physical limits of a scene, each documented in `docs/scene-format.md`: outside them
/// a scene is refused, naming the key and the limit.
pub mod limits {
    /// Each side of a brick, metres: at least 15 mm (4 pixels in the default 128 px top
    /// view, the least the segmentation sees as a brick), at most 0.1 m (more than that
    /// fills over half the effective workspace's depth).
    pub const BRICK_SIZE_M: [f64; 2] = [0.015, 0.1];
    /// The fewest pixels a brick's footprint side may span in the top view at the default
    /// 128 px: the effective workspace grows wider as the table gets shallower, so a brick
    /// inside [`BRICK_SIZE_M`] can still be too small to see.
    pub const MIN_BRICK_PX: f64 = 4.0;
    /// A brick's mass, kilograms: 0.1 g to 1 kg.
    pub const BRICK_MASS_KG: [f64; 2] = [1e-4, 1.0];
    /// A brick's yaw, degrees.
    pub const YAW_DEG: [f64; 2] = [-360.0, 360.0];
    /// The highest stack level (a brick at level 20 starts about 0.4 m up).
    pub const MAX_LEVEL: u32 = 20;
    /// Most bricks in a scene.
    pub const MAX_BRICKS: usize = 500;
    /// Each side of the table, metres.
    pub const TABLE_SIDE_M: [f64; 2] = [0.05, 2.0];
    /// How far from the world origin the table's edges and the robot's base may be, metres.
    pub const MAX_COORDINATE_M: f64 = 5.0;
}

fn out_of_limits(
    key: String,
    value: f64,
    [min, max]: [f64; 2],
    unit: &'static str,
    problems: &mut Vec<SceneProblem>,
) {
    if !(min..=max).contains(&value) {
        problems.push(SceneProblem::OutOfLimits {
            key,
            value,
            min,
            max,
            unit,
        });
    }
}

/// The semantic rules: everything that is not about JSON types and keys. `table_key` is the
/// name the table was given under (`table`, or `workspace` in files written before the
/// robot); brick `k` of `scene` is `bricks[brick_keys[k]]` in the file (bricks that failed
/// to parse are missing from the scene); with `bricks_incomplete`, the rule of one object of
/// interest is not judged (a brick that could not be read may be it).
pub fn check_scene_keys(
    scene: &Scene,
    table_key: &str,
    brick_keys: &[usize],
    bricks_incomplete: bool,
) -> Vec<SceneProblem> {
    use limits::*;
    let mut problems = Vec::new();
    let name_ok = (1..=64).contains(&scene.name.len())
        && scene
            .name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-'));
    if !name_ok {
        problems.push(SceneProblem::Name {
            found: shorten(&scene.name),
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
        } else if ok {
            let before = problems.len();
            for (k, v) in range.iter().enumerate() {
                let lim = [-MAX_COORDINATE_M, MAX_COORDINATE_M];
                out_of_limits(format!("{key}[{k}]"), *v, lim, "m", &mut problems);
            }
            out_of_limits(
                key,
                range[1] - range[0],
                TABLE_SIDE_M,
                "m (its side)",
                &mut problems,
            );
            table_ok &= problems.len() == before;
        }
        table_ok &= ok;
    }
    let [bx, by] = scene.robot.base_in_world_m;
    let mut base_ok = finite("robot.base[0]".into(), bx, &mut problems)
        & finite("robot.base[1]".into(), by, &mut problems);
    if base_ok {
        let before = problems.len();
        for (k, v) in [bx, by].iter().enumerate() {
            let lim = [-MAX_COORDINATE_M, MAX_COORDINATE_M];
            out_of_limits(format!("robot.base[{k}]"), *v, lim, "m", &mut problems);
        }
        base_ok = problems.len() == before;
    }
    if table_ok && base_ok {
        let footprint = Rect::from_ranges(scene.youbot().base_footprint_m());
        if footprint.intersection(&table).is_some() {
            problems.push(SceneProblem::RobotOnTable { footprint });
        } else if scene.effective_workspace().is_none() {
            problems.push(SceneProblem::TableOutOfReach { base_m: [bx, by] });
        }
    }
    let before_size = problems.len();
    for (i, s) in scene.brick.size_m.iter().enumerate() {
        let key = format!("brick.size[{i}]");
        if finite(key.clone(), *s, &mut problems) {
            if *s <= 0.0 {
                problems.push(SceneProblem::NotPositive { key, value: *s });
            } else {
                out_of_limits(key, *s, BRICK_SIZE_M, "m", &mut problems);
            }
        }
    }
    let workspace = (table_ok && base_ok)
        .then(|| scene.effective_workspace())
        .flatten();
    if let (true, Some(ws)) = (problems.len() == before_size, workspace) {
        let (_, half_view_m) = crate::scene::camera::top_view_on_table(&ws);
        let view_m = 2.0 * f64::from(half_view_m);
        let size_px = crate::scene::DEFAULT_SIZE_PX;
        let side_m = scene.brick.size_m[0].min(scene.brick.size_m[1]);
        let px = side_m / view_m * f64::from(size_px);
        if px < MIN_BRICK_PX {
            problems.push(SceneProblem::TooFewPixels {
                side_m,
                px,
                size_px,
                view_m,
                min_px: MIN_BRICK_PX,
            });
        }
    }
    let m = scene.brick.mass_kg;
    if finite("brick.mass".into(), m, &mut problems) {
        if m <= 0.0 {
            problems.push(SceneProblem::NotPositive {
                key: "brick.mass".into(),
                value: m,
            });
        } else {
            out_of_limits("brick.mass".into(), m, BRICK_MASS_KG, "kg", &mut problems);
        }
    }
    let key_of = |k: usize| brick_keys.get(k).copied().unwrap_or(k);
    let total = brick_keys
        .iter()
        .map(|k| k + 1)
        .max()
        .unwrap_or(0)
        .max(scene.bricks.len());
    if total > MAX_BRICKS {
        problems.push(SceneProblem::TooManyBricks {
            count: total,
            max: MAX_BRICKS,
        });
    }
    let interest: Vec<usize> = scene
        .bricks
        .iter()
        .enumerate()
        .filter(|(_, b)| b.role == Role::Interest)
        .map(|(i, _)| key_of(i))
        .collect();
    let interest_count_known = !bricks_incomplete || interest.len() > 1;
    if interest.len() != 1 && interest_count_known {
        problems.push(SceneProblem::InterestCount {
            count: interest.len(),
            indices: if interest.len() > 1 { interest } else { vec![] },
        });
    }
    for (k, b) in scene.bricks.iter().enumerate() {
        let i = key_of(k);
        let key = format!("bricks[{i}]");
        let xy_ok = finite(format!("{key}.x"), b.x_m, &mut problems)
            & finite(format!("{key}.y"), b.y_m, &mut problems);
        if finite(format!("{key}.yaw"), b.yaw_deg, &mut problems) {
            out_of_limits(
                format!("{key}.yaw"),
                b.yaw_deg,
                YAW_DEG,
                "degrees",
                &mut problems,
            );
        }
        if b.level > MAX_LEVEL {
            problems.push(SceneProblem::OutOfLimits {
                key: format!("{key}.level"),
                value: b.level as f64,
                min: 0.0,
                max: MAX_LEVEL as f64,
                unit: "",
            });
        }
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
        if let Some(size) = b.size_m {
            for (j, v) in size.iter().enumerate() {
                let key = format!("bricks[{i}].size[{j}]");
                if finite(key.clone(), *v, &mut problems) {
                    if *v <= 0.0 {
                        problems.push(SceneProblem::NotPositive { key, value: *v });
                    } else {
                        out_of_limits(key, *v, BRICK_SIZE_M, "m", &mut problems);
                    }
                }
            }
        }
    }
    problems
}

/// [`check_scene_keys`] for a scene built in code (every brick present, keyed by position).
pub fn check_scene(scene: &Scene, table_key: &str) -> Vec<SceneProblem> {
    check_scene_keys(scene, table_key, &[], false)
}

/// At most [`SHORTEN_CHARS`] characters of `s`, with "..." and the full length past that:
/// a 10 MB name must not make 10 MB of messages.
pub fn shorten(s: &str) -> String {
    let n = s.chars().count();
    if n <= SHORTEN_CHARS {
        s.to_string()
    } else {
        let head: String = s.chars().take(SHORTEN_CHARS).collect();
        format!("{head}... ({n} characters)")
    }
}

/// How much of a value a message quotes.
pub const SHORTEN_CHARS: usize = 60;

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
