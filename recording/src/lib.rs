//! `run.mcap`: a run of the daemon as an MCAP recording that opens in the tools
//! robotics people use (Foxglove, Lichtblick, PlotJuggler, Rerun, ROS 2 bag
//! tools): joint states and commands, the arm's tf tree and URDF, the station
//! as tf frames and a scene, the daemon's status, events and goals, and the
//! run's setup files and latency figures as attachments.
//!
//! - `channels`: the topics, their schemas, and [`channels::TickEncoder`], the one
//!   encoding of a tick into their messages (for the file and the live feed).
//! - `recording`: [`RunRecording`], the writer (armd's telemetry thread runs it).
//! - `convert`: a recording for an older run folder, from its `telemetry.csv`.
//! - `ros2`: the ROS 2 message types, their `.msg` schemas and CDR encoding.
//! - `frames`: the tf frames; `scene`: the `foxglove.SceneUpdate`;
//!   `setup_files`: the arm and world as TOML files.
//! - `telemetry_file`: a run's `telemetry.csv` as [`Tick`]s; `run_events`: the
//!   events between two ticks. The replay page reads both from here.
pub mod channels;
pub mod convert;
pub mod frames;
pub mod recording;
pub mod ros2;
pub mod run_events;
pub mod scene;
pub mod setup_files;
pub mod telemetry_file;

pub use convert::{convert_run_folder, ConvertError};
pub use recording::{
    Clock, FinishedRecording, GoalNote, RecordingError, RecordingSetup, RunRecording,
    RECORDING_FILE,
};
pub use telemetry_file::{read_ticks, TelemetryFileError, Tick};
