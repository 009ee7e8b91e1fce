//! The timeline under the 3D view, derived from the ticks of a run: phase
//! segments, support-end segments, goals (runs of non-idle phases) and events
//! (magnet switched, latched, unlatched, latch retried, stopping, a fault raised
//! or cleared).
use inchworm_kinematics::World;
use inchworm_protocol::PhaseCode;
pub use inchworm_recording::run_events::Event;
use inchworm_recording::run_events::{base_at, events_between};
use inchworm_recording::Tick;
use serde::Serialize;

#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Segment {
    pub t0: f64,
    pub t1: f64,
    pub label: String,
}

#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Timeline {
    pub phases: Vec<Segment>,
    pub support: Vec<Segment>,
    pub goals: Vec<Segment>,
    pub events: Vec<Event>,
}

/// Segments of equal `key` over the ticks.
fn segments(ticks: &[Tick], key: impl Fn(&Tick) -> String) -> Vec<Segment> {
    let mut out: Vec<Segment> = Vec::new();
    for t in ticks {
        let label = key(t);
        match out.last_mut() {
            Some(s) if s.label == label => s.t1 = t.t_s,
            _ => out.push(Segment {
                t0: t.t_s,
                t1: t.t_s,
                label,
            }),
        }
    }
    out
}

pub fn timeline(ticks: &[Tick], world: &World) -> Timeline {
    let phase_name = |t: &Tick| t.phase.name().to_string();
    let phases = segments(ticks, phase_name);
    let support = segments(ticks, |t| format!("end {}", t.support_end));
    let mut events = Vec::new();
    let mut goals: Vec<Segment> = Vec::new();
    let mut goal_targets: Vec<String> = Vec::new();
    for pair in ticks.windows(2) {
        let (a, b) = (&pair[0], &pair[1]);
        events.extend(events_between(a, b, world));
        for end in 0..2 {
            if !a.latched[end] && b.latched[end] {
                let base = base_at(world, &b.end_position[end]).unwrap_or("no base");
                goal_targets.push(base.to_string());
            }
        }
        let (pa, pb) = (a.phase, b.phase);
        if pa == PhaseCode::Idle && pb != PhaseCode::Idle {
            goal_targets.clear();
            goals.push(Segment {
                t0: b.t_s,
                t1: b.t_s,
                label: String::new(),
            });
        }
        if pb != PhaseCode::Idle {
            if let Some(g) = goals.last_mut() {
                g.t1 = b.t_s;
                g.label = if goal_targets.is_empty() {
                    "goal".to_string()
                } else {
                    format!("goal: {}", goal_targets.join(", "))
                };
            }
        }
    }
    Timeline {
        phases,
        support,
        goals,
        events,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use inchworm_protocol::DaemonFault;

    fn tick(t_s: f64, phase: PhaseCode, latched1: bool, end1: [f64; 3]) -> Tick {
        Tick {
            wall_ns: (t_s * 1e9) as u64,
            t_s,
            end_position: [[0.0; 3], end1],
            magnet_on: [true, latched1],
            latched: [true, latched1],
            ..Tick::sample((t_s * 1000.0) as u64, phase)
        }
    }

    #[test]
    fn a_fault_raised_and_cleared_gives_two_events() {
        let world = World::preset("default").unwrap();
        let mut ticks = [0.0, 1.0, 2.0].map(|t| tick(t, PhaseCode::Idle, false, [0.1, 0.1, 0.5]));
        ticks[1].fault = DaemonFault::BackendLost;
        let t = timeline(&ticks, &world);
        let labels: Vec<(f64, &str)> = t.events.iter().map(|e| (e.t, e.label.as_str())).collect();
        assert_eq!(
            labels,
            [(1.0, "fault: backend lost"), (2.0, "fault cleared")],
            "{labels:?}"
        );
    }

    #[test]
    fn a_step_gives_one_goal_named_for_the_base_it_latched_on() {
        let world = World::preset("default").unwrap();
        let wall = world.bases[1].position.coords;
        let wall = [wall.x, wall.y, wall.z];
        let ticks = [
            tick(0.0, PhaseCode::Idle, false, [0.1, 0.1, 0.5]),
            tick(1.0, PhaseCode::Transfer, false, [0.2, 0.0, 0.4]),
            tick(2.0, PhaseCode::Latch, true, wall),
            tick(3.0, PhaseCode::Idle, true, wall),
        ];
        let t = timeline(&ticks, &world);
        assert_eq!(t.phases.len(), 4);
        assert_eq!(t.goals.len(), 1);
        assert_eq!(t.goals[0].label, "goal: wall");
        assert_eq!((t.goals[0].t0, t.goals[0].t1), (1.0, 2.0));
        assert!(t.events.iter().any(|e| e.label == "end 1 latched on wall"));
        assert!(t.events.iter().any(|e| e.label == "end 1 magnet on"));
    }
}
