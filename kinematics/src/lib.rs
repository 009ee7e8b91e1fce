//! Pure kinematics of the Inchworm walking arm.
//!
//! No I/O on the per-tick paths, no clocks, no allocation in `Chain::fk`,
//! `solve_closed_form`, `solve_nearest`, or segment evaluation.
//!
//! Joint vectors are always in *model* numbering: index 0 is joint 1 (next to
//! end 0), index 6 is joint 7 (next to end 1). A [`Chain`] knows which end is
//! its base and maps internally.

pub mod bounds;
pub mod capture;
pub mod cartesian;
pub mod chain;
pub mod collision;
pub mod electromagnet;
pub mod error;
pub mod fingerprint;
pub mod ik_closed_form;
pub mod ik_numeric;
mod ik_reduced;
pub mod link_mass;
pub mod model;
pub mod path_timing;
pub mod quintic;

pub mod solids;
pub mod span;
mod transform;
mod trig;
pub mod urdf;
pub mod world;

pub use capture::{capture_offset, capturing_base, CaptureOffset};
pub use cartesian::{CartesianLine, CartesianQuintic};
pub use chain::{ArmEnd, Chain};
pub use collision::{Clearance, CollisionModel, LinkSegment, Obstacle};
pub use electromagnet::{
    Electromagnet, LatchChange, LatchLoad, MagnetTiming, LATCH_RATING, WEAK_MAGNET_SHARE,
};
pub use error::{FileError, IkError, ModelError, WorldError};
pub use fingerprint::{arm_fingerprint, setup_fingerprint, world_fingerprint};
pub use ik_closed_form::{residuals, solve_closed_form, solve_nearest, IkSolutions, LockedJoint};
pub use ik_numeric::{jacobian, solve_numeric, NumericIkOptions};
pub use link_mass::LinkMass;
pub use model::{ArmModel, DhRow, JointLimits};
pub use path_timing::{PathTiming, TimingError, TIMING_INTERVALS, TIMING_KNOTS};
pub use quintic::{JointQuintic, JointState, ScalarQuintic};
pub use solids::Solid;
pub use world::{Base, CaptureEnvelope, World};

/// Number of joints of the arm.
pub const JOINTS: usize = 7;

/// A joint vector in model numbering (radians).
pub type JointVector = nalgebra::SVector<f64, JOINTS>;

/// A rigid transform (metres, radians).
pub type Pose = nalgebra::Isometry3<f64>;
