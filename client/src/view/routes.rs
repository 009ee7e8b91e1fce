//! The HTTP side, under the run's token (`/<token>/...`, see `request_gate`):
//! `GET /` the page, `GET /status` the event stream, `POST /step`
//! (`{"base": NAME}`), `POST /stop` and `POST /estop` (the emergency stop, as
//! `armctl estop`) the commands, answered as JSON. A
//! command must be `application/json` (a cross-site form or `text/plain` post
//! cannot send it without a preflight, which is never answered).
use super::bounded_server::{response_bytes, Request};
use super::event_stream;
use super::request_gate::Gate;
use super::status_feed::{CallError, Feed};
use inchworm_protocol::Command;
use std::io::Write;
use std::net::TcpStream;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

/// Pages streaming at once; more are refused (503). A page that stops reading
/// is dropped after `bounded_server::WRITE_TIMEOUT`, freeing its place.
pub const MAX_PAGES: usize = 32;

/// What every request is answered from.
pub struct Routes {
    pub gate: Gate,
    pub page: Arc<str>,
    pub feed: Arc<Feed>,
    pub streams: Arc<AtomicUsize>,
}

impl Routes {
    /// Answers `request` on `stream`.
    pub fn answer(&self, request: Request, mut stream: TcpStream) {
        let path = match self.gate.admit(
            request.host.as_deref(),
            request.origin.as_deref(),
            &request.path,
        ) {
            Ok(path) => path.to_string(),
            Err(refusal) => {
                return reply(
                    &mut stream,
                    403,
                    &serde_json::json!({"reason": refusal.to_string()}),
                );
            }
        };
        match (request.method.as_str(), path.as_str()) {
            ("GET", "/") | ("GET", "/index.html") => {
                let _ = stream.write_all(&response_bytes(
                    200,
                    "text/html; charset=utf-8",
                    self.page.as_bytes(),
                ));
            }
            ("GET", "/status") => self.stream_status(stream),
            ("POST", "/step") | ("POST", "/stop") | ("POST", "/estop") => {
                let json = request.content_type.as_deref().is_some_and(|t| {
                    t.split(';')
                        .next()
                        .unwrap_or("")
                        .trim()
                        .eq_ignore_ascii_case("application/json")
                });
                if !json {
                    return reply(
                        &mut stream,
                        415,
                        &serde_json::json!({"accepted": false, "goal_id": 0, "reason": "a command is sent as application/json"}),
                    );
                }
                let (code, body) = command(&request.body, &path, &self.feed);
                reply(&mut stream, code, &body);
            }
            _ => reply(
                &mut stream,
                404,
                &serde_json::json!({"reason": format!("no such page: {path}")}),
            ),
        }
    }

    fn stream_status(&self, mut stream: TcpStream) {
        if self.streams.fetch_add(1, Ordering::SeqCst) >= MAX_PAGES {
            self.streams.fetch_sub(1, Ordering::SeqCst);
            return reply(
                &mut stream,
                503,
                &serde_json::json!({"reason": format!("{MAX_PAGES} pages already watch")}),
            );
        }
        let feed = self.feed.clone();
        let streams = self.streams.clone();
        let spawned = std::thread::Builder::new()
            .name("view-page".into())
            .spawn(move || {
                event_stream::stream(&mut stream, &feed);
                streams.fetch_sub(1, Ordering::SeqCst);
            });
        if spawned.is_err() {
            self.streams.fetch_sub(1, Ordering::SeqCst);
            eprintln!("armctl view: cannot start a thread for a page");
        }
    }
}

fn reply(stream: &mut TcpStream, code: u16, body: &serde_json::Value) {
    let _ = stream.write_all(&response_bytes(
        code,
        "application/json",
        body.to_string().as_bytes(),
    ));
}

/// The base a step body names: `{"base": "wall"}`.
pub fn step_base(body: &str) -> Result<String, CallError> {
    let v: serde_json::Value = serde_json::from_str(body).map_err(CallError::NotJson)?;
    v["base"]
        .as_str()
        .map(str::to_string)
        .ok_or(CallError::NoBase)
}

/// Runs the command `path` names; the status code and the JSON answer.
fn command(body: &[u8], path: &str, feed: &Feed) -> (u16, serde_json::Value) {
    let body = String::from_utf8_lossy(body);
    let cmd = match path {
        "/stop" => Ok(Command::stop()),
        "/estop" => Ok(Command::emergency_stop()),
        _ => step_base(&body).and_then(|b| Ok(Command::step(&b)?)),
    };
    match cmd.and_then(|c| feed.call(c)) {
        Ok(r) => (
            200,
            serde_json::json!({"accepted": r.is_accepted(), "goal_id": r.goal_id, "reason": r.reason.as_str()}),
        ),
        Err(reason) => (
            400,
            serde_json::json!({"accepted": false, "goal_id": 0, "reason": reason.to_string()}),
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_step_body_names_its_base_or_says_what_is_wrong() {
        assert_eq!(step_base(r#"{"base": "wall"}"#).unwrap(), "wall");
        assert!(matches!(step_base("wall"), Err(CallError::NotJson(_))));
        assert!(matches!(
            step_base(r#"{"name": "wall"}"#),
            Err(CallError::NoBase)
        ));
    }
}
