//! The zenoh configuration of both ends: TLS with client certificates (or, only when a
//! flag asks, plain TCP), no scouting, a short lease, and on the gateway the access
//! control that gives each certificate its role's keys and nothing else.
use crate::keys::Keys;
use crate::roles::{Role, Roles};
use serde_json::json;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// A link is declared dead after this much silence (zenoh's lease; keep-alives go
/// four times a lease). zenoh's default is 10 s.
pub const LEASE_MS: u64 = 2000;

/// The certificate files of one end, found in one folder (`deploy/make-test-certs.sh`
/// writes one per console): `ca.pem` (the CA both ends trust), `cert.pem`, `key.pem`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TlsFiles {
    pub ca: PathBuf,
    pub cert: PathBuf,
    pub key: PathBuf,
}

/// How the link is protected.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Security {
    /// TLS both ways: the gateway shows its certificate and asks for the client's.
    Tls(TlsFiles),
    /// Plain TCP: no encryption and no identity. Only with `--plaintext`.
    Plaintext,
}

#[derive(Debug, Error)]
pub enum ConfigError {
    #[error("{path} is missing: {what} (make them with deploy/make-test-certs.sh)")]
    MissingFile { path: PathBuf, what: &'static str },
    #[error("locator `{locator}` is plain TCP: give --plaintext to allow a link with no encryption and no identity, or use tls/HOST:PORT")]
    PlaintextNotAllowed { locator: String },
    #[error("locator `{locator}` is not {expected}/HOST:PORT")]
    WrongProtocol {
        locator: String,
        expected: &'static str,
    },
    #[error("zenoh refused its configuration at `{key}`")]
    Zenoh {
        key: &'static str,
        #[source]
        source: zenoh::Error,
    },
}

impl TlsFiles {
    pub fn in_dir(dir: &Path) -> Result<TlsFiles, ConfigError> {
        let file = |name: &str, what: &'static str| {
            let path = dir.join(name);
            if path.is_file() {
                Ok(path)
            } else {
                Err(ConfigError::MissingFile { path, what })
            }
        };
        Ok(TlsFiles {
            ca: file("ca.pem", "the CA certificate both ends trust")?,
            cert: file("cert.pem", "this end's certificate")?,
            key: file("key.pem", "this end's private key")?,
        })
    }
}

impl Security {
    /// The locator's protocol must be the security's: `tls/` for TLS, `tcp/` only
    /// with plaintext allowed.
    pub fn check_locator(&self, locator: &str) -> Result<(), ConfigError> {
        check_locator(locator, self.is_plaintext())
    }

    pub fn is_plaintext(&self) -> bool {
        matches!(self, Security::Plaintext)
    }
}

/// `tls/HOST:PORT`, or `tcp/HOST:PORT` only when `plaintext` is allowed.
pub fn check_locator(locator: &str, plaintext: bool) -> Result<(), ConfigError> {
    let expected = if plaintext { "tcp" } else { "tls" };
    match locator.split_once('/') {
        Some((proto, _)) if proto == expected => Ok(()),
        Some(("tcp", _)) => Err(ConfigError::PlaintextNotAllowed {
            locator: locator.to_string(),
        }),
        _ => Err(ConfigError::WrongProtocol {
            locator: locator.to_string(),
            expected,
        }),
    }
}

fn insert(
    config: &mut zenoh::Config,
    key: &'static str,
    value: serde_json::Value,
) -> Result<(), ConfigError> {
    config
        .insert_json5(key, &value.to_string())
        .map_err(|source| ConfigError::Zenoh { key, source })
}

fn common(mode: &str, security: &Security) -> Result<zenoh::Config, ConfigError> {
    let mut c = zenoh::Config::default();
    insert(&mut c, "mode", json!(mode))?;
    // Only the configured locators: nothing is found or offered on the network.
    insert(&mut c, "scouting/multicast/enabled", json!(false))?;
    insert(&mut c, "scouting/gossip/enabled", json!(false))?;
    insert(&mut c, "transport/link/tx/lease", json!(LEASE_MS))?;
    if let Security::Tls(files) = security {
        let path = |p: &Path| json!(p.display().to_string());
        insert(
            &mut c,
            "transport/link/tls/root_ca_certificate",
            path(&files.ca),
        )?;
        insert(&mut c, "transport/link/tls/enable_mtls", json!(true))?;
        insert(
            &mut c,
            "transport/link/tls/verify_name_on_connect",
            json!(true),
        )?;
        if mode == "client" {
            insert(
                &mut c,
                "transport/link/tls/connect_certificate",
                path(&files.cert),
            )?;
            insert(
                &mut c,
                "transport/link/tls/connect_private_key",
                path(&files.key),
            )?;
        } else {
            insert(
                &mut c,
                "transport/link/tls/listen_certificate",
                path(&files.cert),
            )?;
            insert(
                &mut c,
                "transport/link/tls/listen_private_key",
                path(&files.key),
            )?;
        }
    }
    Ok(c)
}

/// The gateway: a router listening on `listen`, with the access control of `roles`.
/// Over plaintext (no identity) every peer gets `plaintext_role`.
pub fn gateway_config(
    listen: &str,
    security: &Security,
    keys: &Keys,
    roles: &Roles,
    plaintext_role: Role,
) -> Result<zenoh::Config, ConfigError> {
    security.check_locator(listen)?;
    let mut c = common("router", security)?;
    insert(&mut c, "listen/endpoints", json!([listen]))?;
    insert(
        &mut c,
        "access_control",
        access_control(keys, roles, security, plaintext_role),
    )?;
    Ok(c)
}

/// The ground end: a client of the gateway at `connect`. The first connection is
/// tried for `open_timeout_ms`; after a cut the session reconnects by itself.
pub fn ground_config(
    connect: &str,
    security: &Security,
    open_timeout_ms: u64,
) -> Result<zenoh::Config, ConfigError> {
    security.check_locator(connect)?;
    let mut c = common("client", security)?;
    insert(&mut c, "connect/endpoints", json!([connect]))?;
    insert(&mut c, "connect/timeout_ms", json!(open_timeout_ms))?;
    insert(&mut c, "connect/exit_on_failure", json!(true))?;
    insert(
        &mut c,
        "connect/retry",
        json!({"period_init_ms": 200, "period_max_ms": 1000, "period_increase_factor": 1.5}),
    )?;
    Ok(c)
}

/// zenoh's access control for `roles`: everything is denied unless a rule allows it.
/// Every role may subscribe to status and events (and be sent them); each may query
/// its own role's command key only (and be told of its queryable, and sent its replies). The gateway then checks
/// the command against the role the key proves (`Role::may`), so that a refusal can
/// name the role that was lacking instead of leaving the query unanswered.
pub fn access_control(
    keys: &Keys,
    roles: &Roles,
    security: &Security,
    plaintext_role: Role,
) -> serde_json::Value {
    let mut rules = vec![
        json!({"id": "read-subscribe", "messages": ["declare_subscriber"], "flows": ["ingress"],
               "permission": "allow", "key_exprs": [keys.status(), keys.events()]}),
        json!({"id": "read-deliver", "messages": ["put"], "flows": ["egress"],
               "permission": "allow", "key_exprs": [keys.status(), keys.events()]}),
    ];
    let mut subjects = Vec::new();
    let mut policies = Vec::new();
    for role in Role::ALL {
        rules.push(
            json!({"id": format!("{role}-query"), "messages": ["query"], "flows": ["ingress"],
                          "permission": "allow", "key_exprs": [keys.command(role)]}),
        );
        rules.push(
            json!({"id": format!("{role}-reply"), "messages": ["reply"], "flows": ["egress"],
                          "permission": "allow", "key_exprs": [keys.command(role)]}),
        );
        // The console learns of its own role's queryable only.
        rules.push(json!({"id": format!("{role}-queryable"), "messages": ["declare_queryable"], "flows": ["egress"],
                          "permission": "allow", "key_exprs": [keys.command(role)]}));
        let rule_ids = json!([
            "read-subscribe",
            "read-deliver",
            format!("{role}-query"),
            format!("{role}-reply"),
            format!("{role}-queryable")
        ]);
        let names = roles.names(role);
        if !names.is_empty() {
            subjects.push(json!({"id": role.name(), "cert_common_names": names}));
            policies.push(json!({"rules": rule_ids, "subjects": [role.name()]}));
        }
        if security.is_plaintext() && role == plaintext_role {
            subjects.push(json!({"id": "plaintext", "link_protocols": ["tcp"]}));
            policies.push(json!({"rules": rule_ids, "subjects": ["plaintext"]}));
        }
    }
    json!({
        "enabled": true,
        "default_permission": "deny",
        "rules": rules,
        "subjects": subjects,
        "policies": policies,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_plain_tcp_locator_needs_the_plaintext_flag() {
        let tls = Security::Tls(TlsFiles {
            ca: "ca.pem".into(),
            cert: "cert.pem".into(),
            key: "key.pem".into(),
        });
        assert!(tls.check_locator("tls/10.0.0.1:7447").is_ok());
        assert!(matches!(
            tls.check_locator("tcp/10.0.0.1:7447"),
            Err(ConfigError::PlaintextNotAllowed { .. })
        ));
        assert!(matches!(
            tls.check_locator("udp/10.0.0.1:7447"),
            Err(ConfigError::WrongProtocol { .. })
        ));
        assert!(Security::Plaintext
            .check_locator("tcp/10.0.0.1:7447")
            .is_ok());
    }

    #[test]
    fn each_role_may_query_only_its_own_command_key() {
        let keys = Keys::new("arm").unwrap();
        let roles = Roles {
            monitor: vec!["m".into()],
            operator: vec!["o".into()],
            safety: vec!["s".into()],
        };
        let acl = access_control(&keys, &roles, &Security::Plaintext, Role::Monitor);
        let rule = |id: &str| {
            acl["rules"]
                .as_array()
                .unwrap()
                .iter()
                .find(|r| r["id"] == id)
                .unwrap_or_else(|| panic!("no rule {id}"))
                .clone()
        };
        assert_eq!(
            rule("safety-query")["key_exprs"],
            json!(["inchworm/arm/command/safety"])
        );
        assert_eq!(acl["default_permission"], "deny");
        let policy_of = |subject: &str| {
            acl["policies"]
                .as_array()
                .unwrap()
                .iter()
                .find(|p| p["subjects"] == json!([subject]))
                .unwrap()["rules"]
                .clone()
        };
        assert_eq!(
            policy_of("monitor"),
            json!([
                "read-subscribe",
                "read-deliver",
                "monitor-query",
                "monitor-reply",
                "monitor-queryable"
            ])
        );
        // Plaintext peers get the plaintext role's rules, the monitor's here.
        assert_eq!(policy_of("plaintext"), policy_of("monitor"));
        // The result is a configuration zenoh accepts.
        let mut c = zenoh::Config::default();
        c.insert_json5("access_control", &acl.to_string()).unwrap();
    }
}
