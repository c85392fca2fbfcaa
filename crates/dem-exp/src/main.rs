//! The `dem` command line.
fn main() {}
