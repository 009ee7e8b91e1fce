//! How the physics model is tuned, with defaults and where they come from;
//! the masses are the arm model's (`inchworm_kinematics::link_mass`).
use inchworm_kinematics::{ArmModel, LinkMass, JOINTS};
use inchworm_planner::latch_load::{LATCH_RATING, MOTOR_TORQUE_RATING_NM};

/// Tuning and physical constants of [`crate::PhysicsBackend`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhysicsOptions {
    /// Gravity in the world frame (m/s^2); zero in orbit, the default.
    pub gravity: [f64; 3],
    /// Fixed internal step (ns); at most 1 ms.
    pub step_ns: u64,
    /// Motor stiffness per joint (N m/rad).
    pub stiffness: [f64; JOINTS],
    /// Motor damping per joint (N m s/rad).
    pub damping: [f64; JOINTS],
    /// Motor torque limit per joint (N m).
    pub torque_limit: [f64; JOINTS],
    /// Largest force a latched magnet holds before it lets go (N).
    pub holding_force_n: f64,
    /// Largest torque a latched magnet holds before it lets go (N m).
    pub holding_torque_nm: f64,
    /// Per end, the share of those holding limits its magnet has (1: all of it; less:
    /// a weak magnet, `armsim --inject weak-magnet:end=E`).
    pub holding_share: [f64; 2],
    /// A joint further than this from its reference is a tracking fault (rad).
    pub tracking_fault_rad: f64,
    /// Solver iterations per step (rapier's substeps).
    pub solver_iterations: usize,
    /// Projected Gauss-Seidel iterations inside each substep.
    pub pgs_iterations: usize,
    /// Start each step's joint solve from the last step's impulses.
    pub warmstart_joints: bool,
}

impl PhysicsOptions {
    /// Default stiffness: 2000 N m/rad, so that the 1.3 N m the whole arm
    /// needs at 2 rad/s^2 about joint 1 (about 0.65 kg m^2) costs under 1 mrad.
    pub const DEFAULT_STIFFNESS: f64 = 2000.0;
    /// Default damping: 100 N m s/rad (zeta about 1.4 about joint 1).
    pub const DEFAULT_DAMPING: f64 = 100.0;
    /// Default torque limit: the motors' rating the planner plans against
    /// (30 N m, the peak of a compact harmonic-drive joint).
    pub const DEFAULT_TORQUE_LIMIT: f64 = MOTOR_TORQUE_RATING_NM;
    /// Default holding force: the latch's rating (300 N, an electromagnet
    /// holding about 30 kg-force, a 40 mm holding magnet's), far above what
    /// 30 N m motors can pull on a 0.3 m lever (100 N), so motion never breaks
    /// a latch; the planner's latch-load rule plans against the same number.
    pub const DEFAULT_HOLDING_FORCE: f64 = LATCH_RATING.force_n;
    /// Default holding torque: 120 N m, four motors' torque limit: saturated
    /// joints load the latch with the sum of their torques (two saturated
    /// joints were measured at 60 N m), so motion alone never twists a latch
    /// off; a load from outside can.
    pub const DEFAULT_HOLDING_TORQUE: f64 = LATCH_RATING.torque_nm;
    /// The share of the holding limits `--inject weak-magnet` leaves a magnet.
    pub const WEAK_MAGNET_SHARE: f64 = inchworm_kinematics::WEAK_MAGNET_SHARE;
    /// Default tracking fault bound: 0.2 rad.
    pub const DEFAULT_TRACKING_FAULT: f64 = 0.2;
}

impl Default for PhysicsOptions {
    fn default() -> PhysicsOptions {
        PhysicsOptions {
            gravity: [0.0; 3],
            step_ns: 1_000_000,
            stiffness: [Self::DEFAULT_STIFFNESS; JOINTS],
            damping: [Self::DEFAULT_DAMPING; JOINTS],
            torque_limit: [Self::DEFAULT_TORQUE_LIMIT; JOINTS],
            holding_force_n: Self::DEFAULT_HOLDING_FORCE,
            holding_torque_nm: Self::DEFAULT_HOLDING_TORQUE,
            holding_share: [1.0; 2],
            tracking_fault_rad: Self::DEFAULT_TRACKING_FAULT,
            // Seven joints in a chain, maximal coordinates. Measured on a
            // 3.6 s quintic over every joint (README, "The physics backend"):
            // 32 substeps of one iteration track within 3.2 mrad at 197 us a
            // step; 4 substeps of 16 iterations, warm-started, within 2.8 mrad
            // at 94 us (4 x 8: 5.4 mrad at 60 us, but a held arm still creeps
            // 3 mrad/s; 4 x 1 cold: 32 mrad).
            solver_iterations: 4,
            pgs_iterations: 16,
            warmstart_joints: true,
        }
    }
}

/// Mass and inertia of each of the 8 bodies: body 0 is end 0's housing
/// (before joint 1), body k the link joint k turns, from the arm model
/// (`ArmModel::link_masses`); body 0 mirrors body 7, the arm being symmetric.
pub fn body_masses(arm: &ArmModel) -> [LinkMass; JOINTS + 1] {
    std::array::from_fn(|body| {
        if body == 0 {
            arm.link_masses[JOINTS - 1]
        } else {
            arm.link_masses[body - 1]
        }
    })
}
