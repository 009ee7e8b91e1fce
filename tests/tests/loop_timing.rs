//! Issue 8, part 1: the loop's timing does not depend on the backend. One run: the loop's
//! tick rate and missed-deadline rate with a healthy backend, then with the backend
//! stopped (silent) and killed (gone). Prints the figures; asserts only the gross failure
//! seen before (125 Hz instead of 1000 with no backend), as a ratio to the same run.
use inchworm_tests::Station;
use std::time::{Duration, Instant};

/// (ticks per second, missed deadlines per 1000 ticks) over `window`.
fn rate(station: &Station, window: Duration) -> (f64, f64) {
    let a = station.status();
    let start = Instant::now();
    std::thread::sleep(window);
    let b = station.status();
    let dt = start.elapsed().as_secs_f64();
    let ticks = (b["tick"].as_u64().unwrap() - a["tick"].as_u64().unwrap()) as f64;
    let missed =
        (b["missed_deadlines"].as_u64().unwrap() - a["missed_deadlines"].as_u64().unwrap()) as f64;
    (ticks / dt, 1000.0 * missed / (ticks + missed).max(1.0))
}

#[test]
fn the_loop_keeps_its_rate_whether_the_backend_is_healthy_silent_or_gone() {
    let dir = tempfile::tempdir().unwrap();
    let mut station = Station::start("loop_timing", "default", "default", &dir.path().join("out"));
    let window = Duration::from_secs(3);
    let (healthy_hz, healthy_missed) = rate(&station, window);

    let sim = station.armsim.as_ref().unwrap();
    sim.signal(libc::SIGSTOP);
    std::thread::sleep(Duration::from_millis(700)); // past the feedback timeout
    let (silent_hz, silent_missed) = rate(&station, window);
    sim.signal(libc::SIGCONT);

    drop(station.armsim.take());
    std::thread::sleep(Duration::from_millis(700));
    let (gone_hz, gone_missed) = rate(&station, window);

    println!("backend   ticks/s   missed per 1000 ticks   ratio to healthy");
    println!("healthy   {healthy_hz:7.1}   {healthy_missed:8.2}");
    for (name, hz, missed) in [
        ("silent", silent_hz, silent_missed),
        ("gone", gone_hz, gone_missed),
    ] {
        println!("{name:<9} {hz:7.1}   {missed:8.2}   {:.3}", hz / healthy_hz);
    }
    // Before the fix the loop ran at an eighth of its rate without a backend.
    assert!(
        silent_hz > 0.7 * healthy_hz,
        "silent: {silent_hz} vs {healthy_hz}"
    );
    assert!(
        gone_hz > 0.7 * healthy_hz,
        "gone: {gone_hz} vs {healthy_hz}"
    );
}
