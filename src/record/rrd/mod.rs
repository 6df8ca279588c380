//! The recordings themselves, made with the rerun SDK (the `rerun` feature): the file's
//! writer, the scene and every state here, each push and its steps in `push.rs`.

mod push;

use std::collections::{BTreeMap, BTreeSet};
use std::sync::Mutex;

use glam::{DAffine3, DQuat, Mat3, Quat, Vec3};
use re_sdk::external::re_log_encoding::{self, Encoder};
use re_sdk::log::LogMsg;
use re_sdk::RecordingStream;
use re_sdk_types::archetypes::{
    AnnotationContext, Boxes2D, Boxes3D, Clear, Cylinders3D, DepthImage, Image, Pinhole, Scalars,
    SegmentationImage, TextDocument, Transform3D, ViewCoordinates,
};
use re_sdk_types::components::{self, FillMode, ImageFormat, MediaType};
use re_sdk_types::datatypes::{ChannelDatatype, Mat3x3, Quaternion, Rgba32};

use super::{EpisodeLog, RecordError};
use crate::episode::RecordedState;
use crate::render::{View, ID_FIRST_BRICK, ID_ROBOT_FIRST, ID_TABLE};
use crate::robot::urdf::{part_in_link, to_urdf, urdf_link_frames, LINK_PARENTS};
use crate::robot::{JointAngles, Part, Shape, Youbot, PARTS};
use crate::scene::snapshot::Snapshot;
use crate::scene::Role;

fn sdk(e: impl std::error::Error + 'static) -> RecordError {
    RecordError::Rerun(crate::error::chain_text(&e))
}

/// The one encoder of a file and the recordings waiting for those before them.
pub(super) struct Writer<W: std::io::Write> {
    state: Mutex<State<W>>,
}

struct State<W: std::io::Write> {
    encoder: Encoder<W>,
    /// The next index to encode.
    next: usize,
    /// Added out of order: `None` for one skipped.
    waiting: BTreeMap<usize, Option<Vec<LogMsg>>>,
}

impl<W: std::io::Write> State<W> {
    fn put(&mut self, index: usize, messages: Option<Vec<LogMsg>>) -> Result<(), RecordError> {
        self.waiting.insert(index, messages);
        while let Some(messages) = self.waiting.remove(&self.next) {
            for m in messages.iter().flatten() {
                self.encoder.append(m).map_err(sdk)?;
            }
            self.next += 1;
        }
        Ok(())
    }
}

impl<W: std::io::Write> Writer<W> {
    /// Encodes into `write` as the recordings come (the stream's header now).
    pub(super) fn new(write: W) -> Result<Writer<W>, RecordError> {
        let encoder = Encoder::new_eager(
            re_log_encoding::CrateVersion::LOCAL,
            re_log_encoding::EncodingOptions::PROTOBUF_COMPRESSED,
            write,
        )
        .map_err(sdk)?;
        Ok(Writer {
            state: Mutex::new(State {
                encoder,
                next: 0,
                waiting: BTreeMap::new(),
            }),
        })
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, State<W>> {
        self.state
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    pub(super) fn add(&self, index: usize, log: &EpisodeLog<'_>) -> Result<(), RecordError> {
        let messages = episode_messages(log)?;
        self.lock().put(index, Some(messages))
    }

    pub(super) fn skip(&self, index: usize) -> Result<(), RecordError> {
        self.lock().put(index, None)
    }

    pub(super) fn finish(self) -> Result<W, RecordError> {
        let mut state = self
            .state
            .into_inner()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        // Whatever waits behind a missing index goes in, in order.
        let waiting = std::mem::take(&mut state.waiting);
        for messages in waiting.into_values().flatten() {
            for m in &messages {
                state.encoder.append(m).map_err(sdk)?;
            }
        }
        state.encoder.finish().map_err(sdk)?;
        state.encoder.into_inner().map_err(sdk)
    }
}

/// One episode's recording, as the SDK's messages.
fn episode_messages(log: &EpisodeLog<'_>) -> Result<Vec<LogMsg>, RecordError> {
    let id = log.recording_id();
    let (rec, storage) = re_sdk::RecordingStreamBuilder::new("isolate")
        .recording_id(id.clone())
        .recording_name(id)
        // Its name and start (wall-clock) time, which an explicit id leaves out.
        .send_properties(true)
        .memory()
        .map_err(sdk)?;
    // Wall-clock time is not part of what happened.
    rec.set_log_time_enabled(false);
    Recorder::new(&rec, log)?.all()?;
    rec.flush_blocking().map_err(sdk)?;
    Ok(storage.take())
}

/// An sRGB colour of a linear one.
fn srgb(linear: [f32; 3]) -> Rgba32 {
    let c = linear.map(|c| (crate::robot::srgb_from_linear(c) * 255.0).round() as u8);
    Rgba32::from_rgb(c[0], c[1], c[2])
}

/// The colour a role is drawn in: the segmentation's and the 3D boxes'.
fn role_colour(role: Role) -> Rgba32 {
    match role {
        Role::Interest => Rgba32::from_rgb(40, 190, 60),
        Role::Noise => Rgba32::from_rgb(50, 100, 235),
        Role::Distractor => Rgba32::from_rgb(230, 60, 40),
    }
}

/// The colour of a push's outcome.
fn kind_colour(kind: &str) -> Rgba32 {
    match kind {
        "ok" => Rgba32::from_rgb(40, 200, 80),
        "empty" => Rgba32::from_rgb(160, 160, 160),
        "lost" => Rgba32::from_rgb(245, 150, 30),
        "missed" => Rgba32::from_rgb(235, 215, 40),
        _ => Rgba32::from_rgb(230, 40, 40),
    }
}

fn role_name(role: Role) -> &'static str {
    match role {
        Role::Interest => "interest",
        Role::Noise => "noise",
        Role::Distractor => "distractor",
    }
}

fn brick_path(index: usize) -> String {
    format!("world/bricks/{index:02}")
}

fn quat(q: DQuat) -> Quaternion {
    let q = q.normalize();
    Quaternion::from_xyzw([q.x as f32, q.y as f32, q.z as f32, q.w as f32])
}

fn vec3(v: glam::DVec3) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}

/// A transform of a rigid `DAffine3`.
fn transform(t: &DAffine3) -> Transform3D {
    let r = DQuat::from_mat3(&t.matrix3);
    Transform3D::from_translation_rotation(vec3(t.translation), quat(r))
}

/// Where each URDF link's entity is: `world/robot/base_link/arm_link_0/...`.
fn link_paths() -> BTreeMap<&'static str, String> {
    let mut paths: BTreeMap<&'static str, String> = BTreeMap::new();
    for (link, parent) in LINK_PARENTS {
        let path = match parent {
            None => "world/robot".to_string(),
            Some(p) => format!("{}/{link}", paths[p]),
        };
        paths.insert(link, path);
    }
    paths
}

/// The five links that move, each child of its joint.
const MOVING_LINKS: [&str; 5] = [
    "arm_link_1",
    "arm_link_2",
    "arm_link_3",
    "arm_link_4",
    "arm_link_5",
];

struct Recorder<'r, 'a> {
    rec: &'r RecordingStream,
    log: &'r EpisodeLog<'a>,
    robot: Option<Youbot>,
    links: BTreeMap<&'static str, String>,
    /// Bricks drawn now.
    shown: BTreeSet<usize>,
    noise_at_start: usize,
}

impl<'r, 'a> Recorder<'r, 'a> {
    fn new(rec: &'r RecordingStream, log: &'r EpisodeLog<'a>) -> Result<Self, RecordError> {
        let first = &log.states[0].snapshot;
        Ok(Recorder {
            rec,
            log,
            robot: first.robot.map(|r| Youbot::new(r.placement)),
            links: link_paths(),
            shown: BTreeSet::new(),
            noise_at_start: first.count(Role::Noise),
        })
    }

    fn at(&self, push: usize, sim_time_s: f64) {
        self.rec.set_time_sequence("push", push as i64);
        self.rec.set_time(
            "sim_time_s",
            std::time::Duration::from_secs_f64(sim_time_s.max(0.0)),
        );
    }

    fn all(&mut self) -> Result<(), RecordError> {
        self.statics()?;
        for (k, state) in self.log.states.iter().enumerate() {
            if k > 0 {
                if let Some(m) = self.log.manipulations.get(k - 1) {
                    self.push(k, &self.log.states[k - 1], m)?;
                }
            }
            self.state(k, state)?;
        }
        Ok(())
    }

    /// What does not change: the axes, the annotation context, the table, the robot's
    /// shapes and fixed joints, the cameras, the URDF.
    fn statics(&mut self) -> Result<(), RecordError> {
        let rec = self.rec;
        let first = &self.log.states[0];
        rec.log_static("world", &ViewCoordinates::RIGHT_HAND_Z_UP())
            .map_err(sdk)?;
        rec.log_static("world", &self.annotation_context(&first.snapshot))
            .map_err(sdk)?;
        let table = first.snapshot.table_m();
        let [cx, cy] = table.centre_m();
        let [w, d] = table.size_m();
        rec.log_static(
            "world/table",
            &Boxes3D::from_centers_and_half_sizes(
                [(cx as f32, cy as f32, -0.025)],
                [(0.5 * w as f32, 0.5 * d as f32, 0.025)],
            )
            .with_class_ids([ID_TABLE as u16])
            .with_fill_mode(FillMode::Solid),
        )
        .map_err(sdk)?;
        if let Some(robot) = self.robot {
            rec.log_static(
                "urdf",
                &TextDocument::new(to_urdf(robot.placement()))
                    .with_media_type(MediaType::plain_text()),
            )
            .map_err(sdk)?;
            let home = robot.home_pose();
            let frames = urdf_link_frames(&robot, &home);
            let frame = |name: &str| frames.iter().find(|(n, _)| *n == name).map(|(_, f)| *f);
            for (link, parent) in LINK_PARENTS {
                let (Some(parent), false) = (parent, MOVING_LINKS.contains(&link)) else {
                    continue;
                };
                if let (Some(p), Some(c)) = (frame(parent), frame(link)) {
                    rec.log_static(self.links[link].as_str(), &transform(&(p.inverse() * c)))
                        .map_err(sdk)?;
                }
            }
            for part in PARTS {
                self.log_part_shape(part)?;
            }
        }
        for view in &first.views.views {
            let c = &view.camera;
            let path = format!("world/cameras/{}", c.name);
            let m = c.world_from_camera();
            let rotation = Mat3::from_mat4(m);
            rec.log_static(
                path.as_str(),
                &Transform3D::from_translation_mat3x3(
                    m.w_axis.truncate().to_array(),
                    Mat3x3::from(rotation.to_cols_array()),
                ),
            )
            .map_err(sdk)?;
            // rerun's matrix is column-major; ours is row-major.
            let k = c.k;
            rec.log_static(
                path.as_str(),
                &Pinhole::new([
                    [k[0][0], k[1][0], k[2][0]],
                    [k[0][1], k[1][1], k[2][1]],
                    [k[0][2], k[1][2], k[2][2]],
                ])
                .with_resolution([c.width_px as f32, c.height_px as f32])
                .with_camera_xyz(components::ViewCoordinates::RDF),
            )
            .map_err(sdk)?;
        }
        Ok(())
    }

    fn annotation_context(&self, first: &Snapshot) -> AnnotationContext {
        let mut classes: Vec<(u16, String, Rgba32)> = vec![
            (0, "background".into(), Rgba32::from_rgb(0, 0, 0)),
            (
                ID_TABLE as u16,
                "table".into(),
                Rgba32::from_rgb(150, 140, 120),
            ),
        ];
        for b in &first.bricks {
            let label = match b.role {
                Role::Interest => "interest".to_string(),
                role => format!("{} {}", role_name(role), b.index),
            };
            classes.push((
                (ID_FIRST_BRICK as usize + b.index) as u16,
                label,
                role_colour(b.role),
            ));
        }
        for part in PARTS {
            classes.push((
                (ID_ROBOT_FIRST as usize + part.index()) as u16,
                part.name().to_string(),
                srgb(part.colour()),
            ));
        }
        AnnotationContext::new(
            classes
                .iter()
                .map(|(id, label, colour)| (*id, label.as_str(), *colour)),
        )
    }

    fn log_part_shape(&self, part: Part) -> Result<(), RecordError> {
        let (shape, offset, rotation) = part_in_link(part);
        let path = format!("{}/shape", self.links[part.name()]);
        let class = (ID_ROBOT_FIRST as usize + part.index()) as u16;
        let colour = srgb(part.colour());
        match shape {
            Shape::Box { half_m } => self.rec.log_static(
                path.as_str(),
                &Boxes3D::from_centers_and_half_sizes([vec3(offset)], [half_m.map(|h| h as f32)])
                    .with_quaternions([quat(rotation)])
                    .with_colors([colour])
                    .with_class_ids([class])
                    .with_fill_mode(FillMode::Solid),
            ),
            Shape::Cylinder {
                radius_m,
                half_length_m,
            } => self.rec.log_static(
                path.as_str(),
                &Cylinders3D::from_lengths_and_radii(
                    [2.0 * half_length_m as f32],
                    [radius_m as f32],
                )
                .with_centers([vec3(offset)])
                .with_quaternions([quat(rotation)])
                .with_colors([colour])
                .with_class_ids([class])
                .with_fill_mode(FillMode::Solid),
            ),
        }
        .map_err(sdk)
    }

    /// The five moving links' transforms (each in its parent) at joint angles `q`.
    fn joint_transforms(&self, q: &JointAngles) -> Vec<(usize, DAffine3)> {
        let Some(robot) = self.robot else {
            return Vec::new();
        };
        let frames = urdf_link_frames(&robot, q);
        let frame = |name: &str| frames.iter().find(|(n, _)| *n == name).map(|(_, f)| *f);
        MOVING_LINKS
            .iter()
            .enumerate()
            .filter_map(|(j, link)| {
                let parent = LINK_PARENTS.iter().find(|(l, _)| l == link)?.1?;
                Some((j, frame(parent)?.inverse() * frame(link)?))
            })
            .collect()
    }

    /// State `k`: the scene after push `k` (before the first, for 0).
    fn state(&mut self, k: usize, state: &RecordedState) -> Result<(), RecordError> {
        let rec = self.rec;
        self.at(k, state.sim_time_s);
        let snapshot = &state.snapshot;
        let standard = snapshot.brick_size_m;
        let present: BTreeSet<usize> = snapshot.bricks.iter().map(|b| b.index).collect();
        for gone in self.shown.difference(&present).copied().collect::<Vec<_>>() {
            rec.log(brick_path(gone), &Clear::recursive())
                .map_err(sdk)?;
            self.shown.remove(&gone);
        }
        for b in &snapshot.bricks {
            let path = brick_path(b.index);
            if self.shown.insert(b.index) {
                let half = b.size_or(standard) * 0.5;
                let label = match b.role {
                    Role::Interest => "interest".to_string(),
                    role => format!("{} {}", role_name(role), b.index),
                };
                rec.log(
                    path.as_str(),
                    &Boxes3D::from_half_sizes([half.to_array()])
                        .with_colors([role_colour(b.role)])
                        .with_class_ids([(ID_FIRST_BRICK as usize + b.index) as u16])
                        .with_labels([label])
                        .with_fill_mode(FillMode::Solid),
                )
                .map_err(sdk)?;
            }
            rec.log(
                path.as_str(),
                &brick_transform(b.p_in_world, b.world_from_brick),
            )
            .map_err(sdk)?;
        }
        if let Some(robot) = snapshot.robot {
            for (j, t) in self.joint_transforms(&robot.joints) {
                rec.log(self.links[MOVING_LINKS[j]].as_str(), &transform(&t))
                    .map_err(sdk)?;
            }
        }
        for view in &state.views.views {
            self.log_view(view)?;
        }
        if state.views.get("top").is_some() {
            self.log_regions(state)?;
        }
        // The paper's figures after push k.
        let noise_left = snapshot.count(Role::Noise);
        rec.log("metrics/noise_left", &Scalars::single(noise_left as f64))
            .map_err(sdk)?;
        let done = &self.log.manipulations[..k.min(self.log.manipulations.len())];
        let events: Vec<_> = done.iter().map(|m| m.events.clone()).collect();
        let figures = crate::metrics::episode_metrics(
            &events,
            self.noise_at_start,
            noise_left,
            done.iter().filter(|m| m.removed_by_hand.is_some()).count(),
            true,
            0.0,
        );
        rec.log(
            "metrics/robot_time_s",
            &Scalars::single(figures.robot_time_s),
        )
        .map_err(sdk)?;
        if k > 0 {
            rec.log("metrics/success_pct", &Scalars::single(figures.success_pct))
                .map_err(sdk)?;
            rec.log("metrics/failure_pct", &Scalars::single(figures.failure_pct))
                .map_err(sdk)?;
        }
        Ok(())
    }

    fn log_view(&self, view: &View) -> Result<(), RecordError> {
        let c = &view.camera;
        let size = [c.width_px, c.height_px];
        let path = format!("world/cameras/{}", c.name);
        let rgb: Vec<u8> = view
            .colour_rgba8
            .chunks_exact(4)
            .flat_map(|p| [p[0], p[1], p[2]])
            .collect();
        self.rec
            .log(format!("{path}/colour"), &Image::from_rgb24(rgb, size))
            .map_err(sdk)?;
        // As the ID PNGs: 16 bits, saturating.
        let ids: Vec<u8> = view
            .ids
            .iter()
            .flat_map(|&i| (i.min(u16::MAX as u32) as u16).to_le_bytes())
            .collect();
        self.rec
            .log(
                format!("{path}/ids"),
                &SegmentationImage::new(ids, ImageFormat::segmentation(size, ChannelDatatype::U16)),
            )
            .map_err(sdk)?;
        // As the depth PNGs: millimetres in 16 bits, 0 where nothing was drawn.
        let depth: Vec<u8> = view
            .depth_m
            .iter()
            .flat_map(|&d| ((d * 1000.0).round().clamp(0.0, u16::MAX as f32) as u16).to_le_bytes())
            .collect();
        self.rec
            .log(
                format!("{path}/depth"),
                &DepthImage::from_gray16(depth, size).with_meter(1000.0),
            )
            .map_err(sdk)?;
        Ok(())
    }

    fn log_regions(&self, state: &RecordedState) -> Result<(), RecordError> {
        let p = &state.perception;
        let regions: Vec<_> = p.interest.iter().chain(&p.noise).collect();
        let mins = regions
            .iter()
            .map(|r| [r.bbox_px[0] as f32, r.bbox_px[1] as f32]);
        let sizes = regions.iter().map(|r| {
            [
                (r.bbox_px[2] + 1 - r.bbox_px[0]) as f32,
                (r.bbox_px[3] + 1 - r.bbox_px[1]) as f32,
            ]
        });
        let labels = regions.iter().map(|r| match r.label {
            crate::vision::Label::Interest => "interest".to_string(),
            _ => format!(
                "noise: {} brick{}",
                r.bricks_estimate,
                if r.bricks_estimate == 1 { "" } else { "s" }
            ),
        });
        let colours = regions.iter().map(|r| match r.label {
            crate::vision::Label::Interest => role_colour(Role::Interest),
            _ => role_colour(Role::Noise),
        });
        self.rec
            .log(
                "world/cameras/top/regions",
                &Boxes2D::from_mins_and_sizes(mins, sizes)
                    .with_labels(labels)
                    .with_colors(colours),
            )
            .map_err(sdk)
    }
}

fn brick_transform(p: Vec3, q: Quat) -> Transform3D {
    Transform3D::from_translation_rotation(p.to_array(), Quaternion::from_xyzw(q.to_array()))
}
