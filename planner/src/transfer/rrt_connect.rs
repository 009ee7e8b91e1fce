//! Bidirectional RRT-Connect from one start configuration to a goal set.
//! One tree grows from the start; the other is a forest with a root at
//! every goal configuration, so the search reaches whichever goal is easiest
//! instead of trying goals one after another. Each iteration draws a
//! configuration uniformly within the joint limits, extends one tree a step
//! toward it and pulls the other tree toward the new node until they meet
//! or it is blocked; the trees then swap roles. A goal found unusable later
//! (its approach blocked) is dropped with its subtree and the search goes
//! on from the trees it has.
use super::seed::SplitMix;
use crate::clearance::edge::edge_contact;
use crate::clearance::SphereCheck;
use inchworm_kinematics::{JointLimits, JointVector, JOINTS};

/// How the search moves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Moves {
    /// Longest extension of a tree in one step (rad, Euclidean over the joints).
    pub extend_rad: f64,
    /// Largest motion of any link point between two samples of an edge (m);
    /// the sphere check must keep the margin plus half of it.
    pub check_step_m: f64,
}

const NO_PARENT: usize = usize::MAX;

#[derive(Debug, Clone, Copy)]
struct Node {
    q: JointVector,
    parent: usize,
    /// The goal the node descends from (goal trees), 0 in the start tree.
    root: usize,
}

/// One tree and which of its roots are no longer wanted.
struct Tree {
    nodes: Vec<Node>,
    goal_tree: bool,
}

/// A path from the start to a goal, and which goal.
#[derive(Debug, Clone, PartialEq)]
pub struct Found {
    pub goal: usize,
    pub path: Vec<JointVector>,
}

/// The search state: kept between calls to [`GoalSearch::run`] so that a
/// dropped goal costs no restart.
pub struct GoalSearch<'a> {
    check: &'a SphereCheck,
    limits: &'a [JointLimits; JOINTS],
    moves: Moves,
    start: Tree,
    goals: Tree,
    dropped: Vec<bool>,
    rng: SplitMix,
    /// Iterations spent so far.
    pub iterations: usize,
}

impl<'a> GoalSearch<'a> {
    /// `start` and every goal must already keep clear by `check`.
    pub fn new(
        check: &'a SphereCheck,
        limits: &'a [JointLimits; JOINTS],
        moves: Moves,
        start: JointVector,
        goals: &[JointVector],
        rng: SplitMix,
    ) -> GoalSearch<'a> {
        GoalSearch {
            check,
            limits,
            moves,
            start: Tree {
                nodes: vec![Node {
                    q: start,
                    parent: NO_PARENT,
                    root: 0,
                }],
                goal_tree: false,
            },
            goals: Tree {
                nodes: goals
                    .iter()
                    .enumerate()
                    .map(|(i, q)| Node {
                        q: *q,
                        parent: NO_PARENT,
                        root: i,
                    })
                    .collect(),
                goal_tree: true,
            },
            dropped: vec![false; goals.len()],
            rng,
            iterations: 0,
        }
    }

    /// Goal `goal` is not wanted any more: nothing more grows from it.
    pub fn drop_goal(&mut self, goal: usize) {
        self.dropped[goal] = true;
    }

    /// Goals not dropped.
    pub fn live_goals(&self) -> usize {
        self.dropped.iter().filter(|d| !**d).count()
    }

    /// The straight edge from the start to `goal`, if it keeps clear.
    pub fn direct(&self, goal: usize) -> Option<Found> {
        let (a, b) = (self.start.nodes[0].q, self.goals.nodes[goal].q);
        edge_contact(self.check, &a, &b, self.moves.check_step_m)
            .is_none()
            .then(|| Found {
                goal,
                path: vec![a, b],
            })
    }

    /// Searches until the trees meet at a live goal or `budget` more
    /// iterations are spent.
    pub fn run(&mut self, budget: usize) -> Option<Found> {
        for _ in 0..budget {
            if self.live_goals() == 0 {
                return None;
            }
            self.iterations += 1;
            let target = self.rng.joints(self.limits);
            let from_start = self.iterations % 2 == 1;
            let (grow, other) = if from_start {
                (&mut self.start, &mut self.goals)
            } else {
                (&mut self.goals, &mut self.start)
            };
            let growth = Growth {
                check: self.check,
                moves: &self.moves,
                dropped: &self.dropped,
            };
            let Some(new) = growth.extend(grow, &target) else {
                continue;
            };
            let q_new = grow.nodes[new].q;
            if let Some(met) = growth.connect(other, &q_new) {
                let (in_start, in_goals) = if from_start { (new, met) } else { (met, new) };
                return Some(self.path(in_start, in_goals));
            }
        }
        None
    }

    /// The path through start-tree node `a` and goal-tree node `b` (the same configuration).
    fn path(&self, a: usize, b: usize) -> Found {
        let mut path = Vec::new();
        let mut i = a;
        while i != NO_PARENT {
            path.push(self.start.nodes[i].q);
            i = self.start.nodes[i].parent;
        }
        path.reverse();
        let mut i = self.goals.nodes[b].parent;
        while i != NO_PARENT {
            path.push(self.goals.nodes[i].q);
            i = self.goals.nodes[i].parent;
        }
        Found {
            goal: self.goals.nodes[b].root,
            path,
        }
    }
}

/// The nearest live node of `tree` to `q`.
fn nearest(tree: &Tree, dropped: &[bool], q: &JointVector) -> Option<usize> {
    tree.nodes
        .iter()
        .enumerate()
        .filter(|(_, n)| !(tree.goal_tree && dropped[n.root]))
        .map(|(i, n)| (i, (n.q - q).norm_squared()))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(i, _)| i)
}

/// What every growth step reads: the collision check, the step sizes and the goals
/// dropped so far.
struct Growth<'a> {
    check: &'a SphereCheck,
    moves: &'a Moves,
    dropped: &'a [bool],
}

impl Growth<'_> {
    /// Grows `tree` one step from its nearest node toward `target`; the new node.
    fn extend(&self, tree: &mut Tree, target: &JointVector) -> Option<usize> {
        let near = nearest(tree, self.dropped, target)?;
        let from = tree.nodes[near].q;
        let gap = target - from;
        let distance = gap.norm();
        let to = if distance <= self.moves.extend_rad {
            *target
        } else {
            from + gap * (self.moves.extend_rad / distance)
        };
        if self.check.check(&to).is_err()
            || edge_contact(self.check, &from, &to, self.moves.check_step_m).is_some()
        {
            return None;
        }
        tree.nodes.push(Node {
            q: to,
            parent: near,
            root: tree.nodes[near].root,
        });
        Some(tree.nodes.len() - 1)
    }

    /// Grows `tree` toward `target` until it reaches it (the node there) or is blocked.
    fn connect(&self, tree: &mut Tree, target: &JointVector) -> Option<usize> {
        loop {
            let new = self.extend(tree, target)?;
            if tree.nodes[new].q == *target {
                return Some(new);
            }
        }
    }
}
