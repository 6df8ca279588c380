//! A push in a recording: its lines, the planner's reason, then the arm and the bricks at
//! every physics step, and the contacts.

use std::collections::BTreeMap;

use glam::{DQuat, Vec3};
use re_sdk::log::TimeColumn;
use re_sdk_types::archetypes::{Arrows3D, Clear, Points3D, TextLog, Transform3D};
use re_sdk_types::components::TextLogLevel;
use re_sdk_types::datatypes::Quaternion;

use super::{brick_path, kind_colour, quat, sdk, vec3, Recorder, MOVING_LINKS};
use crate::episode::{Manipulation, RecordedState};
use crate::record::RecordError;

/// A brick's poses during a push: times (s), translations and rotations.
type PoseColumns = (Vec<f64>, Vec<[f32; 3]>, Vec<Quaternion>);

impl Recorder<'_, '_> {
    /// Push `k` (1-based), from `before` (the state it was planned on): its lines, the
    /// planner's reason, then the arm and the bricks step by step, and the contacts.
    pub(super) fn push(
        &mut self,
        k: usize,
        before: &RecordedState,
        m: &Manipulation,
    ) -> Result<(), RecordError> {
        let rec = self.rec;
        let start_s = before.sim_time_s;
        self.at(k, start_s);
        let colour = kind_colour(m.kind);
        let push = &m.planned.push;
        let from = push.start_in_world;
        let to = push.end_in_world;
        rec.log(
            "world/push/planned",
            &Arrows3D::from_vectors([[to.x - from.x, to.y - from.y, 0.0]])
                .with_origins([[from.x, from.y, push.height_m]])
                .with_colors([colour])
                .with_labels([format!("push {k}: {}", m.kind)]),
        )
        .map_err(sdk)?;
        match &m.outcome.motion {
            Some(motion) if m.outcome.refused.is_none() => {
                let [a, b] = [motion.swept_from_m, motion.swept_to_m];
                rec.log(
                    "world/push/swept",
                    &Arrows3D::from_vectors([[b[0] - a[0], b[1] - a[1], 0.0]])
                        .with_origins([[a[0], a[1], 0.002]])
                        .with_colors([colour])
                        .with_radii([0.004]),
                )
                .map_err(sdk)?;
            }
            _ => rec.log("world/push/swept", &Clear::flat()).map_err(sdk)?,
        }
        rec.log("world/push/contacts", &Clear::flat())
            .map_err(sdk)?;
        let mut text = format!("push {k} ({}): {}", m.kind, m.planned.reason);
        if let Some(refused) = &m.outcome.refused {
            text.push_str(&format!("; refused: {refused}"));
        }
        let parts = m.outcome.touched_by();
        if !parts.is_empty() {
            let names: Vec<&str> = parts.iter().map(|p| p.name()).collect();
            text.push_str(&format!("; touched by {}", names.join(", ")));
        }
        if let Some(hand) = m.removed_by_hand {
            text.push_str(&format!("; brick {hand} removed by hand"));
        }
        let level = if m.kind == "ok" {
            TextLogLevel::INFO
        } else {
            TextLogLevel::WARN
        };
        rec.log("log/planner", &TextLog::new(text).with_level(level))
            .map_err(sdk)?;
        if let Some(trace) = &m.trace {
            self.trace(k, start_s, before, m, trace)?;
        }
        Ok(())
    }

    fn trace(
        &mut self,
        k: usize,
        start_s: f64,
        before: &RecordedState,
        m: &Manipulation,
        trace: &[crate::physics::TraceStep],
    ) -> Result<(), RecordError> {
        let rec = self.rec;
        if trace.is_empty() {
            return Ok(());
        }
        let times: Vec<f64> = trace.iter().map(|s| s.time_s).collect();
        // The arm: each moving link's transform at every step.
        if self.robot.is_some() {
            let mut per_link: Vec<(Vec<[f32; 3]>, Vec<Quaternion>)> =
                vec![(Vec::new(), Vec::new()); MOVING_LINKS.len()];
            for step in trace {
                for (j, t) in self.joint_transforms(&step.joints) {
                    per_link[j].0.push(vec3(t.translation));
                    per_link[j].1.push(quat(DQuat::from_mat3(&t.matrix3)));
                }
            }
            for (j, (translations, rotations)) in per_link.into_iter().enumerate() {
                if translations.len() != times.len() {
                    continue;
                }
                self.send_poses(
                    &self.links[MOVING_LINKS[j]],
                    k,
                    times.clone(),
                    translations,
                    rotations,
                )?;
            }
        }
        // The bricks: each one's pose whenever it moved.
        let mut moves: BTreeMap<usize, PoseColumns> = BTreeMap::new();
        let mut last: BTreeMap<usize, Vec3> = before
            .snapshot
            .bricks
            .iter()
            .map(|b| (b.index, b.p_in_world))
            .collect();
        let mut contacts = m.outcome.contacts.iter().peekable();
        let mut touched: Vec<([f32; 3], String)> = Vec::new();
        for step in trace {
            for &(index, p, q) in &step.moved_bricks {
                let e = moves.entry(index).or_default();
                e.0.push(step.time_s);
                e.1.push(p.to_array());
                e.2.push(Quaternion::from_xyzw(q.to_array()));
                last.insert(index, p);
            }
            for &gone in &step.gone_bricks {
                self.at(k, step.time_s);
                rec.log(brick_path(gone), &Clear::recursive())
                    .map_err(sdk)?;
                self.shown.remove(&gone);
            }
            // The contacts that began by this step, where their brick was then.
            let mut new_contact = false;
            while let Some(c) = contacts.next_if(|c| start_s + c.at_s as f64 <= step.time_s + 1e-9)
            {
                let p = last.get(&c.brick).copied().unwrap_or(Vec3::ZERO);
                touched.push((
                    p.to_array(),
                    format!("{} -> brick {}", c.part.name(), c.brick),
                ));
                new_contact = true;
            }
            if new_contact {
                self.at(k, step.time_s);
                rec.log(
                    "world/push/contacts",
                    &Points3D::new(touched.iter().map(|(p, _)| *p))
                        .with_labels(touched.iter().map(|(_, l)| l.clone()))
                        .with_radii([0.006])
                        .with_colors([kind_colour(m.kind)]),
                )
                .map_err(sdk)?;
            }
        }
        for (index, (times, translations, rotations)) in moves {
            self.send_poses(&brick_path(index), k, times, translations, rotations)?;
        }
        Ok(())
    }

    /// Poses of one entity at the steps of push `k`: its transform at each time.
    fn send_poses(
        &self,
        path: &str,
        k: usize,
        times: Vec<f64>,
        translations: Vec<[f32; 3]>,
        rotations: Vec<Quaternion>,
    ) -> Result<(), RecordError> {
        let n = times.len();
        self.rec
            .send_columns(
                path,
                [
                    TimeColumn::new_sequence("push", vec![k as i64; n]),
                    TimeColumn::new_duration_secs("sim_time_s", times),
                ],
                Transform3D::update_fields()
                    .with_many_translation(translations)
                    .with_many_quaternion(rotations)
                    .columns_of_unit_batches()
                    .map_err(sdk)?,
            )
            .map_err(sdk)
    }
}
