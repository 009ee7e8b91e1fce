//! `armctl view` as a test drives it: started on a free port, its printed URL
//! (address, port and token) read back, and raw HTTP requests sent to it.
use crate::{armctl, Running};
use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::time::Duration;

/// The first word starting with `prefix` on the first line `running` printed
/// (where `armctl view` says where it serves).
pub fn printed_url(running: &mut Running, prefix: &str) -> String {
    let mut first = String::new();
    BufReader::new(running.child.as_mut().unwrap().stdout.as_mut().unwrap())
        .read_line(&mut first)
        .unwrap();
    first
        .split_whitespace()
        .find(|w| w.starts_with(prefix))
        .unwrap_or_else(|| panic!("{} printed no {prefix} URL: {first:?}", running.name))
        .to_string()
}

/// A running `armctl view` and where it serves.
pub struct LiveView {
    pub running: Running,
    /// The URL it printed: `http://127.0.0.1:PORT/TOKEN/`.
    pub url: String,
    pub port: u16,
    /// `/TOKEN`: prefix of every path it answers.
    pub base: String,
}

/// One request as a test writes it.
pub struct Ask<'a> {
    pub method: &'a str,
    pub path: &'a str,
    /// `Host` (`None`: not sent).
    pub host: Option<String>,
    pub origin: Option<&'a str>,
    pub content_type: &'a str,
    pub body: &'a str,
}

impl LiveView {
    /// `armctl view --instance INSTANCE --port 0 EXTRA...`, once it has printed its URL.
    pub fn start(instance: &str, extra: &[&str]) -> LiveView {
        let mut args = vec!["view", "--instance", instance, "--port", "0"];
        args.extend_from_slice(extra);
        let mut running = Running::spawn("armctl view", armctl(), &args);
        let url = printed_url(&mut running, "http://");
        let rest = url.strip_prefix("http://").unwrap();
        let (address, path) = rest.split_once('/').unwrap();
        let port = address.rsplit(':').next().unwrap().parse().unwrap();
        let base = format!("/{}", path.trim_end_matches('/'));
        LiveView {
            running,
            url,
            port,
            base,
        }
    }

    /// The view's own Host header value.
    pub fn host(&self) -> String {
        format!("127.0.0.1:{}", self.port)
    }

    /// A request as the page sends it: own Host and Origin, JSON, under the token.
    pub fn ask<'a>(&self, method: &'a str, path: &'a str, body: &'a str) -> Ask<'a> {
        Ask {
            method,
            path,
            host: Some(self.host()),
            origin: None,
            content_type: "application/json",
            body,
        }
    }

    /// Sends `ask` (its path put under the token when it starts with `~`); returns (code, body).
    pub fn send(&self, ask: &Ask) -> (u16, String) {
        let path = match ask.path.strip_prefix('~') {
            Some(rest) => format!("{}{rest}", self.base),
            None => ask.path.to_string(),
        };
        let mut s = TcpStream::connect(("127.0.0.1", self.port)).expect("connect to armctl view");
        s.set_read_timeout(Some(Duration::from_secs(15))).unwrap();
        let mut head = format!("{} {path} HTTP/1.1\r\n", ask.method);
        if let Some(h) = &ask.host {
            head += &format!("Host: {h}\r\n");
        }
        if let Some(o) = ask.origin {
            head += &format!("Origin: {o}\r\n");
        }
        head += &format!(
            "Content-Type: {}\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{}",
            ask.content_type,
            ask.body.len(),
            ask.body
        );
        s.write_all(head.as_bytes()).unwrap();
        let mut reply = String::new();
        s.read_to_string(&mut reply).unwrap();
        let code = reply
            .split_whitespace()
            .nth(1)
            .and_then(|c| c.parse().ok())
            .unwrap_or_else(|| panic!("no status line: {reply}"));
        let body = reply
            .split_once("\r\n\r\n")
            .map_or("", |(_, b)| b)
            .to_string();
        (code, body)
    }

    /// Threads of the view process now (from /proc).
    pub fn threads(&self) -> usize {
        let status = std::fs::read_to_string(format!("/proc/{}/status", self.running.pid()))
            .expect("the view's /proc status");
        status
            .lines()
            .find_map(|l| l.strip_prefix("Threads:"))
            .and_then(|n| n.trim().parse().ok())
            .expect("a Threads line")
    }
}
