//! The worker threads of `compare` and `sweep`: `--jobs` checked and never
//! more threads than work items.

use anyhow::{Context, Result};
use rayon::ThreadPool;

use crate::UserError;

/// Largest accepted `--jobs`. The work is CPU-bound, so threads beyond the
/// cores only add memory (one simulation each) and start-up time.
pub const MAX_JOBS: usize = 256;

/// The number of worker threads for `items` independent work items:
/// `jobs` (from 1 to [`MAX_JOBS`]; default one per core), and at most
/// `items`.
pub fn threads(jobs: Option<usize>, items: usize) -> Result<usize> {
    let jobs = match jobs {
        Some(0) => return Err(UserError("--jobs = 0: must be at least 1".into()).into()),
        Some(j) if j > MAX_JOBS => {
            return Err(UserError(format!("--jobs = {j}: must be at most {MAX_JOBS}")).into())
        }
        Some(j) => j,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    Ok(jobs.min(items.max(1)))
}

/// A pool of `threads` worker threads.
pub fn build(threads: usize) -> Result<ThreadPool> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("starting the worker threads")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jobs_are_checked_and_capped_by_the_work() {
        assert_eq!(threads(Some(4), 100).unwrap(), 4);
        assert_eq!(threads(Some(100), 3).unwrap(), 3);
        assert_eq!(threads(Some(MAX_JOBS), 1).unwrap(), 1);
        assert!(threads(None, 1000).unwrap() >= 1);
        assert!(threads(Some(0), 5)
            .unwrap_err()
            .to_string()
            .contains("--jobs = 0"));
        let e = threads(Some(MAX_JOBS + 1), 5).unwrap_err().to_string();
        assert!(e.contains("at most 256"), "{e}");
    }
}
