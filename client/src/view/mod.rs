//! `armctl view`: the walk page served live. One thread follows the daemon
//! (`status_feed`), a bounded pool serves HTTP (`bounded_server`, `routes`),
//! and each watching page (at most `routes::MAX_PAGES`) gets a thread that
//! streams the newest status to it as Server-Sent Events (`event_stream`).
//! Every request passes `request_gate`: the view's own Host and Origin, and the
//! run's token in its path. The daemon has one subscriber (this process),
//! however many pages watch; a page that goes away or stops reading ends its
//! own thread only. With `--foxglove` it serves the channels of `run.mcap`
//! live over the Foxglove WebSocket protocol instead (`foxglove_live`), behind
//! the same gate (`foxglove_gate`).
pub(crate) mod bounded_server;
mod event_stream;
mod foxglove_gate;
mod foxglove_live;
mod foxglove_tick;
mod live_status;
mod request_gate;
mod routes;
mod status_feed;

use clap::Args;
use std::net::{IpAddr, Ipv4Addr};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;

#[derive(Debug, Args)]
pub struct ViewArgs {
    /// The global --instance (set by `main`).
    #[arg(skip)]
    pub instance: String,
    /// The global --connect: armgw on the arm's host (set by `main`).
    #[arg(skip)]
    pub remote: Option<crate::ground_link::RemoteTarget>,
    /// TCP port to serve on (default 8740, with --foxglove 8765); 0 picks a
    /// free one (the URL is printed).
    #[arg(long)]
    port: Option<u16>,
    /// Serve the recording's channels live over the Foxglove WebSocket protocol
    /// (for Foxglove or Lichtblick) instead of the HTML page.
    #[arg(long)]
    foxglove: bool,
    /// With --foxglove: an Origin to let in besides the feed's own, as the
    /// client's page sends it (e.g. `https://app.foxglove.dev`, or `file://`
    /// for a desktop app that sends that); repeatable. Any page of that origin
    /// can then read the feed (with the token).
    #[arg(long, value_name = "ORIGIN", requires = "foxglove")]
    allow_origin: Vec<String>,
    /// Address to listen on. Anything but a loopback address (127.0.0.1, ::1)
    /// exposes the page and its step and stop buttons, that is control of the
    /// arm, to every host that can reach this one and knows the token: it needs
    /// --token.
    #[arg(long, default_value_t = IpAddr::V4(Ipv4Addr::LOCALHOST))]
    bind: IpAddr,
    /// The secret in the page's URL (at least 16 letters, digits, `-` or `_`);
    /// without it a fresh one is made each run (loopback only). Prefer the
    /// environment variable: other local users can read a command line, not it.
    #[arg(
        long,
        value_name = "SECRET",
        env = "INCHWORM_VIEW_TOKEN",
        hide_env_values = true
    )]
    token: Option<String>,
    /// `--arm` and `--world`: the ones the daemon runs.
    #[command(flatten)]
    setup: inchworm_cli_args::SetupArgs,
}

/// Why `armctl view` stopped serving (or never served).
#[derive(Debug, thiserror::Error)]
pub enum ViewError {
    #[error(transparent)]
    Setup(#[from] inchworm_cli_args::SetupLoadError),
    #[error(transparent)]
    Server(#[from] bounded_server::ServerError),
    #[error(transparent)]
    Token(#[from] request_gate::TokenError),
    #[error(transparent)]
    Link(#[from] crate::daemon_link::LinkError),
    #[error(transparent)]
    Foxglove(#[from] foxglove_live::FoxgloveError),
    #[error("--foxglove serves the daemon on this host only; over --connect, `armctl view` serves the HTML page")]
    FoxgloveRemote,
}

pub fn run(args: &ViewArgs) -> Result<i32, ViewError> {
    let (model, world) = args.setup.load()?;
    if args.foxglove && args.remote.is_some() {
        return Err(ViewError::FoxgloveRemote);
    }
    let port = args.port.unwrap_or(if args.foxglove { 8765 } else { 8740 });
    let (listener, address) = bounded_server::listen(args.bind, port)?;
    let gate = request_gate::Gate::new(address, args.token.as_deref())?;
    if args.foxglove {
        let gate = gate.also_from(&args.allow_origin);
        return Ok(foxglove_live::serve(
            listener,
            gate,
            &args.instance,
            model,
            world,
        )?);
    }
    let feed = status_feed::start(
        &args.instance,
        args.remote.clone(),
        model.clone(),
        world.clone(),
    )?;
    let page = inchworm_walk_page::live_page(&model, &world, &args.instance);
    println!(
        "armctl view: instance {} on {} (Ctrl-C to stop)",
        args.instance,
        gate.url()
    );
    if !args.bind.is_loopback() {
        eprintln!(
            "armctl view: warning: listening on {}: any host that reaches it and has the token can step and stop the arm",
            args.bind
        );
    }
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        let _ = ctrlc::set_handler(move || stop.store(true, Ordering::SeqCst));
    }
    let routes = Arc::new(routes::Routes {
        gate,
        page: Arc::from(page),
        feed: feed.clone(),
        streams: Arc::new(AtomicUsize::new(0)),
    });
    let served = bounded_server::serve(
        listener,
        Arc::new(move |request, stream| routes.answer(request, stream)),
        &stop,
    );
    feed.stop.store(true, Ordering::SeqCst);
    served.map_err(bounded_server::ServerError::Serve)?;
    Ok(0)
}
