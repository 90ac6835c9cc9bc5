//! The `dsrnet` command line.
fn main() {}
