//! Arbitrary configurations and call sequences: never a panic, and the
//! invariants hold after every step (see `harness/harness.rs`).
#![no_main]

include!("../harness/harness.rs");

libfuzzer_sys::fuzz_target!(|data: &[u8]| run_ops(data));
