//! The report for people: one table of figures, then deadlines, sweep and aims.
use super::figures::{percentiles, PERCENTILES};
use super::report::{BenchReport, ROUND_TRIP_BASELINE, SWEEP_SMOOTHING};
use std::fmt::Write;

fn ratio_cell(r: Option<f64>) -> String {
    match r {
        Some(r) => format!("{r:.2}"),
        None => "-".to_string(),
    }
}

pub fn render(report: &BenchReport) -> String {
    let mut out = String::new();
    write_header(&mut out, report);
    write_figures(&mut out, report);
    write_deadlines(&mut out, report);
    write_sweep(&mut out, report);
    write_aims(&mut out, report);
    let _ = writeln!(
        out,
        "\nhistograms (.hlog, .hgrm) and latency plot in {}",
        report.out_dir.display()
    );
    out
}

/// What ran: the rate, the phases' length, the backend, the real-time settings and each workload.
fn write_header(out: &mut String, report: &BenchReport) {
    let _ = writeln!(
        out,
        "armctl bench: {} Hz, {:.1} s per phase, backend {}, instance {}",
        report.rate_hz, report.duration_s, report.backend, report.instance
    );
    let _ = writeln!(out, "{}", report.realtime);
    for w in &report.workloads {
        let _ = writeln!(
            out,
            "workload ({} wait): {} walk, {} steps succeeded, {} restarts, {:.1} s",
            w.wait_mode, w.walk, w.steps_succeeded, w.restarts, w.duration_s
        );
    }
}

/// The table of figures: percentiles, counts and ratios against each row's baseline.
fn write_figures(out: &mut String, report: &BenchReport) {
    let _ = writeln!(out);
    let _ = write!(
        out,
        "{:<26} {:<4} {:<24}",
        "figure (us)", "", "ratio against"
    );
    for p in PERCENTILES {
        let _ = write!(out, " {p:>9}");
    }
    let _ = write!(out, " {:>8}", "count");
    for p in PERCENTILES {
        let _ = write!(out, " {:>7}", format!("x{p}"));
    }
    let _ = writeln!(out);
    for row in &report.figures.rows {
        let mark = if row.is_baseline() { "[B]" } else { "" };
        let against = row
            .against
            .as_ref()
            .map(|a| a.describe())
            .unwrap_or_else(|| "(baseline)".to_string());
        let _ = write!(out, "{:<26} {:<4} {:<24}", row.name, mark, against);
        for v in percentiles(&row.summary) {
            let _ = write!(out, " {v:>9.1}");
        }
        let _ = write!(out, " {:>8}", row.summary.count);
        for r in row.ratios {
            let _ = write!(out, " {:>7}", ratio_cell(r));
        }
        let _ = writeln!(out);
    }
    let _ = writeln!(
        out,
        "[B] = baseline measured in this run; x = ratio to the row's baseline (- = none)."
    );
    let _ = writeln!(
        out,
        "tick_compute, publish, notify, telemetry_handoff and ik have no same-run baseline: their ratio is the fraction of the period."
    );
    let _ = writeln!(out, "{ROUND_TRIP_BASELINE}.");
}

/// The missed deadlines of the bare loop and of each workload's control loop.
fn write_deadlines(out: &mut String, report: &BenchReport) {
    let _ = writeln!(out, "\nmissed deadlines at {} Hz:", report.rate_hz);
    let line = |who: &str, d: &super::baseline_loop::DeadlineCount| {
        format!(
            "  {who:<26} {:>8} missed of {:>9} due  ({:.5})",
            d.missed,
            d.ticks + d.missed,
            d.missed_rate()
        )
    };
    let _ = writeln!(out, "{}", line("bare loop [B]", &report.baseline_deadlines));
    for w in &report.workloads {
        let _ = writeln!(
            out,
            "{}",
            line(
                &format!("control loop ({} wait)", w.wait_mode),
                &w.deadlines
            )
        );
    }
}

/// The rate sweep and the highest rate within the baseline's bound.
fn write_sweep(out: &mut String, report: &BenchReport) {
    let _ = writeln!(
        out,
        "\nrate sweep (bare loop {0:.2} s; control loop at least {0:.2} s and one whole step):",
        report.sweep_duration_s
    );
    let _ = writeln!(
        out,
        "  {:>8} {:>12} {:>12} {:>10} {:>7} {:>8}",
        "rate Hz", "bare [B]", "loop", "smoothed x", "within", "ik calls"
    );
    for p in &report.sweep {
        let _ = writeln!(
            out,
            "  {:>8.0} {:>12.5} {:>12.5} {:>10.2} {:>7} {:>8}",
            p.rate_hz,
            p.baseline_missed_rate,
            p.loop_missed_rate,
            p.smoothed_ratio,
            if p.within { "yes" } else { "no" },
            p.loop_ik_count
        );
    }
    let highest = report
        .highest_rate_within
        .map(|r| format!("{r:.0} Hz"))
        .unwrap_or_else(|| "none".to_string());
    let _ = writeln!(
        out,
        "  highest rate within 1.2 x the baseline's missed rate: {highest}"
    );
    let _ = writeln!(out, "  {SWEEP_SMOOTHING}.");
}

/// Each aim: met, not met or not measured.
fn write_aims(out: &mut String, report: &BenchReport) {
    let _ = writeln!(out, "\naims (issues 4, 7 and 20):");
    for aim in &report.aims {
        let verdict = match aim.met {
            Some(true) => "met",
            Some(false) => "NOT met",
            None => "not measured",
        };
        let measured = aim
            .measured
            .map(|m| format!("{m:.3}"))
            .unwrap_or_else(|| "-".to_string());
        let _ = writeln!(
            out,
            "  {verdict:<12} {} (measured {measured}, limit {})",
            aim.aim, aim.limit
        );
    }
}
