//! The figures of a run folder, built from the step records.

use std::path::Path;

use anyhow::Result;
use wmr_mpc::scenario::Scenario;
use wmr_mpc::sim::Simulation;

use crate::plot::{write_figure, write_panels, Figure, LineKind, Series};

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
    Ok(())
}
