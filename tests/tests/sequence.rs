//! Sequences over the real binaries (armsim kinematic, armd, armctl), issue 16:
//! - `armctl sequence check` refuses a sequence with a step that cannot be done,
//!   naming the entry, and nothing moves;
//! - `armctl sequence run` killed (SIGKILL) once the daemon has the sequence: the
//!   daemon runs it to its checkpoint and holds there in double support, and
//!   `armctl proceed` takes it to its end;
//! - `armctl stop` mid-sequence ends it with one outcome naming the entry;
//! - armd killed (SIGKILL) mid-sequence and started again: status says the sequence
//!   was interrupted at entry k, and nothing moves by itself.
//!
//! Every run's telemetry passes the walk invariants (never both ends free, no
//! setpoint jump).
use inchworm_kinematics::{ArmModel, World};
use inchworm_tests::walk_invariants::assert_walk_invariants;
use inchworm_tests::{armctl, latest_run, stdout_json, text, Running, Station, Telemetry};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::time::Duration;

const LONG: Duration = Duration::from_secs(240);

/// The walk's sequence with a checkpoint after the first step.
const WITH_CHECKPOINT: &str = r#"
name = "with-checkpoint"
[[entry]]
step = "wall"
[[entry]]
checkpoint = "wall latched"
[[entry]]
wait = 0.2
[[entry]]
step = "ceiling"
"#;

fn write_sequence(dir: &Path, name: &str, body: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, body).unwrap();
    path
}

/// The sequence record this test's daemon left in the state folder (removed at the end).
fn sequence_record(station: &Station) -> PathBuf {
    inchworm_protocol::default_location().join(format!("{}.sequence.json", station.instance))
}

fn remove_records(station: &Station) {
    for kind in ["sequence", "stance"] {
        let _ = std::fs::remove_file(
            inchworm_protocol::default_location().join(format!("{}.{kind}.json", station.instance)),
        );
    }
}

fn path_str(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The newest run under `out`, its walk invariants checked on every row.
fn checked_run(out: &Path) -> Telemetry {
    let t = Telemetry::read(&latest_run(out).join("telemetry.csv"));
    let model = ArmModel::preset("default").unwrap();
    let world = World::preset("default").unwrap();
    assert_walk_invariants(&t, &model, &world, 1000.0);
    t
}

/// Terminates armd and checks the walk invariants on every row of its run.
fn finish(station: &mut Station) -> (Telemetry, String) {
    let (exit, stderr) = station.terminate_daemon();
    assert!(exit.success(), "{stderr}");
    let t = checked_run(&station.out_dir);
    remove_records(station);
    (t, stderr)
}

/// The commanded joints of every row are those of the first (nothing moved).
fn assert_still(t: &Telemetry) {
    assert!(!t.is_empty());
    for i in 0..t.len() {
        for j in 1..=7 {
            let col = format!("q_set_{j}");
            assert_eq!(t.get(i, &col), t.get(0, &col), "row {i}: joint {j} moved");
        }
    }
}

#[test]
fn check_refuses_a_sequence_whose_step_cannot_be_done_and_nothing_moves() {
    let out = tempfile::tempdir().unwrap();
    let mut station = Station::start("seqcheck", "default", "default", out.path());
    // After the step onto the wall the free end is the one on the floor: a step onto
    // the floor is refused, so the whole sequence is.
    let bad = write_sequence(
        out.path(),
        "bad.toml",
        "[[entry]]\nstep = \"wall\"\n[[entry]]\nstep = \"floor\"\n[[entry]]\nstep = \"ceiling\"\n",
    );
    let before = station.status();
    let check = station.armctl(&["sequence", "check", path_str(&bad), "--json"], LONG);
    assert!(!check.status.success(), "the check passed");
    let answer = stdout_json(&check);
    println!("check: {answer}");
    assert_eq!(answer["accepted"], false, "{answer}");
    assert_eq!(answer["entry"], 2, "{answer}");
    assert_eq!(answer["what"], "step floor", "{answer}");
    let text_check = station.armctl(&["sequence", "check", path_str(&bad)], LONG);
    let said = text(&text_check.stdout);
    assert!(
        said.contains("entry 2 (step floor) cannot be done"),
        "{said}"
    );

    // `run` refuses it the same way before the daemon sees it.
    let run = station.armctl(&["sequence", "run", path_str(&bad), "--json"], LONG);
    assert!(!run.status.success());
    assert_eq!(stdout_json(&run)["entry"], 2);

    // A wrong file names its line.
    let typo = write_sequence(
        out.path(),
        "typo.toml",
        "[[entry]]\nstep = \"wall\"\n[[entry]]\nstpe = \"ceiling\"\n",
    );
    let refused = station.armctl(&["sequence", "check", path_str(&typo)], LONG);
    assert!(!refused.status.success());
    let err = text(&refused.stderr);
    assert!(err.contains("typo.toml:4"), "{err}");

    let after = station.status();
    assert_eq!(after["sequence"], Value::Null, "{after}");
    assert_eq!(after["q_commanded"], before["q_commanded"], "the arm moved");
    assert_eq!(
        after["last_goal"]["id"], before["last_goal"]["id"],
        "{after}"
    );
    let (t, _) = finish(&mut station);
    assert_still(&t);
}

#[test]
fn a_sequence_goes_on_without_its_client_holds_at_its_checkpoint_and_proceeds() {
    let out = tempfile::tempdir().unwrap();
    let mut station = Station::start("seqkill", "default", "default", out.path());
    let file = write_sequence(out.path(), "walk.toml", WITH_CHECKPOINT);
    let client = Running::spawn(
        "armctl sequence run",
        armctl(),
        &[
            "sequence",
            "run",
            path_str(&file),
            "--instance",
            &station.instance,
        ],
    );
    let running = station.wait_status(LONG, |s| s["sequence"]["state"] == "running");
    client.signal(libc::SIGKILL);
    let _ = client.wait_with_output(Duration::from_secs(10));
    println!("client killed at: {}", running["sequence"]);

    let held = station.wait_status(LONG, |s| s["sequence"]["state"] == "at-checkpoint");
    assert_eq!(held["sequence"]["entry"], 2, "{held}");
    assert_eq!(held["sequence"]["next_checkpoint"], 2, "{held}");
    assert_eq!(held["phase"], "idle", "{held}");
    assert_eq!(
        held["latched"],
        serde_json::json!([true, true]),
        "double support: {held}"
    );
    assert_eq!(held["latched_base"][1], "wall", "{held}");
    // It holds: a second later it is still there and the arm has not moved.
    std::thread::sleep(Duration::from_secs(1));
    let still = station.status();
    assert_eq!(still["sequence"]["state"], "at-checkpoint", "{still}");
    assert_eq!(
        still["q_commanded"], held["q_commanded"],
        "the arm moved at the checkpoint"
    );
    // A goal of a client's own is refused while the sequence holds.
    let busy = station.refused_step("ceiling");
    assert_eq!(busy["cause"], "busy", "{busy}");

    let proceed = station.armctl(&["proceed", "--json"], LONG);
    assert!(proceed.status.success(), "{}", text(&proceed.stdout));
    let done = station.wait_status(LONG, |s| {
        !matches!(
            s["sequence"]["state"].as_str(),
            Some("running" | "at-checkpoint")
        )
    });
    println!("ended: {}", done["sequence"]);
    assert_eq!(done["sequence"]["state"], "succeeded", "{done}");
    assert_eq!(done["latched_base"][0], "ceiling", "{done}");
    // Nothing to proceed from any more.
    let again = station.armctl(&["proceed", "--json"], LONG);
    assert!(!again.status.success());
    assert_eq!(stdout_json(&again)["cause"], "not-at-checkpoint");
    let (t, _) = finish(&mut station);
    println!("{} telemetry rows", t.len());
}

#[test]
fn a_stop_mid_sequence_ends_it_with_one_outcome_naming_the_entry() {
    let out = tempfile::tempdir().unwrap();
    let mut station = Station::start("seqstop", "default", "default", out.path());
    let file = write_sequence(
        out.path(),
        "two.toml",
        "name = \"two\"\n[[entry]]\nwait = 0.1\n[[entry]]\nstep = \"wall\"\n[[entry]]\nstep = \"ceiling\"\n",
    );
    let run = station.armctl(
        &["sequence", "run", path_str(&file), "--no-wait", "--json"],
        LONG,
    );
    let accepted = stdout_json(&run);
    assert_eq!(accepted["accepted"], true, "{accepted}");
    let id = accepted["sequence_id"].as_u64().unwrap();
    station.wait_status(LONG, |s| {
        s["sequence"]["entry"] == 2 && s["goal"]["active"] == true && s["phase"] == "transfer"
    });
    let stop = station.armctl(&["stop"], LONG);
    assert!(stop.status.success());
    let ended = station.wait_status(LONG, |s| s["sequence"]["state"] == "aborted");
    let q = &ended["sequence"];
    println!("stopped: {q}");
    assert_eq!(q["id"], id);
    assert_eq!(q["entry"], 2, "{q}");
    assert_eq!(q["cause"], "stopped-in-sequence", "{q}");
    assert_eq!(
        q["reason"], "stopped by request in sequence entry 2 of 3 (step wall)",
        "{q}"
    );
    // Nothing after: the third entry never starts.
    std::thread::sleep(Duration::from_millis(500));
    let later = station.status();
    assert_eq!(later["goal"]["active"], false, "{later}");
    assert_eq!(later["sequence"], ended["sequence"], "{later}");
    let (_, stderr) = finish(&mut station);
    let outcomes = stderr
        .lines()
        .filter(|l| l.starts_with(&format!("armd: sequence {id} ")) && !l.contains("accepted"))
        .collect::<Vec<_>>();
    assert_eq!(outcomes.len(), 1, "one outcome: {outcomes:?}");
    assert!(
        outcomes[0].contains("aborted: stopped by request in sequence entry 2"),
        "{outcomes:?}"
    );
}

#[test]
fn a_restarted_daemon_says_the_sequence_was_interrupted_and_moves_nothing() {
    let out = tempfile::tempdir().unwrap();
    let mut station = Station::start("seqrestart", "default", "default", out.path());
    let file = write_sequence(out.path(), "walk.toml", WITH_CHECKPOINT);
    let run = station.armctl(
        &["sequence", "run", path_str(&file), "--no-wait", "--json"],
        LONG,
    );
    assert_eq!(stdout_json(&run)["accepted"], true);
    let held = station.wait_status(LONG, |s| s["sequence"]["state"] == "at-checkpoint");
    assert!(sequence_record(&station).exists());
    let armd = station.armd.take().unwrap();
    armd.signal(libc::SIGKILL);
    let _ = armd.wait_with_output(Duration::from_secs(10));
    // The killed daemon's rows are whole and keep the invariants.
    let first = checked_run(out.path());
    assert!(!first.is_empty());

    let second = tempfile::tempdir().unwrap();
    station.armd = Some(station.spawn_armd(second.path()));
    station.out_dir = second.path().to_path_buf();
    let status = station.wait_status(LONG, |s| s["phase"] == "idle");
    let q = &status["sequence"];
    println!("after the restart: {q}");
    assert_eq!(q["state"], "interrupted", "{status}");
    assert_eq!(q["entry"], 2, "{q}");
    assert_eq!(q["id"], held["sequence"]["id"], "{q}");
    assert_eq!(q["cause"], "interrupted-by-restart", "{q}");
    assert!(
        q["reason"]
            .as_str()
            .unwrap()
            .contains("interrupted at entry 2 of 4"),
        "{q}"
    );
    let said = station.armctl(&["status"], LONG);
    assert!(
        text(&said.stdout).contains("interrupted at entry 2/4"),
        "{}",
        text(&said.stdout)
    );
    // Nothing moves by itself, and nothing is there to proceed from.
    std::thread::sleep(Duration::from_secs(2));
    let later = station.status();
    assert_eq!(later["goal"]["active"], false, "{later}");
    assert_eq!(
        later["last_goal"]["id"], status["last_goal"]["id"],
        "{later}"
    );
    let proceed = station.armctl(&["proceed"], LONG);
    assert!(!proceed.status.success());
    let (t, _) = finish(&mut station);
    assert_still(&t);
}

#[test]
fn a_daemon_told_to_exit_mid_sequence_leaves_it_interrupted_for_the_next() {
    let out = tempfile::tempdir().unwrap();
    let mut station = Station::start("seqterm", "default", "default", out.path());
    let file = write_sequence(out.path(), "walk.toml", WITH_CHECKPOINT);
    let run = station.armctl(
        &["sequence", "run", path_str(&file), "--no-wait", "--json"],
        LONG,
    );
    assert_eq!(stdout_json(&run)["accepted"], true);
    // SIGTERM while the first step moves: its goal ends `shutdown`, and so does the
    // sequence, but the record keeps it under way.
    station.wait_status(LONG, |s| s["phase"] == "transfer");
    let (exit, _) = station.terminate_daemon();
    assert!(exit.success());
    checked_run(out.path());
    let second = tempfile::tempdir().unwrap();
    station.armd = Some(station.spawn_armd(second.path()));
    station.out_dir = second.path().to_path_buf();
    let status = station.wait_status(LONG, |s| s["phase"] == "idle");
    let q = &status["sequence"];
    println!("after SIGTERM and a restart: {q}");
    assert_eq!(q["state"], "interrupted", "{status}");
    assert_eq!(q["entry"], 1, "{q}");
    let (t, _) = finish(&mut station);
    assert_still(&t);
}
