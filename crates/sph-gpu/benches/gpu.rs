//! Criterion benchmarks of the GPU step (filled in below).
fn main() {}
