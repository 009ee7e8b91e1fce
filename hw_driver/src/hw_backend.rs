//! The driver behind the backend trait (placeholder until the boundary lands).
