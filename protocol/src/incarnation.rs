//! Identity of one process start (an incarnation): a daemon's goals and a backend's
//! feedback carry it, so that a peer notices a restart even when every other field looks
//! the same.
use std::collections::hash_map::RandomState;
use std::hash::{BuildHasher, Hasher};

/// A fresh incarnation id: random per call (the standard library's per-process random
/// hash keys, mixed with the wall clock and the pid), never 0 (0 on the wire means "not
/// stated"). Called once at start-up.
pub fn new_incarnation_id() -> u64 {
    let mut hasher = RandomState::new().build_hasher();
    let wall = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos())
        .unwrap_or(0);
    hasher.write_u128(wall);
    hasher.write_u32(std::process::id());
    hasher.finish().max(1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn incarnation_ids_are_nonzero_and_differ() {
        let ids: Vec<u64> = (0..64).map(|_| new_incarnation_id()).collect();
        assert!(ids.iter().all(|&id| id != 0));
        let mut unique = ids.clone();
        unique.sort_unstable();
        unique.dedup();
        assert_eq!(unique.len(), ids.len(), "{ids:?}");
    }
}
