//! The HTTP side: `GET /` the page, `GET /status` the event stream, `POST
//! /step` (`{"base": NAME}`) and `POST /stop` the commands, answered as JSON.
use super::event_stream;
use super::status_feed::Feed;
use inchworm_protocol::Command;
use std::io::Read;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::Duration;
use tiny_http::{Header, Method, Request, Response, Server};

/// Pages streaming at once; more are refused (503) rather than costing threads without end.
pub const MAX_PAGES: usize = 32;
const MAX_BODY_BYTES: u64 = 4096;

/// Serves until SIGINT or SIGTERM.
pub fn serve(server: &Server, page: &str, feed: &Arc<Feed>) {
    let page: Arc<str> = Arc::from(page);
    let streams = Arc::new(AtomicUsize::new(0));
    let stop = Arc::new(std::sync::atomic::AtomicBool::new(false));
    {
        let stop = stop.clone();
        let _ = ctrlc::set_handler(move || stop.store(true, Ordering::SeqCst));
    }
    while !stop.load(Ordering::SeqCst) {
        let request = match server.recv_timeout(Duration::from_millis(200)) {
            Ok(Some(r)) => r,
            Ok(None) => continue,
            Err(e) => {
                eprintln!("armctl view: {e}");
                continue;
            }
        };
        let path = request.url().split('?').next().unwrap_or("").to_string();
        match (request.method(), path.as_str()) {
            (Method::Get, "/") | (Method::Get, "/index.html") => {
                let _ = request.respond(
                    Response::from_string(page.to_string())
                        .with_header(header("Content-Type", "text/html; charset=utf-8")),
                );
            }
            (Method::Get, "/status") => {
                if streams.load(Ordering::SeqCst) >= MAX_PAGES {
                    let _ = request.respond(json_response(
                        503,
                        &serde_json::json!({"reason": format!("{MAX_PAGES} pages already watch")}),
                    ));
                    continue;
                }
                let feed = feed.clone();
                let streams = streams.clone();
                streams.fetch_add(1, Ordering::SeqCst);
                let spawned =
                    std::thread::Builder::new()
                        .name("view-page".into())
                        .spawn(move || {
                            let mut out = request.into_writer();
                            event_stream::stream(&mut *out, &feed);
                            streams.fetch_sub(1, Ordering::SeqCst);
                        });
                if spawned.is_err() {
                    eprintln!("armctl view: cannot start a thread for a page");
                }
            }
            (Method::Post, "/step") | (Method::Post, "/stop") => {
                let feed = feed.clone();
                let _ = std::thread::Builder::new()
                    .name("view-command".into())
                    .spawn(move || command(request, &path, &feed));
            }
            _ => {
                let _ = request.respond(json_response(
                    404,
                    &serde_json::json!({"reason": format!("no such page: {path}")}),
                ));
            }
        }
    }
    feed.stop.store(true, Ordering::SeqCst);
}

fn header(name: &str, value: &str) -> Header {
    Header::from_bytes(name.as_bytes(), value.as_bytes()).expect("ASCII header")
}

fn json_response(code: u16, body: &serde_json::Value) -> Response<std::io::Cursor<Vec<u8>>> {
    Response::from_string(body.to_string())
        .with_status_code(code)
        .with_header(header("Content-Type", "application/json"))
}

/// The base a step body names: `{"base": "wall"}`.
pub fn step_base(body: &str) -> Result<String, String> {
    let v: serde_json::Value =
        serde_json::from_str(body).map_err(|e| format!("the body is not JSON: {e}"))?;
    v["base"]
        .as_str()
        .map(str::to_string)
        .ok_or_else(|| "the body names no base: send {\"base\": NAME}".to_string())
}

fn command(mut request: Request, path: &str, feed: &Feed) {
    let mut body = String::new();
    let read = request
        .as_reader()
        .take(MAX_BODY_BYTES)
        .read_to_string(&mut body);
    let cmd = match (path, read) {
        (_, Err(e)) => Err(format!("cannot read the request: {e}")),
        ("/stop", Ok(_)) => Ok(Command::stop()),
        (_, Ok(_)) => step_base(&body).map(|b| Command::step(&b)),
    };
    let answer = cmd.and_then(|c| feed.call(c));
    let (code, body) = match answer {
        Ok(r) => (
            200,
            serde_json::json!({"accepted": r.is_accepted(), "goal_id": r.goal_id, "reason": r.reason.as_str()}),
        ),
        Err(reason) => (
            400,
            serde_json::json!({"accepted": false, "goal_id": 0, "reason": reason}),
        ),
    };
    let _ = request.respond(json_response(code, &body));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_step_body_names_its_base_or_says_what_is_wrong() {
        assert_eq!(step_base(r#"{"base": "wall"}"#), Ok("wall".to_string()));
        assert!(step_base("wall").unwrap_err().contains("not JSON"));
        assert!(step_base(r#"{"name": "wall"}"#)
            .unwrap_err()
            .contains("names no base"));
    }
}
