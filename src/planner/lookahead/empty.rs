//! Empty pushes in a row: when the bricks the top view shows did not get fewer over
//! [`EMPTY_RUN_LIMIT`] pushes in a row, the planner stops repeating itself. Every approach
//! of that run (a push on the same line from the same side, whatever its length) is left
//! out until a push removes a brick, so the next push takes another brick or another side,
//! and with no other approach left the planner gives up and says why, instead of pushing
//! on to the episode's cap.

use glam::Vec2;

use super::geometry::Estimate;
use crate::physics::Push;

/// How many pushes in a row may leave as many bricks as they found before their approaches
/// are left out.
pub(super) const EMPTY_RUN_LIMIT: usize = 3;

/// Two pushes are one approach when their directions differ by less than this, degrees...
const SAME_SIDE_DEG: f32 = 20.0;
/// ...and their lines pass within this of each other (half a brick: the same brick),
/// metres.
const SAME_LINE_M: f32 = 0.016;

/// The pushes made since the last one that removed a brick, as the top view counts them.
#[derive(Debug, Default)]
pub(super) struct EmptyRun {
    /// The last push made and the bricks seen before it.
    last: Option<(Push, usize)>,
    /// The pushes in a row after which as many bricks were seen as before them.
    empty: Vec<Push>,
}

/// The bricks the estimates stand for (a stack counts each level).
pub(super) fn bricks_seen(estimates: &[Estimate]) -> usize {
    estimates.iter().map(|e| e.levels.max(1) as usize).sum()
}

impl EmptyRun {
    /// Takes in what the top view shows now, `seen` bricks, after the last push.
    pub(crate) fn observe(&mut self, seen: usize) {
        if let Some((push, before)) = self.last.take() {
            if seen >= before {
                self.empty.push(push);
            } else {
                self.empty.clear();
            }
        }
    }

    /// Notes the push about to be made, with `seen` bricks in view before it.
    pub(crate) fn made(&mut self, push: Push, seen: usize) {
        self.last = Some((push, seen));
    }

    /// Whether the run is long enough for its approaches to be left out.
    pub(crate) fn is_long(&self) -> bool {
        self.empty.len() >= EMPTY_RUN_LIMIT
    }

    /// The pushes in a row that removed nothing.
    pub(crate) fn len(&self) -> usize {
        self.empty.len()
    }

    /// Whether `push` repeats an approach of a long run (see [`EmptyRun::is_long`]).
    pub(crate) fn repeats(&self, push: &Push) -> bool {
        self.is_long() && self.empty.iter().any(|e| same_approach(e, push))
    }
}

/// Whether two pushes take the same line from the same side: directions within
/// [`SAME_SIDE_DEG`], each one's start within [`SAME_LINE_M`] of the other's line.
pub(super) fn same_approach(a: &Push, b: &Push) -> bool {
    let (da, db) = (a.direction(), b.direction());
    if da.dot(db) < SAME_SIDE_DEG.to_radians().cos() {
        return false;
    }
    let off_line = |p: Vec2, start: Vec2, dir: Vec2| (p - start).perp_dot(dir).abs();
    off_line(b.start_in_world, a.start_in_world, da) < SAME_LINE_M
        && off_line(a.start_in_world, b.start_in_world, db) < SAME_LINE_M
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_grows_while_nothing_is_removed_and_ends_when_a_brick_goes() {
        let push = Push::new(Vec2::new(0.0, 0.0), Vec2::new(0.1, 0.0));
        let mut run = EmptyRun::default();
        for k in 0..EMPTY_RUN_LIMIT {
            assert!(!run.repeats(&push), "after {k}");
            run.observe(5);
            run.made(push, 5);
        }
        run.observe(5);
        assert!(run.is_long() && run.repeats(&push));
        // Shorter, shifted 1 cm, from the same side: the same approach; the other side or
        // another line is not.
        let shorter = Push::new(Vec2::new(0.02, 0.01), Vec2::new(0.06, 0.01));
        assert!(run.repeats(&shorter));
        assert!(!run.repeats(&Push::new(Vec2::new(0.1, 0.0), Vec2::new(0.0, 0.0))));
        assert!(!run.repeats(&Push::new(Vec2::new(0.0, 0.03), Vec2::new(0.1, 0.03))));
        assert!(!run.repeats(&Push::new(Vec2::new(0.05, -0.05), Vec2::new(0.05, 0.05))));
        run.made(shorter, 5);
        run.observe(4);
        assert_eq!(run.len(), 0);
        assert!(!run.repeats(&push));
    }
}
