//! Fuzzing what comes from outside: world and arm TOML files, command
//! requests, setpoints and feedback. `targets` holds the entries, `mutate`
//! the input mutations, `campaign` the timed run that `inchworm-fuzz
//! --seconds N` starts; `tests/random_bytes.rs` feeds the same entries random
//! bytes in `cargo test`.
pub mod campaign;
pub mod mutate;
pub mod targets;
