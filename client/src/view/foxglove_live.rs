//! `armctl view --foxglove`: the channels of `run.mcap`, live, over the
//! Foxglove WebSocket protocol (the `foxglove` crate's server), for Foxglove,
//! Lichtblick or any client of the protocol. Off the daemon's loop: one thread
//! follows the status topic (as the live view's feed and `armctl metrics` do),
//! turns each new status into a [`Tick`](inchworm_recording::Tick)
//! (`foxglove_tick`) and hands it to the recording's own channel encoder
//! (`inchworm_recording::channels::TickEncoder`), whose messages go to the
//! server's channels instead of a file. It sends the daemon nothing.
//!
//! Who connects: the crate's server checks neither `Host` nor `Origin` and has
//! no connection hook, so it listens on an ephemeral loopback port of its own
//! and every client comes in through the view's gate (`foxglove_gate`) on the
//! port printed: the view's own Host and Origin, and the run's token in the
//! path (`ws://127.0.0.1:8765/TOKEN/`), as for the HTML view.
use super::foxglove_gate::GateRoutes;
use super::foxglove_tick::tick_of;
use super::request_gate::Gate;
use crate::daemon_link::DaemonLink;
use foxglove::websocket::{ChannelView, Client, ServerListener};
use foxglove::{ChannelBuilder, Context, PartialMetadata, RawChannel, Schema, WebSocketServer};
use inchworm_kinematics::{ArmModel, World};
use inchworm_recording::channels::{channel_specs, MessageSink, TickEncoder, Topic};
use inchworm_recording::ros2::EncodeError;
use inchworm_recording::Clock;
use std::net::TcpListener;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// How often the feed looks for a new status (the daemon publishes every 10 ms).
const POLL: Duration = Duration::from_millis(4);
/// After this long without a new status, a person is told the daemon is silent.
const SILENCE: Duration = Duration::from_secs(1);

/// Why the live feed could not start.
#[derive(Debug, thiserror::Error)]
pub enum FoxgloveError {
    #[error("cannot read the listening address: {0}")]
    Address(std::io::Error),
    #[error("cannot make the channel {topic}: {source}")]
    Channel {
        topic: &'static str,
        source: foxglove::FoxgloveError,
    },
    #[error("cannot start the WebSocket runtime: {0}")]
    Runtime(std::io::Error),
    #[error("cannot start the Foxglove WebSocket server on 127.0.0.1: {0}")]
    Server(foxglove::FoxgloveError),
    #[error(transparent)]
    Daemon(#[from] crate::daemon_link::LinkError),
    #[error("cannot start the status thread: {0}")]
    Thread(std::io::Error),
    #[error("cannot serve: {0}")]
    Serve(std::io::Error),
}

/// The server's channels, by [`Topic::index`], as the encoder's sink.
struct ServerChannels(Vec<Arc<RawChannel>>);

impl MessageSink for ServerChannels {
    type Error = EncodeError;

    fn message(&mut self, topic: Topic, log_time: u64, data: &[u8]) -> Result<(), EncodeError> {
        let channel = &self.0[topic.index()];
        // Nobody subscribed: nothing to send (the crate would drop it too).
        if channel.has_sinks() {
            channel.log_with_meta(
                data,
                PartialMetadata {
                    log_time: Some(log_time),
                },
            );
        }
        Ok(())
    }
}

/// Asks the feed to send the statics again when a client subscribes to one
/// of them: they are sent once per subscriber, not with every tick.
struct StaticsOnSubscribe {
    due: Arc<AtomicBool>,
}

impl ServerListener for StaticsOnSubscribe {
    fn on_subscribe(&self, _client: Client, channel: ChannelView) {
        let statics = [Topic::TfStatic, Topic::RobotDescription, Topic::Scene];
        if statics.iter().any(|t| t.name() == channel.topic()) {
            self.due.store(true, Ordering::SeqCst);
        }
    }
}

/// Serves the feed on `listener` behind `gate` (both made by the caller, so
/// that a port in use is reported before anything starts) until Ctrl-C.
pub fn serve(
    listener: TcpListener,
    gate: Gate,
    instance: &str,
    model: ArmModel,
    world: World,
) -> Result<i32, FoxgloveError> {
    let address = listener.local_addr().map_err(FoxgloveError::Address)?;
    // Opened once here so that a bad instance fails before serving.
    drop(DaemonLink::open(instance)?);

    let context = Context::new();
    let mut channels = Vec::new();
    for spec in channel_specs() {
        let topic = spec.topic.name();
        let channel = ChannelBuilder::new(topic)
            .context(&context)
            .message_encoding(spec.message_encoding)
            .schema(Schema::new(
                spec.schema_name,
                spec.schema_encoding,
                spec.schema,
            ))
            .build_raw()
            .map_err(|source| FoxgloveError::Channel { topic, source })?;
        channels.push(channel);
    }
    // One worker thread: the feed is small, and the machine's cores are the loop's.
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .thread_name("foxglove-ws")
        .enable_all()
        .build()
        .map_err(FoxgloveError::Runtime)?;
    let statics_due = Arc::new(AtomicBool::new(false));
    let server = WebSocketServer::new()
        .name(format!("inchworm {instance}"))
        .context(&context)
        .tokio_runtime(runtime.handle())
        .listener(Arc::new(StaticsOnSubscribe {
            due: statics_due.clone(),
        }))
        .bind("127.0.0.1", 0)
        .start_blocking()
        .map_err(FoxgloveError::Server)?;
    let inner = std::net::SocketAddr::from(([127, 0, 0, 1], server.port()));

    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        let _ = ctrlc::set_handler(move || stop.store(true, Ordering::SeqCst));
    }
    let feed = {
        let (instance, stop) = (instance.to_string(), stop.clone());
        std::thread::Builder::new()
            .name("foxglove-feed".into())
            .spawn(move || {
                follow(
                    &instance,
                    &model,
                    &world,
                    ServerChannels(channels),
                    &statics_due,
                    &stop,
                )
            })
            .map_err(FoxgloveError::Thread)?
    };
    let url = format!("ws{}", gate.url().trim_start_matches("http"));
    println!("armctl view --foxglove: instance {instance} on {url} (Ctrl-C to stop)");
    if !address.ip().is_loopback() {
        eprintln!(
            "armctl view --foxglove: warning: listening on {}: any host that reaches it and has the token can watch the arm",
            address.ip()
        );
    }
    let routes = Arc::new(GateRoutes::new(gate, inner));
    let served = super::bounded_server::serve(
        listener,
        Arc::new(move |request, stream| routes.answer(request, stream)),
        &stop,
    );
    stop.store(true, Ordering::SeqCst);
    let _ = feed.join();
    drop(server.stop());
    served.map_err(FoxgloveError::Serve)?;
    Ok(0)
}

/// Follows the status topic until `stop`, sending each new status's messages.
fn follow(
    instance: &str,
    model: &ArmModel,
    world: &World,
    mut channels: ServerChannels,
    statics_due: &AtomicBool,
    stop: &AtomicBool,
) {
    let mut link = match DaemonLink::open(instance) {
        Ok(link) => link,
        Err(e) => {
            eprintln!("armctl view --foxglove: {e}");
            return;
        }
    };
    let clock = Clock::live();
    let mut encoder = TickEncoder::new(model, world);
    let mut last_tick = None;
    let mut last_news = Instant::now();
    let mut said = None::<String>;
    let mut say = |note: String| {
        if said.as_deref() != Some(note.as_str()) {
            eprintln!("armctl view --foxglove: {note}");
            said = Some(note);
        }
    };
    while !stop.load(Ordering::Relaxed) {
        let now = inchworm_protocol::monotonic_ns();
        if statics_due.swap(false, Ordering::SeqCst) {
            if let Err(e) = encoder.statics(clock.log_time(now), &mut channels) {
                say(e.to_string());
            }
        }
        match link.status(Duration::ZERO) {
            Ok(s) if last_tick != Some(s.tick) => {
                last_tick = Some(s.tick);
                last_news = Instant::now();
                // Told to a person once: the feed goes on with the next status.
                match tick_of(&s, model, world, now) {
                    Ok(tick) => {
                        if let Err(e) = encoder.tick(&tick, clock.log_time(now), &mut channels) {
                            say(e.to_string());
                        }
                    }
                    Err(e) => say(e.to_string()),
                }
            }
            _ if last_news.elapsed() > SILENCE => say(format!(
                "no status from a daemon on instance `{instance}` (start armd and armsim with --instance {instance})"
            )),
            _ => {}
        }
        std::thread::sleep(POLL);
    }
}
