//! The closed loop with every plant-side effect and the observer allocates
//! only at set-up: a counting global allocator counts this thread's
//! allocations during runs of different lengths, and they are equal.

use wmr_mpc::mpc::ObserverSettings;
use wmr_mpc::scenario::Scenario;
use wmr_mpc::sim::{ForcePulse, Frame, SensorNoise, Wheel, WheelSlip};

mod alloc_counter;
use alloc_counter::allocations;

/// Allocations on this thread during one closed-loop run of `duration` s
/// with every effect on (set-up excluded).
fn allocations_of_a_run(duration: f64) -> usize {
    let mut s = Scenario {
        duration,
        ..Scenario::default()
    };
    let p = &mut s.plant;
    p.torque_limit = Some(20.0);
    p.delay = 2;
    p.motor_lag = Some(0.02);
    p.mismatch.m_c = 1.2;
    p.noise = SensorNoise {
        x: 0.01,
        y: 0.01,
        phi: 0.01,
        omega: 0.05,
        seed: 3,
    };
    p.pulses.push(ForcePulse {
        start: 0.3,
        duration: 0.4,
        force: [10.0, 5.0],
        frame: Frame::Body,
        torque: 1.0,
    });
    p.slip.push(WheelSlip {
        wheel: Wheel::Left,
        start: 0.5,
        duration: 0.5,
        slip: 0.3,
    });
    s.controller.mpc.observer = Some(ObserverSettings {
        delay: 2,
        ..ObserverSettings::default()
    });
    let mut tracker = s.tracker().unwrap();
    let closed_loop = s.closed_loop().unwrap();
    let (sim, count) = allocations(|| closed_loop.run(&mut tracker));
    assert_eq!(sim.records.len(), closed_loop.steps);
    count
}

#[test]
fn the_closed_loop_with_every_effect_allocates_only_at_set_up() {
    let short = allocations_of_a_run(0.5);
    let long = allocations_of_a_run(2.0);
    assert_eq!(short, long, "allocations grow with the number of steps");
    assert!(short <= 4, "{short} set-up allocations");
}
