//! The control step of `fl-mpc` allocates nothing: a counting global
//! allocator counts the allocations this thread makes inside
//! `Controller::compute`, after one warm-up step, along the measured states
//! of a closed-loop run of the paper circle, with default settings and with
//! soft output bounds that become active.

// The counting allocator needs `unsafe impl GlobalAlloc`; the library does not.
#![allow(unsafe_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use wmr_mpc::control::Controller;
use wmr_mpc::model::RobotModel;
use wmr_mpc::mpc::{AxisBounds, FlMpc, MpcSettings};
use wmr_mpc::scenario::Scenario;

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

/// Allocations made by `f` on this thread.
fn allocations<R>(f: impl FnOnce() -> R) -> (R, usize) {
    COUNT.with(|c| c.set(0));
    COUNTING.with(|c| c.set(true));
    let r = f();
    COUNTING.with(|c| c.set(false));
    (r, COUNT.with(Cell::get))
}

#[test]
fn the_counter_sees_allocations() {
    let (v, n) = allocations(|| vec![1.0; 10]);
    assert_eq!((v.len(), n), (10, 1));
}

/// Runs `scenario` in closed loop, then replays its measured states through
/// a fresh `FlMpc` and counts the allocations of every step after the
/// first. Returns the number of steps with an active QP row.
fn check(scenario: &Scenario) -> usize {
    let reference = scenario.build_reference().unwrap();
    let mut run = scenario.controller().unwrap();
    let sim = scenario
        .closed_loop(reference.as_ref())
        .unwrap()
        .run(&mut run);
    assert!(sim.records.len() > 100);
    let model = RobotModel::new(scenario.robot).unwrap();
    let mut mpc = FlMpc::new(
        model,
        scenario.controller.output_point,
        scenario.controller.mpc,
    )
    .unwrap();
    let first = &sim.records[0];
    mpc.compute(first.t, &first.measured, reference.as_ref());
    let mut active = 0;
    for r in &sim.records[1..] {
        let (command, count) = allocations(|| mpc.compute(r.t, &r.measured, reference.as_ref()));
        assert_eq!(count, 0, "t = {}: {count} allocations", r.t);
        let qp = command.qp.expect("fl-mpc reports its QPs");
        assert!(qp.status.is_solved(), "t = {}: {qp:?}", r.t);
        active += usize::from(qp.active_rows > 0);
    }
    active
}

#[test]
fn control_step_with_default_settings_does_not_allocate() {
    let scenario = Scenario::default();
    assert_eq!(scenario.controller.mpc, MpcSettings::default());
    check(&scenario);
}

#[test]
fn control_step_with_output_bounds_does_not_allocate() {
    let mut scenario = Scenario::default();
    let mpc = &mut scenario.controller.mpc;
    mpc.position_bounds = Some(AxisBounds {
        x: [-2.3, 2.3],
        y: [-2.3, 2.3],
    });
    mpc.velocity_bounds = Some(AxisBounds {
        x: [-1.9, 1.9],
        y: [-1.9, 1.9],
    });
    let active = check(&scenario);
    assert!(active > 100, "bounds active on {active} steps only");
}
