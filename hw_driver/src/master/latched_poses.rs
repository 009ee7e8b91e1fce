//! Where the arm's ends are in the world, from the joints and which ends are
//! latched: a latched end stays where it latched; the free end is forward
//! kinematics from a latched one (the root). When the root lets go and the
//! other end is latched, the root moves to it; when neither is, the arm
//! floats and the last root pose is kept.
//!
//! The simulated bus keeps one (the truth the magnets see); the driver keeps
//! another from measured joints and debounced sensors (what it reports).
use inchworm_kinematics::{ArmEnd, ArmModel, Chain, JointVector, Pose};

/// The pose bookkeeping of one arm.
#[derive(Debug, Clone)]
pub struct LatchedPoses {
    chains: [Chain; 2],
    latched_pose: [Option<Pose>; 2],
    root: ArmEnd,
    root_pose: Pose,
}

impl LatchedPoses {
    /// `support` latched with its frame at `support_pose`; the other end free.
    pub fn new(arm: &ArmModel, support: ArmEnd, support_pose: Pose) -> LatchedPoses {
        let mut latched_pose = [None; 2];
        latched_pose[support.index()] = Some(support_pose);
        LatchedPoses {
            chains: [Chain::new(arm, ArmEnd::End0), Chain::new(arm, ArmEnd::End1)],
            latched_pose,
            root: support,
            root_pose: support_pose,
        }
    }

    /// World pose of `end`'s frame with the joints at `q`.
    pub fn end_pose(&self, end: ArmEnd, q: &JointVector) -> Pose {
        if let Some(pose) = self.latched_pose[end.index()] {
            return pose;
        }
        if end == self.root {
            return self.root_pose;
        }
        self.root_pose * self.chains[self.root.index()].fk(q)
    }

    /// How far the joints `q` would carry latched `end` from where it latched (m): the
    /// stretch of a closed chain the latch takes up; 0 for the root or a free end.
    pub fn strain_m(&self, end: ArmEnd, q: &JointVector) -> f64 {
        match self.latched_pose[end.index()] {
            Some(pose) if end != self.root => {
                let reached = self.root_pose * self.chains[self.root.index()].fk(q);
                (reached.translation.vector - pose.translation.vector).norm()
            }
            _ => 0.0,
        }
    }

    /// `end` latched where it is now (joints at `q`).
    pub fn latch(&mut self, end: ArmEnd, q: &JointVector) {
        let pose = self.end_pose(end, q);
        self.latched_pose[end.index()] = Some(pose);
        self.choose_root();
    }

    /// `end` let go.
    pub fn release(&mut self, end: ArmEnd) {
        self.latched_pose[end.index()] = None;
        self.choose_root();
    }

    /// Neither end is latched.
    pub fn free_floating(&self) -> bool {
        self.latched_pose.iter().all(Option::is_none)
    }

    fn choose_root(&mut self) {
        if let Some(pose) = self.latched_pose[self.root.index()] {
            self.root_pose = pose;
        } else if let Some(pose) = self.latched_pose[self.root.other().index()] {
            self.root = self.root.other();
            self.root_pose = pose;
        }
    }
}
