//! The lookahead's tuning: how many candidates it simulates, the margins it keeps, the
//! limits a prediction must keep and the weights it ranks by. Each was chosen on the
//! development seeds (docs/planners-and-metrics.md) and is used only by the lookahead.

/// How many pushes that carry bricks out are simulated per decision.
pub(super) const SIMULATED_CANDIDATES: usize = 6;
/// How many repositioning pushes are simulated when no push carrying bricks out helps.
pub(super) const SIMULATED_REPOSITIONING: usize = 4;
/// Most candidates checked for executability per decision (each check plans the arm's
/// motion).
pub(super) const EXECUTABILITY_CHECKS: usize = 60;
/// Clearance kept between the fingers' corridor and the object of interest's outline,
/// metres.
pub(super) const INTEREST_MARGIN_M: f32 = 0.006;
/// The same for the short pushes that bring one brick to where a push can take it out.
pub(super) const REPOSITION_MARGIN_M: f32 = 0.004;
/// Pushes at most this long may keep the reduced margin, metres.
pub(super) const SHORT_PUSH_MAX_M: f32 = 0.08;
/// A predicted move of the object of interest larger than this disqualifies a push, metres.
pub(super) const INTEREST_MOVE_LIMIT_M: f32 = 0.004;
/// The same for a push that moves a brick touching the object of interest, metres.
pub(super) const TOUCHING_INTEREST_MOVE_LIMIT_M: f32 = 0.003;
/// Cost to go of a noise brick out of the gripper's reach: a lost object to come, which
/// the success formula counts as a failed manipulation, so worth more than the pushes a
/// push out of the way saves (a push that takes a dozen bricks out and one out of reach
/// does not pay).
pub(super) const OUT_OF_REACH_COST: f32 = 30.0;
/// The proxy counts a brick out of the workspace only once its centre is this far past the
/// border, metres: a brick it sees just past may in truth stop just short (out of reach,
/// perhaps, for good).
pub(super) const PROXY_BORDER_MARGIN_M: f64 = 0.008;
/// A brick the proxy leaves within this of the edge of the reach counts as out of it,
/// metres: for the same reason, and because a brick there can be pushed only outwards.
pub(super) const PROXY_REACH_MARGIN_M: f64 = 0.02;
/// How many more candidates are simulated, of either aim, when the first ones predict
/// nothing that helps.
pub(super) const SIMULATED_SECOND_CHANCE: usize = 10;
/// How many of the best are simulated again with the estimates perturbed, to choose by
/// the worst case.
pub(super) const ROBUST_CHECKS: usize = 3;
/// How far the estimates are shifted for that, metres: about a perception error.
pub(super) const ROBUST_SHIFT_M: f32 = 0.003;
/// How far they are turned for that, degrees.
pub(super) const ROBUST_TURN_DEG: f64 = 8.0;
/// A finger that overlaps a brick by less than this grazes it, metres: it may turn it aside
/// as easily as push it (and, turned aside, perhaps out of reach).
pub(super) const GRAZE_OVERLAP_M: f32 = 0.012;
/// Robot seconds a push predicted to remove nothing is charged on top of its own when
/// pushes are ranked: such a push is an empty manipulation to come, which the paper's
/// failure formula counts, so it must save that much more than one that removes a brick.
pub(super) const EMPTY_PENALTY_S: f32 = 10.0;
/// First pushes of two-push plans followed in the proxy.
pub(super) const PLAN_BEAM: usize = 3;
/// Second pushes simulated after each first.
pub(super) const PLAN_SECOND: usize = 5;
/// An interest region smaller than this share of a brick's area is a sliver under a stack,
/// not a place to trust.
pub(super) const SLIVER_SHARE: f32 = 0.4;
