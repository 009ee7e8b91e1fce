//! The names of the latency figures a run records: armd writes `<name>.hlog` and
//! `<name>.hgrm` for each, the replay page plots them, the tests look for them.
//! One list, in the order they are shown.
pub const LATENCY_FIGURES: [&str; 9] = [
    "wake_latency",
    "tick_compute",
    "ik",
    "setpoint_one_way",
    "round_trip",
    "backend_tick",
    "publish",
    "notify",
    "telemetry_handoff",
];
