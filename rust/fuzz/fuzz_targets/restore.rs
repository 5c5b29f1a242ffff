//! Restoring from arbitrary bytes: an error or a valid state, never a panic
//! (see `harness/harness.rs`).
#![no_main]

include!("../harness/harness.rs");

libfuzzer_sys::fuzz_target!(|data: &[u8]| run_restore(data));
