//! The transfer as a search: bidirectional RRT-Connect from the end of the
//! retreat to the goal set (every pre-approach configuration), validated by
//! the sphere check ([`crate::clearance`]), then shortened by shortcuts with
//! the same check. Seeded ([`seed`]): the same request from the same state
//! gives the same path.
pub mod goal_set;
pub mod rrt_connect;
pub mod seed;
pub mod shortcut;
