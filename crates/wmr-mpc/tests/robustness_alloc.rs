//! The closed loop with every plant-side effect and the observer allocates
//! only at set-up: a counting global allocator counts this thread's
//! allocations during runs of different lengths, and they are equal.

// The counting allocator needs `unsafe impl GlobalAlloc`; the library does not.
#![allow(unsafe_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use wmr_mpc::mpc::ObserverSettings;
use wmr_mpc::scenario::Scenario;
use wmr_mpc::sim::{ForcePulse, Frame, SensorNoise, Wheel, WheelSlip};

struct Counting;

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<usize> = const { Cell::new(0) };
}

fn note() {
    if COUNTING.with(Cell::get) {
        COUNT.with(|c| c.set(c.get() + 1));
    }
}

// SAFETY: forwards every call to `System` unchanged; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note();
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note();
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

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
    let reference = s.build_reference().unwrap();
    let mut controller = s.controller().unwrap();
    let closed_loop = s.closed_loop(reference.as_ref()).unwrap();
    COUNT.with(|c| c.set(0));
    COUNTING.with(|c| c.set(true));
    let sim = closed_loop.run(&mut controller);
    COUNTING.with(|c| c.set(false));
    assert_eq!(sim.records.len(), closed_loop.steps);
    COUNT.with(Cell::get)
}

#[test]
fn the_closed_loop_with_every_effect_allocates_only_at_set_up() {
    let short = allocations_of_a_run(0.5);
    let long = allocations_of_a_run(2.0);
    assert_eq!(short, long, "allocations grow with the number of steps");
    assert!(short <= 4, "{short} set-up allocations");
}
