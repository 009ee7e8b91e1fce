//! `run.mcap` beside `telemetry.csv`: the telemetry writer hands every record
//! to this sink on its own thread (`telemetry::RecordSink`), which writes it
//! into the run's MCAP recording (`inchworm-recording`). The loop sees none of
//! it: it only pushes records into the telemetry queue, as before.
use crate::records::telemetry::{RecordSink, TelemetryRecord};
use inchworm_protocol::{DaemonFault, PhaseCode};
use inchworm_recording::{RunRecording, Tick};

/// A telemetry record as the tick the recording (and the replay page) reads.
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
        qd_measured: None,
        effort: None,
        end_position: r.end_position,
        end0_orientation: r.end_orientation[0],
        magnet_on: r.magnet_on,
        latched: r.latched,
        fault: DaemonFault::try_from(r.fault).unwrap_or(DaemonFault::None),
    }
}

/// The recording the telemetry writer feeds; `None` when it could not be made
/// (the failure is kept for the run's report).
pub struct McapSink {
    pub recording: Option<RunRecording>,
}

impl RecordSink for McapSink {
    fn record(&mut self, record: &TelemetryRecord) {
        if let Some(recording) = self.recording.as_mut() {
            recording.record(&tick_of(record));
        }
    }
}
