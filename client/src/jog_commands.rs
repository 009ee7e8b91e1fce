//! `armctl jog`: move one joint, or the free end, while commands keep coming (each is
//! good for 200 ms in the daemon: stop sending and the arm decelerates to a hold), and
//! `armctl jog latency`: how long from a jog command to the first tick that moves.
use crate::daemon_link::{DaemonLink, LinkError};
use crate::goal_commands::Connection;
use clap::{Args, Subcommand, ValueEnum};
use inchworm_protocol::CALL_TIMEOUT;
use inchworm_protocol::{monotonic_ns, Command, JogFrameCode, Status};
use std::time::{Duration, Instant};

/// How often a held jog is sent again (well inside the daemon's 200 ms deadman).
const RESEND: Duration = Duration::from_millis(50);

#[derive(Debug, Args)]
pub struct JogArgs {
    /// Without a subcommand: jog from the terminal's keys (held keys move, space stops;
    /// the screen shows the joints, the nearest obstacle and the key map).
    #[command(subcommand)]
    pub what: Option<JogWhat>,
    /// The arm and world armd runs, for the interactive mode's nearest obstacle.
    #[command(flatten)]
    pub setup: crate::plan_commands::Setup,
    /// The global --instance (set by `main`).
    #[arg(skip)]
    pub instance: String,
    /// The global --connect: armgw on the arm's host (set by `main`; timed jogs only).
    #[arg(skip)]
    pub remote: Option<crate::ground_link::RemoteTarget>,
    /// Print JSON instead of text.
    #[arg(long, global = true)]
    pub json: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Frame {
    World,
    End,
}

#[derive(Debug, Subcommand)]
pub enum JogWhat {
    /// One joint (1 to 7) at SPEED rad/s (capped at a quarter of its limit) for
    /// `--for` seconds, then the deadman brings it to a hold.
    Joint {
        joint: u8,
        #[arg(allow_negative_numbers = true)]
        speed: f64,
        /// How long to keep sending (s).
        #[arg(long = "for", default_value_t = 1.0)]
        seconds: f64,
    },
    /// The free end at VX VY VZ m/s and WX WY WZ rad/s (capped at 0.05 m/s and
    /// 0.2 rad/s) in the world frame or the end's own, for `--for` seconds.
    Cartesian {
        #[arg(allow_negative_numbers = true, num_args = 3..=6, required = true, value_names = ["VX", "VY", "VZ", "WX", "WY", "WZ"])]
        velocity: Vec<f64>,
        #[arg(long, value_enum, default_value_t = Frame::World)]
        frame: Frame,
        #[arg(long = "for", default_value_t = 1.0)]
        seconds: f64,
    },
    /// Key-to-motion latency: SAMPLES short jogs of joint 1 (alternately each way),
    /// each from rest; prints p50 and p99 of the time from sending the command to the
    /// first loop tick that moved, against the loop period.
    Latency {
        #[arg(long, default_value_t = 20)]
        samples: usize,
    },
}

fn command(what: &JogWhat, sign: f64) -> Command {
    match what {
        JogWhat::Joint { joint, speed, .. } => {
            Command::jog_joint(*joint, *speed * sign, monotonic_ns())
        }
        JogWhat::Cartesian {
            velocity, frame, ..
        } => {
            let v = |i: usize| velocity.get(i).copied().unwrap_or(0.0);
            Command::jog_cartesian(
                [v(0), v(1), v(2)],
                [v(3), v(4), v(5)],
                match frame {
                    Frame::World => JogFrameCode::World,
                    Frame::End => JogFrameCode::End,
                },
                monotonic_ns(),
            )
        }
        JogWhat::Latency { .. } => Command::jog_joint(1, 0.1 * sign, monotonic_ns()),
    }
}

/// Waits until the daemon's status says no jog runs; the last status.
fn wait_for_rest(link: &mut DaemonLink, limit: Duration) -> Result<Status, LinkError> {
    let start = Instant::now();
    loop {
        let s = link.status(Duration::from_secs(2))?;
        if s.jog_active == 0 || start.elapsed() >= limit {
            return Ok(s);
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

pub fn run(args: &JogArgs) -> Result<i32, JogError> {
    let Some(what) = &args.what else {
        return Ok(crate::jog_interactive::run(&args.instance, &args.setup)?);
    };
    Ok(run_timed(args, what)?)
}

/// What `armctl jog` failed on.
#[derive(Debug, thiserror::Error)]
pub enum JogError {
    #[error(transparent)]
    Link(#[from] LinkError),
    #[error(transparent)]
    Interactive(#[from] crate::jog_interactive::InteractiveJogError),
}

fn run_timed(args: &JogArgs, what: &JogWhat) -> Result<i32, LinkError> {
    let c = &Connection {
        instance: args.instance.clone(),
        remote: args.remote.clone(),
        json: args.json,
    };
    let mut link = c.link()?;
    let seconds = match what {
        JogWhat::Latency { samples } => return latency(&mut link, c, *samples),
        JogWhat::Joint { seconds, .. } | JogWhat::Cartesian { seconds, .. } => *seconds,
    };
    if !(seconds.is_finite() && seconds > 0.0 && seconds <= 600.0) {
        println!("jog refused: --for {seconds} s is outside (0, 600] s");
        return Ok(1);
    }
    let start = Instant::now();
    let mut refused = None;
    while start.elapsed().as_secs_f64() < seconds {
        let r = link.call(&command(what, 1.0), CALL_TIMEOUT)?;
        if !r.is_accepted() {
            refused = Some(r.reason);
            break;
        }
        std::thread::sleep(RESEND);
    }
    let s = wait_for_rest(&mut link, Duration::from_secs(10))?;
    let stopped = (!s.jog_stop.is_empty()).then(|| s.jog_stop.as_str().to_string());
    if c.json {
        println!(
            "{}",
            serde_json::json!({
                "accepted": refused.is_none(),
                "reason": refused.map(|r| r.as_str().to_string()),
                "stopped": stopped,
                "q_commanded": s.q,
            })
        );
    } else if let Some(reason) = refused {
        println!("jog refused: {reason}");
    } else {
        let q: Vec<String> = s.q.iter().map(|v| format!("{v:.4}")).collect();
        match &stopped {
            Some(why) => println!("jog stopped: {why}; the arm holds at [{}]", q.join(" ")),
            None => println!("jog released: the arm holds at [{}]", q.join(" ")),
        }
    }
    Ok(if refused.is_some() { 1 } else { 0 })
}

fn latency(link: &mut DaemonLink, c: &Connection, samples: usize) -> Result<i32, LinkError> {
    let mut measured = Vec::with_capacity(samples);
    let mut rate_hz = 0.0;
    for k in 0..samples.max(1) {
        let s = wait_for_rest(link, Duration::from_secs(10))?;
        rate_hz = s.rate_hz;
        let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
        let cmd = command(&JogWhat::Latency { samples }, sign);
        let sent = cmd.jog.sent_ns;
        let r = link.call(&cmd, CALL_TIMEOUT)?;
        if !r.is_accepted() {
            println!("jog refused: {}", r.reason);
            return Ok(1);
        }
        let start = Instant::now();
        loop {
            let s = link.status(Duration::from_secs(2))?;
            if s.jog_sent_ns == sent && s.jog_moved_ns != 0 {
                measured.push(s.jog_moved_ns.saturating_sub(sent));
                break;
            }
            if start.elapsed() > Duration::from_secs(2) {
                println!("jog latency: the arm did not move within 2 s of command {k}");
                return Ok(1);
            }
            std::thread::sleep(Duration::from_millis(1));
        }
    }
    measured.sort_unstable();
    let pick = |p: f64| {
        let i = ((p * measured.len() as f64).ceil() as usize).clamp(1, measured.len()) - 1;
        measured[i] as f64 * 1e-6
    };
    let period_ms = if rate_hz > 0.0 {
        1e3 / rate_hz
    } else {
        f64::NAN
    };
    let (p50, p99, max) = (pick(0.5), pick(0.99), pick(1.0));
    if c.json {
        println!(
            "{}",
            serde_json::json!({
                "samples": measured.len(),
                "p50_ms": p50, "p99_ms": p99, "max_ms": max,
                "period_ms": period_ms,
                "p50_periods": p50 / period_ms, "p99_periods": p99 / period_ms,
            })
        );
    } else {
        println!(
            "jog key-to-motion over {} commands (armctl's send to the first loop tick that moved)",
            measured.len()
        );
        println!("            p50      p99      max   (ms)");
        println!("  latency {p50:8.3} {p99:8.3} {max:8.3}");
        println!(
            "  periods {:8.2} {:8.2} {:8.2}   (loop period {period_ms:.3} ms)",
            p50 / period_ms,
            p99 / period_ms,
            max / period_ms
        );
    }
    Ok(0)
}
