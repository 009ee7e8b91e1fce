//! Tunable numbers of a step: distances, speeds, timeouts, retries.
use serde::Serialize;

#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StepTuning {
    /// How far the released end backs away along its base axis (m).
    pub retreat_distance: f64,
    /// How far out along the target axis the approach starts (m).
    pub approach_distance: f64,
    /// Peak linear speed and acceleration of retreat and approach (m/s, m/s²).
    pub cartesian_speed: f64,
    pub cartesian_acceleration: f64,
    /// Peak angular speed and acceleration of retreat and approach (rad/s, rad/s²).
    pub angular_speed: f64,
    pub angular_acceleration: f64,
    /// Least distance a link keeps from every solid and every non-neighbouring link (m).
    pub clearance_margin: f64,
    /// Length of each end link next to its magnet face left out of the
    /// clearance check beyond the link's radius, so the face may touch its plate (m).
    pub face_standoff: f64,
    /// Longest retreat or approach accepted (s); a longer one is crawling past a singularity.
    pub max_cartesian_duration_s: f64,
    /// Fraction of the joint velocity and acceleration limits a transfer, a retreat
    /// or an approach may be planned with.
    pub joint_limit_fraction: f64,
    /// Longest wait for an unlatch confirmation (s).
    pub release_timeout_s: f64,
    /// Longest wait for a latch confirmation per attempt (s).
    pub latch_timeout_s: f64,
    /// The swing end has settled for latching when every measured joint is
    /// this close to its setpoint at rest (rad): a tracking backend lags at
    /// the end of the approach, and a latch welds the end where it is.
    pub latch_settle_rad: f64,
    /// Longest wait for that settling before the magnet is energised anyway
    /// (s); the capture envelope then decides.
    pub latch_settle_timeout_s: f64,
    /// Latch attempts before the goal is aborted.
    pub latch_attempts: u32,
    /// Time spent in double support before the support swap (s).
    pub double_support_dwell_s: f64,
    /// The hold test of a new latch, before the old support may let go: the setpoint
    /// pulls the new end this far back along its base axis (m; 0: no test) ...
    pub hold_test_pull_m: f64,
    /// ... over this ramp (s), and out of it again over the same ramp ...
    pub hold_test_ramp_s: f64,
    /// ... holding the pull this long (s), the latch sensor confirming throughout.
    pub hold_test_hold_s: f64,
    /// The share of the latch's rating (`latch_load::LATCH_RATING`) the pull may load
    /// the new latch with, as the backend's measured joint efforts tell it: the pull
    /// grows no further once it is reached.
    pub hold_test_rating_share: f64,
    /// Time to decelerate to a hold on stop (s).
    pub stop_time_s: f64,
    /// Feedback older than this holds the trajectory (s): the clock of the
    /// motion stops and the setpoint stays where it is until the backend
    /// answers again, then the clock ramps back up over the stop ramp. A
    /// backend answers each setpoint within a period (its tick and the
    /// one-way latency are a fraction of it), so ten periods without an
    /// answer at 1 kHz is a backend that is not running (stalled, stopped,
    /// starved), not jitter; by then the setpoint has gone at most 10 ms at
    /// the planned speed (8 mrad at 0.8 rad/s) past where the arm was last
    /// seen: far inside the tracking bound, and less than the motors pull
    /// without saturating. Without it the setpoint ran on until the loss
    /// bound (0.5 s), to 0.9 rad ahead of a stalled arm.
    pub feedback_late_s: f64,
    /// Rolls about the target axis tried when planning (evenly spaced).
    pub roll_candidates: usize,
    /// Values of the locked support-side joint tried when planning.
    pub lock_candidates: usize,
    /// The transfer search's budget: iterations of RRT-Connect per step,
    /// the same for a step that succeeds and one refused.
    pub transfer_iterations: usize,
    /// Longest extension of a search tree in one iteration (rad, Euclidean).
    pub transfer_extend_rad: f64,
    /// Largest motion of any link point between two checked samples of a
    /// transfer edge (m): samples keep the margin plus half of it.
    pub transfer_check_step_m: f64,
    /// Cheapest goal configurations whose straight edge is tried before the search.
    pub direct_goals: usize,
    /// Random shortcuts tried on a found transfer before the greedy pass.
    pub shortcut_tries: usize,
    /// Reached goals whose approach (or strand check) is tried before the
    /// step is refused: each costs a rehearsed Cartesian track.
    pub goal_tries: usize,
}

impl StepTuning {
    /// The tuning armd runs with unless told otherwise.
    pub const DEFAULT: StepTuning = StepTuning {
        retreat_distance: 0.05,
        approach_distance: 0.05,
        cartesian_speed: 0.08,
        cartesian_acceleration: 0.3,
        angular_speed: 0.5,
        angular_acceleration: 1.0,
        clearance_margin: 0.01,
        face_standoff: 0.02,
        max_cartesian_duration_s: 20.0,
        joint_limit_fraction: 0.8,
        release_timeout_s: 1.0,
        latch_timeout_s: 0.5,
        latch_settle_rad: 1e-3,
        latch_settle_timeout_s: 1.0,
        latch_attempts: 3,
        double_support_dwell_s: 0.1,
        hold_test_pull_m: 0.004,
        hold_test_ramp_s: 0.1,
        hold_test_hold_s: 0.2,
        hold_test_rating_share: 0.5,
        stop_time_s: 0.3,
        feedback_late_s: 0.010,
        roll_candidates: 12,
        lock_candidates: 12,
        transfer_iterations: 1500,
        transfer_extend_rad: 0.5,
        transfer_check_step_m: 0.01,
        direct_goals: 24,
        shortcut_tries: 40,
        goal_tries: 48,
    };
}

impl Default for StepTuning {
    fn default() -> Self {
        StepTuning::DEFAULT
    }
}
