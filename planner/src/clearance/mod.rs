//! The fast clearance check the transfer search samples with. Every link is
//! a row of spheres covering its capsules (the exact model's segments and
//! radius, kinematics' [`CollisionModel`]); every solid is an oriented box.
//! A configuration is clear when no sphere comes within the clearance of a
//! box or of a sphere of a non-neighbouring link. Each link first meets each
//! box and each other link as one bounding sphere (the coarse bound); only
//! the pairs that bound cannot clear are tested sphere by sphere. The tests
//! run over fixed-size `f32` lanes ([`lanes`]), several configurations' links
//! packed together, without allocation.
//!
//! The spheres cover the capsules (a segment of length `L` carries `n + 1`
//! spheres `L / n <= 3r / 4` apart of radius `sqrt(r^2 + (L / 2n)^2)`, padded
//! for `f32` rounding), so "clear" here implies clear by at least the same amount per
//! parry3d: the check is conservative, never the other way round (the test
//! `the_sphere_check_never_clears_what_parry_puts_inside_the_margin`).
pub mod edge;
pub mod lanes;

use inchworm_kinematics::collision::SEGMENTS;
use inchworm_kinematics::{Chain, CollisionModel, JointVector, Obstacle, Pose, World, JOINTS};
use lanes::{first, too_close_to_box, too_close_to_point, LaneBox, LaneSpheres, LANES};

/// Most spheres a configuration has; a longer link is refused at construction.
pub const MAX_SPHERES: usize = 192;
/// Configurations posed and tested together by [`SphereCheck::first_contact`].
pub const BATCH: usize = 4;
/// Largest distance between neighbouring spheres of a segment, in link
/// radii: each sphere then overhangs the capsule by under 7 % of the radius.
const SPHERE_SPACING: f64 = 0.75;
/// Padding on every sphere for `f32` rounding of coordinates within a few
/// metres of the chain's base (m).
const ROUNDING_PAD: f64 = 1e-5;

/// What a link of a configuration came too close to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Contact {
    /// Numbered like its joint (1..=7).
    pub link: usize,
    pub obstacle: Obstacle,
}

/// The clearance a configuration must keep (m): from solids, and between
/// non-neighbouring links.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Keep {
    pub solid: f64,
    pub link: f64,
}

/// The spheres of one configuration, in the chain's base frame.
#[derive(Debug, Clone, Copy)]
struct Posed {
    center: [[f32; 3]; MAX_SPHERES],
    /// Per link: its bounding sphere's centre and radius.
    bound: [([f32; 3], f32); JOINTS],
    /// Per segment: its bounding sphere's centre and radius.
    segment_bound: [([f32; 3], f32); SEGMENTS],
}

/// Spheres per segment and their radius, fixed by the model.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Layout {
    /// Intervals along the segment (spheres = intervals + 1).
    intervals: usize,
    radius: f32,
}

/// The sphere model of an arm rooted at one end on one station.
#[derive(Debug, Clone)]
pub struct SphereCheck {
    model: CollisionModel,
    chain: Chain,
    boxes: Vec<(usize, LaneBox)>,
    layout: [Layout; SEGMENTS],
    /// Index of each segment's first sphere; `first_sphere[SEGMENTS]` is the count.
    first_sphere: [usize; SEGMENTS + 1],
    radius: [f32; MAX_SPHERES],
    /// Largest sphere radius per link.
    link_radius: [f32; JOINTS],
    keep: [f32; 2],
}

impl SphereCheck {
    /// The check for `chain` rooted at `root` (world pose of its base end)
    /// on `world`, with the link geometry of `model`. Spheres are about one
    /// three quarters of a link radius apart.
    pub fn new(
        model: &CollisionModel,
        world: &World,
        chain: Chain,
        root: &Pose,
        keep: Keep,
    ) -> SphereCheck {
        let root_inv = root.inverse();
        let boxes = world
            .solids
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let pose = root_inv * s.pose;
                let r = pose.rotation.to_rotation_matrix();
                let t = pose.translation.vector;
                let axes = std::array::from_fn(|k| {
                    let c = r.matrix().column(k);
                    [c[0] as f32, c[1] as f32, c[2] as f32]
                });
                let half = s.half_extents;
                (
                    i,
                    LaneBox {
                        center: [t.x as f32, t.y as f32, t.z as f32],
                        axes,
                        half: [half.x as f32, half.y as f32, half.z as f32],
                    },
                )
            })
            .collect();
        // Segment lengths do not depend on the joints: take them at zero.
        let segments = model.link_segments(&chain, &Pose::identity(), &JointVector::zeros());
        let mut layout = [Layout {
            intervals: 0,
            radius: 0.0,
        }; SEGMENTS];
        let mut first_sphere = [0; SEGMENTS + 1];
        let mut radius = [0.0f32; MAX_SPHERES];
        let mut link_radius = [0.0f32; JOINTS];
        for (i, s) in segments.iter().enumerate() {
            let r = model.link_radius(s.link);
            let length = (s.end - s.start).norm();
            let intervals = (length / (SPHERE_SPACING * r)).ceil().max(1.0) as usize;
            let half_gap = 0.5 * length / intervals as f64;
            let covering = ((r * r + half_gap * half_gap).sqrt() + ROUNDING_PAD) as f32;
            layout[i] = Layout {
                intervals,
                radius: covering,
            };
            first_sphere[i + 1] = first_sphere[i] + intervals + 1;
            assert!(
                first_sphere[i + 1] <= MAX_SPHERES,
                "the arm's links need more than {MAX_SPHERES} spheres"
            );
            radius[first_sphere[i]..first_sphere[i + 1]].fill(covering);
            let l = &mut link_radius[s.link - 1];
            *l = l.max(covering);
        }
        SphereCheck {
            model: model.clone(),
            chain,
            boxes,
            layout,
            first_sphere,
            radius,
            link_radius,
            keep: [keep.solid as f32, keep.link as f32],
        }
    }

    /// The chain this check poses.
    pub fn chain(&self) -> &Chain {
        &self.chain
    }

    fn pose(&self, q: &JointVector, out: &mut Posed) {
        let segments = self.model.link_segments(&self.chain, &Pose::identity(), q);
        let f = |v: nalgebra::Vector3<f64>| [v.x as f32, v.y as f32, v.z as f32];
        for (i, s) in segments.iter().enumerate() {
            let n = self.layout[i].intervals;
            let step = (s.end - s.start) / n as f64;
            for k in 0..=n {
                out.center[self.first_sphere[i] + k] = f(s.start + step * k as f64);
            }
        }
        for (i, s) in segments.iter().enumerate() {
            let mid = 0.5 * (s.start + s.end);
            let spread = 0.5 * (s.end - s.start).norm() + ROUNDING_PAD;
            out.segment_bound[i] = (f(mid), spread as f32 + self.layout[i].radius);
        }
        for link in 1..=JOINTS {
            let (a, b) = (&segments[2 * link - 2], &segments[2 * link - 1]);
            let mid = 0.5 * (a.start + b.end);
            let spread = [a.start, a.end, b.start, b.end]
                .iter()
                .map(|p| (p - mid).norm())
                .fold(0.0, f64::max);
            out.bound[link - 1] = (
                f(mid),
                (spread + ROUNDING_PAD) as f32 + self.link_radius[link - 1],
            );
        }
    }

    /// Whether `q` keeps clear; the first contact found otherwise.
    pub fn check(&self, q: &JointVector) -> Result<(), Contact> {
        self.first_contact(std::slice::from_ref(q))
            .map_or(Ok(()), |(_, c)| Err(c))
    }

    /// The first of `qs` (at most [`BATCH`]) that does not keep clear, by
    /// index, and its contact; `None` when all do. The configurations' link
    /// bounds are tested against each box packed into the same lanes.
    pub fn first_contact(&self, qs: &[JointVector]) -> Option<(usize, Contact)> {
        assert!(qs.len() <= BATCH, "at most {BATCH} configurations at once");
        let mut posed = [Posed {
            center: [[0.0; 3]; MAX_SPHERES],
            bound: [([0.0; 3], 0.0); JOINTS],
            segment_bound: [([0.0; 3], 0.0); SEGMENTS],
        }; BATCH];
        for (q, p) in qs.iter().zip(posed.iter_mut()) {
            self.pose(q, p);
        }
        let posed = &posed[..qs.len()];
        let mut found: Option<(usize, Contact)> = None;
        let note = |found: &mut Option<(usize, Contact)>, config: usize, contact: Contact| {
            if found.is_none_or(|(c, _)| config < c) {
                *found = Some((config, contact));
            }
        };
        let [keep_solid, keep_link] = self.keep;
        // Solids: (configuration, link) bounds packed into lanes.
        let pairs = qs.len() * JOINTS;
        for (solid, b) in &self.boxes {
            for start in (0..pairs).step_by(LANES) {
                let mut lanes = LaneSpheres::EMPTY;
                for (lane, k) in (start..(start + LANES).min(pairs)).enumerate() {
                    let (c, r) = posed[k / JOINTS].bound[k % JOINTS];
                    lanes.set(lane, c, r + keep_solid);
                }
                let coarse = too_close_to_box(&lanes, b);
                for (lane, k) in (start..(start + LANES).min(pairs)).enumerate() {
                    if !coarse[lane] {
                        continue;
                    }
                    let (config, link) = (k / JOINTS, k % JOINTS + 1);
                    if self.link_near_box(&posed[config], link, b, keep_solid) {
                        note(
                            &mut found,
                            config,
                            Contact {
                                link,
                                obstacle: Obstacle::Solid(*solid),
                            },
                        );
                    }
                }
            }
        }
        // Non-neighbouring links.
        for (config, p) in posed.iter().enumerate() {
            if found.is_some_and(|(c, _)| c <= config) {
                break;
            }
            for a in 1..=JOINTS {
                for b in a + 2..=JOINTS {
                    let ((ca, ra), (cb, rb)) = (p.bound[a - 1], p.bound[b - 1]);
                    let d2: f32 = (0..3).map(|i| (ca[i] - cb[i]).powi(2)).sum();
                    let reach = ra + rb + keep_link;
                    if d2 >= reach * reach {
                        continue;
                    }
                    if self.links_near(p, a, b, keep_link) {
                        note(
                            &mut found,
                            config,
                            Contact {
                                link: a,
                                obstacle: Obstacle::Link(b),
                            },
                        );
                    }
                }
            }
        }
        found
    }

    /// Whether a sphere of `link` comes within `keep` of box `b`: segment
    /// bounds first, then the segment's spheres.
    fn link_near_box(&self, p: &Posed, link: usize, b: &LaneBox, keep: f32) -> bool {
        let mut bounds = LaneSpheres::EMPTY;
        for (lane, seg) in [2 * link - 2, 2 * link - 1].into_iter().enumerate() {
            let (c, r) = p.segment_bound[seg];
            bounds.set(lane, c, r + keep);
        }
        let coarse = too_close_to_box(&bounds, b);
        [2 * link - 2, 2 * link - 1]
            .into_iter()
            .zip(coarse)
            .any(|(seg, near)| {
                near && self.segment_spheres(seg).step_by(LANES).any(|start| {
                    let lanes = self.lanes_of(p, start, self.first_sphere[seg + 1], keep);
                    first(&too_close_to_box(&lanes, b)).is_some()
                })
            })
    }

    /// Whether a sphere of link `a` comes within `keep` of one of link `b`:
    /// segment pairs' bounds first, then their spheres.
    fn links_near(&self, p: &Posed, a: usize, b: usize, keep: f32) -> bool {
        for sa in [2 * a - 2, 2 * a - 1] {
            for sb in [2 * b - 2, 2 * b - 1] {
                let ((ca, ra), (cb, rb)) = (p.segment_bound[sa], p.segment_bound[sb]);
                let d2: f32 = (0..3).map(|i| (ca[i] - cb[i]).powi(2)).sum();
                let reach = ra + rb + keep;
                if d2 >= reach * reach {
                    continue;
                }
                let end = self.first_sphere[sb + 1];
                let near = self.segment_spheres(sb).step_by(LANES).any(|start| {
                    let lanes = self.lanes_of(p, start, end, keep);
                    self.segment_spheres(sa).any(|s| {
                        first(&too_close_to_point(&lanes, p.center[s], self.radius[s])).is_some()
                    })
                });
                if near {
                    return true;
                }
            }
        }
        false
    }

    fn segment_spheres(&self, seg: usize) -> std::ops::Range<usize> {
        self.first_sphere[seg]..self.first_sphere[seg + 1]
    }

    /// Spheres `start..end` (at most [`LANES`] of them used) in lanes, each
    /// reaching `keep` beyond its radius.
    fn lanes_of(&self, p: &Posed, start: usize, end: usize, keep: f32) -> LaneSpheres {
        let mut lanes = LaneSpheres::EMPTY;
        for (lane, s) in (start..(start + LANES).min(end)).enumerate() {
            lanes.set(lane, p.center[s], self.radius[s] + keep);
        }
        lanes
    }

    /// How far any point of any link may move between `a` and `b` (m),
    /// against the solids or against any non-neighbouring link, by
    /// kinematics' per-link reach bounds.
    pub fn displacement_bound(&self, a: &JointVector, b: &JointVector) -> f64 {
        let absolute = self
            .model
            .link_displacement_bounds(self.chain.base, a, b)
            .into_iter()
            .fold(0.0, f64::max);
        let mut relative = 0.0f64;
        for la in 1..=JOINTS {
            for lb in la + 2..=JOINTS {
                relative = relative.max(self.model.link_pair_displacement_bound(la, lb, a, b));
            }
        }
        absolute.max(relative)
    }
}

#[cfg(test)]
mod tests;
