//! `armctl metrics`: the daemon's figures for Prometheus, served on
//! 127.0.0.1 (by default) at `GET /metrics` in Prometheus's text format 0.0.4
//! (`prometheus-client` encodes them as OpenMetrics; [`prometheus_text`] names a
//! counter's HELP and TYPE lines as its samples, which is all that differs for
//! these figures, and is what `promtool check metrics` reads: client_rust#51). It is off the loop as the view is: one thread follows
//! the daemon's status topic (100 Hz) and updates the figures, the view's
//! bounded HTTP server (`view::bounded_server`) answers scrapes. It sends the
//! daemon no command, so it needs no token; a scrape only reads.
//!
//! Counted from the status as it is sampled: a goal that ends within one status
//! period (10 ms) of the one before it counts once; latency percentiles are not
//! in the status (armd writes them into its run folder when it stops) and are
//! not served here.
use crate::daemon_link::{DaemonLink, LinkError};
use crate::view::bounded_server::{listen, response_bytes, serve, Request, ServerError};
use clap::Args;
use inchworm_protocol::{DaemonFault, OutcomeCode, Status};
use prometheus_client::encoding::text::encode;
use prometheus_client::encoding::EncodeLabelSet;
use prometheus_client::metrics::counter::Counter;
use prometheus_client::metrics::family::Family;
use prometheus_client::metrics::gauge::Gauge;
use prometheus_client::registry::Registry;
use std::io::Write;
use std::net::{IpAddr, Ipv4Addr, TcpStream};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// How often the status is looked at (the daemon publishes every 10 ms).
const POLL: Duration = Duration::from_millis(4);
/// A daemon whose status has not changed for this long counts as down.
const SILENCE: Duration = Duration::from_secs(1);
/// The exposition's media type: Prometheus's text format.
pub const CONTENT_TYPE: &str = "text/plain; version=0.0.4; charset=utf-8";

#[derive(Debug, Args)]
pub struct MetricsArgs {
    /// The global --instance (set by `main`).
    #[arg(skip)]
    pub instance: String,
    /// TCP port to serve on; 0 picks a free one (the URL is printed).
    #[arg(long, default_value_t = 9464)]
    port: u16,
    /// Address to listen on. The figures are read-only, but anything but a
    /// loopback address shows them to every host that reaches this one.
    #[arg(long, default_value_t = IpAddr::V4(Ipv4Addr::LOCALHOST))]
    bind: IpAddr,
}

#[derive(Debug, Clone, Hash, PartialEq, Eq, EncodeLabelSet)]
struct OutcomeLabel {
    outcome: &'static str,
}

#[derive(Debug, Clone, Hash, PartialEq, Eq, EncodeLabelSet)]
struct FaultLabel {
    fault: &'static str,
}

/// The figures, shared between the thread that follows the status and the
/// scrapes (each metric is atomics behind an `Arc`).
#[derive(Default)]
pub struct Figures {
    ticks: Counter,
    missed_deadlines: Counter,
    goals: Family<OutcomeLabel, Counter>,
    faults: Family<FaultLabel, Counter>,
    fault_active: Family<FaultLabel, Gauge>,
    daemon_up: Gauge,
    backend_alive: Gauge,
    feedback_age_seconds: Gauge<f64, AtomicU64>,
    goal_active: Gauge,
    records_unwritten: Gauge,
}

impl Figures {
    /// The figures and the registry that exposes them, every label value
    /// present from the start (a counter that is 0 is still shown).
    pub fn registered() -> (Arc<Figures>, Registry) {
        let figures = Arc::new(Figures::default());
        for outcome in OutcomeCode::ALL.iter().filter(|o| **o != OutcomeCode::None) {
            drop(figures.goals.get_or_create(&OutcomeLabel {
                outcome: outcome.name(),
            }));
        }
        for fault in DaemonFault::ALL.iter().filter(|f| **f != DaemonFault::None) {
            let label = FaultLabel {
                fault: fault.name(),
            };
            drop(figures.faults.get_or_create(&label));
            drop(figures.fault_active.get_or_create(&label));
        }
        let mut registry = Registry::with_prefix("inchworm");
        // One row per metric: its name, its help, the figure that holds it.
        macro_rules! register {
            ($($name:literal, $help:literal => $field:ident;)*) => {
                $(registry.register($name, $help, figures.$field.clone());)*
            };
        }
        register! {
            "loop_ticks", "Ticks of the daemon's loop" => ticks;
            "missed_deadlines", "Loop deadlines missed (skipped, never replayed)" => missed_deadlines;
            "goals", "Goals that ended, by outcome, as this exporter saw them end" => goals;
            "faults", "Faults raised, by fault, as this exporter saw them raised" => faults;
            "fault_active", "1 for the daemon's active fault" => fault_active;
            "daemon_up", "1 while the daemon's status is newer than 1 s" => daemon_up;
            "backend_alive", "1 while the backend answers (feedback younger than the daemon's timeout)" => backend_alive;
            "backend_feedback_age_seconds", "Age of the backend's newest feedback" => feedback_age_seconds;
            "goal_active", "1 while a goal runs" => goal_active;
            "records_unwritten", "Records the daemon could not write (a full disk)" => records_unwritten;
        }
        (figures, registry)
    }
}

/// What the last status was, to turn the daemon's totals and changes into
/// counts: a new daemon (another incarnation) starts its totals from zero.
#[derive(Debug, Default)]
pub struct Follower {
    last: Option<Status>,
}

impl Follower {
    /// Takes one new status into `figures`.
    pub fn observe(&mut self, s: &Status, figures: &Figures) {
        let same = self
            .last
            .as_ref()
            .filter(|l| l.daemon_incarnation == s.daemon_incarnation);
        let (ticks, missed) = match same {
            Some(l) => (
                s.tick.saturating_sub(l.tick),
                s.missed_deadlines.saturating_sub(l.missed_deadlines),
            ),
            None => (s.tick, s.missed_deadlines),
        };
        figures.ticks.inc_by(ticks);
        figures.missed_deadlines.inc_by(missed);
        if let Some(l) = same {
            if s.last_goal_id != 0 && s.last_goal_id != l.last_goal_id {
                if let Ok(outcome) = OutcomeCode::try_from(s.last_outcome) {
                    if outcome != OutcomeCode::None {
                        figures
                            .goals
                            .get_or_create(&OutcomeLabel {
                                outcome: outcome.name(),
                            })
                            .inc();
                    }
                }
            }
        }
        let fault = DaemonFault::try_from(s.fault_code).ok();
        let before = same.and_then(|l| DaemonFault::try_from(l.fault_code).ok());
        if let Some(fault) = fault.filter(|f| *f != DaemonFault::None && Some(*f) != before) {
            figures
                .faults
                .get_or_create(&FaultLabel {
                    fault: fault.name(),
                })
                .inc();
        }
        for known in DaemonFault::ALL.iter().filter(|f| **f != DaemonFault::None) {
            let label = FaultLabel {
                fault: known.name(),
            };
            figures
                .fault_active
                .get_or_create(&label)
                .set(i64::from(fault == Some(*known)));
        }
        figures.daemon_up.set(1);
        figures.backend_alive.set(i64::from(s.backend_alive != 0));
        figures
            .feedback_age_seconds
            .set(f64::from(s.feedback_age_ms) / 1000.0);
        figures.goal_active.set(i64::from(s.goal_active != 0));
        figures
            .records_unwritten
            .set(i64::try_from(s.records_unwritten).unwrap_or(i64::MAX));
        self.last = Some(*s);
    }
}

/// The exposition as a scrape gets it (Prometheus's text format).
pub fn exposition(registry: &Registry) -> String {
    let mut text = String::new();
    encode(&mut text, registry).expect("encoding into a String cannot fail");
    prometheus_text(&text)
}

/// Prometheus's text format 0.0.4 of an OpenMetrics exposition without units,
/// timestamps or exemplars (what [`Figures`] encode): a counter family `x`
/// has its samples named `x_total` in both, but its `# HELP` and `# TYPE` lines
/// say `x` in OpenMetrics and `x_total` in Prometheus's format; and the
/// `# EOF` line is OpenMetrics' only.
pub fn prometheus_text(openmetrics: &str) -> String {
    let counters: std::collections::HashSet<&str> = openmetrics
        .lines()
        .filter_map(|l| l.strip_prefix("# TYPE ")?.strip_suffix(" counter"))
        .collect();
    let mut out = String::with_capacity(openmetrics.len() + 16 * counters.len());
    for line in openmetrics.lines() {
        if line == "# EOF" {
            continue;
        }
        let renamed = ["# HELP ", "# TYPE "].iter().find_map(|tag| {
            let rest = line.strip_prefix(tag)?;
            let (name, tail) = rest.split_once(' ')?;
            counters
                .contains(name)
                .then(|| format!("{tag}{name}_total {tail}"))
        });
        out.push_str(renamed.as_deref().unwrap_or(line));
        out.push('\n');
    }
    out
}

fn answer(registry: &Registry, request: Request, mut stream: TcpStream) {
    let bytes = match (request.method.as_str(), request.path.as_str()) {
        ("GET", "/metrics") => response_bytes(200, CONTENT_TYPE, exposition(registry).as_bytes()),
        (_, "/metrics") => response_bytes(405, "text/plain", b"GET only\n"),
        _ => response_bytes(404, "text/plain", b"the figures are at /metrics\n"),
    };
    let _ = stream.write_all(&bytes);
}

fn follow(instance: &str, figures: &Figures, stop: &AtomicBool) {
    let mut link = match DaemonLink::open(instance) {
        Ok(link) => link,
        Err(e) => {
            eprintln!("armctl metrics: {e}");
            return;
        }
    };
    let mut follower = Follower::default();
    let mut last_news = Instant::now();
    let mut last_tick = None;
    while !stop.load(Ordering::Relaxed) {
        match link.status(Duration::ZERO) {
            Ok(s) if last_tick != Some((s.daemon_incarnation, s.tick)) => {
                last_tick = Some((s.daemon_incarnation, s.tick));
                last_news = Instant::now();
                follower.observe(&s, figures);
            }
            _ if last_news.elapsed() > SILENCE => {
                figures.daemon_up.set(0);
            }
            _ => {}
        }
        std::thread::sleep(POLL);
    }
}

/// Why `armctl metrics` stopped serving (or never served).
#[derive(Debug, thiserror::Error)]
pub enum MetricsError {
    #[error(transparent)]
    Server(#[from] ServerError),
    #[error(transparent)]
    Link(#[from] LinkError),
}

pub fn run(args: &MetricsArgs) -> Result<i32, MetricsError> {
    let (listener, address) = listen(args.bind, args.port)?;
    // Opened once here so that a bad instance fails before serving.
    drop(DaemonLink::open(&args.instance)?);
    let (figures, registry) = Figures::registered();
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        let _ = ctrlc::set_handler(move || stop.store(true, Ordering::SeqCst));
    }
    let follower = {
        let (instance, figures, stop) = (args.instance.clone(), figures.clone(), stop.clone());
        std::thread::Builder::new()
            .name("metrics-feed".into())
            .spawn(move || follow(&instance, &figures, &stop))
            .map_err(ServerError::StatusThread)?
    };
    println!(
        "armctl metrics: instance {} on http://{address}/metrics (Ctrl-C to stop)",
        args.instance
    );
    if !args.bind.is_loopback() {
        eprintln!(
            "armctl metrics: warning: listening on {}: any host that reaches it reads the daemon's figures",
            args.bind
        );
    }
    let registry = Arc::new(registry);
    let served = serve(
        listener,
        Arc::new(move |request, stream| answer(&registry, request, stream)),
        &stop,
    );
    stop.store(true, Ordering::SeqCst);
    let _ = follower.join();
    served.map_err(ServerError::Serve)?;
    Ok(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn status(incarnation: u64, tick: u64) -> Status {
        let mut s = Status::empty();
        s.daemon_incarnation = incarnation;
        s.tick = tick;
        s.backend_alive = 1;
        s
    }

    /// The exposition's line of `series` reads `series value`.
    fn assert_sample(text: &str, series: &str, value: &str) {
        assert_eq!(line(text, series), format!("{series} {value}"));
    }

    fn line<'a>(text: &'a str, name: &str) -> &'a str {
        text.lines()
            .find(|l| l.starts_with(name))
            .unwrap_or_else(|| panic!("no {name} in\n{text}"))
    }

    #[test]
    fn a_goal_ending_counts_once_by_its_outcome_and_a_new_daemon_starts_its_totals_afresh() {
        let (figures, registry) = Figures::registered();
        let mut follower = Follower::default();
        let mut s = status(7, 100);
        s.last_goal_id = 3;
        s.last_outcome = OutcomeCode::Succeeded as u8;
        // The goal that ended before the exporter came is not counted.
        follower.observe(&s, &figures);
        s.tick = 150;
        s.missed_deadlines = 2;
        s.last_goal_id = 4;
        s.last_outcome = OutcomeCode::Rejected as u8;
        follower.observe(&s, &figures);
        s.tick = 160;
        follower.observe(&s, &figures);
        let mut restarted = status(8, 30);
        restarted.fault_code = DaemonFault::BackendLost as u8;
        follower.observe(&restarted, &figures);
        follower.observe(&restarted, &figures);

        let text = exposition(&registry);
        assert_sample(&text, "inchworm_loop_ticks_total", "190");
        assert_sample(&text, "inchworm_missed_deadlines_total", "2");
        assert_sample(&text, "inchworm_goals_total{outcome=\"rejected\"}", "1");
        assert_sample(&text, "inchworm_goals_total{outcome=\"succeeded\"}", "0");
        let lost = DaemonFault::BackendLost.name();
        assert_sample(
            &text,
            &format!("inchworm_faults_total{{fault=\"{lost}\"}}"),
            "1",
        );
        assert_sample(
            &text,
            &format!("inchworm_fault_active{{fault=\"{lost}\"}}"),
            "1",
        );
        assert!(text.contains("# TYPE inchworm_loop_ticks_total counter\n"));
        assert!(text.contains("# HELP inchworm_loop_ticks_total Ticks of the daemon's loop.\n"));
        assert!(text.contains("# TYPE inchworm_daemon_up gauge\n"));
        assert!(!text.contains("# EOF"), "{text}");
    }
}
