//! The report for scripts: one JSON object. Every number is finite; `null`
//! stands for "no baseline" (a baseline row's own ratios, or an empty
//! baseline) and for an aim the run did not measure.
use super::figures::{percentiles, Against, PERCENTILES};
use super::report::{BenchReport, ROUND_TRIP_BASELINE, SWEEP_SMOOTHING};
use serde_json::{json, Map, Value};

fn finite(x: f64) -> Value {
    if x.is_finite() {
        json!(x)
    } else {
        Value::Null
    }
}

fn percentile_map(values: impl Iterator<Item = Value>) -> Value {
    let keys = PERCENTILES.iter().map(|p| p.replace('.', ""));
    Value::Object(keys.zip(values).collect::<Map<String, Value>>())
}

pub fn render(report: &BenchReport) -> Value {
    let figures: Vec<Value> = report
        .figures
        .rows
        .iter()
        .map(|row| {
            let (against, kind) = match &row.against {
                None => (Value::Null, "baseline"),
                Some(Against::Row(name)) => (json!(name), "row"),
                Some(Against::Period { .. }) => (json!("period"), "period"),
            };
            json!({
                "name": row.name,
                "what": row.what,
                "baseline": row.is_baseline(),
                "against": against,
                "against_kind": kind,
                "count": row.summary.count,
                "us": percentile_map(percentiles(&row.summary).into_iter().map(finite)),
                "ratio": percentile_map(row.ratios.into_iter().map(|r| r.map(finite).unwrap_or(Value::Null))),
            })
        })
        .collect();
    let deadlines = |d: &super::baseline_loop::DeadlineCount| json!({"ticks": d.ticks, "missed": d.missed, "missed_rate": finite(d.missed_rate())});
    let workloads: Vec<Value> = report
        .workloads
        .iter()
        .map(|w| {
            json!({
                "wait_mode": w.wait_mode,
                "walk": w.walk,
                "steps_succeeded": w.steps_succeeded,
                "restarts": w.restarts,
                "duration_s": w.duration_s,
                "deadlines": deadlines(&w.deadlines),
            })
        })
        .collect();
    let sweep: Vec<Value> = report
        .sweep
        .iter()
        .map(|p| {
            json!({
                "rate_hz": p.rate_hz,
                "baseline": {"ticks": p.baseline_ticks, "missed": p.baseline_missed, "missed_rate": finite(p.baseline_missed_rate)},
                "loop": {"ticks": p.loop_ticks, "missed": p.loop_missed, "missed_rate": finite(p.loop_missed_rate), "ik_count": p.loop_ik_count, "walk": p.walk},
                "smoothed_ratio": finite(p.smoothed_ratio),
                "within": p.within,
            })
        })
        .collect();
    let aims: Vec<Value> = report
        .aims
        .iter()
        .map(|a| json!({"name": a.name, "aim": a.aim, "measured": a.measured.map(finite), "limit": a.limit, "met": a.met}))
        .collect();
    json!({
        "instance": report.instance,
        "backend": report.backend,
        "rate_hz": report.rate_hz,
        "duration_s": report.duration_s,
        "realtime": report.realtime,
        "units": "microseconds; ratio = figure's percentile / its baseline's (for tick_compute, publish, notify, telemetry_handoff and ik: / the period)",
        "round_trip_baseline": ROUND_TRIP_BASELINE,
        "figures": figures,
        "missed_deadlines": {"baseline": deadlines(&report.baseline_deadlines), "workloads": workloads},
        "sweep": {
            "duration_s": report.sweep_duration_s,
            "smoothing": SWEEP_SMOOTHING,
            "points": sweep,
            "highest_rate_within_1_2x": report.highest_rate_within,
        },
        "aims": aims,
        "out_dir": report.out_dir.display().to_string(),
        "files": report.files.iter().map(|f| f.display().to_string()).collect::<Vec<_>>(),
    })
}
