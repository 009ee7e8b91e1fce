//! The one thread that talks to the daemon: it follows the status topic,
//! turns each new status into the page's message once (for every page), and
//! runs the pages' step and stop commands through the same command service
//! `armctl step` and `armctl stop` use.
use super::bounded_server::ServerError;
use super::ViewError;
use crate::daemon_link::{DaemonLink, LinkError};
use crate::goal_commands::{stale_text, STALE_AFTER};
use crate::ground_link::RemoteTarget;
use inchworm_kinematics::{ArmModel, World};
use inchworm_protocol::CALL_TIMEOUT;
use inchworm_protocol::{Command, CommandResponse};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, Sender};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

/// How often the feed looks for a new status (the daemon publishes every 10 ms).
const POLL: Duration = Duration::from_millis(4);
/// After this long without a new status the pages are told the daemon is silent.
const SILENCE: Duration = Duration::from_secs(1);

/// What the pages read: the newest message, numbered.
#[derive(Debug, Clone, Default)]
pub struct Latest {
    pub seq: u64,
    pub message: Option<Arc<str>>,
    /// Set while the daemon is absent or silent, for a person.
    pub note: Option<String>,
}

struct Call {
    command: Command,
    reply: Sender<Result<CommandResponse, LinkError>>,
}

/// Why a command from the page got no answer from the daemon.
#[derive(Debug, thiserror::Error)]
pub enum CallError {
    #[error("the body is not JSON: {0}")]
    NotJson(#[source] serde_json::Error),
    #[error("the body names no base: send {{\"base\": NAME}}")]
    NoBase,
    #[error(transparent)]
    Goal(#[from] inchworm_protocol::GoalRequestError),
    #[error("the daemon link has stopped")]
    LinkStopped,
    #[error("no answer from the daemon link")]
    NoAnswer,
    #[error(transparent)]
    Link(#[from] LinkError),
}

pub struct Feed {
    latest: Mutex<Latest>,
    changed: Condvar,
    calls: Mutex<Sender<Call>>,
    pub stop: AtomicBool,
}

impl Feed {
    /// The newest state once its number passes `seen`, or `None` after `timeout`.
    pub fn wait_newer(&self, seen: u64, timeout: Duration) -> Option<Latest> {
        let guard = self.latest.lock().expect("feed lock");
        let (guard, _) = self
            .changed
            .wait_timeout_while(guard, timeout, |l| l.seq <= seen)
            .expect("feed lock");
        (guard.seq > seen).then(|| guard.clone())
    }

    /// Runs `command` on the daemon.
    pub fn call(&self, command: Command) -> Result<CommandResponse, CallError> {
        let (reply, answer) = mpsc::channel();
        self.calls
            .lock()
            .expect("feed lock")
            .send(Call { command, reply })
            .map_err(|_| CallError::LinkStopped)?;
        Ok(answer
            .recv_timeout(CALL_TIMEOUT + Duration::from_secs(1))
            .map_err(|_| CallError::NoAnswer)??)
    }

    fn publish(&self, message: Option<Arc<str>>, note: Option<String>) {
        let mut l = self.latest.lock().expect("feed lock");
        l.seq += 1;
        if message.is_some() {
            l.message = message;
        }
        l.note = note;
        self.changed.notify_all();
    }
}

/// Starts the feed thread for `instance`, here or (with `remote`) through armgw.
pub fn start(
    instance: &str,
    remote: Option<RemoteTarget>,
    model: ArmModel,
    world: World,
) -> Result<Arc<Feed>, ViewError> {
    let (calls, incoming) = mpsc::channel();
    let feed = Arc::new(Feed {
        latest: Mutex::new(Latest::default()),
        changed: Condvar::new(),
        calls: Mutex::new(calls),
        stop: AtomicBool::new(false),
    });
    let link = DaemonLink::connect(instance, remote.as_ref())?;
    drop(link); // opened once here so that a bad instance fails before serving
    let thread_feed = feed.clone();
    let instance = instance.to_string();
    std::thread::Builder::new()
        .name("view-feed".into())
        .spawn(move || {
            follow(
                &instance,
                remote.as_ref(),
                &model,
                &world,
                &thread_feed,
                &incoming,
            )
        })
        .map_err(ServerError::StatusThread)?;
    Ok(feed)
}

fn follow(
    instance: &str,
    remote: Option<&RemoteTarget>,
    model: &ArmModel,
    world: &World,
    feed: &Feed,
    calls: &Receiver<Call>,
) {
    let started = Instant::now();
    let mut link = match DaemonLink::connect(instance, remote) {
        Ok(link) => link,
        Err(e) => {
            feed.publish(None, Some(e.to_string()));
            return;
        }
    };
    let mut last_tick = None;
    let mut last_news = Instant::now();
    let mut silent = false;
    while !feed.stop.load(Ordering::Relaxed) {
        while let Ok(call) = calls.try_recv() {
            let _ = call.reply.send(link.call(&call.command, CALL_TIMEOUT));
        }
        match link.status(Duration::ZERO) {
            Ok(s) if last_tick != Some(s.tick) => {
                last_tick = Some(s.tick);
                last_news = Instant::now();
                silent = false;
                // Over armgw a new status may still be old (a late link): never drawn as now.
                if let Some(age) = link.status_age().filter(|a| *a > STALE_AFTER) {
                    feed.publish(None, Some(stale_text(age)));
                    continue;
                }
                let t = started.elapsed().as_secs_f64();
                let message = super::live_status::message(&s, model, world, t)
                    .map(|m| Arc::<str>::from(m.to_string()));
                let note = message.is_none().then(|| {
                    format!(
                        "status names no base for support end {}: nothing to draw",
                        s.support_end
                    )
                });
                feed.publish(message, note);
            }
            _ if !silent && last_news.elapsed() > SILENCE => {
                silent = true;
                feed.publish(
                    None,
                    Some(match link.locator() {
                        Some(locator) => format!(
                            "no new status through armgw at {locator} for {:.0} s: the link or the daemon is silent; what is drawn is stale",
                            SILENCE.as_secs_f64()
                        ),
                        None => format!(
                            "no status from a daemon on instance `{instance}` (start armd and armsim with --instance {instance})"
                        ),
                    }),
                );
            }
            _ => {}
        }
        std::thread::sleep(POLL);
    }
}
