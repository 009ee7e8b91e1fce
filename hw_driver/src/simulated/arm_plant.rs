//! The physical arm behind the simulated bus: joint angles from the drives'
//! motors, end poses from them ([`LatchedPoses`]), and one electromagnet per
//! end that latches by the simulator's rules (the capture envelope,
//! [`inchworm_kinematics::capturing_base`], and the settle and release times,
//! [`inchworm_kinematics::Electromagnet`]). It is what the latch sensors sense.
//!
//! With both ends latched the chain is closed: joints that would carry the second
//! latched end away from where it latched stretch its latch like a stiff spring
//! ([`LATCH_STIFFNESS_N_PER_M`]), and a stretch that pulls harder than the magnet
//! holds tears it off: the magnet lets go (after its release time) and grips again
//! only once its coil has been off.
use crate::master::latched_poses::LatchedPoses;
use inchworm_kinematics::{
    capturing_base, ArmEnd, ArmModel, Electromagnet, JointVector, LatchChange, MagnetTiming, Pose,
    World,
};

const ENDS: [ArmEnd; 2] = [ArmEnd::End0, ArmEnd::End1];

/// The axial stiffness of a latched plate (N/m): a 4 mm pull (the daemon's hold
/// test) loads it with 200 N, within the rating, far beyond a worn magnet's grip.
pub const LATCH_STIFFNESS_N_PER_M: f64 = 50_000.0;

/// The simulated physical arm.
#[derive(Debug, Clone)]
pub struct ArmPlant {
    world: World,
    poses: LatchedPoses,
    magnets: [Electromagnet; 2],
    /// The end's latch tore under load; it stays off until its coil is off.
    torn: [bool; 2],
    q: JointVector,
}

impl ArmPlant {
    /// The arm at `q`, `support` latched on `world.bases[support_base]` with its
    /// frame at `support_pose`.
    pub fn new(
        arm: &ArmModel,
        world: World,
        q: JointVector,
        support: ArmEnd,
        support_base: usize,
        support_pose: Pose,
    ) -> ArmPlant {
        let timing = MagnetTiming::default();
        let mut magnets = [Electromagnet::off(timing); 2];
        magnets[support.index()] = Electromagnet::latched(timing, support_base);
        ArmPlant {
            world,
            poses: LatchedPoses::new(arm, support, support_pose),
            magnets,
            torn: [false; 2],
            q,
        }
    }

    /// Advance to `now_ns` with the joints at `q` and each magnet holding the force
    /// `holding_n` says (N; 0: not energised).
    pub fn update(&mut self, now_ns: u64, q: JointVector, holding_n: [f64; 2]) {
        self.q = q;
        for end in ENDS {
            let e = end.index();
            if holding_n[e] <= 0.0 {
                self.torn[e] = false;
            } else if self.poses.strain_m(end, &self.q) * LATCH_STIFFNESS_N_PER_M > holding_n[e] {
                self.torn[e] = true;
            }
            let energised = holding_n[e] > 0.0 && !self.torn[e];
            let occupied = self.magnets[end.other().index()].latched_base();
            let pose = self.poses.end_pose(end, &self.q);
            let capturing = capturing_base(&self.world, end, &pose, occupied);
            match self.magnets[e].update(now_ns, energised, capturing) {
                Some(LatchChange::Latched { .. }) => self.poses.latch(end, &self.q),
                Some(LatchChange::Released { .. }) => self.poses.release(end),
                None => {}
            }
        }
    }

    /// The base `end` is physically latched to.
    pub fn latched_base(&self, end: ArmEnd) -> Option<usize> {
        self.magnets[end.index()].latched_base()
    }

    /// The true world pose of `end`'s frame.
    pub fn end_pose(&self, end: ArmEnd) -> Pose {
        self.poses.end_pose(end, &self.q)
    }

    /// Neither end is latched.
    pub fn free_floating(&self) -> bool {
        self.poses.free_floating()
    }
}
