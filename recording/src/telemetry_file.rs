//! A run's `telemetry.csv` (written by armd's `telemetry` module), read by
//! column name from the file's own header so that added columns do no harm.
//! The recording, `record-convert` and the replay page (`inchworm-walk-page`)
//! all read ticks from here; armd makes the same [`Tick`] from its records.
use inchworm_kinematics::Pose;
use inchworm_protocol::{DaemonFault, PhaseCode, UnknownCode};
use nalgebra::{Quaternion, Translation3, UnitQuaternion};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Why a telemetry file could not be read.
#[derive(Debug, Error)]
pub enum TelemetryFileError {
    #[error("cannot read {path}: {reason}")]
    Read { path: PathBuf, reason: String },
    #[error("{path}: no column `{column}` in the header")]
    MissingColumn { path: PathBuf, column: String },
    #[error("{path} line {line}: `{value}` in column `{column}` is not a number")]
    BadNumber {
        path: PathBuf,
        line: usize,
        column: String,
        value: String,
    },
    #[error("{path} line {line}: `{value}` in column `{column}` is not a known code ({reason})")]
    BadCode {
        path: PathBuf,
        line: usize,
        column: String,
        value: String,
        reason: String,
    },
    #[error("{path}: no telemetry rows (the run recorded no tick)")]
    Empty { path: PathBuf },
}

/// The columns a run's readers use, one per tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tick {
    pub tick: u64,
    /// CLOCK_MONOTONIC ns when the loop woke for this tick (0 in files without the column).
    pub wall_ns: u64,
    /// Trajectory clock (s).
    pub t_s: f64,
    pub phase: PhaseCode,
    pub support_end: u8,
    pub q_set: [f64; 7],
    pub q_measured: [f64; 7],
    /// Measured joint velocities (rad/s), in files that have them (`q_vel_1`..).
    pub qd_measured: Option<[f64; 7]>,
    /// Joint efforts the backend reports (N m), in files that have them (`effort_1`..).
    pub effort: Option<[f64; 7]>,
    /// World position of each end's frame.
    pub end_position: [[f64; 3]; 2],
    /// World orientation of end 0's frame (DH frame 0), (w, x, y, z).
    pub end0_orientation: [f64; 4],
    pub magnet_on: [bool; 2],
    pub latched: [bool; 2],
    /// The daemon's active fault (runs recorded before the column existed read none).
    pub fault: DaemonFault,
    /// Each end's coil current (mA; 0 from a backend without a current sense), in files
    /// that have it (`coil_ma0`, `coil_ma1`).
    pub coil_current_ma: Option<[f64; 2]>,
    /// The hold test's pull of the setpoint this tick (m; 0 outside a test), in files
    /// that have it (`hold_pull_m`).
    pub hold_pull_m: Option<f64>,
}

#[cfg(any(test, feature = "test-support"))]
impl Tick {
    /// The one tick the tests start from: tick `n` of a 1 kHz run (its wall and
    /// trajectory clocks from `n`) in `phase`, standing on end 0 with end 1 free, every
    /// joint at zero, no fault and no optional column. Tests set what they look at.
    pub fn sample(n: u64, phase: PhaseCode) -> Tick {
        Tick {
            tick: n,
            wall_ns: 1_000_000 * n,
            t_s: n as f64 * 1e-3,
            phase,
            support_end: 0,
            q_set: [0.0; 7],
            q_measured: [0.0; 7],
            qd_measured: None,
            effort: None,
            end_position: [[0.0; 3]; 2],
            end0_orientation: [1.0, 0.0, 0.0, 0.0],
            magnet_on: [true, false],
            latched: [true, false],
            fault: DaemonFault::None,
            coil_current_ma: None,
            hold_pull_m: None,
        }
    }
}

impl Tick {
    /// The record's `end_position` and `end0_orientation` from DH frame 0 and end 1's
    /// frame in the world: the inverse of [`Tick::frame0`].
    pub fn end_fields(frame0: &Pose, end1: &Pose) -> ([[f64; 3]; 2], [f64; 4]) {
        let r = frame0.rotation;
        (
            [
                frame0.translation.vector.into(),
                end1.translation.vector.into(),
            ],
            [r.w, r.i, r.j, r.k],
        )
    }

    /// DH frame 0 in the world: the record's end-0 position and (w, x, y, z) orientation.
    pub fn frame0(&self) -> Pose {
        let [x, y, z] = self.end_position[0];
        let [qw, qx, qy, qz] = self.end0_orientation;
        Pose::from_parts(
            Translation3::new(x, y, z),
            UnitQuaternion::from_quaternion(Quaternion::new(qw, qx, qy, qz)),
        )
    }
}

/// Every tick of the file, in order.
pub fn read_ticks(path: &Path) -> Result<Vec<Tick>, TelemetryFileError> {
    let text = std::fs::read_to_string(path).map_err(|e| TelemetryFileError::Read {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let columns = Columns::find(&header, path)?;
    let mut ticks = Vec::new();
    for (n, line) in lines.enumerate() {
        if line.is_empty() {
            continue;
        }
        let row = Row {
            path,
            header: &header,
            fields: line.split(',').collect(),
            line: n + 2,
        };
        ticks.push(columns.tick(&row)?);
    }
    if ticks.is_empty() {
        return Err(TelemetryFileError::Empty {
            path: path.to_path_buf(),
        });
    }
    Ok(ticks)
}

/// Where each of a [`Tick`]'s columns stands in the file (the optional ones `None` in
/// files without them).
struct Columns {
    tick: usize,
    t_s: usize,
    phase: usize,
    support: usize,
    q_set: Vec<usize>,
    q_meas: Vec<usize>,
    pos: [Vec<usize>; 2],
    orientation: Vec<usize>,
    magnet: Vec<usize>,
    latched: Vec<usize>,
    fault: Option<usize>,
    wall_ns: Option<usize>,
    q_vel: Option<Vec<usize>>,
    effort: Option<Vec<usize>>,
    coil: Option<Vec<usize>>,
    hold_pull: Option<usize>,
}

impl Columns {
    /// The columns in `header`; a required one missing is an error.
    fn find(header: &[&str], path: &Path) -> Result<Columns, TelemetryFileError> {
        let col = |name: &str| {
            header.iter().position(|h| *h == name).ok_or_else(|| {
                TelemetryFileError::MissingColumn {
                    path: path.to_path_buf(),
                    column: name.to_string(),
                }
            })
        };
        let cols = |names: &[String]| names.iter().map(|n| col(n)).collect::<Result<Vec<_>, _>>();
        let named =
            |prefix: &str, n: usize| (1..=n).map(|i| format!("{prefix}{i}")).collect::<Vec<_>>();
        Ok(Columns {
            tick: col("tick")?,
            t_s: col("t_s")?,
            phase: col("phase")?,
            support: col("support_end")?,
            q_set: cols(&named("q_set_", 7))?,
            q_meas: cols(&named("q_meas_", 7))?,
            pos: [
                cols(&["end0_x", "end0_y", "end0_z"].map(String::from))?,
                cols(&["end1_x", "end1_y", "end1_z"].map(String::from))?,
            ],
            orientation: cols(&["end0_qw", "end0_qx", "end0_qy", "end0_qz"].map(String::from))?,
            magnet: cols(&["magnet0", "magnet1"].map(String::from))?,
            latched: cols(&["latched0", "latched1"].map(String::from))?,
            fault: col("fault").ok(),
            wall_ns: col("wall_ns").ok(),
            q_vel: cols(&named("q_vel_", 7)).ok(),
            effort: cols(&named("effort_", 7)).ok(),
            coil: cols(&["coil_ma0", "coil_ma1"].map(String::from)).ok(),
            hold_pull: col("hold_pull_m").ok(),
        })
    }

    /// The tick of one row.
    fn tick(&self, row: &Row) -> Result<Tick, TelemetryFileError> {
        let number = |i: usize| row.number(i);
        let array7 = |c: &[usize]| row.array7(c);
        let point = |c: &[usize]| -> Result<[f64; 3], TelemetryFileError> {
            Ok([number(c[0])?, number(c[1])?, number(c[2])?])
        };
        let (magnet, latched, orientation) = (&self.magnet, &self.latched, &self.orientation);
        Ok(Tick {
            tick: number(self.tick)? as u64,
            wall_ns: self.wall_ns.map_or(Ok(0), |i| row.whole(i))?,
            t_s: number(self.t_s)?,
            phase: row.code(self.phase)?,
            support_end: number(self.support)? as u8,
            q_set: array7(&self.q_set)?,
            q_measured: array7(&self.q_meas)?,
            qd_measured: self.q_vel.as_deref().map(array7).transpose()?,
            effort: self.effort.as_deref().map(array7).transpose()?,
            end_position: [point(&self.pos[0])?, point(&self.pos[1])?],
            end0_orientation: [
                number(orientation[0])?,
                number(orientation[1])?,
                number(orientation[2])?,
                number(orientation[3])?,
            ],
            magnet_on: [number(magnet[0])? > 0.5, number(magnet[1])? > 0.5],
            latched: [number(latched[0])? > 0.5, number(latched[1])? > 0.5],
            fault: match self.fault {
                Some(i) => row.code(i)?,
                None => DaemonFault::None,
            },
            coil_current_ma: match &self.coil {
                Some(c) => Some([number(c[0])?, number(c[1])?]),
                None => None,
            },
            hold_pull_m: self.hold_pull.map(number).transpose()?,
        })
    }
}

/// One line of the file, split into its fields, and how its values read.
struct Row<'a> {
    path: &'a Path,
    header: &'a [&'a str],
    fields: Vec<&'a str>,
    /// Its line number in the file (the header is line 1).
    line: usize,
}

impl Row<'_> {
    fn raw(&self, i: usize) -> &str {
        self.fields.get(i).copied().unwrap_or("")
    }

    fn bad_number(&self, i: usize) -> TelemetryFileError {
        TelemetryFileError::BadNumber {
            path: self.path.to_path_buf(),
            line: self.line,
            column: self.header[i].to_string(),
            value: self.raw(i).to_string(),
        }
    }

    /// Column `i` as a number.
    fn number(&self, i: usize) -> Result<f64, TelemetryFileError> {
        self.raw(i).parse::<f64>().map_err(|_| self.bad_number(i))
    }

    /// Column `i` parsed whole: monotonic nanoseconds exceed what an f64 holds exactly.
    fn whole(&self, i: usize) -> Result<u64, TelemetryFileError> {
        self.raw(i).parse::<u64>().map_err(|_| self.bad_number(i))
    }

    /// Column `i` as a wire code: a whole number that decodes as one of `T`'s codes.
    fn code<T: TryFrom<u8, Error = UnknownCode>>(&self, i: usize) -> Result<T, TelemetryFileError> {
        let value = self.number(i)?;
        let decoded = if value.fract() != 0.0 || !(0.0..=255.0).contains(&value) {
            Err("not a byte".to_string())
        } else {
            T::try_from(value as u8).map_err(|e| e.to_string())
        };
        decoded.map_err(|reason| TelemetryFileError::BadCode {
            path: self.path.to_path_buf(),
            line: self.line,
            column: self.header[i].to_string(),
            value: self.raw(i).to_string(),
            reason,
        })
    }

    /// Seven columns (a joint vector) as numbers.
    fn array7(&self, c: &[usize]) -> Result<[f64; 7], TelemetryFileError> {
        let mut out = [0.0; 7];
        for (o, &i) in out.iter_mut().zip(c) {
            *o = self.number(i)?;
        }
        Ok(out)
    }
}
