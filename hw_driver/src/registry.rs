//! The stub as a row of a backend table, so that a host that chooses
//! backends by name (`armctl demo --backend hw-stub`) can run it.
use crate::hw_backend::{HwBackend, HW_STUB_NAME};
use inchworm_backend::{AnyBackend, BackendEntry, Registry};

fn hw_stub() -> AnyBackend {
    Box::new(HwBackend::default())
}

/// The hardware-driver backends: the stub on its simulated bus.
pub const HW_BACKENDS: Registry = Registry::new(&[BackendEntry {
    name: HW_STUB_NAME,
    summary: "seven CiA 402 drives and two magnet controllers on a simulated fieldbus (armhw)",
    make: hw_stub,
}]);
