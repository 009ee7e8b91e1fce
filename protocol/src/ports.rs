//! Thin iceoryx2 port wrappers (filled in by the protocol work).
