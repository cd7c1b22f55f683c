//! Arbitrary bytes as a small QP and a sequence of solves by the dual
//! active-set solver: never a panic, and every `Solved` solve passes the
//! KKT check (see `run_qp` in the harness).
#![no_main]

use libfuzzer_sys::fuzz_target;

#[path = "../../crates/wmr-mpc/tests/fuzz_harness/mod.rs"]
mod harness;

fuzz_target!(|data: &[u8]| {
    let _ = harness::run_qp(data, true);
});
