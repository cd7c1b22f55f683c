//! The figures of a run folder, built from the step records.

use std::path::Path;

use anyhow::Result;
use wmr_mpc::scenario::Scenario;
use wmr_mpc::sim::Simulation;

use crate::plot::{write_figure, write_panels, Figure, LineKind, Series};

/// Cells per side of the grid of [`thin_path`]: about a pixel of the
/// figure's 1000-pixel-wide axes.
const PATH_CELLS: f64 = 1000.0;

/// Thins an xy path for `path.svg`. The time series of the other figures
/// are thinned per pixel column by the plot module; a path doubles back
/// (a long run goes round the same loop thousands of times), so here a
/// point is dropped when its grid cell ([`PATH_CELLS`] across the path's
/// extent) was visited before, except the first and last of each run of
/// such points, which keep the line joined where it re-enters drawn ground;
/// a NaN breaks the line where points were dropped. A path that does not
/// double back keeps every point once its steps are a cell apart; a
/// retraced loop costs a few points per turn after the first.
fn thin_path(points: impl Iterator<Item = (f64, f64)> + Clone) -> (Vec<f64>, Vec<f64>) {
    let finite = points
        .clone()
        .filter(|(x, y)| x.is_finite() && y.is_finite());
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for (x, y) in finite {
        lo = [lo[0].min(x), lo[1].min(y)];
        hi = [hi[0].max(x), hi[1].max(y)];
    }
    let extent = (hi[0] - lo[0]).max(hi[1] - lo[1]);
    let cell = if extent > 0.0 && extent.is_finite() {
        extent / PATH_CELLS
    } else {
        1.0
    };
    let mut visited = std::collections::HashSet::new();
    let (mut xs, mut ys) = (Vec::new(), Vec::new());
    let mut push = |(x, y): (f64, f64)| {
        xs.push(x);
        ys.push(y);
    };
    // Consecutive points in visited cells so far, and the last of them.
    let mut run = 0usize;
    let mut last_visited = None;
    for (x, y) in points {
        if !(x.is_finite() && y.is_finite()) {
            push((f64::NAN, f64::NAN));
            run = 0;
            last_visited = None;
            continue;
        }
        let key = (((x - lo[0]) / cell) as i64, ((y - lo[1]) / cell) as i64);
        if visited.insert(key) {
            if let Some(p) = last_visited.take() {
                push(p);
            }
            push((x, y));
            run = 0;
        } else {
            run += 1;
            match run {
                1 => push((x, y)),
                2 => {
                    push((f64::NAN, f64::NAN));
                    last_visited = Some((x, y));
                }
                _ => last_visited = Some((x, y)),
            }
        }
    }
    if let Some(p) = last_visited {
        push(p);
    }
    (xs, ys)
}

/// Writes `path` (xy path against the reference, the paper's Figure 2),
/// `error` (tracking error over time), `torques` (torques and wheel speeds).
pub fn write_run_figures(
    dir: &Path,
    scenario: &Scenario,
    sim: &Simulation,
    png: bool,
) -> Result<()> {
    let r = &sim.records;
    let col = |f: &dyn Fn(&wmr_mpc::sim::StepRecord) -> f64| r.iter().map(f).collect::<Vec<f64>>();
    let t = col(&|s| s.t);
    let (xr, yr) = thin_path(r.iter().map(|s| (s.reference[0], s.reference[1])));
    let (xp, yp) = thin_path(r.iter().map(|s| (s.point[0], s.point[1])));
    let (xc, yc) = thin_path(r.iter().map(|s| (s.state.q[0], s.state.q[1])));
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
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn circle(turns: f64, n: usize) -> Vec<(f64, f64)> {
        (0..n)
            .map(|k| {
                let a = std::f64::consts::TAU * turns * k as f64 / n as f64;
                (2.0 * a.cos(), 2.0 * a.sin())
            })
            .collect()
    }

    #[test]
    fn a_path_that_does_not_double_back_is_kept_whole() {
        // One turn in 600 steps: 2 cm apart, cells of 4 mm.
        let p = circle(1.0, 600);
        let (x, y) = thin_path(p.iter().copied());
        let kept: Vec<(f64, f64)> = x.into_iter().zip(y).collect();
        assert_eq!(kept, p);
    }

    #[test]
    fn a_retraced_loop_costs_a_few_points_per_turn() {
        let (one, _) = thin_path(circle(1.0, 600).into_iter());
        let (many, y) = thin_path(circle(1000.0, 600_000).into_iter());
        assert_eq!(many.len(), y.len());
        assert!(many.len() < one.len() + 4 * 1000, "{} points", many.len());
        // The first turn is drawn whole, in order.
        assert!(many[..600]
            .iter()
            .zip(&one)
            .all(|(a, b)| (a - b).abs() < 1e-12));
    }

    #[test]
    fn non_finite_points_break_the_line() {
        let p = [(0.0, 0.0), (1.0, 1.0), (f64::NAN, 0.0), (2.0, 0.0)];
        let (x, _) = thin_path(p.into_iter());
        assert_eq!(x.len(), 4);
        assert!(x[2].is_nan());
        assert_eq!(x[3], 2.0);
    }
}
