//! armd library.
