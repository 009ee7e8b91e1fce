//! `run.mcap` beside `telemetry.csv`: the telemetry writer hands every record
//! to this sink on its own thread (`telemetry::RecordSink`), which writes it
//! into the run's MCAP recording (`inchworm-recording`). The loop sees none of
//! it: it only pushes records into the telemetry queue, as before.
use crate::r#loop::goals_and_state::Handoff;
use crate::records::telemetry::{RecordSink, TelemetryRecord};
use inchworm_protocol::{DaemonFault, PhaseCode};
use inchworm_recording::{RunRecording, Tick};
use std::sync::Arc;

/// A telemetry record as the tick the recording (and the replay page) reads
/// (`inchworm_recording::read_ticks` makes the same from the CSV).
/// The codes were the loop's own, so they decode; a byte that did not would
/// read as idle / no fault.
pub fn tick_of(r: &TelemetryRecord) -> Tick {
    Tick {
        tick: r.tick,
        wall_ns: r.wall_ns,
        t_s: r.t_s,
        phase: PhaseCode::try_from(r.phase).unwrap_or(PhaseCode::Idle),
        support_end: r.support_end,
        q_set: r.q_set,
        q_measured: r.q_measured,
        qd_measured: Some(r.qd_measured),
        effort: Some(r.effort),
        end_position: r.end_position,
        end0_orientation: r.end_orientation[0],
        magnet_on: r.magnet_on,
        latched: r.latched,
        fault: DaemonFault::try_from(r.fault).unwrap_or(DaemonFault::None),
        coil_current_ma: Some(r.coil_current_ma),
        hold_pull_m: Some(r.hold_pull_m),
    }
}

/// The recording the telemetry writer feeds; `None` when it could not be made
/// (the failure is kept for the run's report). After each pass over the
/// telemetry queue it takes the goal notes the command thread queued.
pub struct McapSink {
    pub recording: Option<RunRecording>,
    pub handoff: Arc<Handoff>,
}

impl RecordSink for McapSink {
    fn record(&mut self, record: &TelemetryRecord) {
        if let Some(recording) = self.recording.as_mut() {
            recording.record(&tick_of(record));
        }
    }

    fn drained(&mut self) {
        while let Some(note) = self.handoff.recorded_goals.pop() {
            if let Some(recording) = self.recording.as_mut() {
                recording.goal(&note);
            }
        }
    }
}
