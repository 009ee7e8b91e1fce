//! armgw-probe: figures for the ground link, not a tool for operators.
//!
//! `local` and `ground` watch the daemon's status for a while, on the arm's host over
//! iceoryx2 or on the ground through armgw, and print the age of each new status as it
//! arrived (p50, p99, max) as one JSON line. The age is CLOCK_MONOTONIC now less the
//! status's `published_ns`: it holds only where both ends share one clock (one host, or
//! network namespaces of one host, as in the ground-station tests).
//!
//! `relay` forwards TCP connections and holds back what flows from the arm to the
//! ground by a fixed delay: the figures' stand-in for `tc netem` on kernels built
//! without it (written here because it is twenty lines and no packaged tool is on a
//! fresh machine).
use clap::{Parser, Subcommand};
use crossbeam::channel::unbounded;
use inchworm_gateway::zenoh_config::ConfigError;
use inchworm_gateway::{GroundError, GroundLink, Security, TlsFiles};
use inchworm_protocol::{monotonic_ns, Node, OpenError, Status, TopicSubscriber};
use std::io::{Read, Write};
use std::net::{Shutdown, SocketAddr, TcpListener, TcpStream};
use std::path::PathBuf;
use std::time::{Duration, Instant};

#[derive(Debug, Parser)]
#[command(name = "armgw-probe")]
struct Args {
    #[command(subcommand)]
    what: What,
}

#[derive(Debug, Subcommand)]
enum What {
    /// On the arm's host, from the daemon's iceoryx2 status topic.
    Local {
        #[command(flatten)]
        watch: Watch,
    },
    /// On the ground, through armgw.
    Ground {
        #[command(flatten)]
        watch: Watch,
        #[arg(long)]
        connect: String,
        #[arg(long, required_unless_present = "plaintext")]
        tls_dir: Option<PathBuf>,
        #[arg(long)]
        plaintext: bool,
    },
    /// On the ground, through armgw: the daemon's events for a while, as one JSON list
    /// of names.
    Events {
        #[command(flatten)]
        watch: Watch,
        #[arg(long)]
        connect: String,
        #[arg(long)]
        tls_dir: PathBuf,
        /// Stop at the first event of this name (or after --seconds).
        #[arg(long)]
        until: Option<String>,
    },
    /// Forward connections on LISTEN to TO, holding back the bytes from TO by
    /// --delay-ms (the other way is not delayed).
    Relay {
        listen: SocketAddr,
        to: SocketAddr,
        #[arg(long, default_value_t = 0)]
        delay_ms: u64,
    },
}

#[derive(Debug, clap::Args)]
struct Watch {
    #[arg(long, default_value = inchworm_protocol::DEFAULT_INSTANCE)]
    instance: String,
    /// How long to watch.
    #[arg(long, default_value_t = 5.0)]
    seconds: f64,
}

#[derive(Debug, thiserror::Error)]
enum ProbeError {
    #[error(transparent)]
    Open(#[from] OpenError),
    #[error(transparent)]
    Tls(#[from] ConfigError),
    #[error(transparent)]
    Ground(#[from] GroundError),
    #[error("relay: {0}")]
    Relay(#[from] std::io::Error),
}

/// Both watchers look this often (the daemon publishes every 10 ms).
const POLL: Duration = Duration::from_millis(1);

fn main() {
    let args = Args::parse();
    inchworm_protocol::set_log_level_quiet();
    let result = match &args.what {
        What::Local { watch } => watch_local(watch).map(|ages| summary("local", ages)),
        What::Ground {
            watch,
            connect,
            tls_dir,
            plaintext,
        } => {
            let security = match (plaintext, tls_dir) {
                (false, Some(dir)) => TlsFiles::in_dir(dir).map(Security::Tls),
                _ => Ok(Security::Plaintext),
            };
            security
                .map_err(ProbeError::from)
                .and_then(|security| watch_ground(watch, connect, &security))
                .map(|ages| summary("ground", ages))
        }
        What::Events {
            watch,
            connect,
            tls_dir,
            until,
        } => TlsFiles::in_dir(tls_dir)
            .map_err(ProbeError::from)
            .and_then(|tls| watch_events(watch, connect, &Security::Tls(tls), until.as_deref())),
        What::Relay {
            listen,
            to,
            delay_ms,
        } => relay(*listen, *to, Duration::from_millis(*delay_ms)).map(|()| serde_json::json!({})),
    };
    match result {
        Ok(line) => println!("{line}"),
        Err(e) => {
            eprintln!("armgw-probe: {}", inchworm_cli_args::with_chain(&e));
            std::process::exit(1);
        }
    }
}

/// The age of each new status `next` gives, for `seconds`.
fn ages(
    watch: &Watch,
    mut next: impl FnMut() -> Result<Option<Status>, ProbeError>,
) -> Result<Vec<u64>, ProbeError> {
    let limit = Duration::from_secs_f64(watch.seconds);
    let start = Instant::now();
    let mut ages = Vec::new();
    let mut last: Option<u64> = None;
    while start.elapsed() < limit {
        if let Some(s) = next()? {
            if last != Some(s.published_ns) && s.published_ns != 0 {
                last = Some(s.published_ns);
                ages.push(monotonic_ns().saturating_sub(s.published_ns));
            }
        }
        std::thread::sleep(POLL);
    }
    Ok(ages)
}

fn watch_local(watch: &Watch) -> Result<Vec<u64>, ProbeError> {
    let node = Node::open_named(&watch.instance, "armgw-probe")?;
    let sub = TopicSubscriber::<Status>::open(&node)?;
    ages(watch, || Ok(sub.latest().ok().flatten()))
}

fn watch_ground(watch: &Watch, locator: &str, security: &Security) -> Result<Vec<u64>, ProbeError> {
    let mut link = GroundLink::connect(locator, &watch.instance, security)?;
    ages(watch, || Ok(link.poll()?.and_then(|r| r.envelope.status)))
}

fn watch_events(
    watch: &Watch,
    locator: &str,
    security: &Security,
    until: Option<&str>,
) -> Result<serde_json::Value, ProbeError> {
    let link = GroundLink::connect(locator, &watch.instance, security)?;
    let events = link.watch_events()?;
    // Ready: the test starts what makes the events once it reads this.
    eprintln!("armgw-probe: watching events");
    let limit = Duration::from_secs_f64(watch.seconds);
    let start = Instant::now();
    let mut names = Vec::new();
    'watch: while start.elapsed() < limit {
        while let Some(e) = events.try_next()? {
            let last = until == Some(e.event.as_str());
            names.push(e.event);
            if last {
                break 'watch;
            }
        }
        std::thread::sleep(POLL);
    }
    Ok(serde_json::json!(names))
}

fn summary(side: &str, mut ages: Vec<u64>) -> serde_json::Value {
    ages.sort_unstable();
    let at = |q: f64| -> Option<f64> {
        if ages.is_empty() {
            return None;
        }
        let i = ((ages.len() - 1) as f64 * q).round() as usize;
        Some(ages[i] as f64 / 1e6)
    };
    serde_json::json!({
        "side": side,
        "count": ages.len(),
        "p50_ms": at(0.5),
        "p99_ms": at(0.99),
        "max_ms": at(1.0),
    })
}

/// Serves until killed: each connection to `listen` gets its own connection to `to`.
fn relay(listen: SocketAddr, to: SocketAddr, delay: Duration) -> Result<(), ProbeError> {
    let listener = TcpListener::bind(listen)?;
    eprintln!(
        "armgw-probe: relaying {listen} to {to}, {} ms back",
        delay.as_millis()
    );
    for ground in listener.incoming() {
        let ground = ground?;
        let arm = TcpStream::connect(to)?;
        ground.set_nodelay(true)?;
        arm.set_nodelay(true)?;
        pump(ground.try_clone()?, arm.try_clone()?, Duration::ZERO);
        pump(arm, ground, delay);
    }
    Ok(())
}

/// Copies `from` to `to`, each chunk written `delay` after it was read, in order.
fn pump(mut from: TcpStream, mut to: TcpStream, delay: Duration) {
    let (chunks, due) = unbounded::<(Instant, Vec<u8>)>();
    std::thread::spawn(move || {
        let mut buf = vec![0u8; 64 * 1024];
        while let Ok(n @ 1..) = from.read(&mut buf) {
            if chunks
                .send((Instant::now() + delay, buf[..n].to_vec()))
                .is_err()
            {
                break;
            }
        }
    });
    std::thread::spawn(move || {
        for (at, bytes) in due {
            if let Some(wait) = at.checked_duration_since(Instant::now()) {
                std::thread::sleep(wait);
            }
            if to.write_all(&bytes).is_err() {
                break;
            }
        }
        let _ = to.shutdown(Shutdown::Both);
    });
}
