//! Clearance of the arm from the station: every link is a capsule (the DH
//! link's `d` part and its `a` part, each a segment with the link's radius),
//! every solid a box; distances by parry3d. A link keeps clear of every solid
//! and of every link that is not its neighbour. The last `standoff` of each
//! end link next to its magnet face is left out, so that face may touch the
//! plate it latches on.
use crate::{chain::ArmEnd, Chain, JointVector, Pose, World, JOINTS};
use nalgebra::Vector3;
use parry3d_f64::bounding_volume::Aabb;
use parry3d_f64::math::{Pose as ParryPose, Vector as ParryVector};
use parry3d_f64::query;
use parry3d_f64::shape::{Capsule, Cuboid};

/// Two segments per link.
pub const SEGMENTS: usize = 2 * JOINTS;
/// Clearances beyond this are not measured exactly (m): a link's bounding
/// box that far from an obstacle's is reported at this distance.
const FAR: f64 = 1.0;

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

/// One straight piece of a link's core: the link's surface is within its
/// radius of the piece.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkSegment {
    /// Numbered like the joint that turns it (1..=7).
    pub link: usize,
    pub start: Vector3<f64>,
    pub end: Vector3<f64>,
}

/// The arm's capsules and the station's boxes, ready for queries.
#[derive(Debug, Clone)]
pub struct CollisionModel {
    radii: [f64; JOINTS],
    /// Per end (by index): how much of the end link next to the face is left out (m).
    standoff: [f64; 2],
    boxes: Vec<(ParryPose, Cuboid, Aabb)>,
    /// Per chain base end (by index), per joint j and link k (model
    /// numbering, from 0): an upper bound on the distance of any point of
    /// link k from joint j's axis when joint j moves link k relative to
    /// that end, else 0. Link k turns with joint k's frame: from end 0 the
    /// joints 1..=k move it, from end 1 the joints k+1..=7.
    link_reach: [[[f64; JOINTS]; JOINTS]; 2],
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
                let pose = ParryPose::new(
                    vector(&s.pose.translation.vector),
                    vector(&s.pose.rotation.scaled_axis()),
                );
                let cuboid = Cuboid::new(vector(&s.half_extents));
                let aabb = cuboid.aabb(&pose);
                (pose, cuboid, aabb)
            })
            .collect();
        let radii = arm.link_radii;
        let length: [f64; JOINTS] =
            std::array::from_fn(|i| arm.rows[i].a.abs() + arm.rows[i].d.abs());
        let mut link_reach = [[[0.0; JOINTS]; JOINTS]; 2];
        for j in 0..JOINTS {
            for k in 0..JOINTS {
                // Joint j's axis passes through the start of link j; link k's
                // points are within the chain's length between them.
                if j <= k {
                    link_reach[0][j][k] = length[j..=k].iter().sum::<f64>() + radii[k];
                } else {
                    link_reach[1][j][k] = length[k..j].iter().sum::<f64>() + radii[k];
                }
            }
        }
        CollisionModel {
            radii,
            standoff: [radii[0] + face_standoff, radii[JOINTS - 1] + face_standoff],
            boxes,
            link_reach,
        }
    }

    /// Per link (index 0 = link 1): an upper bound on how far any of its
    /// points moves between `a` and `b` with the chain rooted at `base` (m).
    pub fn link_displacement_bounds(
        &self,
        base: ArmEnd,
        a: &JointVector,
        b: &JointVector,
    ) -> [f64; JOINTS] {
        let reach = &self.link_reach[base.index()];
        std::array::from_fn(|k| (0..JOINTS).map(|j| reach[j][k] * (a[j] - b[j]).abs()).sum())
    }

    /// An upper bound on how far any point of link `b` moves relative to
    /// link `a` (numbered 1..=7, `a < b`) between `qa` and `qb` (m): only the
    /// joints between them turn one against the other, whichever end is the
    /// chain's base.
    pub fn link_pair_displacement_bound(
        &self,
        a: usize,
        b: usize,
        qa: &JointVector,
        qb: &JointVector,
    ) -> f64 {
        let reach = &self.link_reach[0];
        (a..b)
            .map(|j| reach[j][b - 1] * (qa[j] - qb[j]).abs())
            .sum()
    }

    /// The link segments at `q` for `chain` rooted at `root` (world pose of
    /// the chain's base end), two per link in order from end 0: each link's
    /// `d` part then its `a` part, with the end links' faces pulled back by
    /// their standoff. Every link's surface is within its radius
    /// ([`Self::link_radius`]) of its two segments. The one description of
    /// the link geometry: the exact check and the planner's sphere check both
    /// read it.
    pub fn link_segments(
        &self,
        chain: &Chain,
        root: &Pose,
        q: &JointVector,
    ) -> [LinkSegment; SEGMENTS] {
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
        let zero = Vector3::zeros();
        let mut out = [LinkSegment {
            link: 0,
            start: zero,
            end: zero,
        }; SEGMENTS];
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
            out[2 * k] = LinkSegment {
                link: k + 1,
                start: d_part.0,
                end: d_part.1,
            };
            out[2 * k + 1] = LinkSegment {
                link: k + 1,
                start: a_part.0,
                end: a_part.1,
            };
            previous = next;
        }
        out
    }

    /// The radius of link `link` (numbered 1..=7) about its segments (m).
    pub fn link_radius(&self, link: usize) -> f64 {
        self.radii[link - 1]
    }

    /// The link capsules at `q` (from [`Self::link_segments`]): (link number, capsule).
    fn capsules(
        &self,
        chain: &Chain,
        root: &Pose,
        q: &JointVector,
    ) -> [(usize, Capsule); SEGMENTS] {
        self.link_segments(chain, root, q).map(|s| {
            (
                s.link,
                Capsule::new(vector(&s.start), vector(&s.end), self.radii[s.link - 1]),
            )
        })
    }

    /// The smallest clearance at `q` over every link against every solid and
    /// every non-neighbouring link.
    pub fn clearance(&self, chain: &Chain, root: &Pose, q: &JointVector) -> Clearance {
        least(&self.link_clearances(chain, root, q))
    }

    /// Per link (index 0 = link 1): its smallest clearance at `q` from every
    /// solid and every non-neighbouring link, and what it is from. A link
    /// farther than [`FAR`] from everything (by bounding boxes) reports
    /// [`FAR`]. Pairs whose bounding boxes are already farther apart than
    /// both links' best so far are not measured exactly.
    pub fn link_clearances(
        &self,
        chain: &Chain,
        root: &Pose,
        q: &JointVector,
    ) -> [Clearance; JOINTS] {
        let capsules = self.capsules(chain, root, q);
        let identity = ParryPose::IDENTITY;
        let bounds: [Aabb; SEGMENTS] = std::array::from_fn(|i| capsules[i].1.aabb(&identity));
        let mut best: [Clearance; JOINTS] = std::array::from_fn(|k| Clearance {
            distance: FAR,
            link: k + 1,
            obstacle: Obstacle::Solid(0),
        });
        for (i, (link, capsule)) in capsules.iter().enumerate() {
            for (s, (pose, cuboid, aabb)) in self.boxes.iter().enumerate() {
                let slot = &mut best[link - 1];
                if gap(&bounds[i], aabb) >= slot.distance {
                    continue;
                }
                let d =
                    query::distance(&identity, capsule, pose, cuboid).map_or(0.0, |d| d.distance);
                if d < slot.distance {
                    *slot = Clearance {
                        distance: d,
                        link: *link,
                        obstacle: Obstacle::Solid(s),
                    };
                }
            }
        }
        for (i, (link_a, a)) in capsules.iter().enumerate() {
            for (k, (link_b, b)) in capsules.iter().enumerate().skip(i + 1) {
                if link_b - link_a < 2 {
                    continue;
                }
                let bar = best[link_a - 1].distance.max(best[link_b - 1].distance);
                if gap(&bounds[i], &bounds[k]) >= bar {
                    continue;
                }
                let d = query::distance(&identity, a, &identity, b).map_or(0.0, |d| d.distance);
                if d < best[link_a - 1].distance {
                    best[link_a - 1] = Clearance {
                        distance: d,
                        link: *link_a,
                        obstacle: Obstacle::Link(*link_b),
                    };
                }
                if d < best[link_b - 1].distance {
                    best[link_b - 1] = Clearance {
                        distance: d,
                        link: *link_b,
                        obstacle: Obstacle::Link(*link_a),
                    };
                }
            }
        }
        best
    }

    /// Checks the joint path `path` (consecutive joint vectors) densely, by
    /// conservative advancement per link: after a check that found link k at
    /// clearance `c_k`, no obstacle of link k can come closer than
    /// `c_k - d_k - d_other` while link k moves at most `d_k` (bounded by
    /// [`Self::link_displacement_bounds`]), so the next check is due once
    /// some link may have moved `max((c_k - margin) / 2, spacing / 2)`.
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
        let mut seen: Option<Clearance> = None;
        // Checks `q`; on success returns how far each link may move before the next check.
        let mut check = |q: &JointVector| -> Result<[f64; JOINTS], Clearance> {
            let links = self.link_clearances(chain, root, q);
            let c = least(&links);
            if c.distance < margin {
                return Err(c);
            }
            if seen.is_none_or(|l| c.distance < l.distance) {
                seen = Some(c);
            }
            Ok(links.map(|l| (0.5 * (l.distance - margin)).max(0.5 * spacing)))
        };
        let moved_past = |q: &JointVector, anchor: &JointVector, allowance: &[f64; JOINTS]| {
            self.link_displacement_bounds(chain.base, q, anchor)
                .iter()
                .zip(allowance)
                .any(|(d, a)| d > a)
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
            if moved_past(&q, &anchor, &allowance) {
                if previous != anchor {
                    allowance = check(&previous)?;
                    anchor = previous;
                }
                if moved_past(&q, &anchor, &allowance) {
                    allowance = check(&q)?;
                    anchor = q;
                }
            }
            previous = q;
        }
        if previous != anchor {
            check(&previous)?;
        }
        Ok(seen.expect("the first sample was checked"))
    }
}

/// The smallest of per-link clearances.
fn least(links: &[Clearance; JOINTS]) -> Clearance {
    *links
        .iter()
        .min_by(|a, b| a.distance.total_cmp(&b.distance))
        .expect("seven links")
}

/// The distance between two axis-aligned boxes (0 when they overlap): a
/// lower bound on the distance between what they hold.
fn gap(a: &Aabb, b: &Aabb) -> f64 {
    (a.mins - b.maxs)
        .max(b.mins - a.maxs)
        .max(ParryVector::ZERO)
        .length()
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
