//! `walk.html`: one self-contained page that shows a run of the arm in 3D
//! (three.js) with its timeline and plots (uPlot), both libraries embedded so
//! that the page opens offline from disk. The same page, given live data
//! instead of a run, is what `armctl view` serves.
//!
//! Where things are:
//! - the ticks of a run's `telemetry.csv` and the events between them come
//!   from `inchworm-recording` (`telemetry_file`, `run_events`), as the MCAP
//!   recording reads them.
//! - `latency_curves`: the `.hgrm` percentile distributions as plot curves.
//! - `skeleton`: the drawn arm (link polyline and joint axes) from the DH model.
//! - `station`: bases (and solids) as the page draws them.
//! - `timeline`: phases, support end, goals and events derived from the ticks.
//! - `replay_data`: everything a replay page shows, from a run folder.
//! - `page`: the HTML with the vendored libraries and the data embedded.

pub mod error;
pub mod latency_curves;
pub mod page;
pub mod replay_data;
pub mod skeleton;
pub mod station;
pub mod timeline;

pub use error::PageError;
pub use page::{live_page, write_replay_page, PAGE_FILE};
pub use replay_data::ReplayData;
pub use skeleton::{magnet_state, root_from_support, skeleton, MagnetState};
