//! `armctl view` over real sockets as a hostile web page, a local user without
//! the URL, and a flood of connections would use it: forged Host, foreign
//! Origin and token-less requests are refused and the arm does not move; a
//! `text/plain` command is refused; 200 half-open connections do not cost 200
//! threads; pages that stop reading are dropped so a real page gets in.
use inchworm_tests::live_view::LiveView;
use inchworm_tests::{armctl, run, text, unique_instance, Station};
use std::io::{BufRead, BufReader, Write};
use std::net::TcpStream;
use std::os::fd::AsRawFd;
use std::time::{Duration, Instant};

#[test]
fn forged_host_foreign_origin_and_tokenless_commands_are_refused_and_the_arm_stays() {
    let out_dir = tempfile::tempdir().unwrap();
    let station = Station::start("view-gate", "default", "default", out_dir.path());
    let view = LiveView::start(&station.instance, &[]);
    let wall = r#"{"base": "wall"}"#;
    let port = view.port;
    let own = || Some(view.host());
    let evil_host = || Some(format!("evil.example:{port}"));
    let cases = [
        (
            "forged Host and foreign Origin, text/plain (the DNS-rebinding attack)",
            ask(
                evil_host(),
                Some("http://evil.example"),
                "text/plain",
                "~/step",
            ),
            403,
        ),
        (
            "own Host, foreign Origin",
            ask(
                own(),
                Some(&format!("http://evil.example:{port}")),
                JSON,
                "~/step",
            ),
            403,
        ),
        ("no Host", ask(None, None, JSON, "~/step"), 403),
        (
            "text/plain without the token (a local user with curl)",
            ask(own(), None, "text/plain", "/step"),
            403,
        ),
        (
            "the page's own request with a wrong token",
            ask(
                own(),
                Some(&format!("http://127.0.0.1:{port}")),
                JSON,
                "/0000000000000000000000000000000/step",
            ),
            403,
        ),
        (
            "text/plain with the token (no preflight: still refused)",
            ask(own(), None, "text/plain", "~/step"),
            415,
        ),
    ];
    for (what, ask, expected) in &cases {
        let mut a = view.ask("POST", ask.path, wall);
        a.host = ask.host.clone();
        a.origin = ask.origin.as_deref();
        a.content_type = ask.content_type;
        let (code, body) = view.send(&a);
        println!("{what}: {code} {body}");
        assert_eq!(code, *expected, "{what}: {body}");
        assert!(!body.contains("\"accepted\":true"), "{what}: {body}");
    }
    // Reading is gated too: the page and the stream need the view's Host and the token.
    let mut rebinding = view.ask("GET", "~/status", "");
    rebinding.host = Some(format!("evil.example:{port}"));
    assert_eq!(
        view.send(&rebinding).0,
        403,
        "a rebinding page reads status"
    );
    assert_eq!(
        view.send(&view.ask("GET", "/", "")).0,
        403,
        "the page without its token"
    );
    assert_eq!(
        view.send(&view.ask("GET", "~/", "")).0,
        200,
        "the page with its token"
    );

    // None of them reached the daemon: no goal was ever taken.
    let status = station.status();
    assert_eq!(status["goal"]["active"], false, "{status}");
    assert_eq!(
        status["last_goal"]["id"], 0,
        "a refused request commanded: {status}"
    );

    // The page's own request, with its Origin, is accepted (the gate is not simply shut).
    let mut own = view.ask("POST", "~/stop", "{}");
    let origin = format!("http://{}", view.host());
    own.origin = Some(&origin);
    let (code, body) = view.send(&own);
    assert_eq!(code, 200, "{body}");
}

/// The fields one refused case varies.
struct LiveViewAsk<'a> {
    host: Option<String>,
    origin: Option<String>,
    content_type: &'a str,
    path: &'a str,
}

const JSON: &str = "application/json";

/// One row of the gate's table: the request's Host, Origin, content type and path.
fn ask<'a>(
    host: Option<String>,
    origin: Option<&str>,
    content_type: &'a str,
    path: &'a str,
) -> LiveViewAsk<'a> {
    LiveViewAsk {
        host,
        origin: origin.map(str::to_string),
        content_type,
        path,
    }
}

/// Sets the kernel's receive buffer of a test socket small, so that a client
/// that never reads is seen as one within a second or two.
fn small_receive_buffer(s: &TcpStream) {
    let size: libc::c_int = 4096;
    // SAFETY: setsockopt on our own socket with a c_int option of its size.
    unsafe {
        libc::setsockopt(
            s.as_raw_fd(),
            libc::SOL_SOCKET,
            libc::SO_RCVBUF,
            (&size as *const libc::c_int).cast(),
            std::mem::size_of::<libc::c_int>() as libc::socklen_t,
        );
    }
}

#[test]
fn pages_that_stop_reading_are_dropped_and_a_real_page_gets_in() {
    let out_dir = tempfile::tempdir().unwrap();
    let station = Station::start("view-stalled", "default", "default", out_dir.path());
    let view = LiveView::start(&station.instance, &[]);
    let request = format!(
        "GET {}/status HTTP/1.1\r\nHost: {}\r\n\r\n",
        view.base,
        view.host()
    );
    // 40 watchers (more than the 32 places) that never read a byte.
    let stalled: Vec<TcpStream> = (0..40)
        .map(|_| {
            let s = TcpStream::connect(("127.0.0.1", view.port)).unwrap();
            small_receive_buffer(&s);
            s.try_clone()
                .unwrap()
                .write_all(request.as_bytes())
                .unwrap();
            s
        })
        .collect();
    let started = Instant::now();
    let mut refused = 0;
    let events = loop {
        assert!(
            started.elapsed() < Duration::from_secs(60),
            "no real page got in within 60 s ({refused} refusals)"
        );
        let s = TcpStream::connect(("127.0.0.1", view.port)).unwrap();
        s.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
        (&s).write_all(request.as_bytes()).unwrap();
        let mut lines = BufReader::new(s).lines();
        let first = lines.next().and_then(Result::ok).unwrap_or_default();
        if first.contains(" 200 ") {
            let data: Vec<String> = lines
                .map_while(Result::ok)
                .filter(|l| l.starts_with("data: "))
                .take(5)
                .collect();
            break data;
        }
        refused += 1;
        std::thread::sleep(Duration::from_millis(250));
    };
    println!(
        "a real page got in after {:.1} s and {refused} refusals (503) with 40 stalled watchers; {} events read",
        started.elapsed().as_secs_f64(),
        events.len()
    );
    assert_eq!(events.len(), 5, "the real page read no events");
    assert!(
        refused > 0,
        "the 32 places were never full: the test shows nothing"
    );
    drop(stalled);
}

#[test]
fn two_hundred_half_open_connections_cost_a_bounded_pool_not_two_hundred_threads() {
    // No daemon is needed: the view serves its page without one.
    let instance = unique_instance("view-flood");
    let view = LiveView::start(&instance, &[]);
    // Its pool runs once it has answered a request.
    assert_eq!(view.send(&view.ask("GET", "~/", "")).0, 200);
    let before = view.threads();
    let open: Vec<TcpStream> = (0..200)
        .map(|_| {
            let s = TcpStream::connect(("127.0.0.1", view.port)).unwrap();
            (&s).write_all(b"GET / HTTP/1.1\r\nHost: ").unwrap(); // and never the rest
            s
        })
        .collect();
    std::thread::sleep(Duration::from_millis(500));
    let during = view.threads();
    println!("view threads: {before} before, {during} with 200 half-open connections");
    assert!(
        during <= before + 2,
        "200 half-open connections made {} threads",
        during - before
    );
    drop(open);
    // Once they are gone (or timed out), a real request is answered.
    let started = Instant::now();
    loop {
        let (code, _) = view.send(&view.ask("GET", "~/", ""));
        if code == 200 {
            break;
        }
        assert!(
            started.elapsed() < Duration::from_secs(20),
            "still {code} after 20 s"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    let after = view.threads();
    println!("view threads after they closed: {after}");
    assert!(
        after <= before + 2,
        "threads left behind: {before} -> {after}"
    );
}

/// `armctl view --instance INSTANCE --port 0 EXTRA...`, which must refuse to
/// start: its stderr.
fn view_refused(instance: &str, extra: &[&str]) -> String {
    let mut args = vec!["view", "--instance", instance, "--port", "0"];
    args.extend_from_slice(extra);
    let out = run(armctl(), &args, Duration::from_secs(30));
    let err = text(&out.stderr);
    assert!(!out.status.success(), "armctl {args:?} started: {err}");
    err
}

#[test]
fn listening_off_loopback_needs_a_token_of_the_users() {
    let instance = unique_instance("view-bind");
    let err = view_refused(&instance, &["--bind", "0.0.0.0"]);
    assert!(err.contains("needs --token"), "{err}");
    let err = view_refused(&instance, &["--token", "short"]);
    assert!(err.contains("at least 16 characters"), "{err}");
    let view = LiveView::start(
        &instance,
        &["--bind", "0.0.0.0", "--token", "a-token-the-user-chose"],
    );
    assert!(
        view.url.ends_with("/a-token-the-user-chose/"),
        "{}",
        view.url
    );
    assert_eq!(view.send(&view.ask("GET", "~/", "")).0, 200);

    // The token from the environment (hidden from other users' `ps`).
    let mut child = std::process::Command::new(armctl())
        .args([
            "view",
            "--instance",
            &instance,
            "--port",
            "0",
            "--bind",
            "0.0.0.0",
        ])
        .env("INCHWORM_VIEW_TOKEN", "a-token-from-the-environment")
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let mut first = String::new();
    std::io::BufRead::read_line(
        &mut std::io::BufReader::new(child.stdout.as_mut().unwrap()),
        &mut first,
    )
    .unwrap();
    let _ = child.kill();
    let _ = child.wait();
    assert!(first.contains("/a-token-from-the-environment/"), "{first}");
}
