//! The arm's clearance from the station at one instant, measured on its own:
//! link capsules built here from the DH frames (not the planner's
//! `CollisionModel`), rooted at the simulator's own end-0 pose, and parry
//! distances to every solid and every non-neighbouring link, every tick, with
//! no advancement or bounds. The planner promises at least half its margin
//! between its checks; this is what holds it to that.
use inchworm_kinematics::{ArmEnd, ArmModel, Chain, JointVector, Pose, World, JOINTS};
use nalgebra::Vector3;
use parry3d_f64::math::{Pose as PPose, Vector as PVector};
use parry3d_f64::query;
use parry3d_f64::shape::{Capsule, Cuboid};

pub struct TickClearance {
    chain: Chain,
    radii: [f64; JOINTS],
    a: [f64; JOINTS],
    /// Left out next to each magnet face (m), as the planner's rule says.
    face: f64,
    solids: Vec<(String, PPose, Cuboid)>,
}

fn v(x: &Vector3<f64>) -> PVector {
    PVector::new(x.x, x.y, x.z)
}

impl TickClearance {
    pub fn new(model: &ArmModel, world: &World, face_standoff: f64) -> TickClearance {
        TickClearance {
            chain: Chain::new(model, ArmEnd::End0),
            radii: model.link_radii,
            a: std::array::from_fn(|i| model.rows[i].a),
            face: face_standoff,
            solids: world
                .solids
                .iter()
                .map(|s| {
                    (
                        s.name.clone(),
                        PPose::new(
                            v(&s.pose.translation.vector),
                            v(&s.pose.rotation.scaled_axis()),
                        ),
                        Cuboid::new(v(&s.half_extents)),
                    )
                })
                .collect(),
        }
    }

    /// The least distance (m) at joints `q` with end 0's frame at `end0`, and
    /// what it is between.
    pub fn least(&self, end0: &Pose, q: &JointVector) -> (f64, String) {
        let mut frames = [Pose::identity(); JOINTS + 1];
        self.chain.fk_frames(q, &mut frames);
        let o = |k: usize| (end0 * frames[k]).translation.vector;
        let x = |k: usize| (end0 * frames[k]).rotation * Vector3::x();
        // Per link: points along it (start, bend, end), made capsules.
        let mut caps: Vec<(usize, Capsule)> = Vec::new();
        for k in 0..JOINTS {
            let (start, end) = (o(k), o(k + 1));
            let bend = end - x(k + 1) * self.a[k];
            let mut pieces = vec![(start, bend), (bend, end)];
            let cut = self.radii[k] + self.face;
            if k == 0 {
                pieces[0].0 = toward(start, pieces[0].1, cut);
            }
            if k == JOINTS - 1 {
                let last = if (end - bend).norm() > 1e-12 { 1 } else { 0 };
                let from = if last == 1 { bend } else { start };
                pieces[last].1 = toward(end, from, cut);
                pieces.truncate(last + 1);
            }
            for (p, q) in pieces {
                caps.push((k + 1, Capsule::new(v(&p), v(&q), self.radii[k])));
            }
        }
        let id = PPose::IDENTITY;
        let mut best = (f64::INFINITY, String::new());
        for (link, c) in &caps {
            for (name, pose, b) in &self.solids {
                let d = query::distance(&id, c, pose, b).map_or(0.0, |d| d.distance);
                if d < best.0 {
                    best = (d, format!("link {link} and solid `{name}`"));
                }
            }
        }
        for (i, (la, ca)) in caps.iter().enumerate() {
            for (lb, cb) in &caps[i + 1..] {
                if lb - la >= 2 {
                    let d = query::distance(&id, ca, &id, cb).map_or(0.0, |d| d.distance);
                    if d < best.0 {
                        best = (d, format!("links {la} and {lb}"));
                    }
                }
            }
        }
        best
    }
}

fn toward(from: Vector3<f64>, to: Vector3<f64>, by: f64) -> Vector3<f64> {
    let gap = to - from;
    if gap.norm() <= by {
        to
    } else {
        from + gap * (by / gap.norm())
    }
}
