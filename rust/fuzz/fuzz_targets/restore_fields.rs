//! Restoring checkpoints whose decoded fields were edited and re-encoded
//! under a valid checksum: refused, or a state that keeps working (see
//! `harness/harness.rs`).
#![no_main]

include!("../harness/harness.rs");

libfuzzer_sys::fuzz_target!(|data: &[u8]| run_restore_fields(data));
