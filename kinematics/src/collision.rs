//! Clearance of the arm from the station: every link is a capsule (the DH
//! link's `d` part and its `a` part, each a segment with the link's radius),
//! every solid a box; distances by parry3d. A link keeps clear of every solid
//! and of every link that is not its neighbour. The last `standoff` of each
//! end link next to its magnet face is left out, so that face may touch the
//! plate it latches on.
use crate::{chain::ArmEnd, Chain, JointVector, Pose, World, JOINTS};
use nalgebra::Vector3;
use parry3d_f64::math::{Pose as ParryPose, Vector as ParryVector};
use parry3d_f64::query;
use parry3d_f64::shape::{Capsule, Cuboid};

/// Two segments per link.
const SEGMENTS: usize = 2 * JOINTS;

/// What a link came closest to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Obstacle {
    /// Index into `World::solids`.
    Solid(usize),
    /// Another link, numbered like its joint (1..=7).
    Link(usize),
}

/// The smallest distance between a link and an obstacle, and which.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Clearance {
    /// Surface to surface (m); 0 when they touch or overlap.
    pub distance: f64,
    /// The link, numbered like the joint that turns it (1..=7).
    pub link: usize,
    pub obstacle: Obstacle,
}

/// The arm's capsules and the station's boxes, ready for queries.
#[derive(Debug, Clone)]
pub struct CollisionModel {
    radii: [f64; JOINTS],
    /// Per end (by index): how much of the end link next to the face is left out (m).
    standoff: [f64; 2],
    boxes: Vec<(ParryPose, Cuboid)>,
    /// An upper bound on any point's distance from any joint axis (m): a
    /// joint turned by `dq` moves no point of the arm by more than `reach * dq`.
    reach: f64,
}

fn vector(v: &Vector3<f64>) -> ParryVector {
    ParryVector::new(v.x, v.y, v.z)
}

impl CollisionModel {
    /// The model for `arm` on `world`; each end link's face keeps
    /// `face_standoff` beyond its own radius out of the check.
    pub fn new(arm: &crate::ArmModel, world: &World, face_standoff: f64) -> CollisionModel {
        let boxes = world
            .solids
            .iter()
            .map(|s| {
                (
                    ParryPose::new(
                        vector(&s.pose.translation.vector),
                        vector(&s.pose.rotation.scaled_axis()),
                    ),
                    Cuboid::new(vector(&s.half_extents)),
                )
            })
            .collect();
        let radii = arm.link_radii;
        let reach = arm.rows.iter().map(|r| r.a.abs() + r.d.abs()).sum::<f64>()
            + radii.iter().copied().fold(0.0, f64::max);
        CollisionModel {
            radii,
            standoff: [radii[0] + face_standoff, radii[JOINTS - 1] + face_standoff],
            boxes,
            reach,
        }
    }

    /// Upper bound on how far any point of the arm moves between `a` and `b` (m).
    pub fn displacement_bound(&self, a: &JointVector, b: &JointVector) -> f64 {
        self.reach * (a - b).abs().sum()
    }

    /// The link capsules at `q` for `chain` rooted at `root` (world pose of
    /// the chain's base end): (link number, start, end, radius).
    fn capsules(
        &self,
        chain: &Chain,
        root: &Pose,
        q: &JointVector,
    ) -> [(usize, Capsule); SEGMENTS] {
        let mut frames = [Pose::identity(); JOINTS + 1];
        chain.fk_frames(q, &mut frames);
        // DH frame k of the model, in the world.
        let dh = |k: usize| {
            let f = match chain.base {
                ArmEnd::End0 => frames[k],
                ArmEnd::End1 => frames[JOINTS - k],
            };
            root * f
        };
        let mut out = [(0, Capsule::new(ParryVector::ZERO, ParryVector::ZERO, 0.0)); SEGMENTS];
        let mut previous = dh(0);
        for k in 0..JOINTS {
            let next = dh(k + 1);
            let origin = previous.translation.vector;
            let end = next.translation.vector;
            // Frame k+1 = frame k * Rz(theta) Tz(d) Tx(a) Rx(alpha): the bend
            // point is the end less `a` along frame k+1's x axis.
            let x = next.rotation * Vector3::x();
            let a = (end - origin).dot(&x).clamp(-1e3, 1e3);
            let along_x = x * a;
            let bend = end - along_x;
            let mut d_part = (origin, bend);
            let mut a_part = (bend, end);
            if k == 0 {
                d_part.0 = pulled_toward(origin, bend, self.standoff[0]);
            }
            if k == JOINTS - 1 {
                if along_x.norm() > 1e-12 {
                    a_part.1 = pulled_toward(end, bend, self.standoff[1]);
                } else {
                    d_part.1 = pulled_toward(end, origin, self.standoff[1]);
                    a_part = (d_part.1, d_part.1);
                }
            }
            let r = self.radii[k];
            out[2 * k] = (k + 1, Capsule::new(vector(&d_part.0), vector(&d_part.1), r));
            out[2 * k + 1] = (k + 1, Capsule::new(vector(&a_part.0), vector(&a_part.1), r));
            previous = next;
        }
        out
    }

    /// The smallest clearance at `q` over every link against every solid and
    /// every non-neighbouring link.
    pub fn clearance(&self, chain: &Chain, root: &Pose, q: &JointVector) -> Clearance {
        let capsules = self.capsules(chain, root, q);
        let mut best = Clearance {
            distance: f64::INFINITY,
            link: 1,
            obstacle: Obstacle::Solid(0),
        };
        let identity = ParryPose::IDENTITY;
        for (link, capsule) in &capsules {
            for (i, (pose, cuboid)) in self.boxes.iter().enumerate() {
                let d =
                    query::distance(&identity, capsule, pose, cuboid).map_or(0.0, |d| d.distance);
                if d < best.distance {
                    best = Clearance {
                        distance: d,
                        link: *link,
                        obstacle: Obstacle::Solid(i),
                    };
                }
            }
        }
        for (i, (link_a, a)) in capsules.iter().enumerate() {
            for (link_b, b) in &capsules[i + 1..] {
                if link_b - link_a < 2 {
                    continue;
                }
                let d = query::distance(&identity, a, &identity, b).map_or(0.0, |d| d.distance);
                if d < best.distance {
                    best = Clearance {
                        distance: d,
                        link: *link_a,
                        obstacle: Obstacle::Link(*link_b),
                    };
                }
            }
        }
        best
    }

    /// Checks the joint path `path` (consecutive joint vectors) densely, by
    /// conservative advancement: after a check that found clearance `c`, no
    /// point of the arm can come closer than `c - 2 d` while it moves at most
    /// `d` (two links may close in on each other), so the next check is due
    /// once the arm may have moved `max((c - margin) / 2, spacing / 2)`.
    /// Every check must find at least `margin`; in between, the clearance is
    /// then at least `margin - spacing`. The first and last samples are always
    /// checked. Returns the smallest clearance seen, or the first one under
    /// `margin`.
    pub fn sweep(
        &self,
        chain: &Chain,
        root: &Pose,
        path: impl IntoIterator<Item = JointVector>,
        margin: f64,
        spacing: f64,
    ) -> Result<Clearance, Clearance> {
        let mut least: Option<Clearance> = None;
        // Checks `q`; on success returns how far the arm may move before the next check.
        let mut check = |q: &JointVector| -> Result<f64, Clearance> {
            let c = self.clearance(chain, root, q);
            if c.distance < margin {
                return Err(c);
            }
            if least.is_none_or(|l| c.distance < l.distance) {
                least = Some(c);
            }
            Ok((0.5 * (c.distance - margin)).max(0.5 * spacing))
        };
        let mut path = path.into_iter();
        let Some(first) = path.next() else {
            return Err(Clearance {
                distance: f64::NAN,
                link: 0,
                obstacle: Obstacle::Link(0),
            });
        };
        let mut allowance = check(&first)?;
        let (mut anchor, mut previous) = (first, first);
        for q in path {
            if self.displacement_bound(&q, &anchor) > allowance {
                if previous != anchor {
                    allowance = check(&previous)?;
                    anchor = previous;
                }
                if self.displacement_bound(&q, &anchor) > allowance {
                    allowance = check(&q)?;
                    anchor = q;
                }
            }
            previous = q;
        }
        if previous != anchor {
            check(&previous)?;
        }
        Ok(least.expect("the first sample was checked"))
    }
}

/// `from` moved toward `to` by `by`, never past `to`.
fn pulled_toward(from: Vector3<f64>, to: Vector3<f64>, by: f64) -> Vector3<f64> {
    let gap = to - from;
    let length = gap.norm();
    if length <= by || length <= 0.0 {
        to
    } else {
        from + gap * (by / length)
    }
}
