//! The backend conformance suite, run on the hardware-driver stub.
use inchworm_hw::HwBackend;
use inchworm_sim::conformance;

#[test]
fn the_hw_stub_passes_the_whole_suite() {
    conformance::run_all(HwBackend::default);
}
