//! Which end holds the arm to the station, and where.
use inchworm_kinematics::{ArmEnd, Chain, JointVector, Pose, World};

/// The arm's contact with the station: the support end (the kinematic root),
/// the base it is latched on with its roll about the base axis, and the base
/// the swing end is latched on, if any.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stance {
    pub support: ArmEnd,
    pub support_base: usize,
    pub support_roll: f64,
    pub swing_base: Option<usize>,
}

impl Stance {
    /// The start of every run: end 0 latched on the first base, end 1 free.
    pub fn initial(world: &World) -> Stance {
        Stance {
            support: ArmEnd::End0,
            support_base: 0,
            support_roll: world.start_roll,
            swing_base: None,
        }
    }

    pub fn swing(&self) -> ArmEnd {
        self.support.other()
    }

    /// World pose of the support end's frame (the chain's base frame).
    pub fn root_in_world(&self, world: &World) -> Pose {
        world.bases[self.support_base].frame(self.support_roll) * self.support.latch_offset()
    }

    /// Base each end is latched on (index by end), `None` when free.
    pub fn latched_bases(&self) -> [Option<usize>; 2] {
        let mut out = [None, None];
        out[self.support.index()] = Some(self.support_base);
        out[self.swing().index()] = self.swing_base;
        out
    }
}

/// Index of the joint next to `end` in model numbering.
pub fn joint_next_to(end: ArmEnd) -> usize {
    match end {
        ArmEnd::End0 => 0,
        ArmEnd::End1 => 6,
    }
}

/// Why the arm's stance cannot be taken from what the backend reports.
/// `Copy` with indices, so that the control loop can hold one without allocating.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum AdoptError {
    #[error("the backend reports neither end latched")]
    NoEndLatched,
    #[error("the backend reports end {end} latched on base index {base}, but the world has {count} bases")]
    UnknownBase { end: usize, base: i32, count: usize },
    #[error("only end {end} is latched (on base #{base}) and that is not the world's start: the roll about the base axis cannot be told from the joints, and no daemon left a stance record for this backend (see `armd --help`)")]
    RollUnknown { end: usize, base: usize },
    #[error("end 1 is reported latched on base #{base}, but the joints put it {distance_m:.3} m from it")]
    Inconsistent { base: usize, distance_m: f64 },
}

/// Largest distance (m) between where the joints put a latched end and its base, when the
/// stance is taken from the backend. The capture envelope is 5 mm; a latched end sits inside.
const ADOPT_TOLERANCE_M: f64 = 0.01;

/// The backend's latches per end (`latched_base`, -1 free) as base indices, checked
/// against the world.
pub fn latched_bases_of(
    world: &World,
    latched_base: [i32; 2],
) -> Result<[Option<usize>; 2], AdoptError> {
    let mut out = [None, None];
    for (end, &base) in latched_base.iter().enumerate() {
        if base < 0 {
            continue;
        }
        let index = base as usize;
        if index >= world.bases.len() {
            return Err(AdoptError::UnknownBase {
                end,
                base,
                count: world.bases.len(),
            });
        }
        out[end] = Some(index);
    }
    Ok(out)
}

impl Stance {
    /// The stance the backend's state implies: which end is latched to which base, with the
    /// roll of the support end solved from the joints. With both ends latched end 0 is the
    /// support and the roll is the one that puts end 1 on its base; with only end 0 latched
    /// on the world's first base it is the world's start roll. One end latched anywhere
    /// else takes its roll from `remembered` (the stance an earlier daemon recorded with
    /// this very backend) when that names the same end on the same base; otherwise it is
    /// refused: one latched end's roll about its base axis cannot be told from the joints.
    pub fn from_backend(
        world: &World,
        end0_chain: &Chain,
        latched: [Option<usize>; 2],
        q: &JointVector,
        remembered: Option<Stance>,
    ) -> Result<Stance, AdoptError> {
        if let Some(r) = remembered.filter(|r| r.swing_base.is_none()) {
            if r.latched_bases() == latched {
                return Ok(r);
            }
        }
        match latched {
            [None, None] => Err(AdoptError::NoEndLatched),
            [Some(0), None] => Ok(Stance::initial(world)),
            [Some(base), None] => Err(AdoptError::RollUnknown { end: 0, base }),
            [None, Some(base)] => Err(AdoptError::RollUnknown { end: 1, base }),
            [Some(support), Some(swing)] => {
                let s = &world.bases[support];
                let frame = s.frame(0.0) * ArmEnd::End0.latch_offset();
                let v = (ArmEnd::End0.latch_offset() * end0_chain.fk(q))
                    .translation
                    .vector;
                let w = frame.rotation.inverse() * (world.bases[swing].position - s.position);
                let roll = w.y.atan2(w.x) - v.y.atan2(v.x);
                let placed =
                    nalgebra::Rotation3::from_axis_angle(&nalgebra::Vector3::z_axis(), roll) * v;
                let distance_m = (placed - w).norm();
                if distance_m > ADOPT_TOLERANCE_M {
                    return Err(AdoptError::Inconsistent {
                        base: swing,
                        distance_m,
                    });
                }
                Ok(Stance {
                    support: ArmEnd::End0,
                    support_base: support,
                    support_roll: roll,
                    swing_base: Some(swing),
                })
            }
        }
    }
}
