//! The Foxglove feed's front door: every WebSocket handshake arrives here (the
//! view's bounded HTTP server reads it), passes the view's gate
//! (`request_gate`: its own Host and Origin, the run's token in the path; a
//! second Host or Origin header is refused as malformed by the server), and is
//! then handed, head and connection, to the `foxglove` crate's server on its
//! loopback port; bytes are copied both ways until either side closes. The
//! crate's server has no hook to refuse a connection itself: hence this
//! splice, written here (two copying threads per client, at most
//! [`MAX_CLIENTS`]).
use super::bounded_server::{response_bytes, Request, WRITE_TIMEOUT};
use super::request_gate::Gate;
use std::io::Write;
use std::net::{Shutdown, SocketAddr, TcpStream};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::Duration;

/// Clients connected at once; more are refused (503).
pub const MAX_CLIENTS: usize = 16;
const CONNECT_TIMEOUT: Duration = Duration::from_secs(2);

/// What the gate answers from: the gate, where the crate's server listens,
/// and how many clients are in.
pub struct GateRoutes {
    gate: Gate,
    inner: SocketAddr,
    clients: Arc<AtomicUsize>,
}

/// Gives a place back when a client's copying ends.
struct Place(Arc<AtomicUsize>);

impl Drop for Place {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::SeqCst);
    }
}

fn refuse(stream: &mut TcpStream, code: u16, reason: &str) {
    let body = serde_json::json!({ "reason": reason }).to_string();
    let _ = stream.write_all(&response_bytes(code, "application/json", body.as_bytes()));
}

impl GateRoutes {
    pub fn new(gate: Gate, inner: SocketAddr) -> GateRoutes {
        GateRoutes {
            gate,
            inner,
            clients: Arc::new(AtomicUsize::new(0)),
        }
    }

    /// Admits `request` and splices its connection to the crate's server, or refuses it.
    pub fn answer(&self, request: Request, mut stream: TcpStream) {
        let path = match self.gate.admit(
            request.host.as_deref(),
            request.origin.as_deref(),
            &request.path,
        ) {
            Ok(path) => path,
            Err(refusal) => return refuse(&mut stream, 403, &refusal.to_string()),
        };
        if path != "/" {
            return refuse(
                &mut stream,
                404,
                "the Foxglove feed is at the URL `armctl view --foxglove` printed",
            );
        }
        if self.clients.fetch_add(1, Ordering::SeqCst) >= MAX_CLIENTS {
            self.clients.fetch_sub(1, Ordering::SeqCst);
            return refuse(
                &mut stream,
                503,
                &format!("{MAX_CLIENTS} clients are connected: the most this feed serves"),
            );
        }
        let place = Place(self.clients.clone());
        let mut inner = match TcpStream::connect_timeout(&self.inner, CONNECT_TIMEOUT) {
            Ok(inner) => inner,
            Err(e) => {
                return refuse(
                    &mut stream,
                    503,
                    &format!("the Foxglove server does not answer: {e}"),
                )
            }
        };
        if inner.write_all(&request.head).is_err() || splice(stream, inner, place).is_err() {
            eprintln!("armctl view --foxglove: a client could not be handed on");
        }
    }
}

/// Copies `client` <-> `inner` on two threads until either side ends, then closes both.
fn splice(client: TcpStream, inner: TcpStream, place: Place) -> std::io::Result<()> {
    let _ = inner.set_write_timeout(Some(WRITE_TIMEOUT));
    let (mut client_in, mut inner_out) = (client.try_clone()?, inner.try_clone()?);
    let (mut inner_in, mut client_out) = (inner, client);
    let close = |a: &TcpStream, b: &TcpStream| {
        let _ = a.shutdown(Shutdown::Both);
        let _ = b.shutdown(Shutdown::Both);
    };
    std::thread::Builder::new()
        .name("foxglove-to-server".into())
        .spawn(move || {
            let _ = std::io::copy(&mut client_in, &mut inner_out);
            close(&client_in, &inner_out);
        })?;
    std::thread::Builder::new()
        .name("foxglove-to-client".into())
        .spawn(move || {
            let _place = place;
            let _ = std::io::copy(&mut inner_in, &mut client_out);
            close(&inner_in, &client_out);
        })?;
    Ok(())
}
