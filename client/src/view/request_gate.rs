//! Who the view answers: a request must name the view's own address in `Host`
//! (a DNS-rebinding page names its own domain), come from the view's own page
//! if it says where it comes from (`Origin`), and carry the run's token in its
//! path (`/<token>/...`): the token is printed by `armctl view` and is part of
//! the page's URL, so the page's own requests (all relative) carry it, and
//! nobody who was not given the URL, a local user without access to the
//! daemon's files included, can read the page or command the arm.
use std::net::{IpAddr, SocketAddr};

/// Bytes of randomness in a generated token (hex in the URL: twice as many characters).
const TOKEN_BYTES: usize = 16;
/// The shortest token a user may give (`--token`): guessing it must be out of reach.
pub const MIN_TOKEN_CHARS: usize = 16;

/// Why a request was refused; each is answered 403 (or 400) with this text.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Refusal {
    #[error("the request names no Host")]
    NoHost,
    #[error("Host `{host}` is not this view's address ({expected})")]
    ForeignHost { host: String, expected: String },
    #[error("Origin `{origin}` is not this view's page (http://{host})")]
    ForeignOrigin { origin: String, host: String },
    #[error("the path carries no valid token: open the URL `armctl view` printed")]
    NoToken,
}

/// Why a token given with `--token` is refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum TokenError {
    #[error("--token must be at least {MIN_TOKEN_CHARS} characters, got {chars}")]
    TooShort { chars: usize },
    #[error("--token may hold only letters, digits, `-` and `_` (it goes into the URL)")]
    NotUrlSafe,
    #[error("listening on {bind} (not a loopback address) needs --token: any host that reaches it could read the page and step the arm otherwise")]
    NeededOffLoopback { bind: IpAddr },
    #[error("no randomness for the token: {0}")]
    NoRandomness(String),
}

/// The view's address and token, against which every request is checked.
#[derive(Debug, Clone)]
pub struct Gate {
    bound: SocketAddr,
    token: String,
    /// Origins let in besides the view's own (`--allow-origin`, the Foxglove feed only).
    also_origins: Vec<String>,
}

impl Gate {
    /// The gate for a view bound at `bound`: `given` is the user's `--token`,
    /// required unless `bound` is a loopback address, where a fresh one is made.
    pub fn new(bound: SocketAddr, given: Option<&str>) -> Result<Gate, TokenError> {
        let token = match given {
            Some(t) => {
                if t.chars().count() < MIN_TOKEN_CHARS {
                    return Err(TokenError::TooShort {
                        chars: t.chars().count(),
                    });
                }
                if !t
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
                {
                    return Err(TokenError::NotUrlSafe);
                }
                t.to_string()
            }
            None if bound.ip().is_loopback() => fresh_token()?,
            None => return Err(TokenError::NeededOffLoopback { bind: bound.ip() }),
        };
        Ok(Gate {
            bound,
            token,
            also_origins: Vec::new(),
        })
    }

    /// The same gate letting in requests from `origins` too (an app's page, such
    /// as a browser-based Foxglove, exactly as its `Origin` header names it).
    pub fn also_from(mut self, origins: &[String]) -> Gate {
        self.also_origins = origins.to_vec();
        self
    }

    /// The page's URL (the one to open), for the address the view is bound at.
    pub fn url(&self) -> String {
        format!("http://{}/{}/", self.bound, self.token)
    }

    /// Checks `host` and `origin` (the headers, if sent) and the token that
    /// begins `path`; returns the rest of the path (`/status`, `/step`, ...).
    pub fn admit<'p>(
        &self,
        host: Option<&str>,
        origin: Option<&str>,
        path: &'p str,
    ) -> Result<&'p str, Refusal> {
        let host = host.ok_or(Refusal::NoHost)?;
        if !self.host_is_ours(host) {
            return Err(Refusal::ForeignHost {
                host: host.to_string(),
                expected: self.bound.to_string(),
            });
        }
        if let Some(origin) = origin {
            if origin != format!("http://{host}") && !self.also_origins.iter().any(|o| o == origin)
            {
                return Err(Refusal::ForeignOrigin {
                    origin: origin.to_string(),
                    host: host.to_string(),
                });
            }
        }
        let rest = path.strip_prefix('/').ok_or(Refusal::NoToken)?;
        let (token, after) = match rest.split_once('/') {
            Some((token, after)) => (token, &path[path.len() - after.len() - 1..]),
            None => (rest, "/"),
        };
        if !same_secret(token.as_bytes(), self.token.as_bytes()) {
            return Err(Refusal::NoToken);
        }
        Ok(after)
    }

    /// `host` names this view: its address and port; `localhost` too when it is
    /// bound on loopback; any address literal (never a name, which a rebinding
    /// page controls) when it listens on every address.
    fn host_is_ours(&self, host: &str) -> bool {
        let Ok(named) = host.parse::<SocketAddr>().or_else(|_| {
            host.strip_prefix("localhost:")
                .filter(|_| self.bound.ip().is_loopback())
                .and_then(|port| port.parse::<u16>().ok())
                .map(|port| SocketAddr::new(self.bound.ip(), port))
                .ok_or(())
        }) else {
            return false;
        };
        named.port() == self.bound.port()
            && (named.ip() == self.bound.ip() || self.bound.ip().is_unspecified())
    }
}

/// Compares without stopping at the first difference, so that the time taken
/// does not tell a guesser how many leading characters were right.
fn same_secret(a: &[u8], b: &[u8]) -> bool {
    a.len() == b.len() && a.iter().zip(b).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
}

fn fresh_token() -> Result<String, TokenError> {
    let mut bytes = [0u8; TOKEN_BYTES];
    getrandom::fill(&mut bytes).map_err(|e| TokenError::NoRandomness(e.to_string()))?;
    Ok(bytes.iter().map(|b| format!("{b:02x}")).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn loopback() -> Gate {
        Gate::new(
            "127.0.0.1:8740".parse().unwrap(),
            Some("a-token-of-16-chars"),
        )
        .unwrap()
    }

    #[test]
    fn a_request_with_the_views_host_origin_and_token_is_admitted() {
        let g = loopback();
        let host = Some("127.0.0.1:8740");
        assert_eq!(
            g.admit(host, None, "/a-token-of-16-chars/step"),
            Ok("/step")
        );
        assert_eq!(
            g.admit(
                Some("localhost:8740"),
                Some("http://localhost:8740"),
                "/a-token-of-16-chars/"
            ),
            Ok("/")
        );
        assert_eq!(g.admit(host, None, "/a-token-of-16-chars"), Ok("/"));
    }

    #[test]
    fn a_foreign_host_origin_or_token_is_refused() {
        let g = loopback();
        let path = "/a-token-of-16-chars/step";
        assert!(matches!(
            g.admit(Some("evil.example:8740"), None, path),
            Err(Refusal::ForeignHost { .. })
        ));
        assert!(matches!(
            g.admit(Some("127.0.0.1:9999"), None, path),
            Err(Refusal::ForeignHost { .. })
        ));
        assert_eq!(g.admit(None, None, path), Err(Refusal::NoHost));
        assert!(matches!(
            g.admit(Some("127.0.0.1:8740"), Some("http://evil.example"), path),
            Err(Refusal::ForeignOrigin { .. })
        ));
        assert!(matches!(
            g.admit(Some("127.0.0.1:8740"), Some("null"), path),
            Err(Refusal::ForeignOrigin { .. })
        ));
        for wrong in [
            "/step",
            "/",
            "/a-token-of-16-charsX/step",
            "/A-token-of-16-chars/step",
        ] {
            assert_eq!(
                g.admit(Some("127.0.0.1:8740"), None, wrong),
                Err(Refusal::NoToken),
                "{wrong}"
            );
        }
    }

    #[test]
    fn an_origin_let_in_by_name_is_admitted_and_no_other() {
        let g = loopback().also_from(&["https://app.example".to_string()]);
        let (host, path) = (Some("127.0.0.1:8740"), "/a-token-of-16-chars/");
        assert_eq!(g.admit(host, Some("https://app.example"), path), Ok("/"));
        assert!(matches!(
            g.admit(host, Some("https://app.example.evil"), path),
            Err(Refusal::ForeignOrigin { .. })
        ));
        assert!(matches!(
            loopback().admit(host, Some("https://app.example"), path),
            Err(Refusal::ForeignOrigin { .. })
        ));
    }

    #[test]
    fn off_loopback_the_user_gives_a_long_url_safe_token() {
        let any: SocketAddr = "0.0.0.0:8740".parse().unwrap();
        assert!(matches!(
            Gate::new(any, None),
            Err(TokenError::NeededOffLoopback { .. })
        ));
        assert!(matches!(
            Gate::new(any, Some("short")),
            Err(TokenError::TooShort { chars: 5 })
        ));
        assert_eq!(
            Gate::new(any, Some("sixteen chars/../x")).unwrap_err(),
            TokenError::NotUrlSafe
        );
        let g = Gate::new(any, Some("0123456789abcdefXYZ")).unwrap();
        // Listening on every address: any address literal with the port, never a name.
        assert!(g
            .admit(Some("10.1.2.3:8740"), None, "/0123456789abcdefXYZ/")
            .is_ok());
        assert!(g
            .admit(Some("evil.example:8740"), None, "/0123456789abcdefXYZ/")
            .is_err());
        assert!(g
            .admit(Some("localhost:8740"), None, "/0123456789abcdefXYZ/")
            .is_err());
    }

    #[test]
    fn a_generated_token_is_fresh_each_run() {
        let at: SocketAddr = "127.0.0.1:1".parse().unwrap();
        let a = Gate::new(at, None).unwrap();
        let b = Gate::new(at, None).unwrap();
        assert_eq!(a.token.len(), 2 * TOKEN_BYTES);
        assert_ne!(a.token, b.token);
        assert!(a.url().ends_with(&format!("/{}/", a.token)));
    }
}
