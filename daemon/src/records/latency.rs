//! Latency histograms owned by the control loop. Recording never allocates.
use hdrhistogram::Histogram;

/// The figures the loop records, in nanoseconds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Figure {
    /// Wake time minus deadline.
    WakeLatency,
    /// From wake to setpoint ready (feedback taken, supervision, step machine, IK); the
    /// publish, notify and telemetry hand-off that follow are figures of their own.
    TickCompute,
    /// One inverse-kinematics call.
    Ik,
    /// Setpoint sent by the daemon to taken by the backend.
    SetpointOneWay,
    /// Setpoint sent to its feedback seen by the daemon.
    RoundTrip,
    /// The backend's own tick, as its feedback stamps it: setpoint taken to
    /// feedback published (the model advanced, the state read).
    BackendTick,
    /// Publishing the setpoint: loan shared memory, write the sample, send it.
    Publish,
    /// Notifying the backend's listener of the setpoint (a system call).
    Notify,
    /// Handing off the tick's telemetry record and status snapshot (lock-free queues).
    TelemetryHandoff,
}

impl Figure {
    pub const ALL: [Figure; 9] = [
        Figure::WakeLatency,
        Figure::TickCompute,
        Figure::Ik,
        Figure::SetpointOneWay,
        Figure::RoundTrip,
        Figure::BackendTick,
        Figure::Publish,
        Figure::Notify,
        Figure::TelemetryHandoff,
    ];

    /// The figure's file name (`inchworm_protocol::LATENCY_FIGURES`, in this order).
    pub fn name(self) -> &'static str {
        inchworm_protocol::LATENCY_FIGURES[self.index()]
    }

    fn index(self) -> usize {
        self as usize
    }
}

/// Highest value a histogram tracks (60 s); larger values saturate.
const HIGHEST_NS: u64 = 60_000_000_000;

/// An empty histogram with the loop's bounds: 1 ns .. 60 s, 3 significant digits.
pub fn latency_histogram() -> Histogram<u64> {
    Histogram::<u64>::new_with_bounds(1, HIGHEST_NS, 3).expect("valid histogram bounds")
}

/// One histogram per [`Figure`], 3 significant digits, 1 ns .. 60 s.
#[derive(Debug, Clone)]
pub struct LatencyHistograms {
    histograms: [Histogram<u64>; Figure::ALL.len()],
}

impl Default for LatencyHistograms {
    fn default() -> Self {
        Self::new()
    }
}

impl LatencyHistograms {
    pub fn new() -> LatencyHistograms {
        LatencyHistograms {
            histograms: std::array::from_fn(|_| latency_histogram()),
        }
    }

    /// Records one value; values above the range saturate. No allocation.
    pub fn record(&mut self, figure: Figure, value_ns: u64) {
        self.histograms[figure.index()].saturating_record(value_ns.max(1));
    }

    pub fn get(&self, figure: Figure) -> &Histogram<u64> {
        &self.histograms[figure.index()]
    }

    /// p50/p90/p99/p99.9/max/count of one figure, in microseconds.
    pub fn summary(&self, figure: Figure) -> Summary {
        Summary::of(self.get(figure))
    }
}

/// Percentiles of one histogram, microseconds.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Summary {
    pub count: u64,
    pub p50_us: f64,
    pub p90_us: f64,
    pub p99_us: f64,
    pub p999_us: f64,
    pub max_us: f64,
}

impl Summary {
    pub fn of(h: &Histogram<u64>) -> Summary {
        let us = |v: u64| v as f64 / 1_000.0;
        if h.is_empty() {
            return Summary {
                count: 0,
                p50_us: 0.0,
                p90_us: 0.0,
                p99_us: 0.0,
                p999_us: 0.0,
                max_us: 0.0,
            };
        }
        Summary {
            count: h.len(),
            p50_us: us(h.value_at_quantile(0.50)),
            p90_us: us(h.value_at_quantile(0.90)),
            p99_us: us(h.value_at_quantile(0.99)),
            p999_us: us(h.value_at_quantile(0.999)),
            max_us: us(h.max()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_come_from_the_recorded_values() {
        let mut h = LatencyHistograms::new();
        for v in 1..=1000u64 {
            h.record(Figure::Ik, v * 1_000);
        }
        let s = h.summary(Figure::Ik);
        assert_eq!(s.count, 1000);
        assert!((s.p50_us - 500.0).abs() < 1.0, "{s:?}");
        assert!((s.p99_us - 990.0).abs() < 1.5, "{s:?}");
        assert!((s.max_us - 1000.0).abs() < 1.5, "{s:?}");
        assert_eq!(h.summary(Figure::RoundTrip).count, 0);
    }

    #[test]
    fn values_above_the_range_saturate_instead_of_failing() {
        let mut h = LatencyHistograms::new();
        h.record(Figure::WakeLatency, u64::MAX);
        assert_eq!(h.summary(Figure::WakeLatency).count, 1);
    }

    #[test]
    fn each_figure_has_its_own_file_name_in_the_shown_order() {
        let names: Vec<&str> = Figure::ALL.iter().map(|f| f.name()).collect();
        assert_eq!(names, inchworm_protocol::LATENCY_FIGURES);
        assert_eq!(Figure::Ik.name(), "ik");
        assert_eq!(Figure::BackendTick.name(), "backend_tick");
        assert_eq!(Figure::TelemetryHandoff.name(), "telemetry_handoff");
    }
}
