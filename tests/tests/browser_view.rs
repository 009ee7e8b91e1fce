//! The walk page in a real browser (headless Chromium): the replay page of a
//! demo run, and the live view during a walk. Each loads without a script
//! error, draws the arm (pixels of the link colour in the 3D view), and shows
//! the pose of the run: the replay page the recorded joints at the time it was
//! opened at, the live view the joints the daemon published. Without WebGL
//! (`--disable-3d-apis`) the replay page still draws its plots, timeline and
//! events and says in one line that the 3D view needs WebGL.
use inchworm_tests::chromium::{
    dump_dom_with, is_link_orange, probe, screenshot_with, Graphics, Picture,
};
use inchworm_tests::live_view::LiveView;
use inchworm_tests::{armctl, latest_run, run, text, unique_instance, Station, Telemetry};
use std::io::{BufRead, BufReader, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

const WINDOW: (u32, u32) = (1400, 900);
/// Link-coloured pixels a drawn arm gives at least in the 3D view (it gives thousands).
const MIN_ARM_PIXELS: usize = 1500;

/// Where the screenshots go: kept after the test for a person to look at.
fn shots_dir() -> PathBuf {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join("target")
        .join("browser");
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Console lines that are the page's errors (Chromium logs them as CONSOLE ... "Uncaught ...").
fn console_errors(console: &[String]) -> Vec<&String> {
    console
        .iter()
        .filter(|l| l.contains("Uncaught") || l.contains("Error") || l.contains(":ERROR:CONSOLE"))
        .collect()
}

/// The 3D view's rectangle (CSS pixels = screenshot pixels at scale 1), from the probe.
fn canvas_rect(p: &serde_json::Value) -> [u32; 4] {
    let r: Vec<u32> = p["canvas"]
        .as_array()
        .expect("probe.canvas")
        .iter()
        .map(|v| v.as_u64().unwrap() as u32)
        .collect();
    assert!(r[2] > 200 && r[3] > 200, "3D view too small: {r:?}");
    [r[0], r[1], r[2], r[3]]
}

/// A screenshot with no console error whose 3D view (`rect`) shows the arm: link-coloured
/// pixels there, fewer of them anywhere above it (so the count is about the arm).
fn assert_shows_the_arm(which: &str, console: &[String], png: &Path, rect: [u32; 4]) {
    assert!(
        console_errors(console).is_empty(),
        "{which} console errors: {console:?}"
    );
    let picture = Picture::read(png);
    let orange = picture.count(rect, is_link_orange);
    let outside = picture.count([0, 0, picture.width, rect[1]], is_link_orange);
    println!(
        "{which} screenshot {} ({}x{}): {orange} link-coloured pixels in the 3D view {rect:?}",
        png.display(),
        picture.width,
        picture.height
    );
    assert!(
        orange >= MIN_ARM_PIXELS,
        "the {which} 3D view shows no arm ({orange} pixels)"
    );
    assert!(
        outside < orange,
        "link colour outside the {which} 3D view ({outside}): the check is not about the arm"
    );
}

fn floats(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .unwrap_or_else(|| panic!("not an array: {v}"))
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

/// `url` in headless Chromium for `virtual_ms`: the page's probe, once the
/// page has started, with no script error and no console error.
fn loaded_clean(what: &str, url: &str, virtual_ms: u64) -> serde_json::Value {
    loaded_clean_with(what, url, virtual_ms, Graphics::SoftwareWebGl).0
}

/// [`loaded_clean`] with `graphics`; also the dumped DOM.
fn loaded_clean_with(
    what: &str,
    url: &str,
    virtual_ms: u64,
    graphics: Graphics,
) -> (serde_json::Value, String) {
    let dom = dump_dom_with(url, virtual_ms, WINDOW, graphics);
    let p = probe(&dom.dom);
    println!("{what} probe: {}", serde_json::to_string(&p).unwrap());
    for line in &dom.console {
        println!("{what} console: {line}");
    }
    assert_eq!(
        p["ready"], true,
        "{what}: the page did not finish starting: {p}"
    );
    assert_eq!(
        p["errors"],
        serde_json::json!([]),
        "{what}: script errors: {p}"
    );
    assert!(
        console_errors(&dom.console).is_empty(),
        "{what}: console errors: {:?}",
        dom.console
    );
    (p, dom.dom)
}

/// The timeline's phase colours (walk.js `PHASE_COLOURS`), drawn as flat bars.
const PHASE_COLOURS: [[u8; 3]; 6] = [
    [0x9b, 0x59, 0xb6], // release
    [0x34, 0x98, 0xdb], // retreat
    [0x1a, 0xbc, 0x9c], // transfer
    [0x2e, 0x86, 0xc1], // approach
    [0x27, 0xae, 0x60], // latch
    [0x34, 0x49, 0x5e], // support-swap
];
/// The plots' joint colours (walk.js `JOINT_COLOURS`, the first four).
const JOINT_COLOURS: [[u8; 3]; 4] = [
    [0x1f, 0x77, 0xb4],
    [0x2c, 0xa0, 0x2c],
    [0xd6, 0x27, 0x28],
    [0x94, 0x67, 0xbd],
];

fn near(a: [u8; 3], b: [u8; 3], by: i32) -> bool {
    (0..3).all(|k| (a[k] as i32 - b[k] as i32).abs() <= by)
}

/// A screenshot of the replay page shows its timeline (phase bars) and its
/// plots (joint-coloured lines right of the 3D view's column).
fn assert_shows_timeline_and_plots(which: &str, png: &Path) {
    let picture = Picture::read(png);
    let whole = [0, 0, picture.width, picture.height];
    let bars = picture.count(whole, |c| PHASE_COLOURS.contains(&c));
    let plots_left = picture.width * 58 / 100 + 8;
    let plots = [plots_left, 0, picture.width - plots_left, picture.height];
    let lines = picture.count(plots, |c| JOINT_COLOURS.iter().any(|j| near(c, *j, 12)));
    println!(
        "{which} screenshot {}: {bars} timeline phase pixels, {lines} plot-line pixels",
        png.display()
    );
    assert!(
        bars > 1000,
        "the {which} page draws no timeline ({bars} phase pixels)"
    );
    assert!(
        lines > 300,
        "the {which} page draws no plots ({lines} line pixels)"
    );
}

/// The rows of the page's event list (`<div id="events">`), from a dumped DOM.
fn event_rows(dom: &str) -> usize {
    let start = dom.find("id=\"events\"").expect("an event list in the DOM");
    let list = &dom[start..];
    let end = list.find("</div></div>").unwrap_or(list.len());
    list[..end].matches("<div>").count()
}

/// What a drawn frame is held to: its joints against the telemetry columns
/// `<q_column>_1..7`, each within `q_tolerance` rad; its end 1 (`tip`) against
/// `end1_x/y/z`, within `tip_tolerance` m.
struct Drawn {
    q_column: &'static str,
    q_tolerance: f64,
    tip_tolerance: f64,
}

/// The replay page draws the measured joints, and end 1 where the telemetry has it.
const REPLAY_DRAWN: Drawn = Drawn {
    q_column: "q_meas",
    q_tolerance: 1e-4,
    tip_tolerance: 1e-3,
};

/// The page's frame `p` (`q`, `tip`) drew telemetry row `row` as `drawn` says.
fn assert_drawn_as_recorded(
    what: &str,
    p: &serde_json::Value,
    t: &Telemetry,
    row: usize,
    drawn: Drawn,
) {
    let q = floats(&p["q"]);
    assert_eq!(q.len(), 7, "{what}: the frame draws seven joints: {p}");
    for (j, v) in q.iter().enumerate() {
        let column = format!("{}_{}", drawn.q_column, j + 1);
        let recorded = t.get(row, &column);
        assert!(
            (v - recorded).abs() < drawn.q_tolerance,
            "{what}: q{} drawn {v}, {column} {recorded}",
            j + 1
        );
    }
    let tip = floats(&p["tip"]);
    let end1: Vec<f64> = ["end1_x", "end1_y", "end1_z"]
        .iter()
        .map(|c| t.get(row, c))
        .collect();
    let gap = (0..3)
        .map(|k| (tip[k] - end1[k]).powi(2))
        .sum::<f64>()
        .sqrt();
    println!(
        "{what}: drawn end 1 {tip:?}, recorded {end1:?}, {:.2} mm apart",
        gap * 1e3
    );
    assert!(
        gap < drawn.tip_tolerance,
        "{what}: the drawn end 1 is {gap} m from the recorded one"
    );
}

/// One headless Chromium at a time: two at once on a 2-core machine starve
/// each other's virtual-time runs past their limit.
static ONE_BROWSER: std::sync::Mutex<()> = std::sync::Mutex::new(());

#[test]
fn the_replay_page_of_a_demo_loads_and_draws_the_recorded_arm() {
    let _browser = ONE_BROWSER.lock().unwrap_or_else(|e| e.into_inner());
    let out_dir = tempfile::tempdir().unwrap();
    let instance = unique_instance("replay-page");
    let out = run(
        armctl(),
        &[
            "demo",
            "--instance",
            &instance,
            "--out",
            out_dir.path().to_str().unwrap(),
        ],
        Duration::from_secs(240),
    );
    let stdout = text(&out.stdout);
    assert!(
        out.status.success(),
        "demo failed\n{stdout}\n{}",
        text(&out.stderr)
    );
    let last = stdout.lines().last().unwrap_or("");
    let page = last
        .strip_prefix("replay page: ")
        .unwrap_or_else(|| panic!("the demo's last line names no page: {last:?}"));
    let page = PathBuf::from(page);
    assert!(page.is_file(), "{} missing", page.display());
    assert!(page.starts_with(std::fs::canonicalize(out_dir.path()).unwrap()));
    let size = std::fs::metadata(&page).unwrap().len();
    println!("replay page {} ({} KiB)", page.display(), size / 1024);

    // Opened at 6 s into the walk (the first step's transfer), paused there.
    let at_s = 6.0;
    let url = format!("file://{}#t={at_s}", page.display());
    let p = loaded_clean("replay", &url, 5000);
    assert!(p["drawn_frames"].as_u64().unwrap() >= 1);

    // The drawn joints are the recorded (measured) joints at the frame's time.
    let run_dir = page.parent().expect("the page's folder");
    let t = Telemetry::read(&run_dir.join("telemetry.csv"));
    let frame_t = p["t"].as_f64().unwrap();
    assert!(
        (frame_t - at_s).abs() < 0.05,
        "frame at {frame_t} s, asked {at_s} s"
    );
    let row = (0..t.len())
        .min_by(|&a, &b| {
            (t.get(a, "t_s") - frame_t)
                .abs()
                .total_cmp(&(t.get(b, "t_s") - frame_t).abs())
        })
        .unwrap();
    assert_drawn_as_recorded("replay", &p, &t, row, REPLAY_DRAWN);

    assert_eq!(p["webgl"], true, "the software renderer gives WebGL: {p}");
    let png = shots_dir().join("walk_replay.png");
    let shot = screenshot_with(&url, 5000, WINDOW, Graphics::SoftwareWebGl, &png);
    assert_shows_the_arm("replay", &shot.console, &png, canvas_rect(&p));
    assert_shows_timeline_and_plots("replay", &png);

    // Without WebGL: the same frame, plots, timeline and events; one line for the 3D view.
    let (flat, dom) = loaded_clean_with("replay without WebGL", &url, 5000, Graphics::NoWebGl);
    assert_eq!(flat["webgl"], false, "WebGL was off: {flat}");
    assert!(flat["drawn_frames"].as_u64().unwrap() >= 1);
    assert_eq!(flat["t"], p["t"], "the same frame with and without WebGL");
    assert_drawn_as_recorded("replay without WebGL", &flat, &t, row, REPLAY_DRAWN);
    assert!(
        dom.contains("id=\"no-webgl\"") && dom.contains("The 3D view needs WebGL"),
        "no line about WebGL in the page"
    );
    assert!(
        !dom.contains("<canvas data-engine"),
        "a 3D canvas without WebGL"
    );
    let rows = event_rows(&dom);
    println!("replay without WebGL: {rows} event rows");
    assert!(rows >= 4, "the event list has {rows} rows");
    let png = shots_dir().join("walk_replay_no_webgl.png");
    let shot = screenshot_with(&url, 5000, WINDOW, Graphics::NoWebGl, &png);
    assert!(
        console_errors(&shot.console).is_empty(),
        "{:?}",
        shot.console
    );
    assert_shows_timeline_and_plots("replay without WebGL", &png);

    // `armctl replay` rewrites the page from the same folder.
    std::fs::remove_file(&page).unwrap();
    let again = run(
        armctl(),
        &["replay", run_dir.to_str().unwrap()],
        Duration::from_secs(60),
    );
    assert!(
        again.status.success(),
        "replay failed: {}",
        text(&again.stderr)
    );
    assert_eq!(text(&again.stdout).trim(), last);
    assert_eq!(std::fs::metadata(&page).unwrap().len(), size);
}

/// Reads `n` status events from /status as a second page would; returns them and the time taken.
fn read_events(view: &LiveView, n: usize) -> (Vec<serde_json::Value>, Duration) {
    let mut s = TcpStream::connect(("127.0.0.1", view.port)).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    write!(
        s,
        "GET {}/status HTTP/1.1\r\nHost: {}\r\n\r\n",
        view.base,
        view.host()
    )
    .unwrap();
    let mut lines = BufReader::new(s).lines();
    let mut events = Vec::new();
    let mut started = None;
    while events.len() < n {
        let line = lines.next().expect("the stream ended").expect("a line");
        if let Some(data) = line.strip_prefix("data: ") {
            started.get_or_insert_with(Instant::now);
            events.push(serde_json::from_str(data).expect("JSON event"));
        }
    }
    (events, started.unwrap().elapsed())
}

#[test]
fn the_live_view_follows_the_daemon_during_a_walk_and_sends_its_goals() {
    let _browser = ONE_BROWSER.lock().unwrap_or_else(|e| e.into_inner());
    let out_dir = tempfile::tempdir().unwrap();
    let mut station = Station::start("live-view", "default", "default", out_dir.path());
    let view = LiveView::start(&station.instance, &[]);
    println!("view: {}", view.url);
    let url = view.url.clone();
    let http = |method, path, body| view.send(&view.ask(method, path, body));

    // The command path: a base the world lacks is refused, a real one accepted.
    let (code, body) = http("POST", "~/step", r#"{"base": "nowhere"}"#);
    println!("POST /step nowhere: {code} {body}");
    let refused: serde_json::Value = serde_json::from_str(&body).unwrap();
    assert_eq!(refused["accepted"], false);
    assert!(
        refused["reason"].as_str().unwrap().contains("nowhere"),
        "{body}"
    );
    let (code, body) = http("POST", "~/step", r#"{"base": "wall"}"#);
    println!("POST /step wall: {code} {body}");
    let accepted: serde_json::Value = serde_json::from_str(&body).unwrap();
    assert_eq!(accepted["accepted"], true, "{body}");
    let goal_id = accepted["goal_id"].as_u64().unwrap();
    assert!(goal_id > 0);

    // A second watcher reads events, then goes away; the view and the daemon carry on.
    let (events, took) = read_events(&view, 40);
    let ticks: Vec<u64> = events.iter().map(|e| e["tick"].as_u64().unwrap()).collect();
    assert!(
        ticks.windows(2).all(|w| w[0] < w[1]),
        "ticks rise: {ticks:?}"
    );
    println!(
        "second page: 40 events in {:.2} s ({:.0} per s), ticks {}..{}",
        took.as_secs_f64(),
        39.0 / took.as_secs_f64(),
        ticks[0],
        ticks[39]
    );

    // The page in the browser, during the walk.
    // The page stops following after 60 messages, so the headless run can end.
    let page_url = format!("{url}?messages=60");
    let p = loaded_clean("live", &page_url, 3000);
    assert_eq!(
        p["messages"], 60,
        "the page drew {} status messages",
        p["messages"]
    );
    assert_eq!(
        p["stale"], false,
        "a page that draws the arm now is not greyed"
    );
    let png = shots_dir().join("walk_live.png");
    let shot = screenshot_with(&page_url, 3000, WINDOW, Graphics::SoftwareWebGl, &png);

    // The goal ends; stop is accepted through the same path.
    let status = loop {
        let s = station.status();
        if s["last_goal"]["id"] == goal_id && s["goal"]["active"] == false {
            break s;
        }
        std::thread::sleep(Duration::from_millis(200));
    };
    assert_eq!(status["last_goal"]["outcome"], "succeeded", "{status}");
    let (code, body) = http("POST", "~/stop", "{}");
    println!("POST /stop: {code} {body}");
    assert_eq!(code, 200);
    let (code, _) = http("GET", "~/nothing-here", "");
    assert_eq!(code, 404);

    let (exit, err) = station.terminate_daemon();
    assert!(exit.success(), "armd: {err}");
    view.running.signal(libc::SIGTERM);

    // The joints the page drew are the daemon's setpoint at the tick it drew.
    let t = Telemetry::read(&latest_run(out_dir.path()).join("telemetry.csv"));
    let tick = p["tick"].as_f64().unwrap();
    let row = (0..t.len())
        .find(|&i| t.get(i, "tick") == tick)
        .unwrap_or_else(|| panic!("tick {tick} not in the telemetry"));
    println!("live: tick {tick}, drawn q {:?}", floats(&p["q"]));
    assert_drawn_as_recorded(
        "live",
        &p,
        &t,
        row,
        Drawn {
            q_column: "q_set",
            q_tolerance: 1e-8,
            tip_tolerance: 5e-3,
        },
    );

    assert_shows_the_arm("live", &shot.console, &png, canvas_rect(&p));
}
