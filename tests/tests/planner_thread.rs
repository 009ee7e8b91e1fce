//! Issue 21: planning must not compete with the loop. armd started with the loop pinned
//! (`--cpu`) and on SCHED_FIFO (`--rt-priority`): its planning thread runs on the default
//! scheduler below the loop, and on every CPU the process may use but the loop's. Read from
//! the kernel (`/proc/PID/task/TID`), not from armd's own report.
use inchworm_tests::{armd, armsim, unique_instance, wait_for_daemon, Running, Station};
use std::time::Duration;

/// What the kernel says of one of armd's threads.
#[derive(Debug)]
struct ThreadInfo {
    /// `policy` from `stat` (0 SCHED_OTHER, 1 SCHED_FIFO).
    policy: u32,
    rt_priority: u32,
    /// `Cpus_allowed_list` from `status`, expanded.
    cpus: Vec<usize>,
}

fn cpu_list(text: &str) -> Vec<usize> {
    let mut cpus = Vec::new();
    for part in text.trim().split(',').filter(|p| !p.is_empty()) {
        match part.split_once('-') {
            Some((a, b)) => cpus.extend(a.parse::<usize>().unwrap()..=b.parse().unwrap()),
            None => cpus.push(part.parse().unwrap()),
        }
    }
    cpus
}

/// The thread of `pid` named `name`.
fn thread(pid: i32, name: &str) -> ThreadInfo {
    for task in std::fs::read_dir(format!("/proc/{pid}/task")).unwrap() {
        let dir = task.unwrap().path();
        let comm = std::fs::read_to_string(dir.join("comm")).unwrap_or_default();
        if comm.trim() != name {
            continue;
        }
        let stat = std::fs::read_to_string(dir.join("stat")).unwrap();
        // Fields after the command name in parentheses; rt_priority is field 40, policy 41.
        let after = &stat[stat.rfind(')').unwrap() + 2..];
        let fields: Vec<&str> = after.split_whitespace().collect();
        let status = std::fs::read_to_string(dir.join("status")).unwrap();
        let cpus = status
            .lines()
            .find_map(|l| l.strip_prefix("Cpus_allowed_list:"))
            .expect("Cpus_allowed_list");
        return ThreadInfo {
            rt_priority: fields[40 - 3].parse().unwrap(),
            policy: fields[41 - 3].parse().unwrap(),
            cpus: cpu_list(cpus),
        };
    }
    panic!("armd (pid {pid}) has no thread named {name}");
}

#[test]
fn the_planning_thread_runs_below_the_loop_and_off_its_cpu() {
    let allowed = cpu_list(
        std::fs::read_to_string("/proc/self/status")
            .unwrap()
            .lines()
            .find_map(|l| l.strip_prefix("Cpus_allowed_list:"))
            .unwrap(),
    );
    assert!(
        allowed.len() >= 2,
        "precondition: the test needs two CPUs, has {allowed:?}"
    );
    let loop_cpu = *allowed.last().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let instance = unique_instance("planner_thread");
    let sim = Running::spawn("armsim", armsim(), &["--instance", &instance]);
    let out = dir.path().join("out");
    let cpu = loop_cpu.to_string();
    let daemon = Running::spawn(
        "armd",
        armd(),
        &[
            "--instance",
            &instance,
            "--out",
            out.to_str().unwrap(),
            "--rt-priority",
            "10",
            "--cpu",
            &cpu,
            "--no-mlock",
        ],
    );
    let station = Station {
        instance: instance.clone(),
        armsim: Some(sim),
        armd: Some(daemon),
        out_dir: out,
    };
    wait_for_daemon(&instance, Duration::from_secs(60));
    let pid = station.armd.as_ref().unwrap().pid();

    let control = thread(pid, "armd-loop");
    let planner = thread(pid, "armd-planner");
    assert_eq!(
        control.cpus,
        vec![loop_cpu],
        "the loop is pinned: {control:?}"
    );
    let root = unsafe { libc::geteuid() } == 0;
    if root {
        // Only a privileged armd gets SCHED_FIFO; the rest holds either way.
        assert_eq!(
            (control.policy, control.rt_priority),
            (1, 10),
            "{control:?}"
        );
    }
    assert_eq!(planner.policy, 0, "the planner is SCHED_OTHER: {planner:?}");
    assert_eq!(planner.rt_priority, 0, "{planner:?}");
    assert!(
        !planner.cpus.contains(&loop_cpu),
        "the planner is off the loop's CPU {loop_cpu}: {planner:?}"
    );
    let others: Vec<usize> = allowed.iter().copied().filter(|&c| c != loop_cpu).collect();
    assert_eq!(planner.cpus, others, "and on every other CPU: {planner:?}");

    // A plan still runs there: a step is planned and walked.
    let step = station.step_succeeds("wall", Duration::from_secs(300));
    println!("loop {control:?}; planner {planner:?}; step: {step}");
}
