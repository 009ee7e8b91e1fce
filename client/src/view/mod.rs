//! `armctl view`: the walk page served live. One thread follows the daemon
//! (`status_feed`), one serves HTTP (`routes`), and each watching page gets a
//! thread that streams the newest status to it as Server-Sent Events
//! (`event_stream`). The daemon has one subscriber (this process), however
//! many pages watch; a page that goes away ends its own thread only.
mod event_stream;
mod live_status;
mod routes;
mod status_feed;

use clap::Args;
use std::net::{IpAddr, Ipv4Addr};

#[derive(Debug, Args)]
pub struct ViewArgs {
    /// The global --instance (set by `main`).
    #[arg(skip)]
    pub instance: String,
    /// TCP port to serve on; 0 picks a free one (the URL is printed).
    #[arg(long, default_value_t = 8740)]
    port: u16,
    /// Address to listen on. Anything but a loopback address (127.0.0.1, ::1)
    /// exposes the page and its step and stop buttons, that is control of the
    /// arm, to every host that can reach this one, with no authentication.
    #[arg(long, default_value_t = IpAddr::V4(Ipv4Addr::LOCALHOST))]
    bind: IpAddr,
    /// `--arm` and `--world`: the ones the daemon runs.
    #[command(flatten)]
    setup: inchworm_backend::SetupArgs,
}

pub fn run(args: &ViewArgs) -> Result<i32, String> {
    let (model, world) = args.setup.load().map_err(|e| e.to_string())?;
    let feed = status_feed::start(&args.instance, model.clone(), world.clone())?;
    let page = inchworm_walk_page::live_page(&model, &world, &args.instance);
    let server = tiny_http::Server::http((args.bind, args.port))
        .map_err(|e| format!("cannot listen on {}:{}: {e}", args.bind, args.port))?;
    let address = server
        .server_addr()
        .to_ip()
        .map_or_else(|| format!("{}:{}", args.bind, args.port), |a| a.to_string());
    println!(
        "armctl view: instance {} on http://{address}/ (Ctrl-C to stop)",
        args.instance
    );
    if !args.bind.is_loopback() {
        eprintln!(
            "armctl view: warning: listening on {}: any host that reaches it can step and stop the arm",
            args.bind
        );
    }
    routes::serve(&server, &page, &feed);
    Ok(0)
}
