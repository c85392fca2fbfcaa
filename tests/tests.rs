//! The workspace integration tests: one binary, a module per capability (ripgrep's layout).
//! They run the `dem` binary and the library end to end in temporary folders.

#[macro_use]
mod util;

mod check;
mod checkpoints;
mod cli;
mod corrupt_files;
mod determinism;
mod input_errors;
mod merge;
mod mutation;
mod provenance;
mod reproduce;
mod sample;
mod saved;
mod snapshots;
mod specimen;
