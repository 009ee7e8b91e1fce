//! The aims of issues 4, 7 and 20, judged from the figures of this run (never assumed).
use super::figures::FigureSet;
use super::sweep::{SweepPoint, WITHIN_FACTOR};
use serde::Serialize;

/// One aim and whether this run met it.
#[derive(Debug, Clone, Serialize)]
pub struct Aim {
    pub name: &'static str,
    pub aim: String,
    /// The figure the aim is judged on (a ratio, or microseconds), `None` if not measured.
    pub measured: Option<f64>,
    pub limit: f64,
    /// `None` when the run did not measure what the aim needs.
    pub met: Option<bool>,
}

fn at_most(name: &'static str, aim: String, measured: Option<f64>, limit: f64) -> Aim {
    Aim {
        name,
        aim,
        measured,
        limit,
        met: measured.map(|m| m <= limit),
    }
}

/// Indices of p50 and p99 in a row's ratios (see `figures::PERCENTILES`).
const P50: usize = 0;
const P99: usize = 2;

pub fn judge(figures: &FigureSet, sweep: &[SweepPoint], top_rate_hz: f64) -> Vec<Aim> {
    let ratio = |row: &str, at: usize| figures.get(row).and_then(|r| r.ratios[at]);
    let mut aims = vec![
        at_most(
            "wake_latency_p99_within_1.2x_baseline",
            "loop wake latency p99 at most 1.2 x the bare loop's p99".into(),
            ratio("wake_latency", P99),
            1.2,
        ),
        at_most(
            "tick_compute_p99_under_10us",
            "tick compute p99 (wake to setpoint ready, IK included; publish, notify and telemetry hand-off are rows of their own) under 10 us".into(),
            figures
                .get("tick_compute")
                .filter(|r| r.summary.count > 0)
                .map(|r| r.summary.p99_us),
            10.0,
        ),
    ];
    for mode in ["event", "poll"] {
        aims.push(at_most(
            if mode == "event" { "setpoint_one_way_p50_within_1.2x_bare_event" } else { "setpoint_one_way_p50_within_1.2x_bare_poll" },
            format!("setpoint one-way p50 at most 1.2 x bare iceoryx2 one-way p50 (backend waits by {mode})"),
            ratio(&format!("setpoint_one_way_{mode}"), P50),
            1.2,
        ));
    }
    for (mode, limit, name) in [
        ("event", 1.5, "round_trip_p50_within_1.5x_bare_event"),
        ("poll", 2.0, "round_trip_p50_within_2x_bare_poll"),
    ] {
        aims.push(at_most(
            name,
            format!("round trip p50 at most {limit} x bare iceoryx2 ping-pong p50 (backend waits by {mode})"),
            ratio(&format!("round_trip_{mode}"), P50),
            limit,
        ));
    }
    for mode in ["event", "poll"] {
        aims.push(at_most(
            if mode == "event" {
                "backend_tick_p99_under_quarter_period_event"
            } else {
                "backend_tick_p99_under_quarter_period_poll"
            },
            format!(
                "backend tick p99 under a quarter of the period (backend waits by {mode}; issue 7)"
            ),
            ratio(&format!("backend_tick_{mode}"), P99),
            0.25,
        ));
    }
    for (rate_hz, name) in [
        (
            top_rate_hz / 2.0,
            "sustains_5khz_within_1.2x_baseline_missed_rate",
        ),
        (
            top_rate_hz,
            "sustains_10khz_within_1.2x_baseline_missed_rate",
        ),
    ] {
        let point = sweep.iter().find(|p| p.rate_hz == rate_hz);
        aims.push(Aim {
            name,
            aim: format!(
                "at {rate_hz:.0} Hz under the walk (IK per tick in Cartesian phases), smoothed missed-deadline rate at most {WITHIN_FACTOR} x the bare loop's"
            ),
            measured: point.map(|p| p.smoothed_ratio),
            limit: WITHIN_FACTOR,
            met: point.map(|p| p.within),
        });
    }
    aims
}
