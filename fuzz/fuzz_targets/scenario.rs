//! Arbitrary bytes as a scenario file: parsing, validation, set-up and a
//! few closed-loop steps must never panic (errors are fine).
#![no_main]

use libfuzzer_sys::fuzz_target;

#[path = "../../crates/wmr-mpc/tests/fuzz_harness/mod.rs"]
mod harness;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = harness::run_scenario(text);
    }
});
