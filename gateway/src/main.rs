//! armgw: the arm host's gateway to the ground. See the crate documentation.
use clap::Parser;
use inchworm_gateway::zenoh_config::{gateway_config, ConfigError};
use inchworm_gateway::{bridge, Keys, Role, Roles, Security, TlsFiles};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use zenoh::Wait;

/// Bridges the daemon's status and events to zenoh and the ground consoles' commands
/// to the daemon, over TLS with client certificates; roles from a roles file.
#[derive(Debug, Parser)]
#[command(name = "armgw", version)]
struct Args {
    /// Instance name: the prefix of the daemon's services (as armd's --instance).
    #[arg(long, default_value = inchworm_protocol::DEFAULT_INSTANCE)]
    instance: String,
    /// Where to listen: tls/ADDRESS:PORT (tcp/... only with --plaintext).
    #[arg(long, default_value = "tls/0.0.0.0:7447")]
    listen: String,
    /// Folder with ca.pem, cert.pem (this gateway's) and key.pem.
    #[arg(long, value_name = "DIR", required_unless_present = "plaintext")]
    tls_dir: Option<PathBuf>,
    /// The roles file: certificate common names per role (monitor, operator, safety).
    #[arg(long, value_name = "FILE", required_unless_present = "plaintext")]
    roles: Option<PathBuf>,
    /// Listen on plain TCP: no encryption, no identity; every peer gets --plaintext-role.
    #[arg(long)]
    plaintext: bool,
    /// The role of every peer over --plaintext.
    #[arg(long, value_enum, default_value_t = Role::Monitor, requires = "plaintext")]
    plaintext_role: Role,
    /// Show zenoh's and iceoryx2's own logs.
    #[arg(long)]
    verbose: bool,
}

#[derive(Debug, thiserror::Error)]
enum GatewayError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error(transparent)]
    Roles(#[from] inchworm_gateway::roles::RolesError),
    #[error(transparent)]
    Key(#[from] inchworm_gateway::keys::KeyError),
    #[error("zenoh cannot listen on {listen}")]
    Open {
        listen: String,
        #[source]
        source: zenoh::Error,
    },
    #[error(transparent)]
    Bridge(#[from] bridge::BridgeError),
    #[error("cannot install the signal handler: {0}")]
    Signal(#[from] ctrlc::Error),
}

fn main() {
    let args = Args::parse();
    if args.verbose {
        inchworm_protocol::set_log_level_exactly(inchworm_protocol::LogLevel::Info);
        zenoh::init_log_from_env_or("info");
    } else {
        inchworm_protocol::set_log_level_quiet();
    }
    if let Err(e) = run(&args) {
        eprintln!("armgw: {}", inchworm_cli_args::with_chain(&e));
        std::process::exit(1);
    }
}

fn run(args: &Args) -> Result<(), GatewayError> {
    let (security, roles) = if args.plaintext {
        eprintln!(
            "armgw: WARNING: --plaintext: {} is neither encrypted nor authenticated; every peer that reaches it has role {}",
            args.listen, args.plaintext_role
        );
        let roles = match &args.roles {
            Some(path) => Roles::load(path)?,
            None => Roles::default(),
        };
        (Security::Plaintext, roles)
    } else {
        let dir = args.tls_dir.as_deref().expect("clap requires --tls-dir");
        let path = args.roles.as_deref().expect("clap requires --roles");
        (Security::Tls(TlsFiles::in_dir(dir)?), Roles::load(path)?)
    };
    let keys = Keys::new(&args.instance)?;
    let config = gateway_config(&args.listen, &security, &keys, &roles, args.plaintext_role)?;
    let session = zenoh::open(config)
        .wait()
        .map_err(|source| GatewayError::Open {
            listen: args.listen.clone(),
            source,
        })?;
    let shutdown = Arc::new(AtomicBool::new(false));
    let flag = shutdown.clone();
    ctrlc::set_handler(move || flag.store(true, Ordering::Relaxed))?;
    let count = |r: Role| roles.names(r).len();
    eprintln!(
        "armgw: instance {} on {} ({}); roles: {} monitor, {} operator, {} safety",
        args.instance,
        args.listen,
        if args.plaintext {
            "plaintext"
        } else {
            "TLS, client certificates"
        },
        count(Role::Monitor),
        count(Role::Operator),
        count(Role::Safety),
    );
    bridge::run(&session, &args.instance, &keys, &shutdown)?;
    let _ = session.close().wait();
    eprintln!("armgw: stopped");
    Ok(())
}
