//! `armctl bench` in a short run: its JSON parses, has every field, every
//! ratio is a finite number or null where documented, and the histogram files
//! and the plot are written. No timing threshold: this machine's figures are
//! whatever they are.
use inchworm_tests::{armctl, run, text, unique_instance, UNPRIVILEGED_ARMD_FLAGS};
use serde_json::Value;
use std::time::Duration;

fn number_or_null(v: &Value, what: &str) {
    assert!(
        v.is_null() || v.as_f64().is_some_and(f64::is_finite),
        "{what} is neither a finite number nor null: {v}"
    );
}

#[test]
fn a_short_bench_reports_every_figure_with_finite_ratios_and_writes_its_files() {
    let out_dir = tempfile::tempdir().expect("temp dir");
    let out = out_dir.path().to_str().expect("utf-8 path");
    let instance = unique_instance("bench");
    let mut args = vec![
        "bench",
        "--duration",
        "1",
        "--rates",
        "1000,2000",
        "--json",
        "--out",
        out,
        "--instance",
        &instance,
    ];
    args.extend(UNPRIVILEGED_ARMD_FLAGS);
    let output = run(armctl(), &args, Duration::from_secs(240));
    assert!(
        output.status.success(),
        "armctl bench failed:\n{}",
        text(&output.stderr)
    );
    let report: Value = serde_json::from_slice(&output.stdout)
        .unwrap_or_else(|e| panic!("bench JSON: {e}\n{}", text(&output.stdout)));

    for field in [
        "rate_hz",
        "duration_s",
        "realtime",
        "figures",
        "missed_deadlines",
        "sweep",
        "aims",
        "files",
    ] {
        assert!(report.get(field).is_some(), "no `{field}` in {report}");
    }
    let figures = report["figures"].as_array().expect("figures is an array");
    let names: Vec<&str> = figures
        .iter()
        .map(|f| f["name"].as_str().expect("figure name"))
        .collect();
    for name in [
        "bare_wake_latency",
        "wake_latency",
        "tick_compute",
        "ik",
        "bare_one_way_event",
        "setpoint_one_way_event",
        "bare_round_trip_event",
        "round_trip_event",
        "bare_one_way_poll",
        "setpoint_one_way_poll",
        "bare_round_trip_poll",
        "round_trip_poll",
        "backend_tick_event",
        "backend_tick_poll",
    ] {
        assert!(
            names.contains(&name),
            "figure {name} missing from {names:?}"
        );
    }
    for f in figures {
        let name = f["name"].as_str().unwrap();
        let is_baseline = f["baseline"].as_bool().expect("baseline flag");
        assert!(f["count"].as_u64().is_some(), "{name}: count");
        for p in ["p50", "p90", "p99", "p999", "max"] {
            let value = &f["us"][p];
            assert!(
                value.as_f64().is_some_and(f64::is_finite),
                "{name}: {p} = {value}"
            );
            let ratio = &f["ratio"][p];
            number_or_null(ratio, &format!("{name}: ratio {p}"));
            // A baseline row has no ratio of its own.
            if is_baseline {
                assert!(
                    ratio.is_null(),
                    "{name} is a baseline but has ratio {p} = {ratio}"
                );
            }
        }
        if !is_baseline {
            assert!(
                !f["against"].is_null(),
                "{name}: a measured row names its baseline"
            );
        }
    }
    // Every measured row with samples against a row with samples has ratios.
    let wake = figures
        .iter()
        .find(|f| f["name"] == "wake_latency")
        .unwrap();
    assert!(
        wake["ratio"]["p99"].as_f64().is_some(),
        "wake latency has a ratio: {wake}"
    );

    let points = report["sweep"]["points"].as_array().expect("sweep points");
    assert_eq!(points.len(), 2);
    for p in points {
        number_or_null(&p["smoothed_ratio"], "sweep smoothed ratio");
        assert!(
            p["smoothed_ratio"].is_number(),
            "smoothed ratio is always finite: {p}"
        );
        assert!(p["within"].is_boolean());
    }
    number_or_null(
        &report["sweep"]["highest_rate_within_1_2x"],
        "highest rate within",
    );

    let aims = report["aims"].as_array().expect("aims");
    assert_eq!(aims.len(), 10, "{aims:?}");
    for a in aims {
        number_or_null(&a["measured"], "aim measured");
        assert!(
            a["met"].is_boolean() || a["met"].is_null(),
            "aim met flag: {a}"
        );
    }
    // 10 kHz is not in this sweep: that aim says "not measured" rather than guessing.
    let top = aims
        .iter()
        .find(|a| a["name"].as_str().unwrap().starts_with("sustains_10khz"))
        .expect("10 kHz aim");
    assert!(top["met"].is_null(), "{top}");

    for name in names {
        for ext in ["hlog", "hgrm"] {
            let path = out_dir.path().join(format!("{name}.{ext}"));
            assert!(path.is_file(), "{} missing", path.display());
        }
    }
    let svg = std::fs::read_to_string(out_dir.path().join("latency.svg")).expect("latency.svg");
    assert!(
        svg.contains("<svg") && svg.contains("<text"),
        "the plot is an SVG with text labels"
    );
}
