//! The view's HTTP/1.1 server, one request per connection, with every cost
//! bounded: [`WORKERS`] threads read and answer requests, at most [`QUEUE`]
//! accepted connections wait for one (more are answered 503 at once), a request
//! must arrive whole within [`REQUEST_TIMEOUT`] of the connection (a half-open or
//! idle connection is closed then), and a write that a reader does not take
//! within [`WRITE_TIMEOUT`] ends the connection. Written here rather than with an
//! HTTP crate because those bounds are the point: the crate this replaced
//! (tiny_http) spawns a thread per connection without limit and has no request
//! timeout. Parsing is httparse's.
use crossbeam::channel::{bounded, Receiver, Sender, TrySendError};
use std::io::{Read, Write};
use std::net::{TcpListener, TcpStream};
use std::os::fd::AsRawFd;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Why a server (the view's, the metrics') could not listen or stopped serving.
#[derive(Debug, thiserror::Error)]
pub enum ServerError {
    #[error("cannot listen on {bind}:{port}: {source}")]
    Listen {
        bind: std::net::IpAddr,
        port: u16,
        #[source]
        source: std::io::Error,
    },
    #[error("cannot read the listening address: {0}")]
    Address(#[source] std::io::Error),
    #[error("cannot start the status thread: {0}")]
    StatusThread(#[source] std::io::Error),
    #[error("cannot serve: {0}")]
    Serve(#[source] std::io::Error),
}

/// A listener on `bind:port` and the address it has (`port` 0 picks a free one).
pub fn listen(
    bind: std::net::IpAddr,
    port: u16,
) -> Result<(TcpListener, std::net::SocketAddr), ServerError> {
    let listener = TcpListener::bind((bind, port)).map_err(|source| ServerError::Listen {
        bind,
        port,
        source,
    })?;
    let address = listener.local_addr().map_err(ServerError::Address)?;
    Ok((listener, address))
}

/// Threads that read and answer requests.
pub const WORKERS: usize = 8;
/// Accepted connections waiting for a worker; beyond this, 503 at once.
pub const QUEUE: usize = 32;
/// A request's head and body must arrive within this of its connection being taken up.
pub const REQUEST_TIMEOUT: Duration = Duration::from_secs(2);
/// A write the reader has not taken within this ends the connection (an event
/// stream whose page stopped reading included).
pub const WRITE_TIMEOUT: Duration = Duration::from_secs(2);
/// A longer request head is refused (431).
pub const MAX_HEAD_BYTES: usize = 8 * 1024;
/// A longer body is refused (413).
pub const MAX_BODY_BYTES: usize = 4 * 1024;
/// The kernel's send buffer per connection: small, so that a page that stops
/// reading fills it (and is dropped after [`WRITE_TIMEOUT`]) within seconds.
const SEND_BUFFER_BYTES: libc::c_int = 32 * 1024;
const MAX_HEADERS: usize = 32;

/// One request as the routes read it.
#[derive(Debug)]
pub struct Request {
    pub method: String,
    /// The path without its query.
    pub path: String,
    pub host: Option<String>,
    pub origin: Option<String>,
    pub content_type: Option<String>,
    pub body: Vec<u8>,
    /// The request's head as it arrived (request line and headers), for a
    /// route that hands the connection on (the Foxglove feed's gate).
    pub head: Vec<u8>,
}

/// Why a request could not be read; answered with the code, or not at all.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    #[error("the request did not arrive within {} s", REQUEST_TIMEOUT.as_secs_f64())]
    TimedOut,
    #[error("the connection closed before the request was whole")]
    Closed,
    #[error("the request head is over {MAX_HEAD_BYTES} bytes")]
    HeadTooLarge,
    #[error("the body is over {MAX_BODY_BYTES} bytes")]
    BodyTooLarge,
    #[error("not an HTTP request: {0}")]
    Malformed(String),
    #[error("reading the request: {0}")]
    Io(#[from] std::io::Error),
}

impl ReadError {
    /// The status code to answer with, if the peer can still be answered.
    pub fn code(&self) -> Option<u16> {
        match self {
            ReadError::TimedOut => Some(408),
            ReadError::HeadTooLarge => Some(431),
            ReadError::BodyTooLarge => Some(413),
            ReadError::Malformed(_) => Some(400),
            ReadError::Closed | ReadError::Io(_) => None,
        }
    }
}

/// What answers a request; it owns the connection (an event stream keeps it).
pub type Handler = dyn Fn(Request, TcpStream) + Send + Sync;

/// Accepts on `listener` until `stop`, handing each request to `handler` on a worker.
pub fn serve(
    listener: TcpListener,
    handler: Arc<Handler>,
    stop: &AtomicBool,
) -> std::io::Result<()> {
    listener.set_nonblocking(true)?;
    let (queue, taken): (Sender<TcpStream>, Receiver<TcpStream>) = bounded(QUEUE);
    for n in 0..WORKERS {
        let taken = taken.clone();
        let handler = handler.clone();
        std::thread::Builder::new()
            .name(format!("view-worker-{n}"))
            .spawn(move || {
                for stream in taken {
                    answer(stream, &*handler);
                }
            })?;
    }
    while !stop.load(Ordering::SeqCst) {
        match listener.accept() {
            Ok((stream, _)) => {
                if let Err(TrySendError::Full(mut stream)) = queue.try_send(stream) {
                    let _ = stream.set_nonblocking(true);
                    let _ = stream.write_all(&response_bytes(
                        503,
                        "application/json",
                        br#"{"reason":"armctl view is busy: every worker and queue place is taken"}"#,
                    ));
                }
            }
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                std::thread::sleep(Duration::from_millis(10));
            }
            Err(e) => {
                eprintln!("armctl view: accept: {e}");
                std::thread::sleep(Duration::from_millis(100));
            }
        }
    }
    Ok(())
}

fn answer(mut stream: TcpStream, handler: &Handler) {
    if stream.set_nonblocking(false).is_err()
        || stream.set_write_timeout(Some(WRITE_TIMEOUT)).is_err()
    {
        return;
    }
    limit_send_buffer(&stream);
    match read_request(&mut stream) {
        Ok(request) => {
            let _ = stream.set_read_timeout(None);
            handler(request, stream);
        }
        Err(e) => {
            if let Some(code) = e.code() {
                let body = serde_json::json!({ "reason": e.to_string() }).to_string();
                let _ =
                    stream.write_all(&response_bytes(code, "application/json", body.as_bytes()));
            }
        }
    }
}

fn limit_send_buffer(stream: &TcpStream) {
    let size = SEND_BUFFER_BYTES;
    // SAFETY: setsockopt on a socket this process owns, with a c_int option of its size.
    unsafe {
        libc::setsockopt(
            stream.as_raw_fd(),
            libc::SOL_SOCKET,
            libc::SO_SNDBUF,
            (&size as *const libc::c_int).cast(),
            std::mem::size_of::<libc::c_int>() as libc::socklen_t,
        );
    }
}

/// Reads one request within [`REQUEST_TIMEOUT`].
pub fn read_request(stream: &mut TcpStream) -> Result<Request, ReadError> {
    let deadline = Instant::now() + REQUEST_TIMEOUT;
    let mut buf = Vec::with_capacity(1024);
    let mut chunk = [0u8; 1024];
    let (head_len, mut request) = loop {
        let mut headers = [httparse::EMPTY_HEADER; MAX_HEADERS];
        let mut parsed = httparse::Request::new(&mut headers);
        match parsed.parse(&buf) {
            Ok(httparse::Status::Complete(len)) => break (len, request_of(&parsed)?),
            Ok(httparse::Status::Partial) => {}
            Err(e) => return Err(ReadError::Malformed(e.to_string())),
        }
        if buf.len() >= MAX_HEAD_BYTES {
            return Err(ReadError::HeadTooLarge);
        }
        let n = read_before(stream, deadline, &mut chunk)?;
        buf.extend_from_slice(&chunk[..n]);
    };
    let length = request.body.capacity();
    request.body = buf[head_len..].to_vec();
    while request.body.len() < length {
        let n = read_before(stream, deadline, &mut chunk)?;
        request.body.extend_from_slice(&chunk[..n]);
    }
    request.body.truncate(length);
    request.head = buf[..head_len].to_vec();
    Ok(request)
}

/// The request's fields; its body is empty with the capacity of its Content-Length.
/// A second `Host` or `Origin` is refused: which one a check read would be a guess.
fn request_of(parsed: &httparse::Request) -> Result<Request, ReadError> {
    for name in ["host", "origin"] {
        let count = parsed
            .headers
            .iter()
            .filter(|h| h.name.eq_ignore_ascii_case(name))
            .count();
        if count > 1 {
            return Err(ReadError::Malformed(format!("{count} `{name}` headers")));
        }
    }
    let header = |name: &str| {
        parsed
            .headers
            .iter()
            .find(|h| h.name.eq_ignore_ascii_case(name))
            .map(|h| String::from_utf8_lossy(h.value).trim().to_string())
    };
    let length = match header("content-length") {
        None => 0,
        Some(v) => v
            .parse::<usize>()
            .map_err(|_| ReadError::Malformed(format!("Content-Length `{v}`")))?,
    };
    if length > MAX_BODY_BYTES {
        return Err(ReadError::BodyTooLarge);
    }
    if header("transfer-encoding").is_some() {
        return Err(ReadError::Malformed(
            "a chunked body (send Content-Length)".into(),
        ));
    }
    let target = parsed.path.unwrap_or("/");
    Ok(Request {
        method: parsed.method.unwrap_or("").to_string(),
        path: target.split('?').next().unwrap_or("").to_string(),
        host: header("host"),
        origin: header("origin"),
        content_type: header("content-type"),
        body: Vec::with_capacity(length),
        head: Vec::new(),
    })
}

fn read_before(
    stream: &mut TcpStream,
    deadline: Instant,
    chunk: &mut [u8],
) -> Result<usize, ReadError> {
    let left = deadline
        .checked_duration_since(Instant::now())
        .filter(|d| !d.is_zero())
        .ok_or(ReadError::TimedOut)?;
    stream.set_read_timeout(Some(left))?;
    match stream.read(chunk) {
        Ok(0) => Err(ReadError::Closed),
        Ok(n) => Ok(n),
        Err(e)
            if matches!(
                e.kind(),
                std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
            ) =>
        {
            Err(ReadError::TimedOut)
        }
        Err(e) => Err(ReadError::Io(e)),
    }
}

/// A whole response with `Connection: close`.
pub fn response_bytes(code: u16, content_type: &str, body: &[u8]) -> Vec<u8> {
    let reason = match code {
        200 => "OK",
        400 => "Bad Request",
        403 => "Forbidden",
        404 => "Not Found",
        405 => "Method Not Allowed",
        408 => "Request Timeout",
        413 => "Payload Too Large",
        415 => "Unsupported Media Type",
        431 => "Request Header Fields Too Large",
        503 => "Service Unavailable",
        _ => "",
    };
    let mut out = format!(
        "HTTP/1.1 {code} {reason}\r\nContent-Type: {content_type}\r\nContent-Length: {}\r\nCache-Control: no-store\r\nX-Content-Type-Options: nosniff\r\nConnection: close\r\n\r\n",
        body.len()
    )
    .into_bytes();
    out.extend_from_slice(body);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::net::TcpListener;

    fn pair() -> (TcpStream, TcpStream) {
        let l = TcpListener::bind("127.0.0.1:0").unwrap();
        let client = TcpStream::connect(l.local_addr().unwrap()).unwrap();
        let (server, _) = l.accept().unwrap();
        (client, server)
    }

    #[test]
    fn a_request_is_read_with_its_headers_and_body() {
        let (mut client, mut server) = pair();
        client
            .write_all(b"POST /t/step?x=1 HTTP/1.1\r\nHost: 127.0.0.1:1\r\nOrigin: http://a\r\nContent-Type: application/json\r\nContent-Length: 4\r\n\r\nabcdEXTRA")
            .unwrap();
        let r = read_request(&mut server).unwrap();
        assert_eq!((r.method.as_str(), r.path.as_str()), ("POST", "/t/step"));
        assert_eq!(r.host.as_deref(), Some("127.0.0.1:1"));
        assert_eq!(r.origin.as_deref(), Some("http://a"));
        assert_eq!(r.body, b"abcd");
    }

    #[test]
    fn a_silent_or_oversized_request_is_refused() {
        let (_client, mut server) = pair();
        assert!(matches!(
            read_request(&mut server),
            Err(ReadError::TimedOut)
        ));
        let (mut client, mut server) = pair();
        client
            .write_all(b"POST / HTTP/1.1\r\nContent-Length: 5000\r\n\r\n")
            .unwrap();
        assert!(matches!(
            read_request(&mut server),
            Err(ReadError::BodyTooLarge)
        ));
        let (mut client, mut server) = pair();
        let long = format!("GET / HTTP/1.1\r\nX: {}\r\n", "a".repeat(MAX_HEAD_BYTES));
        client.write_all(long.as_bytes()).unwrap();
        assert!(matches!(
            read_request(&mut server),
            Err(ReadError::HeadTooLarge)
        ));
    }

    #[test]
    fn a_second_host_or_origin_is_refused_and_the_head_is_kept() {
        for twice in [
            "Host: 127.0.0.1:1\r\nHost: evil.example\r\n",
            "Host: 127.0.0.1:1\r\nOrigin: http://127.0.0.1:1\r\norigin: http://evil.example\r\n",
        ] {
            let (mut client, mut server) = pair();
            client
                .write_all(format!("GET / HTTP/1.1\r\n{twice}\r\n").as_bytes())
                .unwrap();
            assert!(
                matches!(read_request(&mut server), Err(ReadError::Malformed(_))),
                "{twice}"
            );
        }
        let (mut client, mut server) = pair();
        let head = "GET /t/ HTTP/1.1\r\nHost: 127.0.0.1:1\r\nUpgrade: websocket\r\n\r\n";
        client.write_all(head.as_bytes()).unwrap();
        assert_eq!(read_request(&mut server).unwrap().head, head.as_bytes());
    }
}
