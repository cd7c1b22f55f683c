//! The figures of a run folder, built from the step records and the
//! predictions a [`Capture`] kept while the closed loop ran.

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::Result;
use nalgebra::Vector2;
use wmr_mpc::control::Prediction;
use wmr_mpc::scenario::Scenario;
use wmr_mpc::sim::Simulation;

use crate::animation::FramePlan;
use crate::plot::{write_figure, write_grid, write_panels, Figure, LineKind, Series};

/// Number of instants of the horizon figure.
const HORIZON_PANELS: usize = 4;

/// The MPC's predicted outputs at the steps the figures and the animation
/// draw, kept while the loop runs (memory bounded by the frame cap, not by
/// the run's length).
pub struct Capture {
    /// Steps of the horizon figure: 0, 1/4, 1/2 and 3/4 of the run.
    horizon: [usize; HORIZON_PANELS],
    /// The animation's frames, if one is written.
    pub frames: Option<FramePlan>,
    /// Predicted outputs (world frame, m) by step.
    kept: BTreeMap<usize, Vec<Vector2<f64>>>,
    step: usize,
}

impl Capture {
    /// For a run of `steps` control periods of `dt` s, with an animation if
    /// `animate`.
    pub fn new(steps: usize, dt: f64, animate: bool) -> Self {
        Capture {
            horizon: std::array::from_fn(|i| i * steps / HORIZON_PANELS),
            frames: animate.then(|| FramePlan::new(steps, dt)),
            kept: BTreeMap::new(),
            step: 0,
        }
    }

    /// Observes one step of the closed loop (call once per step, in order).
    pub fn observe(&mut self, prediction: Option<Prediction>) {
        let wanted = self.horizon.contains(&self.step)
            || self.frames.as_ref().is_some_and(|f| f.is_frame(self.step));
        if let (true, Some(p)) = (wanted, prediction) {
            self.kept.insert(self.step, p.outputs.to_vec());
        }
        self.step += 1;
    }

    /// The predicted outputs of `step`, if kept.
    pub fn prediction(&self, step: usize) -> Option<&[Vector2<f64>]> {
        self.kept.get(&step).map(Vec::as_slice)
    }
}

/// Writes `path` (xy path against the reference, the paper's Figure 2),
/// `error` (tracking error over time), `torques` (torques and wheel speeds),
/// `horizon` (the predictions of `capture`, if any), `speed` (the time law
/// of an untimed path reference) and, if `capture` plans frames,
/// `animation.gif`.
pub fn write_run_figures(
    dir: &Path,
    scenario: &Scenario,
    sim: &Simulation,
    capture: &Capture,
    png: bool,
) -> Result<()> {
    let r = &sim.records;
    let col = |f: &dyn Fn(&wmr_mpc::sim::StepRecord) -> f64| r.iter().map(f).collect::<Vec<f64>>();
    let t = col(&|s| s.t);
    let (xr, yr) = (col(&|s| s.reference[0]), col(&|s| s.reference[1]));
    let (xp, yp) = (col(&|s| s.point[0]), col(&|s| s.point[1]));
    let (xc, yc) = (col(&|s| s.state.q[0]), col(&|s| s.state.q[1]));
    let title = format!("{}: output point path", scenario.name);
    write_figure(
        &Figure {
            title: &title,
            x_label: "x (m)",
            y_label: "y (m)",
            series: vec![
                Series {
                    label: "reference",
                    x: &xr,
                    y: &yr,
                    style: LineKind::Dashed,
                },
                Series {
                    label: "output point",
                    x: &xp,
                    y: &yp,
                    style: LineKind::Solid,
                },
                Series {
                    label: "centre of mass",
                    x: &xc,
                    y: &yc,
                    style: LineKind::Solid,
                },
            ],
            equal_aspect: true,
        },
        dir,
        "path",
        png,
    )?;
    let (ex, ey, e) = (
        col(&|s| s.error()[0]),
        col(&|s| s.error()[1]),
        col(&|s| s.error().norm()),
    );
    let title = format!("{}: tracking error", scenario.name);
    write_figure(
        &Figure {
            title: &title,
            x_label: "t (s)",
            y_label: "error (m)",
            series: vec![
                Series {
                    label: "|e|",
                    x: &t,
                    y: &e,
                    style: LineKind::Solid,
                },
                Series {
                    label: "e_x",
                    x: &t,
                    y: &ex,
                    style: LineKind::Solid,
                },
                Series {
                    label: "e_y",
                    x: &t,
                    y: &ey,
                    style: LineKind::Solid,
                },
            ],
            equal_aspect: false,
        },
        dir,
        "error",
        png,
    )?;
    let (tr, tl) = (col(&|s| s.tau[0]), col(&|s| s.tau[1]));
    let (wr, wl) = (col(&|s| s.state.nu[0]), col(&|s| s.state.nu[1]));
    let title = format!("{}: wheel torques and speeds", scenario.name);
    write_panels(
        &title,
        &[
            Figure {
                title: "",
                x_label: "t (s)",
                y_label: "torque (N m)",
                series: vec![
                    Series {
                        label: "tau_r",
                        x: &t,
                        y: &tr,
                        style: LineKind::Solid,
                    },
                    Series {
                        label: "tau_l",
                        x: &t,
                        y: &tl,
                        style: LineKind::Solid,
                    },
                ],
                equal_aspect: false,
            },
            Figure {
                title: "",
                x_label: "t (s)",
                y_label: "wheel speed (rad/s)",
                series: vec![
                    Series {
                        label: "omega_r",
                        x: &t,
                        y: &wr,
                        style: LineKind::Solid,
                    },
                    Series {
                        label: "omega_l",
                        x: &t,
                        y: &wl,
                        style: LineKind::Solid,
                    },
                ],
                equal_aspect: false,
            },
        ],
        dir,
        "torques",
        png,
    )?;
    write_horizon(dir, scenario, sim, capture, png)?;
    write_speed_profile(dir, scenario, png)?;
    if let Some(frames) = &capture.frames {
        crate::animation::write_run(dir, scenario, sim, capture, frames)?;
    }
    Ok(())
}

/// `horizon`: reference, path so far and the predicted output trajectory at
/// the capture's instants, on common axes; not written if the controller
/// predicts nothing.
fn write_horizon(
    dir: &Path,
    scenario: &Scenario,
    sim: &Simulation,
    capture: &Capture,
    png: bool,
) -> Result<()> {
    let r = &sim.records;
    let (xr, yr): (Vec<f64>, Vec<f64>) = r.iter().map(|s| (s.reference[0], s.reference[1])).unzip();
    let (xp, yp): (Vec<f64>, Vec<f64>) = r.iter().map(|s| (s.point[0], s.point[1])).unzip();
    let shown: Vec<(usize, Vec<f64>, Vec<f64>, String)> = capture
        .horizon
        .iter()
        .filter_map(|&k| {
            let p = capture.prediction(k)?;
            let (x, y) = p.iter().map(|v| (v[0], v[1])).unzip();
            Some((k, x, y, format!("t = {:.2} s", r.get(k)?.t)))
        })
        .collect();
    if shown.is_empty() {
        return Ok(());
    }
    let panels: Vec<Figure> = shown
        .iter()
        .map(|(k, x, y, title)| Figure {
            title,
            x_label: "x (m)",
            y_label: "y (m)",
            series: vec![
                Series::dashed("reference", &xr, &yr),
                Series::solid("path so far", &xp[..=*k], &yp[..=*k]),
                Series::points("prediction", x, y),
            ],
            equal_aspect: true,
        })
        .collect();
    let title = format!("{}: predicted output over the horizon", scenario.name);
    write_grid(&title, &panels, 2, dir, "horizon", png)
}

/// `speed`, for an untimed path reference: its time law along the arc
/// length, the speed limit `U(s)` (the smallest of the limits), the fastest
/// (bang-bang) profile under it and the smoothed profile the reference
/// follows. Not written for the other references.
fn write_speed_profile(dir: &Path, scenario: &Scenario, png: bool) -> Result<()> {
    let path = scenario.build_path()?;
    let Some(profile) = path.as_ref().and_then(|p| p.profile()) else {
        return Ok(());
    };
    let finite = |s: &[f64], v: &[f64]| -> (Vec<f64>, Vec<f64>) {
        s.iter()
            .zip(v)
            .filter(|(a, b)| a.is_finite() && b.is_finite())
            .map(|(a, b)| (*a, *b))
            .unzip()
    };
    let (s_limit, limit) = finite(profile.limit_arc_length(), profile.speed_limit());
    let (s_fast, fast) = finite(profile.fast_arc_length(), profile.fast_speed());
    let span = profile.end_time() - profile.start_time();
    let samples = profile.samples(span / 2000.0);
    let (s_smooth, smooth): (Vec<f64>, Vec<f64>) =
        samples.iter().map(|p| (p.arc_length, p.speed)).unzip();
    let title = format!(
        "{}: speed profile ({:.2} m in {:.2} s)",
        scenario.name,
        profile.length(),
        span
    );
    write_figure(
        &Figure {
            title: &title,
            x_label: "arc length s (m)",
            y_label: "path speed (m/s)",
            series: vec![
                Series {
                    label: "limit U(s)",
                    x: &s_limit,
                    y: &limit,
                    style: LineKind::Dashed,
                },
                Series {
                    label: "fastest profile",
                    x: &s_fast,
                    y: &fast,
                    style: LineKind::Solid,
                },
                Series {
                    label: "followed (smoothed)",
                    x: &s_smooth,
                    y: &smooth,
                    style: LineKind::Solid,
                },
            ],
            equal_aspect: false,
        },
        dir,
        "speed",
        png,
    )
}
