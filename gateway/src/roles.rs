//! Who may do what over the gateway: the three roles, the one rule of which command
//! each may send, and the roles file that names the certificates of each.
use inchworm_protocol::CommandKind;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// A console's role, given to a certificate's common name by the roles file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Role {
    /// Reads status and events.
    Monitor,
    /// Reads, and sends every command: goals, sequences, jog, stop, reset, and the
    /// emergency stop and its release.
    Operator,
    /// Reads, and may only stop (stop and emergency stop): a second console that can
    /// always stop the arm.
    Safety,
}

impl Role {
    pub const ALL: [Role; 3] = [Role::Monitor, Role::Operator, Role::Safety];

    pub fn name(self) -> &'static str {
        match self {
            Role::Monitor => "monitor",
            Role::Operator => "operator",
            Role::Safety => "safety",
        }
    }

    /// The one rule of which command a role may send. Every role reads status and
    /// events (a console that may stop the arm must see what it stops). A safety
    /// console stops and emergency-stops; releasing an emergency stop, like every
    /// command that moves the arm, is the operator's.
    pub fn may(self, kind: CommandKind) -> bool {
        match self {
            Role::Operator => true,
            Role::Safety => matches!(kind, CommandKind::Stop | CommandKind::EmergencyStop),
            Role::Monitor => false,
        }
    }

    /// The roles that may send `kind` (from [`Role::may`]), for a refusal's text.
    pub fn allowed_for(kind: CommandKind) -> Vec<Role> {
        Role::ALL.into_iter().filter(|r| r.may(kind)).collect()
    }
}

impl std::fmt::Display for Role {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// "operator", "operator or safety": the roles of a refusal, for a person.
pub fn role_list(roles: &[Role]) -> String {
    let names: Vec<&str> = roles.iter().map(|r| r.name()).collect();
    names.join(" or ")
}

/// The roles file: certificate common names per role.
///
/// ```toml
/// monitor = ["ground-monitor"]
/// operator = ["ground-operator"]
/// safety = ["crew-safety"]
/// ```
#[derive(Debug, Clone, Default, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Roles {
    #[serde(default)]
    pub monitor: Vec<String>,
    #[serde(default)]
    pub operator: Vec<String>,
    #[serde(default)]
    pub safety: Vec<String>,
}

#[derive(Debug, Error)]
pub enum RolesError {
    #[error("cannot read the roles file {path}: {source}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("the roles file {path} is not valid: {source}")]
    Parse {
        path: PathBuf,
        source: toml::de::Error,
    },
    #[error(
        "the roles file names `{name}` both as {first} and as {second}: a certificate has one role"
    )]
    TwoRoles {
        name: String,
        first: Role,
        second: Role,
    },
    #[error("the roles file has an empty name under {role}")]
    EmptyName { role: Role },
    #[error("the roles file names no certificate at all: nobody could connect")]
    NoNames,
}

impl Roles {
    pub fn load(path: &Path) -> Result<Roles, RolesError> {
        let text = std::fs::read_to_string(path).map_err(|source| RolesError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        Roles::parse(&text).map_err(|e| match e {
            ParseOrCheck::Parse(source) => RolesError::Parse {
                path: path.to_path_buf(),
                source,
            },
            ParseOrCheck::Check(e) => e,
        })
    }

    fn parse(text: &str) -> Result<Roles, ParseOrCheck> {
        let roles: Roles = toml::from_str(text).map_err(ParseOrCheck::Parse)?;
        roles.check().map_err(ParseOrCheck::Check)?;
        Ok(roles)
    }

    /// Every name once, none empty, at least one.
    pub fn check(&self) -> Result<(), RolesError> {
        let mut seen: Vec<(&str, Role)> = Vec::new();
        for role in Role::ALL {
            for name in self.names(role) {
                if name.trim().is_empty() {
                    return Err(RolesError::EmptyName { role });
                }
                if let Some((_, first)) = seen.iter().find(|(n, _)| *n == name) {
                    return Err(RolesError::TwoRoles {
                        name: name.clone(),
                        first: *first,
                        second: role,
                    });
                }
                seen.push((name, role));
            }
        }
        if seen.is_empty() {
            return Err(RolesError::NoNames);
        }
        Ok(())
    }

    pub fn names(&self, role: Role) -> &[String] {
        match role {
            Role::Monitor => &self.monitor,
            Role::Operator => &self.operator,
            Role::Safety => &self.safety,
        }
    }

    /// The role of certificate name `name`, if it has one.
    pub fn role_of(&self, name: &str) -> Option<Role> {
        Role::ALL
            .into_iter()
            .find(|r| self.names(*r).iter().any(|n| n == name))
    }
}

enum ParseOrCheck {
    Parse(toml::de::Error),
    Check(RolesError),
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn operator_sends_everything_safety_only_stops_monitor_nothing() {
        use CommandKind::*;
        let every = [
            Step,
            Walk,
            Stop,
            Reset,
            EmergencyStop,
            EmergencyStopRelease,
            JogJoint,
            JogCartesian,
            SequenceRun,
            Proceed,
        ];
        for kind in every {
            assert!(Role::Operator.may(kind), "{kind:?}");
            assert!(!Role::Monitor.may(kind), "{kind:?}");
            let stops = matches!(kind, Stop | EmergencyStop);
            assert_eq!(Role::Safety.may(kind), stops, "{kind:?}");
        }
        assert_eq!(role_list(&Role::allowed_for(Stop)), "operator or safety");
        assert_eq!(
            role_list(&Role::allowed_for(EmergencyStop)),
            "operator or safety"
        );
        assert_eq!(role_list(&Role::allowed_for(Step)), "operator");
        assert_eq!(
            role_list(&Role::allowed_for(EmergencyStopRelease)),
            "operator"
        );
    }

    #[test]
    fn a_roles_file_gives_each_name_its_role() {
        let roles = Roles::parse(
            "monitor = [\"ground-monitor\"]\noperator = [\"ground-operator\", \"crew-laptop\"]\nsafety = [\"crew-safety\"]\n",
        )
        .ok()
        .unwrap();
        assert_eq!(roles.role_of("crew-laptop"), Some(Role::Operator));
        assert_eq!(roles.role_of("crew-safety"), Some(Role::Safety));
        assert_eq!(roles.role_of("ground-monitor"), Some(Role::Monitor));
        assert_eq!(roles.role_of("someone-else"), None);
    }

    #[test]
    fn a_name_in_two_roles_an_empty_name_or_no_name_is_refused() {
        let check = |text: &str| match Roles::parse(text) {
            Err(ParseOrCheck::Check(e)) => Some(e),
            Err(ParseOrCheck::Parse(_)) => None,
            Ok(r) => panic!("accepted {r:?}"),
        };
        assert!(matches!(
            check("monitor = [\"a\"]\nsafety = [\"a\"]"),
            Some(RolesError::TwoRoles { name, first: Role::Monitor, second: Role::Safety }) if name == "a"
        ));
        assert!(matches!(
            check("operator = [\" \"]"),
            Some(RolesError::EmptyName {
                role: Role::Operator
            })
        ));
        assert!(matches!(check(""), Some(RolesError::NoNames)));
        // An unknown role is a parse error (deny_unknown_fields).
        assert!(check("admin = [\"a\"]").is_none());
    }
}
