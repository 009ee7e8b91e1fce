//! armsim library.
