//! Per-tick telemetry: the loop pushes fixed-size records into a bounded
//! lock-free crossbeam queue; a writer thread drains it every few
//! milliseconds into CSV. The loop never wakes the writer (no futex, no lock);
//! a full queue drops the record and counts it; the count is reported.
use crossbeam::queue::ArrayQueue;
use std::io::{BufWriter, Write};
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;

/// One tick as the loop saw it. End positions and axes are in the world frame;
/// an end's axis is the direction that coincides with a base's axis when latched.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TelemetryRecord {
    pub tick: u64,
    /// CLOCK_MONOTONIC ns when the loop woke for this tick.
    pub wall_ns: u64,
    /// Trajectory clock (s): one nominal period per tick.
    pub t_s: f64,
    pub phase: u8,
    pub support_end: u8,
    pub q_set: [f64; 7],
    pub q_measured: [f64; 7],
    pub end_position: [[f64; 3]; 2],
    pub end_axis: [[f64; 3]; 2],
    /// Orientation of each end's frame (DH frame 0 / 7) as a unit quaternion (w, x, y, z).
    pub end_orientation: [[f64; 4]; 2],
    pub magnet_on: [bool; 2],
    pub latched: [bool; 2],
    pub wake_latency_ns: u64,
}

pub const CSV_HEADER: &str = "tick,wall_ns,t_s,phase,support_end,\
q_set_1,q_set_2,q_set_3,q_set_4,q_set_5,q_set_6,q_set_7,\
q_meas_1,q_meas_2,q_meas_3,q_meas_4,q_meas_5,q_meas_6,q_meas_7,\
end0_x,end0_y,end0_z,end0_ax,end0_ay,end0_az,end0_qw,end0_qx,end0_qy,end0_qz,\
end1_x,end1_y,end1_z,end1_ax,end1_ay,end1_az,end1_qw,end1_qx,end1_qy,end1_qz,\
magnet0,magnet1,latched0,latched1,wake_latency_ns";

/// The loop's end of the queue. Dropping it tells the writer to finish.
pub struct TelemetrySender {
    queue: Arc<ArrayQueue<TelemetryRecord>>,
    dropped: Arc<AtomicU64>,
    closed: Arc<AtomicBool>,
}

impl TelemetrySender {
    /// Never blocks, never allocates: a full queue counts a drop.
    pub fn send(&self, record: TelemetryRecord) {
        if self.queue.push(record).is_err() {
            self.dropped.fetch_add(1, Ordering::Relaxed);
        }
    }

    pub fn dropped(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }
}

impl Drop for TelemetrySender {
    fn drop(&mut self) {
        self.closed.store(true, Ordering::Release);
    }
}

/// The writer's end.
pub struct TelemetryReceiver {
    queue: Arc<ArrayQueue<TelemetryRecord>>,
    closed: Arc<AtomicBool>,
}

/// A queue of `capacity` records (allocated here, once).
pub fn channel(capacity: usize) -> (TelemetrySender, TelemetryReceiver) {
    let queue = Arc::new(ArrayQueue::new(capacity));
    let closed = Arc::new(AtomicBool::new(false));
    (
        TelemetrySender {
            queue: queue.clone(),
            dropped: Arc::new(AtomicU64::new(0)),
            closed: closed.clone(),
        },
        TelemetryReceiver { queue, closed },
    )
}

/// Writes every record until the sender is gone and the queue empty; returns the count written.
pub fn write_csv(path: &Path, rx: TelemetryReceiver) -> std::io::Result<u64> {
    let mut out = BufWriter::new(std::fs::File::create(path)?);
    writeln!(out, "{CSV_HEADER}")?;
    let mut written = 0;
    loop {
        let closed = rx.closed.load(Ordering::Acquire);
        while let Some(r) = rx.queue.pop() {
            write_row(&mut out, &r)?;
            written += 1;
        }
        if closed {
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    out.flush()?;
    Ok(written)
}

fn write_row(out: &mut impl Write, r: &TelemetryRecord) -> std::io::Result<()> {
    write!(
        out,
        "{},{},{:.6},{},{}",
        r.tick, r.wall_ns, r.t_s, r.phase, r.support_end
    )?;
    for v in r.q_set.iter().chain(r.q_measured.iter()) {
        write!(out, ",{v:.9}")?;
    }
    for e in 0..2 {
        for v in r.end_position[e]
            .iter()
            .chain(r.end_axis[e].iter())
            .chain(r.end_orientation[e].iter())
        {
            write!(out, ",{v:.9}")?;
        }
    }
    writeln!(
        out,
        ",{},{},{},{},{}",
        r.magnet_on[0] as u8,
        r.magnet_on[1] as u8,
        r.latched[0] as u8,
        r.latched[1] as u8,
        r.wake_latency_ns
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_row_has_one_value_per_header_column_and_nothing_is_lost() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.csv");
        let (tx, rx) = channel(4);
        let record = TelemetryRecord {
            tick: 1,
            wall_ns: 2,
            t_s: 0.001,
            phase: 3,
            support_end: 0,
            q_set: [0.1; 7],
            q_measured: [0.2; 7],
            end_position: [[1.0, 2.0, 3.0]; 2],
            end_axis: [[0.0, 0.0, 1.0]; 2],
            end_orientation: [[1.0, 0.0, 0.0, 0.0]; 2],
            magnet_on: [true, false],
            latched: [true, false],
            wake_latency_ns: 5,
        };
        let writer = std::thread::spawn(move || write_csv(&path, rx).map(|n| (n, path)));
        for _ in 0..6 {
            tx.send(record);
        }
        let dropped = tx.dropped();
        drop(tx);
        let (written, path) = writer.join().unwrap().unwrap();
        assert_eq!(
            written + dropped,
            6,
            "every record is written or counted as dropped"
        );
        let text = std::fs::read_to_string(path).unwrap();
        let mut lines = text.lines();
        let columns = lines.next().unwrap().split(',').count();
        for line in lines {
            assert_eq!(line.split(',').count(), columns, "{line}");
        }
    }
}
