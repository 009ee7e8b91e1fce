//! The backend conformance suite, run on the hardware-driver stub: a
//! tracking backend. Each drive closes a 2 ms lag on its target, so a smooth
//! reference at 80% of the limits is followed within a few milliradians and
//! a still one is reached within a couple of encoder counts.
use inchworm_backend::conformance::Tolerances;
use inchworm_hw::HwBackend;

const HW_STUB: Tolerances = Tolerances {
    tracking_rad: 5e-3,
    final_rad: 1e-6,
    settle_ns: 50_000_000,
    velocity_slack: 1e-6,
    still_rad: 1e-9,
    still_rad_per_s: 1e-9,
};

inchworm_backend::conformance_suite!(hw_stub, HwBackend::default, HW_STUB);
