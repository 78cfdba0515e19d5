//! Criterion benchmarks of ZonoReach live in `benches/`; this library is empty.
