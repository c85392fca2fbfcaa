//! The workspace integration tests: one binary, modules per capability.
