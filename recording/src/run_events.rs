//! The events of a run, derived from its ticks: a magnet switched, an end
//! latched on or unlatched from a base, a fault raised or cleared, a back-off
//! or a stop begun. The recording's `/inchworm/events` channel and the replay
//! page's timeline (`inchworm-walk-page`) both take their events from here.
use crate::telemetry_file::Tick;
use inchworm_kinematics::World;
use inchworm_protocol::{DaemonFault, PhaseCode};
use serde::Serialize;

/// An end counts as at a base within this distance of it (m).
const AT_BASE_M: f64 = 0.02;

#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Event {
    pub t: f64,
    pub label: String,
}

/// The base nearest to `p` within [`AT_BASE_M`], by name.
pub fn base_at<'w>(world: &'w World, p: &[f64; 3]) -> Option<&'w str> {
    world
        .bases
        .iter()
        .map(|b| {
            let d = (b.position.coords - nalgebra::Vector3::from(*p)).norm();
            (d, b.name.as_str())
        })
        .filter(|(d, _)| *d <= AT_BASE_M)
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, name)| name)
}

/// The events between two successive ticks `a` and `b`, at `b`'s time: a magnet
/// switched, an end latched on or unlatched from a base (named when within
/// [`AT_BASE_M`]), a fault raised or cleared, a back-off or a stop begun.
pub fn events_between(a: &Tick, b: &Tick, world: &World) -> Vec<Event> {
    let mut events = Vec::new();
    for end in 0..2 {
        if a.magnet_on[end] != b.magnet_on[end] {
            let state = if b.magnet_on[end] { "on" } else { "off" };
            events.push(Event {
                t: b.t_s,
                label: format!("end {end} magnet {state}"),
            });
        }
        if a.latched[end] != b.latched[end] {
            let base = base_at(world, &b.end_position[end]).unwrap_or("no base");
            let label = if b.latched[end] {
                format!("end {end} latched on {base}")
            } else {
                format!("end {end} unlatched from {base}")
            };
            events.push(Event { t: b.t_s, label });
        }
    }
    if a.fault != b.fault {
        let label = match b.fault {
            DaemonFault::None => "fault cleared".to_string(),
            kind => format!("fault: {}", kind.name()),
        };
        events.push(Event { t: b.t_s, label });
    }
    if a.phase != b.phase && matches!(b.phase, PhaseCode::BackOff | PhaseCode::Stopping) {
        events.push(Event {
            t: b.t_s,
            label: b.phase.name().to_string(),
        });
    }
    events
}
