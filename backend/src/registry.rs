//! Backends chosen by name: a [`Registry`] is a table of entries, each a
//! name, a one-line summary and a constructor. `armsim --backend` and
//! `armctl demo --backend` look names up in the same table; adding a backend
//! is adding a row, not a match arm.
use crate::backend::AnyBackend;

/// One backend that can be chosen by name.
#[derive(Debug, Clone, Copy)]
pub struct BackendEntry {
    /// The name on the command line (`kinematic`, `physics`, ...).
    pub name: &'static str,
    /// What it models, in one line (for `--help` and messages).
    pub summary: &'static str,
    /// A new, unconfigured backend with its default options.
    pub make: fn() -> AnyBackend,
}

/// A name that no entry has.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown backend `{name}`: known backends are {known}")]
pub struct UnknownBackend {
    /// The name asked for.
    pub name: String,
    /// The known names, comma separated.
    pub known: String,
}

/// A table of backends.
#[derive(Debug, Clone, Copy)]
pub struct Registry {
    entries: &'static [BackendEntry],
}

impl Registry {
    /// A registry of `entries` (names must be distinct; the first is the default).
    pub const fn new(entries: &'static [BackendEntry]) -> Registry {
        Registry { entries }
    }

    /// Every entry, the default first.
    pub fn entries(&self) -> &'static [BackendEntry] {
        self.entries
    }

    /// The names, the default first.
    pub fn names(&self) -> impl Iterator<Item = &'static str> {
        self.entries.iter().map(|e| e.name)
    }

    /// The default backend's name.
    pub fn default_name(&self) -> &'static str {
        self.entries.first().map_or("", |e| e.name)
    }

    /// The entry called `name`.
    pub fn find(&self, name: &str) -> Result<&'static BackendEntry, UnknownBackend> {
        self.entries
            .iter()
            .find(|e| e.name == name)
            .ok_or_else(|| UnknownBackend {
                name: name.to_string(),
                known: self.names().collect::<Vec<_>>().join(", "),
            })
    }

    /// A new backend called `name`.
    pub fn make(&self, name: &str) -> Result<AnyBackend, UnknownBackend> {
        self.find(name).map(|e| (e.make)())
    }
}
