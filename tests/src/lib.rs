//! Helpers for locating the binaries under test.
