//! Goal ids that stay unique across daemon restarts: the top half is taken from the issuing
//! daemon's incarnation id, the bottom half counts its goals from 1. A client that holds a
//! goal id and sees a status from another incarnation knows its goal is lost.

/// The `n`th goal (from 1) of the daemon incarnation `daemon_incarnation`.
pub fn goal_id(daemon_incarnation: u64, n: u32) -> u64 {
    (u64::from(incarnation_tag(daemon_incarnation)) << 32) | u64::from(n)
}

/// Whether `goal_id` was issued by the daemon incarnation `daemon_incarnation`.
pub fn issued_by(goal_id: u64, daemon_incarnation: u64) -> bool {
    (goal_id >> 32) as u32 == incarnation_tag(daemon_incarnation)
}

/// The part of an incarnation id a goal id carries; never 0, so no goal id is below 2^32.
fn incarnation_tag(daemon_incarnation: u64) -> u32 {
    let folded = (daemon_incarnation >> 32) as u32 ^ daemon_incarnation as u32;
    folded.max(1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn goal_ids_of_two_incarnations_differ_and_say_who_issued_them() {
        let (a, b) = (0x1234_5678_9abc_def0, 0x1111_2222_3333_4444);
        assert_ne!(goal_id(a, 1), goal_id(b, 1));
        assert!(issued_by(goal_id(a, 1), a));
        assert!(!issued_by(goal_id(a, 1), b));
        assert_eq!(goal_id(a, 7) - goal_id(a, 1), 6);
    }

    #[test]
    fn no_goal_id_is_zero() {
        assert!(goal_id(0, 0) != 0);
        assert!(goal_id(0xffff_ffff_ffff_ffff, 0) != 0);
    }
}
