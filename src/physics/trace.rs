//! A push step by step, for recordings that play the arm's motion back: the arm's joints and
//! the bricks' poses after every physics step (what [`World::start_trace`] keeps).

use glam::{Quat, Vec3};

use super::World;
use crate::robot::motion::Phase;
use crate::robot::JointAngles;

/// The state after one physics step.
#[derive(Clone, Debug, PartialEq)]
pub struct TraceStep {
    /// The world's simulated time after the step, seconds.
    pub time_s: f64,
    /// The phase of the push the arm was in; `None` while the scene settles (after the
    /// push, or after a brick was taken out by hand).
    pub phase: Option<Phase>,
    /// The arm's joints.
    pub joints: JointAngles,
    /// The bricks still in the scene whose pose differs from the one the trace last kept
    /// for them (the first step keeps every brick): scene index, centre in the world frame
    /// (metres) and `world_from_brick`. A sleeping brick is kept once.
    pub moved_bricks: Vec<(usize, Vec3, Quat)>,
    /// Bricks the trace had kept that are out of the scene now (they left it, or were
    /// taken out by hand), by scene index.
    pub gone_bricks: Vec<usize>,
}

/// What [`World::start_trace`] keeps, until [`World::take_trace`].
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct Trace {
    /// Every step, in order.
    pub steps: Vec<TraceStep>,
    /// Each brick's last kept pose, by scene index.
    last: Vec<Option<(Vec3, Quat)>>,
}

impl World {
    /// From now on keeps the state after every step (and after every move of the arm that
    /// is not stepped), until [`World::take_trace`]. Costs a copy of the moving bricks'
    /// poses a step.
    pub fn start_trace(&mut self) {
        self.trace = Some(Trace::default());
    }

    /// What was kept since [`World::start_trace`] or the last call (the trace goes on);
    /// empty when no trace was started.
    pub fn take_trace(&mut self) -> Vec<TraceStep> {
        match &mut self.trace {
            Some(trace) => std::mem::take(&mut trace.steps),
            None => Vec::new(),
        }
    }

    /// Keeps the current state, when tracing.
    pub(super) fn trace_step(&mut self, phase: Option<Phase>) {
        let Some(trace) = &mut self.trace else {
            return;
        };
        trace.last.resize(self.bricks.len(), None);
        let (mut moved_bricks, mut gone_bricks) = (Vec::new(), Vec::new());
        for (index, brick) in self.bricks.iter().enumerate() {
            let Some(body) = brick.body.and_then(|h| self.rapier.bodies.get(h)) else {
                if trace.last[index].take().is_some() {
                    gone_bricks.push(index);
                }
                continue;
            };
            let pose = (body.translation(), *body.rotation());
            if trace.last[index] != Some(pose) {
                trace.last[index] = Some(pose);
                moved_bricks.push((index, pose.0, pose.1));
            }
        }
        trace.steps.push(TraceStep {
            time_s: self.time_s,
            phase,
            joints: self.arm.pose,
            moved_bricks,
            gone_bricks,
        });
    }
}
