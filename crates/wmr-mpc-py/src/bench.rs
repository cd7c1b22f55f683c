//! For `bench/overhead.py`: the Rust side of the call-overhead benchmark.
//! [`_bench_compute`] times `Tracker::compute` in a Rust loop over the same
//! odometry sequence the script feeds `Controller.compute` from Python, in
//! the same process and build, so that the difference is the cost of the
//! Python call (argument conversion, the lock, the result array).

use std::time::Instant;

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use wmr_mpc::control::{Motion, Odometry, Pose2};

use crate::controller::kind_of;
use crate::convert::rows;
use crate::errors::{guard, to_py};
use crate::scenario::PyScenario;

/// Runs the scenario's controller (`controller`: another kind) over the
/// odometry rows `[t, x, y, yaw, omega_r, omega_l]` `passes` times, each
/// pass from a reset controller, and returns the mean time per call of
/// each pass (ns).
#[pyfunction]
#[pyo3(signature = (scenario, odometry, passes, controller = None))]
pub fn _bench_compute(
    py: Python<'_>,
    scenario: &PyScenario,
    odometry: &Bound<'_, PyAny>,
    passes: usize,
    controller: Option<&str>,
) -> PyResult<Vec<f64>> {
    let (_, values) = rows("odometry", &[6], odometry)?;
    if values.is_empty() || passes == 0 {
        return Err(PyValueError::new_err(
            "odometry and passes must not be empty",
        ));
    }
    let calls: Vec<(f64, Odometry)> = values
        .chunks(6)
        .map(|r| {
            (
                r[0],
                Odometry {
                    pose: Pose2 {
                        x: r[1],
                        y: r[2],
                        yaw: r[3],
                    },
                    motion: Motion::WheelSpeeds {
                        right: r[4],
                        left: r[5],
                    },
                },
            )
        })
        .collect();
    let kind = kind_of(&scenario.inner, controller)?;
    let mut tracker = scenario.inner.tracker_for(kind).map_err(to_py)?;
    guard(|| {
        py.detach(|| {
            let mut means = Vec::with_capacity(passes);
            for _ in 0..passes {
                tracker.reset();
                let start = Instant::now();
                for (t, odometry) in &calls {
                    std::hint::black_box(tracker.compute(*t, std::hint::black_box(odometry)).ok());
                }
                means.push(start.elapsed().as_secs_f64() * 1e9 / calls.len() as f64);
            }
            Ok(means)
        })
    })
}
