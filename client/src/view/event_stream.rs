//! One watching page: the newest status as Server-Sent Events, at most
//! [`MAX_RATE_HZ`], until the page goes away (a write fails).
use super::status_feed::Feed;
use std::io::Write;
use std::time::{Duration, Instant};

pub const MAX_RATE_HZ: f64 = 50.0;
/// A comment this often tells a quiet connection from a closed one.
const KEEP_ALIVE: Duration = Duration::from_secs(1);

const HEAD: &str = "HTTP/1.1 200 OK\r\nContent-Type: text/event-stream\r\nCache-Control: no-cache\r\nConnection: close\r\n\r\nretry: 1000\n\n";

/// Streams to `out` until it fails; returns how many status messages were sent.
pub fn stream(out: &mut dyn Write, feed: &Feed) -> u64 {
    let gap = Duration::from_secs_f64(1.0 / MAX_RATE_HZ);
    let mut seen = 0;
    let mut sent = 0;
    let mut note: Option<String> = None;
    let mut last_message: Option<std::sync::Arc<str>> = None;
    if out
        .write_all(HEAD.as_bytes())
        .and_then(|_| out.flush())
        .is_err()
    {
        return 0;
    }
    loop {
        let started = Instant::now();
        let result = match feed.wait_newer(seen, KEEP_ALIVE) {
            None => out.write_all(b": keep-alive\n\n"),
            Some(latest) => {
                seen = latest.seq;
                let mut text = String::new();
                if latest.note != note {
                    note = latest.note.clone();
                    let m = serde_json::json!({ "message": note.clone().unwrap_or_default() });
                    text += &format!("event: daemon\ndata: {m}\n\n");
                }
                if let Some(m) = latest.message {
                    if last_message
                        .as_ref()
                        .is_none_or(|l| !std::sync::Arc::ptr_eq(l, &m))
                    {
                        text += &format!("data: {m}\n\n");
                        last_message = Some(m);
                        sent += 1;
                    }
                }
                out.write_all(text.as_bytes())
            }
        };
        if result.and_then(|_| out.flush()).is_err() {
            return sent;
        }
        if let Some(rest) = gap.checked_sub(started.elapsed()) {
            std::thread::sleep(rest);
        }
    }
}
