//! Why `armctl bench` measured nothing: one error for the bench and its parts (flags,
//! hosted runs, baselines, files).
use crate::daemon_link::LinkError;
use crate::hosted_station::HostError;
use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    #[error("--duration must be a positive number of seconds, not {0}")]
    Duration(f64),
    #[error(transparent)]
    Rate(#[from] inchworm_daemon::config::rate_bound::RateOutOfBounds),
    #[error("--rates needs at least one rate")]
    NoRates,
    #[error("--rt-priority must be 0..=99, not {0}")]
    RtPriority(i32),
    #[error(transparent)]
    Setup(#[from] inchworm_cli_args::SetupLoadError),
    #[error("cannot create {}: {source}", path.display())]
    CreateOut {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("writing {name} into {}: {source}", out.display())]
    Histogram {
        name: String,
        out: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("plotting {}: {source}", path.display())]
    Plot {
        path: PathBuf,
        #[source]
        source: plotters::drawing::DrawingAreaErrorKind<std::io::Error>,
    },
    #[error("merging {figure}: {source:?}")]
    Merge {
        figure: &'static str,
        #[source]
        source: hdrhistogram::errors::AdditionError,
    },
    #[error(transparent)]
    Host(#[from] HostError),
    #[error(transparent)]
    Link(#[from] LinkError),
    #[error("the fallback demo walk's step to {base} failed: {reason}")]
    FallbackStep { base: String, reason: String },
    #[error("rate {0} Hz gives a zero period")]
    ZeroPeriod(f64),
    #[error("cannot start the {thread} thread: {source}")]
    Thread {
        thread: &'static str,
        #[source]
        source: std::io::Error,
    },
    #[error("the {thread} thread panicked")]
    Panicked { thread: &'static str },
    #[error("the echo thread ended before it was ready")]
    EchoNotReady,
    #[error("bare pub/sub echo on `{instance}`: {source}")]
    EchoPorts {
        instance: String,
        #[source]
        source: inchworm_protocol::OpenError,
    },
    #[error(transparent)]
    Open(#[from] inchworm_protocol::OpenError),
    #[error(transparent)]
    Receive(#[from] inchworm_protocol::ReceiveError),
    #[error(transparent)]
    Wait(#[from] inchworm_protocol::WaitError),
    #[error("bare pub/sub on `{instance}`: no answer within {seconds:.0} s")]
    NoEcho { instance: String, seconds: f64 },
    #[error("sweep at {rate} Hz: {source}")]
    Sweep {
        rate: f64,
        #[source]
        source: Box<BenchError>,
    },
}
