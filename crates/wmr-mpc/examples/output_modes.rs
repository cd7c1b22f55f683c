//! The three output modes on the suite: `fl-mpc-tuned` sending wheel
//! torques to the torque drive, and wheel-speed or twist set-points to the
//! velocity drive (a PI loop per wheel, `[plant] drive_bandwidth`), each
//! scenario as shipped otherwise. Prints a Markdown table of the IAE
//! (integral of the tracking error, m s) and the ratio to torque mode.
//!
//! ```sh
//! cargo run --release -p wmr-mpc --example output_modes
//! ```

use wmr_mpc::control::OutputMode;
use wmr_mpc::metrics::Metrics;
use wmr_mpc::scenario::{ControllerKind, Scenario, SUITE};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    println!("| scenario | IAE torque (m s) | IAE wheel-speed (m s) | ratio | IAE twist (m s) | ratio | saturated steps torque / wheel-speed / twist |");
    println!("|---|---:|---:|---:|---:|---:|---:|");
    let mut worst: f64 = 0.0;
    for name in SUITE {
        let base = Scenario::preset(name)?;
        let mut row = Vec::new();
        for mode in [
            OutputMode::Torque,
            OutputMode::WheelSpeed,
            OutputMode::Twist,
        ] {
            let mut s = base.clone();
            s.controller.output = mode;
            let m = Metrics::of(&s.simulate_with(ControllerKind::FlMpcTuned)?);
            if !m.completed {
                return Err(format!("{name}, {}: {:?}", mode.as_str(), m.failure).into());
            }
            row.push((m.iae, m.saturated_steps));
        }
        let (t, w, v) = (row[0], row[1], row[2]);
        worst = worst.max(w.0 / t.0).max(v.0 / t.0);
        println!(
            "| {name} | {:.4} | {:.4} | {:.2}x | {:.4} | {:.2}x | {} / {} / {} |",
            t.0,
            w.0,
            w.0 / t.0,
            v.0,
            v.0 / t.0,
            t.1,
            w.1,
            v.1
        );
    }
    println!("\nlargest ratio to torque mode: {worst:.2}x");
    Ok(())
}
