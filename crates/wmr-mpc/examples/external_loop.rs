//! A robot's control loop outside the simulator: a path from a planner's
//! CSV file, odometry in, wheel torques out, at a period that jitters.
//!
//! The "robot" is the library's plant ([`Plant`]), used only through what
//! a real robot offers: it is given the torques, it runs for however long
//! the period really lasted, and it reports the `base_link` pose and the
//! wheel speeds ([`Odometry`]). The controller never sees the plant's
//! state, only that odometry and the time it was measured at.
//!
//! The path is the paper's circle `(2 cos t, 2 sin t)` sampled at 10 Hz
//! (`paper-circle-10hz.csv`, a timed `t,x,y` table); the robot starts
//! 0.5 m outside it at rest. The period is `h = 0.05 s` plus or minus up to
//! 30 % (uniform, seeded), the torques held over it. The run passes if the
//! output point is within 1 cm of the path over the last 5 s.
//!
//! ```sh
//! cargo run --release -p wmr-mpc --example external_loop
//! ```

use std::sync::Arc;

use nalgebra::Vector2;
use wmr_mpc::control::{Odometry, OutputMode, Tracker};
use wmr_mpc::feedback::OutputPoint;
use wmr_mpc::model::{RobotModel, RobotParams, RobotState};
use wmr_mpc::mpc::{FlMpc, MpcSettings};
use wmr_mpc::reference::{PathTable, Reference, Start};
use wmr_mpc::sim::{DriveInput, Plant};

/// Uniform numbers in `[-1, 1)` from a seeded xorshift generator: the
/// period's jitter, the same on every run.
struct Jitter(u64);

impl Jitter {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // The planner's path.
    let file = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/paper-circle-10hz.csv"
    );
    let table = PathTable::from_csv(&std::fs::read_to_string(file)?, file)?;
    let path = table.to_path(&Default::default(), Start::default())?;
    let end = path.end_time();

    // The controller: the paper's fl-mpc on the robot's model.
    let params = RobotParams::default();
    let model = RobotModel::new(params)?;
    let settings = MpcSettings::default();
    let h = settings.dt;
    let controller = FlMpc::new(model, OutputPoint::default(), settings)?;
    let path: Arc<dyn Reference> = Arc::new(path);
    let mut tracker = Tracker::new(
        Box::new(controller),
        model,
        path.clone(),
        OutputMode::Torque,
        h,
    )?;

    // The robot: at rest, its centre of mass at (2.5, 0), heading +y.
    let robot = Plant::new(model, Some(20.0), 10);
    let mut state = robot.initial_state(RobotState::at_rest(2.5, 0.0, std::f64::consts::FRAC_PI_2));
    let read_odometry = |s: &RobotState| Odometry::of_state(s, &params);

    let law = wmr_mpc::feedback::FeedbackLinearization::new(model, OutputPoint::default())?;
    let mut jitter = Jitter(0x2545_f491_4f6c_dd1d);
    let (mut t, mut worst_late, mut steps) = (0.0, 0.0_f64, 0);
    while t < 30.0 {
        let odometry = read_odometry(&state.robot);
        let command = tracker.compute(t, &odometry)?;
        let tau: Vector2<f64> = command.values();
        let period = h * (1.0 + 0.3 * jitter.next());
        state = robot.step(
            t,
            &state,
            &DriveInput::Torque(robot.applied_torque(&tau, &state.robot.nu)),
            period,
        );
        t += period;
        steps += 1;
        // The tracking error, measured here for the report only.
        let error = (law.output(&state.robot) - path.sample(t.min(end)).position).norm();
        if t > 25.0 {
            worst_late = worst_late.max(error);
        }
    }
    println!(
        "{steps} steps of 50 ms +- 30 %, max error over the last 5 s: {:.2} mm",
        worst_late * 1e3
    );
    if worst_late < 0.01 {
        Ok(())
    } else {
        Err(format!("the error over the last 5 s is {worst_late} m, not under 1 cm").into())
    }
}
