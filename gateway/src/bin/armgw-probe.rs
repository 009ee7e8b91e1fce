//! armgw-probe: figures for the ground link, not a tool for operators. Watches the
//! daemon's status for a while, on the ground through armgw or on the arm's host over
//! iceoryx2, and prints the age of each new status as it arrived (p50, p99, max) as
//! one JSON line. The age is CLOCK_MONOTONIC now less the status's `published_ns`:
//! it holds only where both ends share one clock (one host, or network namespaces of
//! one host, as in the ground-station tests).
use clap::{Parser, ValueEnum};
use inchworm_gateway::{GroundLink, Security, TlsFiles};
use inchworm_protocol::{monotonic_ns, Node, Status, TopicSubscriber};
use std::path::PathBuf;
use std::time::{Duration, Instant};

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Side {
    /// On the arm's host, from the daemon's iceoryx2 status topic.
    Local,
    /// On the ground, through armgw (--connect).
    Ground,
}

#[derive(Debug, Parser)]
#[command(name = "armgw-probe")]
struct Args {
    side: Side,
    #[arg(long, default_value = inchworm_protocol::DEFAULT_INSTANCE)]
    instance: String,
    /// How long to watch.
    #[arg(long, default_value_t = 5.0)]
    seconds: f64,
    #[arg(long, required_if_eq("side", "ground"))]
    connect: Option<String>,
    #[arg(long)]
    tls_dir: Option<PathBuf>,
    #[arg(long)]
    plaintext: bool,
}

/// Both sides look this often (the daemon publishes every 10 ms).
const POLL: Duration = Duration::from_millis(1);

fn main() {
    let args = Args::parse();
    inchworm_protocol::set_log_level_quiet();
    match watch(&args) {
        Ok(ages) => println!("{}", summary(&args, ages)),
        Err(e) => {
            eprintln!("armgw-probe: {e}");
            std::process::exit(1);
        }
    }
}

fn watch(args: &Args) -> Result<Vec<u64>, String> {
    let limit = Duration::from_secs_f64(args.seconds);
    let mut ages = Vec::new();
    let mut last: Option<u64> = None;
    let mut record = |s: Option<Status>| {
        if let Some(s) = s {
            if last != Some(s.published_ns) && s.published_ns != 0 {
                last = Some(s.published_ns);
                ages.push(monotonic_ns().saturating_sub(s.published_ns));
            }
        }
    };
    let start = Instant::now();
    match args.side {
        Side::Local => {
            let node =
                Node::open_named(&args.instance, "armgw-probe").map_err(|e| e.to_string())?;
            let sub = TopicSubscriber::<Status>::open(&node).map_err(|e| e.to_string())?;
            while start.elapsed() < limit {
                record(sub.latest().ok().flatten());
                std::thread::sleep(POLL);
            }
        }
        Side::Ground => {
            let security = if args.plaintext {
                Security::Plaintext
            } else {
                let dir = args.tls_dir.as_deref().ok_or("--tls-dir or --plaintext")?;
                Security::Tls(TlsFiles::in_dir(dir).map_err(|e| e.to_string())?)
            };
            let locator = args.connect.as_deref().expect("clap requires --connect");
            let mut link = GroundLink::connect(locator, &args.instance, &security)
                .map_err(|e| e.to_string())?;
            while start.elapsed() < limit {
                let s = link
                    .poll()
                    .map_err(|e| e.to_string())?
                    .and_then(|r| r.envelope.status);
                record(s);
                std::thread::sleep(POLL);
            }
        }
    }
    Ok(ages)
}

fn summary(args: &Args, mut ages: Vec<u64>) -> serde_json::Value {
    ages.sort_unstable();
    let at = |q: f64| -> Option<f64> {
        if ages.is_empty() {
            return None;
        }
        let i = ((ages.len() - 1) as f64 * q).round() as usize;
        Some(ages[i] as f64 / 1e6)
    };
    serde_json::json!({
        "side": format!("{:?}", args.side).to_lowercase(),
        "count": ages.len(),
        "p50_ms": at(0.5),
        "p99_ms": at(0.99),
        "max_ms": at(1.0),
    })
}
