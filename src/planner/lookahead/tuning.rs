//! The lookahead's tuning: how many candidates it simulates, the margins it keeps, the
//! limits a prediction must keep and the weights it ranks by. Each default was chosen on
//! the development seeds (docs/planners-and-metrics.md); a caller may change any of them
//! ([`super::LookaheadPlanner::with_tuning`]) to study the planner, at the price of figures
//! no longer being the published ones.

/// The lookahead planner's tuning. [`LookaheadConfig::default`] is the tuning every
/// published figure was measured with.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LookaheadConfig {
    /// How many pushes that carry bricks out are simulated per decision.
    pub simulated_candidates: usize,
    /// How many repositioning pushes are simulated when no push carrying bricks out helps.
    pub simulated_repositioning: usize,
    /// Most candidates checked for executability per decision (each check plans the arm's
    /// motion).
    pub executability_checks: usize,
    /// Clearance kept between the fingers' corridor and the object of interest's outline,
    /// metres.
    pub interest_margin_m: f32,
    /// The same for the short pushes that bring one brick to where a push can take it out.
    pub reposition_margin_m: f32,
    /// Pushes at most this long may keep the reduced margin, metres.
    pub short_push_max_m: f32,
    /// A predicted move of the object of interest larger than this disqualifies a push, metres.
    pub interest_move_limit_m: f32,
    /// The same for a push that moves a brick touching the object of interest, metres.
    pub touching_interest_move_limit_m: f32,
    /// Cost to go of a noise brick out of the gripper's reach: a lost object to come, which
    /// the success formula counts as a failed manipulation, so worth more than the pushes a
    /// push out of the way saves (a push that takes a dozen bricks out and one out of reach
    /// does not pay).
    pub out_of_reach_cost: f32,
    /// The proxy counts a brick out of the workspace only once its centre is this far past the
    /// border, metres: a brick it sees just past may in truth stop just short (out of reach,
    /// perhaps, for good).
    pub proxy_border_margin_m: f64,
    /// A brick the proxy leaves within this of the edge of the reach counts as out of it,
    /// metres: for the same reason, and because a brick there can be pushed only outwards.
    pub proxy_reach_margin_m: f64,
    /// How many more candidates are simulated, of either aim, when the first ones predict
    /// nothing that helps.
    pub simulated_second_chance: usize,
    /// How many of the best are simulated again with the estimates perturbed, to choose by
    /// the worst case.
    pub robust_checks: usize,
    /// How far the estimates are shifted for that, metres: about a perception error.
    pub robust_shift_m: f32,
    /// How far they are turned for that, degrees.
    pub robust_turn_deg: f64,
    /// A finger that overlaps a brick by less than this grazes it, metres: it may turn it aside
    /// as easily as push it (and, turned aside, perhaps out of reach).
    pub graze_overlap_m: f32,
    /// Robot seconds a push predicted to remove nothing is charged on top of its own when
    /// pushes are ranked: such a push is an empty manipulation to come, which the paper's
    /// failure formula counts, so it must save that much more than one that removes a brick.
    pub empty_penalty_s: f32,
    /// First pushes of two-push plans followed in the proxy.
    pub plan_beam: usize,
    /// Second pushes simulated after each first.
    pub plan_second: usize,
    /// An interest region smaller than this share of a brick's area is a sliver under a stack,
    /// not a place to trust.
    pub sliver_share: f32,
    /// Most pushes of a brick near a border straight out over it simulated when nothing
    /// else is left, before the planner gives up.
    pub simulated_last_resort: usize,
    /// A chosen push is simulated once more at this finer step before it is made, and
    /// refused if the object of interest moves there (`None`: not confirmed), seconds.
    pub confirmation_dt_s: Option<f32>,
    /// An object of interest seen with less than this share of a brick's top area (and
    /// more than `sliver_share`) is taken to lie partly under a brick: the keep-out around
    /// it grows by the width hidden.
    pub partly_hidden_share: f32,
}

impl Default for LookaheadConfig {
    fn default() -> Self {
        Self {
            simulated_candidates: 6,
            simulated_repositioning: 4,
            executability_checks: 60,
            interest_margin_m: 0.006,
            reposition_margin_m: 0.004,
            short_push_max_m: 0.08,
            interest_move_limit_m: 0.004,
            touching_interest_move_limit_m: 0.003,
            out_of_reach_cost: 30.0,
            proxy_border_margin_m: 0.008,
            proxy_reach_margin_m: 0.02,
            simulated_second_chance: 10,
            robust_checks: 3,
            robust_shift_m: 0.003,
            robust_turn_deg: 8.0,
            graze_overlap_m: 0.012,
            empty_penalty_s: 10.0,
            plan_beam: 3,
            plan_second: 5,
            sliver_share: 0.4,
            simulated_last_resort: 8,
            confirmation_dt_s: Some(1.0 / 120.0),
            partly_hidden_share: 0.8,
        }
    }
}
