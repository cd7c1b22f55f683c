//! The problem class and the dual active-set solver of the base commit, by
//! path from the worktree of `run.sh` (its `qp/mod.rs` is not used: it also
//! holds the Clarabel backend).
#![allow(dead_code, missing_docs)]

#[path = "../../../../../target/bench-vs-base/base/crates/wmr-mpc/src/qp/problem.rs"]
pub mod problem;

#[path = "../../../../../target/bench-vs-base/base/crates/wmr-mpc/src/qp/dual_active_set/mod.rs"]
pub mod dual_active_set;
