//! Scenes: the workspace, the brick type and where each brick is placed.
//!
//! The on-disk form is the JSON format of `SCENE-FORMAT.md` (`isolate-scene/1`). Loading
//! parses the text into a [`serde_json::Value`] first (so syntax errors carry line and
//! column), then walks it by hand so that every broken rule is reported with the key path
//! that broke it (`bricks[3].x`), all of them at once rather than the first only.
//!
//! World frame: the table top is z = 0, x right, y away from the robot, z up; lengths in
//! metres, angles in degrees (as in the file).

pub mod generate;

use std::fmt;
use std::path::{Path, PathBuf};

use serde_json::{Map, Value};

/// The `format` string of version 1 of the scene format.
pub const FORMAT: &str = "isolate-scene/1";

/// Default Duplo 2x2 brick size in metres (x, y, z).
pub const DEFAULT_BRICK_SIZE_M: [f64; 3] = [0.032, 0.032, 0.019];
/// Default brick mass in kilograms.
pub const DEFAULT_BRICK_MASS_KG: f64 = 0.0035;
/// Default workspace half-extent in metres (the workspace is `[-0.15, 0.15]` in x and y).
pub const DEFAULT_WORKSPACE_HALF_M: f64 = 0.15;

/// The role of a brick: the one object of interest, or noise to be cleared away.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Role {
    /// The object of interest (green).
    Interest,
    /// A noise object (blue).
    Noise,
}

impl Role {
    /// The default colour of bricks with this role, linear RGB in 0..1.
    pub fn default_colour(self) -> [f64; 3] {
        match self {
            Role::Interest => [0.10, 0.62, 0.18],
            Role::Noise => [0.10, 0.25, 0.80],
        }
    }

    /// The name used in scene files.
    pub fn as_str(self) -> &'static str {
        match self {
            Role::Interest => "interest",
            Role::Noise => "noise",
        }
    }
}

/// The effective workspace: an axis-aligned rectangle on the table, in the world frame.
///
/// Its edges are the paper's `x_border_min/max` and `y_border_min/max`. The table top is
/// exactly this rectangle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Workspace {
    /// `[x_border_min, x_border_max]` in metres.
    pub x_m: [f64; 2],
    /// `[y_border_min, y_border_max]` in metres.
    pub y_m: [f64; 2],
}

impl Default for Workspace {
    fn default() -> Self {
        let h = DEFAULT_WORKSPACE_HALF_M;
        Self {
            x_m: [-h, h],
            y_m: [-h, h],
        }
    }
}

impl Workspace {
    /// Whether the point lies inside the workspace (borders included).
    pub fn contains(&self, x_m: f64, y_m: f64) -> bool {
        x_m >= self.x_m[0] && x_m <= self.x_m[1] && y_m >= self.y_m[0] && y_m <= self.y_m[1]
    }

    /// The centre of the workspace in the world frame.
    pub fn centre_m(&self) -> [f64; 2] {
        [
            0.5 * (self.x_m[0] + self.x_m[1]),
            0.5 * (self.y_m[0] + self.y_m[1]),
        ]
    }

    /// Width (x) and depth (y) in metres.
    pub fn size_m(&self) -> [f64; 2] {
        [self.x_m[1] - self.x_m[0], self.y_m[1] - self.y_m[0]]
    }
}

/// The brick type shared by every brick of a scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BrickSpec {
    /// Size `[sx, sy, sz]` in metres.
    pub size_m: [f64; 3],
    /// Mass in kilograms.
    pub mass_kg: f64,
}

impl Default for BrickSpec {
    fn default() -> Self {
        Self {
            size_m: DEFAULT_BRICK_SIZE_M,
            mass_kg: DEFAULT_BRICK_MASS_KG,
        }
    }
}

/// One brick as placed (before the physics settles the scene).
#[derive(Clone, Debug, PartialEq)]
pub struct Brick {
    /// Interest or noise.
    pub role: Role,
    /// Footprint centre x in the world frame, metres.
    pub x_m: f64,
    /// Footprint centre y in the world frame, metres.
    pub y_m: f64,
    /// Rotation about z, degrees.
    pub yaw_deg: f64,
    /// Stack level: 0 on the table, n rests on whatever is below it.
    pub level: u32,
    /// Colour override, RGB in 0..1.
    pub colour: Option<[f64; 3]>,
}

impl Brick {
    /// A brick on the table with no yaw and the role's colour.
    pub fn new(role: Role, x_m: f64, y_m: f64) -> Self {
        Self {
            role,
            x_m,
            y_m,
            yaw_deg: 0.0,
            level: 0,
            colour: None,
        }
    }

    /// The colour to draw this brick with.
    pub fn colour_or_default(&self) -> [f64; 3] {
        self.colour.unwrap_or_else(|| self.role.default_colour())
    }
}

/// A whole scene: what a scene file holds.
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    /// Short identifier, 1-64 characters of `[A-Za-z0-9._-]`.
    pub name: String,
    /// The workspace (and table top).
    pub workspace: Workspace,
    /// The brick type.
    pub brick: BrickSpec,
    /// The bricks; exactly one has role `interest`.
    pub bricks: Vec<Brick>,
}

impl Scene {
    /// Index of the object of interest in `bricks`.
    ///
    /// A validated scene always has exactly one; `None` only for a scene built by hand that
    /// has none.
    pub fn interest_index(&self) -> Option<usize> {
        self.bricks.iter().position(|b| b.role == Role::Interest)
    }

    /// Number of noise bricks.
    pub fn noise_count(&self) -> usize {
        self.bricks.iter().filter(|b| b.role == Role::Noise).count()
    }

    /// Checks every rule of the format on a scene built in code; the same rules as loading.
    pub fn validate(&self) -> Result<(), Vec<SceneProblem>> {
        let problems = check_scene(self);
        if problems.is_empty() {
            Ok(())
        } else {
            Err(problems)
        }
    }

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
            Some(scene) if problems.is_empty() => {
                let more = check_scene(&scene);
                if more.is_empty() {
                    Ok(scene)
                } else {
                    Err(invalid(more))
                }
            }
            Some(scene) => {
                // Report the semantic problems too, so one pass shows everything.
                problems.extend(check_scene(&scene));
                Err(invalid(problems))
            }
            None => Err(invalid(problems)),
        }
    }

    /// Reads, parses and validates a scene file.
    pub fn load(path: &Path) -> Result<Scene, SceneError> {
        let text = std::fs::read_to_string(path).map_err(|source| SceneError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Scene::from_json_str(&text, path)
    }

    /// The scene as JSON text in the file format, pretty-printed, ending in a newline.
    ///
    /// Workspace and brick type are always written out; `yaw`, `level` and `colour` only
    /// where they differ from their defaults.
    pub fn to_json_string(&self) -> String {
        let mut root = Map::new();
        root.insert("format".into(), Value::from(FORMAT));
        root.insert("name".into(), Value::from(self.name.clone()));
        let mut ws = Map::new();
        ws.insert("x".into(), num_array(&self.workspace.x_m));
        ws.insert("y".into(), num_array(&self.workspace.y_m));
        root.insert("workspace".into(), Value::Object(ws));
        let mut brick = Map::new();
        brick.insert("size".into(), num_array(&self.brick.size_m));
        brick.insert("mass".into(), Value::from(self.brick.mass_kg));
        root.insert("brick".into(), Value::Object(brick));
        let bricks = self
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

    /// Writes the scene to `path` atomically (a temporary file renamed into place).
    pub fn save(&self, path: &Path) -> Result<(), SceneError> {
        crate::fsutil::write_atomic(path, self.to_json_string().as_bytes()).map_err(|source| {
            SceneError::Io {
                path: path.to_path_buf(),
                source,
            }
        })
    }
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

/// A scene file (or text) that could not be used.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// The text broke one or more rules of the format; every one is listed.
    #[error("{}", format_problems(path, problems))]
    Invalid {
        /// The file.
        path: PathBuf,
        /// Every problem found.
        problems: Vec<SceneProblem>,
    },
    /// A generator was asked for something it cannot make.
    #[error("{0}")]
    Generate(String),
}

fn format_problems(path: &Path, problems: &[SceneProblem]) -> String {
    let lines: Vec<String> = problems
        .iter()
        .map(|p| format!("{}: {p}", path.display()))
        .collect();
    lines.join("\n")
}

/// One broken rule of the scene format, naming the key that broke it.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SceneProblem {
    /// The text is not JSON.
    #[error("line {line}, column {column}: invalid JSON: {message}")]
    Syntax {
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// The parser's message.
        message: String,
    },
    /// A value has the wrong JSON type.
    #[error("`{key}`: expected {expected}, found {found}")]
    WrongType {
        /// Key path, such as `bricks[3].x`.
        key: String,
        /// What the format wants.
        expected: &'static str,
        /// What the file has.
        found: String,
    },
    /// A key the format does not know (a typo must not pass silently).
    #[error("`{key}`: unknown key")]
    UnknownKey {
        /// Key path.
        key: String,
    },
    /// A required key is absent.
    #[error("`{key}`: required key is missing")]
    Missing {
        /// Key path.
        key: String,
    },
    /// `format` is not `isolate-scene/1`.
    #[error("`format`: expected \"{FORMAT}\", found {found}")]
    Format {
        /// What the file has.
        found: String,
    },
    /// `name` is empty, too long, or has characters outside `[A-Za-z0-9._-]`.
    #[error("`name`: {found:?} is not 1-64 characters of [A-Za-z0-9._-]")]
    Name {
        /// What the file has.
        found: String,
    },
    /// `role` is neither `interest` nor `noise`.
    #[error("`{key}`: expected \"interest\" or \"noise\", found {found}")]
    Role {
        /// Key path.
        key: String,
        /// What the file has.
        found: String,
    },
    /// Not exactly one brick has role `interest`.
    #[error("`bricks`: exactly one brick must have role \"interest\", found {count}{}", list_indices(.indices))]
    InterestCount {
        /// How many there are.
        count: usize,
        /// Their indices.
        indices: Vec<usize>,
    },
    /// A brick's footprint centre is outside the workspace.
    #[error("`{key}`: ({x_m}, {y_m}) is outside the workspace x [{}, {}], y [{}, {}]", .workspace.x_m[0], .workspace.x_m[1], .workspace.y_m[0], .workspace.y_m[1])]
    OutsideWorkspace {
        /// Key path of the brick.
        key: String,
        /// Its x.
        x_m: f64,
        /// Its y.
        y_m: f64,
        /// The workspace.
        workspace: Workspace,
    },
    /// A number too large for a 64-bit float (it would be infinite).
    #[error("line {line}, column {column}: number is out of range (not finite)")]
    OutOfRange {
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
    },
    /// A number is NaN or infinite.
    #[error("`{key}`: number is not finite")]
    NonFinite {
        /// Key path.
        key: String,
    },
    /// A size or mass is zero or negative.
    #[error("`{key}`: must be positive, found {value}")]
    NotPositive {
        /// Key path.
        key: String,
        /// The value.
        value: f64,
    },
    /// A workspace range whose min is not below its max.
    #[error("`{key}`: min {min} is not below max {max}")]
    EmptyRange {
        /// Key path.
        key: String,
        /// The min.
        min: f64,
        /// The max.
        max: f64,
    },
    /// A level that is negative or fractional.
    #[error("`{key}`: level must be a whole number 0 or more, found {found}")]
    Level {
        /// Key path.
        key: String,
        /// What the file has.
        found: String,
    },
    /// A colour component outside 0-1.
    #[error("`{key}`: colour component must be in 0-1, found {value}")]
    Colour {
        /// Key path of the component.
        key: String,
        /// The value.
        value: f64,
    },
    /// An array of the wrong length.
    #[error("`{key}`: expected {expected} numbers, found {found}")]
    Length {
        /// Key path.
        key: String,
        /// Wanted length.
        expected: usize,
        /// Actual length.
        found: usize,
    },
}

fn list_indices(indices: &[usize]) -> String {
    if indices.is_empty() {
        String::new()
    } else {
        let s: Vec<String> = indices.iter().map(|i| format!("bricks[{i}]")).collect();
        format!(" ({})", s.join(", "))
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

/// Parses the structure; returns a scene when every required piece could be read.
/// Type and key problems go to `problems`; semantic rules are left to [`check_scene`].
fn parse_scene(value: &Value, problems: &mut Vec<SceneProblem>) -> Option<Scene> {
    let root = ObjectReader::new(
        value,
        "",
        &["format", "name", "workspace", "brick", "bricks"],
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
    let workspace = match root.get("workspace", false, problems) {
        None => Some(Workspace::default()),
        Some(v) => ObjectReader::new(v, "workspace", &["x", "y"], problems).and_then(|ws| {
            let x = ws.numbers::<2>("x", false, problems);
            let y = ws.numbers::<2>("y", false, problems);
            let d = Workspace::default();
            let x_present = ws.map.contains_key("x");
            let y_present = ws.map.contains_key("y");
            match (x, y) {
                (x, y) if (x.is_some() || !x_present) && (y.is_some() || !y_present) => {
                    Some(Workspace {
                        x_m: x.unwrap_or(d.x_m),
                        y_m: y.unwrap_or(d.y_m),
                    })
                }
                _ => None,
            }
        }),
    };
    complete &= workspace.is_some();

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
    Some(Scene {
        name: name.to_string(),
        workspace: workspace?,
        brick: brick?,
        bricks,
    })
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
fn check_scene(scene: &Scene) -> Vec<SceneProblem> {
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
    let ws = scene.workspace;
    let mut ws_ok = true;
    for (axis, range) in [("x", ws.x_m), ("y", ws.y_m)] {
        let key = format!("workspace.{axis}");
        let ok = finite(format!("{key}[0]"), range[0], &mut problems)
            & finite(format!("{key}[1]"), range[1], &mut problems);
        if ok && range[0] >= range[1] {
            problems.push(SceneProblem::EmptyRange {
                key,
                min: range[0],
                max: range[1],
            });
            ws_ok = false;
        }
        ws_ok &= ok;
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
        if xy_ok && ws_ok && !ws.contains(b.x_m, b.y_m) {
            problems.push(SceneProblem::OutsideWorkspace {
                key,
                x_m: b.x_m,
                y_m: b.y_m,
                workspace: ws,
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

impl fmt::Display for Role {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn problems_of(text: &str) -> Vec<SceneProblem> {
        match Scene::from_json_str(text, Path::new("t.json")) {
            Err(SceneError::Invalid { problems, .. }) => problems,
            other => panic!("expected invalid, got {other:?}"),
        }
    }

    #[test]
    fn minimal_scene_gets_defaults() {
        let s = Scene::from_json_str(
            r#"{"format":"isolate-scene/1","name":"a","bricks":[{"role":"interest","x":0,"y":0}]}"#,
            Path::new("t.json"),
        )
        .unwrap();
        assert_eq!(s.workspace, Workspace::default());
        assert_eq!(s.brick, BrickSpec::default());
        assert_eq!(s.bricks[0].level, 0);
    }

    #[test]
    fn round_trip_is_exact() {
        let mut s = Scene {
            name: "rt".into(),
            workspace: Workspace {
                x_m: [-0.2, 0.1],
                y_m: [-0.15, 0.15],
            },
            brick: BrickSpec::default(),
            bricks: vec![Brick::new(Role::Interest, 0.0123456789, -0.1)],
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
        let back = Scene::from_json_str(&text, Path::new("t.json")).unwrap();
        assert_eq!(s, back);
        assert_eq!(text, back.to_json_string());
    }

    #[test]
    fn every_problem_is_reported_at_once() {
        let p = problems_of(
            r#"{"format":"isolate-scene/1","name":"a","bricks":[{"role":"noise","x":1,"y":0,"colr":1}]}"#,
        );
        // unknown key, and (after the parse fails on it? no: unknown keys do not stop parsing)
        assert!(p
            .iter()
            .any(|p| matches!(p, SceneProblem::UnknownKey { key } if key == "bricks[0].colr")));
        assert!(p
            .iter()
            .any(|p| matches!(p, SceneProblem::InterestCount { count: 0, .. })));
        assert!(p.iter().any(
            |p| matches!(p, SceneProblem::OutsideWorkspace { key, .. } if key == "bricks[0]")
        ));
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
