//! Per-tick telemetry: the loop pushes fixed-size records into a bounded
//! lock-free crossbeam queue; a writer thread drains it every few
//! milliseconds into CSV. The loop never wakes the writer (no futex, no lock);
//! a full queue drops the record and counts it; the count is reported.
use crossbeam::queue::ArrayQueue;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, OnceLock};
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
    /// Measured joint velocities (rad/s), from the newest feedback.
    pub qd_measured: [f64; 7],
    /// Joint efforts the backend reports (N m); all 0 from a backend that has none.
    pub effort: [f64; 7],
    pub end_position: [[f64; 3]; 2],
    pub end_axis: [[f64; 3]; 2],
    /// Orientation of each end's frame (DH frame 0 / 7) as a unit quaternion (w, x, y, z).
    pub end_orientation: [[f64; 4]; 2],
    pub magnet_on: [bool; 2],
    pub latched: [bool; 2],
    pub wake_latency_ns: u64,
    /// The active fault, a `DaemonFault` as u8 (0: none).
    pub fault: u8,
    /// The emergency stop's state, an `EmergencyStopState` as u8 (0: clear).
    pub estop: u8,
    /// The brakes the setpoint commands, and the brakes the backend reports engaged.
    pub brakes: bool,
    pub brakes_engaged: bool,
    /// A jog runs this tick (the setpoint is the jog's).
    pub jog: bool,
    /// Each end's coil current (mA) the backend measures; 0 without a current sense.
    pub coil_current_ma: [f64; 2],
    /// The hold test's pull of the setpoint (m); 0 outside a test.
    pub hold_pull_m: f64,
}

pub const CSV_HEADER: &str = "tick,wall_ns,t_s,phase,support_end,\
q_set_1,q_set_2,q_set_3,q_set_4,q_set_5,q_set_6,q_set_7,\
q_meas_1,q_meas_2,q_meas_3,q_meas_4,q_meas_5,q_meas_6,q_meas_7,\
end0_x,end0_y,end0_z,end0_ax,end0_ay,end0_az,end0_qw,end0_qx,end0_qy,end0_qz,\
end1_x,end1_y,end1_z,end1_ax,end1_ay,end1_az,end1_qw,end1_qx,end1_qy,end1_qz,\
magnet0,magnet1,latched0,latched1,wake_latency_ns,fault,estop,brakes,brakes_engaged,jog,\
q_vel_1,q_vel_2,q_vel_3,q_vel_4,q_vel_5,q_vel_6,q_vel_7,\
effort_1,effort_2,effort_3,effort_4,effort_5,effort_6,effort_7,\
coil_ma0,coil_ma1,hold_pull_m";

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

/// How much telemetry a run keeps on disk: `files` files of at most
/// `file_bytes` each. `telemetry.csv` is the newest; when it is full it becomes
/// `telemetry.1.csv` (the older ones move up by one) and the oldest beyond
/// `files` is deleted, so the newest records are kept and the total stays
/// under `files * file_bytes`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TelemetryBound {
    pub file_bytes: u64,
    pub files: u32,
}

impl TelemetryBound {
    /// Files the cap is split into.
    pub const FILES: u32 = 4;

    /// A total cap of `cap_bytes` in [`Self::FILES`] files; `None`: no bound.
    pub fn from_cap(cap_bytes: Option<u64>) -> Option<TelemetryBound> {
        cap_bytes.map(|cap| TelemetryBound {
            file_bytes: (cap / u64::from(Self::FILES)).max(1),
            files: Self::FILES,
        })
    }
}

/// The writer's health, read by the command thread (never by the loop).
#[derive(Debug, Default)]
pub struct OutputHealth {
    unwritten: AtomicU64,
    written: AtomicU64,
    first_error: OnceLock<String>,
}

impl OutputHealth {
    /// Records that could not be written (the disk refused them).
    pub fn unwritten(&self) -> u64 {
        self.unwritten.load(Ordering::Relaxed)
    }
    /// Records written so far.
    pub fn written(&self) -> u64 {
        self.written.load(Ordering::Relaxed)
    }
    /// The first write failure, for a person: the file and the system's reason.
    pub fn first_error(&self) -> Option<&str> {
        self.first_error.get().map(String::as_str)
    }
    fn fail(&self, path: &Path, e: &std::io::Error, rows: u64) {
        let _ = self
            .first_error
            .set(format!("cannot write {}: {e}", path.display()));
        self.unwritten.fetch_add(rows, Ordering::Relaxed);
    }
}

/// Where the writer hands every record besides the CSV (armd: `run.mcap`,
/// `mcap_sink.rs`), on the writer's thread.
pub trait RecordSink {
    fn record(&mut self, record: &TelemetryRecord);
    /// Called after each pass over the queue.
    fn drained(&mut self) {}
}

/// No sink: the CSV alone.
impl RecordSink for () {
    fn record(&mut self, _: &TelemetryRecord) {}
}

/// Writes every record until the sender is gone and the queue empty. A write
/// failure (a full disk) is recorded in `health` at once; from then on the
/// writer keeps draining the queue and counts each record as unwritten, so the
/// loop is never held up. Returns the count written.
pub fn write_csv(
    path: &Path,
    rx: TelemetryReceiver,
    bound: Option<TelemetryBound>,
    health: &OutputHealth,
    sink: &mut dyn RecordSink,
) -> u64 {
    let mut file = RotatingCsv::open(path, bound).map_err(|e| health.fail(path, &e, 0));
    let mut batch = Vec::with_capacity(64 * 1024);
    loop {
        let closed = rx.closed.load(Ordering::Acquire);
        batch.clear();
        let mut rows = 0u64;
        while let Some(r) = rx.queue.pop() {
            write_row(&mut batch, &r).expect("writing to memory");
            sink.record(&r);
            rows += 1;
        }
        sink.drained();
        if rows > 0 {
            match &mut file {
                Ok(f) => match f.append(&batch) {
                    Ok(()) => {
                        health.written.fetch_add(rows, Ordering::Relaxed);
                    }
                    Err(e) => {
                        health.fail(&f.current, &e, rows);
                        // The file ends at its last whole row; nothing more goes into it.
                        file = Err(());
                    }
                },
                Err(()) => {
                    health.unwritten.fetch_add(rows, Ordering::Relaxed);
                }
            }
        }
        if closed {
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    health.written()
}

/// `telemetry.csv` and its rotated predecessors.
struct RotatingCsv {
    current: PathBuf,
    file: std::fs::File,
    bytes: u64,
    bound: Option<TelemetryBound>,
}

impl RotatingCsv {
    fn open(path: &Path, bound: Option<TelemetryBound>) -> std::io::Result<RotatingCsv> {
        let mut file = std::fs::File::create(path)?;
        let header = format!("{CSV_HEADER}\n");
        file.write_all(header.as_bytes())?;
        Ok(RotatingCsv {
            current: path.to_path_buf(),
            file,
            bytes: header.len() as u64,
            bound,
        })
    }

    fn append(&mut self, rows: &[u8]) -> std::io::Result<()> {
        if let Some(bound) = self.bound {
            if self.bytes + rows.len() as u64 > bound.file_bytes
                && self.bytes > CSV_HEADER.len() as u64 + 1
            {
                self.rotate(bound)?;
            }
        }
        if let Err(e) = self.file.write_all(rows) {
            // A full disk may have taken part of the batch: cut the file back to
            // its last whole row, so that what is on disk is whole rows only and
            // as many as were counted written.
            let _ = self.file.set_len(self.bytes);
            return Err(e);
        }
        self.bytes += rows.len() as u64;
        Ok(())
    }

    fn rotate(&mut self, bound: TelemetryBound) -> std::io::Result<()> {
        let oldest = rotated_path(&self.current, bound.files - 1);
        match std::fs::remove_file(&oldest) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(e),
            _ => {}
        }
        for n in (1..bound.files - 1).rev() {
            let from = rotated_path(&self.current, n);
            if from.exists() {
                std::fs::rename(&from, rotated_path(&self.current, n + 1))?;
            }
        }
        std::fs::rename(&self.current, rotated_path(&self.current, 1))?;
        *self = RotatingCsv::open(&self.current, self.bound)?;
        Ok(())
    }
}

/// `telemetry.csv` -> `telemetry.N.csv`.
pub fn rotated_path(path: &Path, n: u32) -> PathBuf {
    let stem = path
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("telemetry");
    path.with_file_name(format!("{stem}.{n}.csv"))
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
    write!(
        out,
        ",{},{},{},{},{},{},{},{},{},{}",
        r.magnet_on[0] as u8,
        r.magnet_on[1] as u8,
        r.latched[0] as u8,
        r.latched[1] as u8,
        r.wake_latency_ns,
        r.fault,
        r.estop,
        r.brakes as u8,
        r.brakes_engaged as u8,
        r.jog as u8
    )?;
    for v in r.qd_measured.iter().chain(r.effort.iter()) {
        write!(out, ",{v:.9}")?;
    }
    write!(
        out,
        ",{:.1},{:.1},{:.9}",
        r.coil_current_ma[0], r.coil_current_ma[1], r.hold_pull_m
    )?;
    writeln!(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(tick: u64) -> TelemetryRecord {
        TelemetryRecord {
            tick,
            wall_ns: 2,
            t_s: 0.001,
            phase: 3,
            support_end: 0,
            q_set: [0.1; 7],
            q_measured: [0.2; 7],
            qd_measured: [0.3; 7],
            effort: [0.0; 7],
            end_position: [[1.0, 2.0, 3.0]; 2],
            end_axis: [[0.0, 0.0, 1.0]; 2],
            end_orientation: [[1.0, 0.0, 0.0, 0.0]; 2],
            magnet_on: [true, false],
            latched: [true, false],
            wake_latency_ns: 5,
            fault: 0,
            estop: 0,
            brakes: false,
            brakes_engaged: false,
            jog: false,
            coil_current_ma: [0.0; 2],
            hold_pull_m: 0.0,
        }
    }

    /// The file this writer makes is the file the replay page reads: the columns are
    /// named in both, and this round trip is what keeps them one format.
    #[test]
    fn the_replay_page_reads_back_every_value_the_writer_wrote() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("telemetry.csv");
        let mut r = record(7);
        r.t_s = 0.25;
        r.phase = 4;
        r.support_end = 1;
        r.q_set = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7];
        r.q_measured = [-0.1, -0.2, -0.3, -0.4, -0.5, -0.6, -0.7];
        r.qd_measured = [0.01, 0.02, 0.03, 0.04, 0.05, 0.06, 0.07];
        r.effort = [1.5, -2.5, 3.0, 0.0, 0.25, -0.125, 4.0];
        r.end_position = [[1.5, -2.0, 0.25], [0.125, 0.5, -0.75]];
        r.end_orientation = [[0.5, 0.5, -0.5, 0.5], [1.0, 0.0, 0.0, 0.0]];
        r.magnet_on = [false, true];
        r.latched = [true, false];
        r.fault = 3;
        r.coil_current_ma = [1_500.0, 612.5];
        r.hold_pull_m = 0.003_25;
        let mut out = format!("{CSV_HEADER}\n").into_bytes();
        write_row(&mut out, &r).unwrap();
        std::fs::write(&path, out).unwrap();
        let ticks = inchworm_recording::read_ticks(&path).unwrap();
        assert_eq!(ticks.len(), 1);
        let t = ticks[0];
        assert_eq!(
            (t.tick, t.t_s, t.phase, t.support_end),
            (7, 0.25, inchworm_protocol::PhaseCode::Approach, 1)
        );
        assert_eq!(t.q_set, r.q_set);
        assert_eq!(t.q_measured, r.q_measured);
        assert_eq!(t.qd_measured, Some(r.qd_measured));
        assert_eq!(t.effort, Some(r.effort));
        assert_eq!(t.coil_current_ma, Some(r.coil_current_ma));
        assert_eq!(t.hold_pull_m, Some(r.hold_pull_m));
        assert_eq!(t.wall_ns, r.wall_ns);
        assert_eq!(t.end_position, r.end_position);
        assert_eq!(t.end0_orientation, r.end_orientation[0]);
        assert_eq!(
            (t.magnet_on, t.latched, t.fault),
            (
                r.magnet_on,
                r.latched,
                inchworm_protocol::DaemonFault::TrackingError
            )
        );
    }

    #[test]
    fn the_replay_page_refuses_a_phase_or_fault_that_is_no_known_code() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("telemetry.csv");
        for (phase, fault, message) in [
            (
                42,
                0,
                "`42` in column `phase` is not a known code (phase code 42 is unknown)",
            ),
            (
                0,
                9,
                "`9` in column `fault` is not a known code (daemon fault code 9 is unknown)",
            ),
        ] {
            let mut r = record(1);
            r.phase = phase;
            r.fault = fault;
            let mut out = format!("{CSV_HEADER}\n").into_bytes();
            write_row(&mut out, &r).unwrap();
            std::fs::write(&path, out).unwrap();
            let refused = inchworm_recording::read_ticks(&path).unwrap_err();
            assert!(
                refused.to_string().ends_with(&format!("line 2: {message}")),
                "{refused}"
            );
        }
    }

    /// Sends `n` records through a queue of `capacity` into `path`; returns (written, dropped).
    fn send_through(
        path: &Path,
        n: u64,
        capacity: usize,
        bound: Option<TelemetryBound>,
        health: Arc<OutputHealth>,
    ) -> (u64, u64) {
        let (tx, rx) = channel(capacity);
        let path = path.to_path_buf();
        let writer = std::thread::spawn(move || write_csv(&path, rx, bound, &health, &mut ()));
        for tick in 0..n {
            tx.send(record(tick));
            if tick % 16 == 15 {
                std::thread::sleep(Duration::from_millis(6));
            }
        }
        let dropped = tx.dropped();
        drop(tx);
        (writer.join().unwrap(), dropped)
    }

    #[test]
    fn every_row_has_one_value_per_header_column_and_nothing_is_lost() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.csv");
        let health = Arc::new(OutputHealth::default());
        let (written, dropped) = send_through(&path, 6, 4, None, health.clone());
        assert_eq!(
            written + dropped,
            6,
            "every record is written or counted as dropped"
        );
        assert_eq!(health.unwritten(), 0);
        assert_eq!(health.first_error(), None);
        let text = std::fs::read_to_string(path).unwrap();
        let mut lines = text.lines();
        let columns = lines.next().unwrap().split(',').count();
        for line in lines {
            assert_eq!(line.split(',').count(), columns, "{line}");
        }
    }

    #[test]
    fn rotation_keeps_the_newest_records_within_the_bound() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("telemetry.csv");
        let bound = TelemetryBound {
            file_bytes: 20_000,
            files: 3,
        };
        let health = Arc::new(OutputHealth::default());
        let (written, dropped) = send_through(&path, 2_000, 4096, Some(bound), health.clone());
        assert_eq!((written, dropped, health.unwritten()), (2_000, 0, 0));
        let mut files: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        files.sort();
        assert_eq!(
            files,
            vec![rotated_path(&path, 1), rotated_path(&path, 2), path.clone()],
            "the current file and files - 1 rotated ones"
        );
        let total: u64 = files.iter().map(|f| f.metadata().unwrap().len()).sum();
        assert!(
            total <= bound.file_bytes * u64::from(bound.files),
            "{total}"
        );
        // The newest record is in telemetry.csv, the oldest were dropped.
        let newest = std::fs::read_to_string(&path).unwrap();
        assert!(newest.lines().last().unwrap().starts_with("1999,"));
        let oldest = std::fs::read_to_string(rotated_path(&path, 2)).unwrap();
        let first_kept: u64 = oldest
            .lines()
            .nth(1)
            .unwrap()
            .split(',')
            .next()
            .unwrap()
            .parse()
            .unwrap();
        assert!(first_kept > 0, "the oldest records were dropped");
        for f in &files {
            let text = std::fs::read_to_string(f).unwrap();
            assert!(
                text.starts_with(CSV_HEADER),
                "{} has the header",
                f.display()
            );
        }
    }

    #[test]
    fn a_full_device_is_reported_and_every_record_counted_as_unwritten() {
        let full = Path::new("/dev/full");
        if !full.exists() {
            eprintln!("skipped: /dev/full does not exist on this machine");
            return;
        }
        let health = Arc::new(OutputHealth::default());
        let (written, dropped) = send_through(full, 100, 4096, None, health.clone());
        assert_eq!(written, 0);
        assert_eq!(health.unwritten() + dropped, 100);
        let error = health.first_error().expect("the failure is recorded");
        assert!(error.contains("/dev/full"), "{error}");
        assert!(error.contains("No space left on device"), "{error}");
    }
}
