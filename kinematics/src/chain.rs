//! The kinematic chain from either end, derived from the model.
//!
//! Any serial chain of revolute joints about local z axes can be written as
//! `T(q) = P0 Rz(theta_1) P1 Rz(theta_2) P2 ... Rz(theta_7) P7` with constant
//! transforms `P_k` and `theta_k = sigma_k q_m(k)`. For the model's DH chain
//! (rooted at `End0`) `P0 = I`, `P_k = C_k = Rz(offset_k) Tz(d_k) Tx(a_k) Rx(alpha_k)`,
//! `sigma_k = sign_k` and `m(k) = k`. The chain rooted at `End1` is the
//! inverse of that product: `P0 = C7^-1`, `P_k = C_(7-k)^-1`, `P7 = I`,
//! `sigma_k = -sign_(8-k)`, `m(k) = 8 - k`. Both are the same data type, so
//! FK, the Jacobian and the closed-form IK need no per-direction code.
use crate::{
    ik_reduced::{reduce_for_lock, ReducedChain},
    model::ArmModel,
    transform::{Frame, GapBound, Link},
    trig::sin_cos,
    JointVector, Pose, JOINTS,
};
use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};

/// An end of the symmetric arm. `End0` is next to joint 1, `End1` next to joint 7.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ArmEnd {
    End0,
    End1,
}

impl ArmEnd {
    pub fn other(self) -> ArmEnd {
        match self {
            ArmEnd::End0 => ArmEnd::End1,
            ArmEnd::End1 => ArmEnd::End0,
        }
    }
    pub fn index(self) -> usize {
        match self {
            ArmEnd::End0 => 0,
            ArmEnd::End1 => 1,
        }
    }
    /// The transform from this end's frame (DH frame 0 for End0, DH frame 7
    /// for End1) to the frame it has when latched to a base, expressed so that
    /// `world_T_end = world_T_base * Rz(roll) * latch_offset()`.
    /// End0's DH frame 0 already has z along the base axis (identity);
    /// End1's DH frame 7 has z pointing out of the arm, i.e. into the base (Rx(pi)).
    pub fn latch_offset(self) -> Pose {
        match self {
            ArmEnd::End0 => Pose::identity(),
            ArmEnd::End1 => Isometry3::from_parts(
                Translation3::identity(),
                UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI),
            ),
        }
    }
}

/// A chain rooted at `base` end: `fk(q)` is the pose of the other end's frame
/// in the base end's frame. Fixed size, `Copy`, no heap.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Chain {
    pub base: ArmEnd,
    /// `P0`: constant transform before the first chain joint.
    pub(crate) head: Pose,
    /// `P1..P7`: constant transform after each chain joint.
    pub(crate) tails: [Pose; JOINTS],
    /// `sigma_k`: `theta_k = sigma_k * q[model_index[k]]`.
    pub(crate) signs: [f64; JOINTS],
    /// Model joint index (0-based) driven by chain joint k.
    pub(crate) model_index: [usize; JOINTS],
    /// `head` and `tails` as matrices.
    pub(crate) head_frame: Frame,
    pub(crate) tail_frames: [Frame; JOINTS],
    /// The same chain for the fast FK: `P_k = Rz(before_k) L_k Rz(after_k)`
    /// with the z rotations moved into the joint angles, so that
    /// `T(q) = P0 Rz(theta_1 + o_1) L_1 Rz(theta_2 + o_2) L_2 ... L_7 Rz(after_7)`,
    /// `o_k = before_k + after_(k-1)` (`after_0 = 0`).
    pub(crate) links: [Link; JOINTS],
    pub(crate) link_offsets: [f64; JOINTS],
    /// Cosine and sine of `after_7`.
    pub(crate) end_turn: (f64, f64),
    /// The reduced 6R problems for a locked base joint and a locked tip
    /// joint; `None` when the model lacks the three-parallel-axes structure.
    pub(crate) reduced: [Option<ReducedChain>; 2],
    /// `reach_bound`, summed once.
    reach: f64,
}

/// The constant part of a DH row: `Rz(offset) Tz(d) Tx(a) Rx(alpha)`.
pub fn dh_constant(row: &crate::model::DhRow) -> Pose {
    let rz = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), row.offset);
    let rx = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), row.alpha);
    let translation = rz * Vector3::new(row.a, 0.0, row.d);
    Isometry3::from_parts(Translation3::from(translation), rz * rx)
}

impl Chain {
    /// An upper bound on the distance between the two end frames' origins
    /// (m): the sum of the constant offsets between successive joint frames.
    /// A target further than this is out of reach whatever the joints do.
    pub fn reach_bound(&self) -> f64 {
        self.reach
    }

    /// Chain rooted at `base`. For `End0` this is the model's DH chain
    /// (fk = T_0^7); for `End1` it is the reversed chain (fk = (T_0^7)^-1).
    pub fn new(model: &ArmModel, base: ArmEnd) -> Chain {
        let constants: [Pose; JOINTS] = std::array::from_fn(|i| dh_constant(&model.rows[i]));
        let (head, tails, signs, model_index) = match base {
            ArmEnd::End0 => (
                Pose::identity(),
                constants,
                std::array::from_fn(|k| model.rows[k].sign),
                std::array::from_fn(|k| k),
            ),
            ArmEnd::End1 => (
                constants[JOINTS - 1].inverse(),
                std::array::from_fn(|k| {
                    if k + 1 < JOINTS {
                        constants[JOINTS - 2 - k].inverse()
                    } else {
                        Pose::identity()
                    }
                }),
                std::array::from_fn(|k| -model.rows[JOINTS - 1 - k].sign),
                std::array::from_fn(|k| JOINTS - 1 - k),
            ),
        };
        let tail_frames = tails.map(|tail| Frame::from_pose(&tail));
        let split = tail_frames.map(|tail| tail.split_z_x_z());
        let (end_sin, end_cos) = split[JOINTS - 1].2.sin_cos();
        let mut chain = Chain {
            base,
            head,
            tails,
            signs,
            model_index,
            head_frame: Frame::from_pose(&head),
            tail_frames,
            links: split.map(|(_, link, _)| link),
            link_offsets: std::array::from_fn(|k| {
                split[k].0 + if k > 0 { split[k - 1].2 } else { 0.0 }
            }),
            end_turn: (end_cos, end_sin),
            reduced: [None, None],
            reach: head.translation.vector.norm()
                + tails
                    .iter()
                    .map(|t| t.translation.vector.norm())
                    .sum::<f64>(),
        };
        chain.reduced = [
            reduce_for_lock(&chain, false),
            reduce_for_lock(&chain, true),
        ];
        chain
    }

    /// The angle of chain joint `k` (0-based) for model joint vector `q`.
    #[inline]
    pub(crate) fn theta(&self, k: usize, q: &JointVector) -> f64 {
        self.signs[k] * q[self.model_index[k]]
    }

    /// Pose of the tip end's frame in the base end's frame. No allocation.
    pub fn fk(&self, q: &JointVector) -> Pose {
        self.fk_frame(q).to_pose()
    }

    /// `fk` as a matrix frame: one `sin_cos` and 33 products a joint.
    pub(crate) fn fk_frame(&self, q: &JointVector) -> Frame {
        // The sines and cosines first: they are independent of each other,
        // so they overlap instead of waiting on the chain of products.
        let trig: [(f64, f64); JOINTS] =
            std::array::from_fn(|k| sin_cos(self.theta(k, q) + self.link_offsets[k]));
        let mut frame = self.head_frame;
        for (link, (s, c)) in self.links.iter().zip(trig) {
            frame = frame.turn_link(c, s, link);
        }
        frame.turn(self.end_turn.0, self.end_turn.1)
    }

    /// The frames before the first and after the last of six free joints
    /// when chain joint 0 (`tip = false`) or 6 is locked at `theta`, in the
    /// form `fk_six` takes: (first free joint, head, tail). Computed once
    /// per IK call, not once per branch.
    pub(crate) fn fold_lock(&self, tip: bool, theta: f64) -> (usize, Frame, Frame) {
        let (end_c, end_s) = self.end_turn;
        let locked = if tip { JOINTS - 1 } else { 0 };
        let (s, c) = sin_cos(theta + self.link_offsets[locked]);
        if tip {
            let tail = self.links[JOINTS - 2]
                .frame()
                .turn_link(c, s, &self.links[JOINTS - 1])
                .turn(end_c, end_s);
            (0, self.head_frame, tail)
        } else {
            let head = self.head_frame.turn_link(c, s, &self.links[0]);
            (1, head, self.links[JOINTS - 1].frame().turn(end_c, end_s))
        }
    }

    /// FK with the six chain joints `first..first + 6` free and the other
    /// one folded into `head` and `tail` (from `fold_lock`): the product
    /// that `BranchCheck` splits, kept as its reference in the tests.
    #[cfg(test)]
    pub(crate) fn fk_six(
        &self,
        q: &JointVector,
        first: usize,
        head: &Frame,
        tail: &Frame,
    ) -> Frame {
        let trig: [(f64, f64); 6] = std::array::from_fn(|i| {
            sin_cos(self.theta(first + i, q) + self.link_offsets[first + i])
        });
        let mut frame = *head;
        for (i, &(s, c)) in trig[..5].iter().enumerate() {
            frame = frame.turn_link(c, s, &self.links[first + i]);
        }
        let (s, c) = trig[5];
        frame.turn_then(c, s, tail)
    }

    /// The angle chain joint `k` turns its link by: `theta_k + o_k`.
    #[inline]
    fn link_angle(&self, k: usize, q: &JointVector) -> f64 {
        self.theta(k, q) + self.link_offsets[k]
    }

    /// The DH frames of the model in order from the chain's base end,
    /// expressed in the base end's frame: `out[0]` is the identity (the base
    /// end's frame), `out[7]` equals `fk(q)`. For an `End0` chain `out[k]` is
    /// DH frame k; for an `End1` chain it is DH frame 7 - k. No allocation.
    pub fn fk_frames(&self, q: &JointVector, out: &mut [Pose; JOINTS + 1]) {
        out[0] = Pose::identity();
        let mut frame = self.head_frame;
        for k in 0..JOINTS {
            let (s, c) = sin_cos(self.theta(k, q));
            match self.base {
                ArmEnd::End0 => {
                    frame = frame.turn_then(c, s, &self.tail_frames[k]);
                    out[k + 1] = frame.to_pose();
                }
                ArmEnd::End1 => {
                    frame = frame.turn_then(c, s, &Frame::IDENTITY);
                    out[k + 1] = frame.to_pose();
                    frame = frame.then(&self.tail_frames[k]);
                }
            }
        }
        if self.base == ArmEnd::End1 {
            out[JOINTS] = frame.to_pose();
        }
    }

    /// Joint axes (unit z of the frame each chain joint turns in, and a
    /// point on it), in the base frame, plus the tip pose. Used by the
    /// Jacobian. No allocation.
    pub(crate) fn axes(
        &self,
        q: &JointVector,
    ) -> ([Vector3<f64>; JOINTS], [Vector3<f64>; JOINTS], Pose) {
        let mut directions = [Vector3::zeros(); JOINTS];
        let mut points = [Vector3::zeros(); JOINTS];
        let mut frame = self.head_frame;
        for k in 0..JOINTS {
            // A turn about the joint's own z axis moves neither.
            directions[k] = frame.r.column(2).into();
            points[k] = frame.t;
            let (s, c) = sin_cos(self.theta(k, q) + self.link_offsets[k]);
            frame = frame.turn_link(c, s, &self.links[k]);
        }
        let tip = frame.turn(self.end_turn.0, self.end_turn.1);
        (directions, points, tip.to_pose())
    }
}

/// The FK check of the branches of one closed-form call, to the tolerance
/// of `Frame::within`, for a few of the products of a full FK a branch.
///
/// With the six free chain joints `first..first + 6` (local 0..6, the
/// locked one folded into `head` and `tail` as for `fk_six`), the chain is
/// `F = Pre Mid Post`: `Pre = head Rz(a_0) L_0 .. Rz(a_(p-1)) L_(p-1)`,
/// `Mid = Rz(a_p) L_p Rz(a_(p+1)) L_(p+1) Rz(a_(p+2))` and
/// `Post = L_(p+2) .. Rz(a_5) tail`. `F = T` exactly when
/// `Mid = G = Pre^-1 T Post^-1`; and the gaps of `F` against `T` (position
/// of the tip, angle of the rotation) are those of `Mid` against `G` with
/// the position taken at `Post`'s origin, since `Pre` and `Post` are rigid
/// (`Frame::within_at`). Every branch is checked whole, from its own joint
/// values; what the split saves is that the closed form's branches share
/// the joints outside `Mid` (the first free joint's two values and the
/// wrist's four pairs, when `Mid` holds the three parallel joints: `p = 1`,
/// or `p = 2` for a chain solved on the inverse pose), so `Pre`, `Post` and
/// `G` are formed again only when those joint values change (compared bit
/// for bit), and each branch costs three `sin_cos` and two links.
pub(crate) struct BranchCheck {
    first: usize,
    split: usize,
    head: Frame,
    tail: Frame,
    /// `L_(p+2)` as a frame: where `Post` starts.
    post_link: Frame,
    target: Frame,
    bound: GapBound,
    /// The angles `Pre` was formed for, `Pre.r^T T.r` and `Pre^-1 T.t`.
    pre: Option<([u64; 2], Matrix3<f64>, Vector3<f64>)>,
    /// The angles `Post` was formed for, and `Post`.
    post: Option<([u64; 2], Frame)>,
    /// `G.r`, for the current `pre` and `post`.
    gap_rotation: Option<Matrix3<f64>>,
}

impl BranchCheck {
    /// The check of branches against `target` for the free joints from
    /// `first`, split before local joint `split` (1 or 2: `Pre` and `Post`
    /// hold one or two joints; the last free joint's link is in `tail`).
    pub(crate) fn new(
        chain: &Chain,
        first: usize,
        split: usize,
        head: Frame,
        tail: Frame,
        target: Frame,
        bound: GapBound,
    ) -> BranchCheck {
        debug_assert!(
            (1..=2).contains(&split),
            "Pre and Post hold one or two joints"
        );
        BranchCheck {
            first,
            split,
            head,
            tail,
            post_link: chain.links[first + split + 2].frame(),
            target,
            bound,
            pre: None,
            post: None,
            gap_rotation: None,
        }
    }

    /// Whether `fk_six(q)` is within the tolerance of the target (to
    /// rounding: the same products in another order).
    pub(crate) fn passes(&mut self, chain: &Chain, q: &JointVector) -> bool {
        let (first, split) = (self.first, self.split);
        let angle = |i: usize| chain.link_angle(first + i, q);
        let link = |i: usize| &chain.links[first + i];
        let mut pre_key = [0u64; 2];
        for (i, key) in pre_key.iter_mut().enumerate().take(split) {
            *key = angle(i).to_bits();
        }
        let mut post_key = [0u64; 2];
        for (i, key) in post_key.iter_mut().enumerate().take(3 - split) {
            *key = angle(split + 3 + i).to_bits();
        }
        if self.pre.is_none_or(|(key, _, _)| key != pre_key) {
            let mut pre = self.head;
            for i in 0..split {
                let (s, c) = sin_cos(angle(i));
                pre = pre.turn_link(c, s, link(i));
            }
            let back = pre.r.transpose();
            self.pre = Some((
                pre_key,
                back * self.target.r,
                back * (self.target.t - pre.t),
            ));
            self.gap_rotation = None;
        }
        if self.post.is_none_or(|(key, _)| key != post_key) {
            let mut post = self.post_link;
            for i in split + 3..5 {
                let (s, c) = sin_cos(angle(i));
                post = post.turn_link(c, s, link(i));
            }
            let (s, c) = sin_cos(angle(5));
            self.post = Some((post_key, post.turn_then(c, s, &self.tail)));
            self.gap_rotation = None;
        }
        let (Some((_, pre_rotation, point)), Some((_, post))) = (self.pre, self.post) else {
            unreachable!("both formed above");
        };
        let gap_rotation = *self
            .gap_rotation
            .get_or_insert_with(|| pre_rotation * post.r.transpose());
        let trig: [(f64, f64); 3] = std::array::from_fn(|i| sin_cos(angle(split + i)));
        let mid = link(split)
            .turned(trig[0].1, trig[0].0)
            .turn_link(trig[1].1, trig[1].0, link(split + 1))
            .turn(trig[2].1, trig[2].0);
        mid.within_at(&post.t, &point, &gap_rotation, &self.bound)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit(state: &mut u64) -> f64 {
        *state ^= *state << 13;
        *state ^= *state >> 7;
        *state ^= *state << 17;
        (*state >> 11) as f64 / (1u64 << 53) as f64
    }

    /// `target` moved by `distance` (m) along a seeded direction and turned
    /// by `angle` (rad) about another.
    fn moved(target: &Frame, distance: f64, angle: f64, state: &mut u64) -> Frame {
        let direction = |state: &mut u64| {
            Vector3::new(unit(state) - 0.5, unit(state) - 0.5, unit(state) - 0.5).normalize()
        };
        let turn = UnitQuaternion::from_axis_angle(
            &nalgebra::Unit::new_normalize(direction(state)),
            angle,
        );
        Frame {
            r: target.r * turn.to_rotation_matrix().into_inner(),
            t: target.t + distance * direction(state),
        }
    }

    /// A joint vector with the chain's end joint (`tip`) locked at its value there,
    /// folded into the head and tail the closed form solves between.
    struct Locked {
        /// The locked joint (chain order).
        joint: usize,
        first: usize,
        head: Frame,
        tail: Frame,
    }

    impl Locked {
        fn new(chain: &Chain, tip: bool, q: &JointVector) -> Locked {
            let joint = if tip { JOINTS - 1 } else { 0 };
            let (first, head, tail) = chain.fold_lock(tip, chain.theta(joint, q));
            Locked {
                joint,
                first,
                head,
                tail,
            }
        }

        /// The six free joints' forward kinematics at `q`.
        fn fk(&self, chain: &Chain, q: &JointVector) -> Frame {
            chain.fk_six(q, self.first, &self.head, &self.tail)
        }

        /// The split check (at `split`) that reaches `target` within `tolerance`.
        fn check(&self, chain: &Chain, split: usize, target: Frame, tolerance: f64) -> BranchCheck {
            BranchCheck::new(
                chain,
                self.first,
                split,
                self.head,
                self.tail,
                target,
                GapBound::new(tolerance),
            )
        }
    }

    /// Every chain and lock the closed form solves, with its split.
    fn setups() -> Vec<(Chain, bool, usize)> {
        let mut out = Vec::new();
        for name in ["default", "seed"] {
            let model = ArmModel::preset(name).unwrap();
            for end in [ArmEnd::End0, ArmEnd::End1] {
                let chain = Chain::new(&model, end);
                for tip in [false, true] {
                    let reduced = chain.reduced[usize::from(tip)].expect("both presets reduce");
                    out.push((chain, tip, 1 + usize::from(reduced.inverted)));
                }
            }
        }
        out
    }

    /// The split check gives the verdict of the full six-joint FK, at every
    /// split, for targets on both sides of the tolerance in position and in
    /// angle; only gaps within rounding of the tolerance may differ.
    #[test]
    fn the_split_check_agrees_with_the_full_fk_on_both_sides_of_the_tolerance() {
        let tolerance = 1e-9;
        let mut state = 0x5eed_0b5e_55ed_u64;
        let mut checked = [0usize; 2];
        for (chain, tip, _) in setups() {
            for _ in 0..300 {
                let q = JointVector::from_fn(|_, _| 9.0 * unit(&mut state) - 4.5);
                let locked = Locked::new(&chain, tip, &q);
                let exact = locked.fk(&chain, &q);
                for (distance, angle) in [
                    (0.0, 0.0),
                    (0.5e-9, 0.0),
                    (0.0, 0.5e-9),
                    (0.7e-9, 0.7e-9),
                    (1.1e-9, 0.0),
                    (0.0, 1.1e-9),
                    (3e-9, 3e-9),
                    (1e-3, 0.0),
                    (0.0, 0.2),
                    (0.0, 3.0),
                ] {
                    let target = moved(&exact, distance, angle, &mut state);
                    let full = exact.within(&target, tolerance);
                    for split in [1, 2] {
                        let mut check = locked.check(&chain, split, target, tolerance);
                        assert_eq!(
                            check.passes(&chain, &q),
                            full,
                            "{:?} tip {tip} split {split}: {distance:e} m {angle:e} rad",
                            chain.base
                        );
                    }
                    checked[usize::from(full)] += 1;
                }
            }
        }
        assert!(checked[0] > 1000 && checked[1] > 1000, "{checked:?}");
    }

    /// What is formed once and kept follows the joint values: changing any
    /// one free joint of a passing vector by 1e-6 fails the check, and the
    /// vector passes again after, in every order of calls.
    #[test]
    fn the_kept_products_follow_every_free_joint() {
        let mut state = 0xc0ff_ee11_u64;
        for (chain, tip, split) in setups() {
            let q = JointVector::from_fn(|_, _| 6.0 * unit(&mut state) - 3.0);
            let locked = Locked::new(&chain, tip, &q);
            let target = locked.fk(&chain, &q);
            let mut check = locked.check(&chain, split, target, 1e-9);
            assert!(check.passes(&chain, &q));
            for free in 0..6 {
                let mut other = q;
                other[chain.model_index[locked.first + free]] += 1e-6;
                assert!(!check.passes(&chain, &other), "free joint {free}");
                assert!(check.passes(&chain, &q), "back from free joint {free}");
                assert!(!check.passes(&chain, &other), "free joint {free} again");
            }
            // The locked joint is folded into head and tail: not a free joint.
            let mut locked_moved = q;
            locked_moved[chain.model_index[locked.joint]] += 1e-6;
            assert!(check.passes(&chain, &locked_moved));
        }
    }
}
