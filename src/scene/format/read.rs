//! Walking the parsed JSON by hand, so that every type or key problem names the key path
//! that broke it (`bricks[3].x`), and reading the scene as far as it can be read.

use serde_json::{Map, Value};

use super::type_name;
use crate::robot::Placement;
use crate::scene::rules::{check_scene_keys, shorten};
use crate::scene::{
    placement_at_table, Brick, BrickSpec, Rect, Role, Scene, SceneProblem, DEFAULT_BRICK_MASS_KG,
    DEFAULT_BRICK_SIZE_M, FORMAT,
};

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
pub(super) fn parse_scene(value: &Value, problems: &mut Vec<SceneProblem>) -> Option<Parsed> {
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
    let robot = parse_robot(&root, problems);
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
    let table = parse_table(&root, table_key, problems);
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

    let brick = parse_brick_spec(&root, problems);
    complete &= brick.is_some();

    let listed = parse_bricks(&root, problems);
    complete &= listed.is_some();
    let (bricks, brick_keys, bricks_incomplete) = listed.unwrap_or_default();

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

/// The `robot` object: `Some(None)` when there is none, `None` when it cannot be read.
fn parse_robot(
    root: &ObjectReader<'_>,
    problems: &mut Vec<SceneProblem>,
) -> Option<Option<Placement>> {
    match root.get("robot", false, problems) {
        None => Some(None),
        Some(v) => ObjectReader::new(v, "robot", &["base"], problems).and_then(|r| {
            r.numbers::<2>("base", true, problems).map(|base| {
                Some(Placement {
                    base_in_world_m: base,
                    ..Placement::PAPER
                })
            })
        }),
    }
}

/// The table object under `key`: each range as given (`None` where missing), `Some(None)`
/// when there is none, `None` when it cannot be read.
fn parse_table(
    root: &ObjectReader<'_>,
    key: &'static str,
    problems: &mut Vec<SceneProblem>,
) -> Option<Option<TableRanges>> {
    match root.get(key, false, problems) {
        None => Some(None),
        Some(v) => ObjectReader::new(v, key, &["x", "y"], problems).and_then(|t| {
            let x = t.numbers::<2>("x", false, problems);
            let y = t.numbers::<2>("y", false, problems);
            let x_ok = x.is_some() || !t.map.contains_key("x");
            let y_ok = y.is_some() || !t.map.contains_key("y");
            (x_ok && y_ok).then_some(Some((x, y)))
        }),
    }
}

/// A table's x and y ranges as a file gives them, metres.
type TableRanges = (Option<[f64; 2]>, Option<[f64; 2]>);

/// The `brick` object (the bricks' size and mass): the default when there is none, `None`
/// when it cannot be read.
fn parse_brick_spec(
    root: &ObjectReader<'_>,
    problems: &mut Vec<SceneProblem>,
) -> Option<BrickSpec> {
    match root.get("brick", false, problems) {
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
    }
}

/// The `bricks` array: the bricks read, the file's index of each, and whether any could
/// not be read (left out, the others still checked); `None` when there is no array.
fn parse_bricks(
    root: &ObjectReader<'_>,
    problems: &mut Vec<SceneProblem>,
) -> Option<(Vec<Brick>, Vec<usize>, bool)> {
    let mut bricks = Vec::new();
    let mut brick_keys = Vec::new();
    let mut bricks_incomplete = false;
    match root.get("bricks", true, problems) {
        None => return None,
        Some(Value::Array(items)) => {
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
            return None;
        }
    }
    Some((bricks, brick_keys, bricks_incomplete))
}

/// A scene as far as it could be read, and what the checks need to know of that.
pub(super) struct Parsed {
    pub(super) scene: Scene,
    /// `table`, or `workspace` in files written before the robot.
    pub(super) table_key: &'static str,
    /// The file's index of each brick read.
    pub(super) brick_keys: Vec<usize>,
    /// Whether some brick could not be read.
    pub(super) bricks_incomplete: bool,
}

impl Parsed {
    pub(super) fn check(&self) -> Vec<SceneProblem> {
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
