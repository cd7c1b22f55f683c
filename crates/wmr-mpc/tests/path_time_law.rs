//! The time law of untimed paths, checked on the sampled reference (what a
//! controller sees), not on the profile's internals: every limit holds
//! within 1 %, the profile is within 2 % of the analytic optimum on a
//! straight line and on a circle, time increases, the reference is C2 in
//! time, and a profile started at a speed continues from it.

use std::f64::consts::{FRAC_PI_2, TAU};

use nalgebra::Vector2;
use wmr_mpc::reference::{Path, RefSample, Reference, SpeedLimits, Start, WheelSpeedLimit};

/// Samples of `path` every `dt` from its start to its end time.
fn samples(path: &Path, dt: f64) -> Vec<(f64, RefSample)> {
    let (t0, t1) = (path.start_time(), path.end_time());
    let n = ((t1 - t0) / dt).ceil() as usize;
    (0..=n)
        .map(|k| {
            let t = t0 + k as f64 * dt;
            (t, path.sample(t))
        })
        .collect()
}

/// Tangential and lateral acceleration of a sample: the components of
/// `y''` along and across `y'`.
fn tangential_lateral(s: &RefSample) -> (f64, f64) {
    let v = s.velocity;
    let speed = v.norm();
    if speed < 1e-9 {
        return (s.acceleration.norm(), 0.0);
    }
    let a = s.acceleration;
    (v.dot(&a) / speed, (v[0] * a[1] - v[1] * a[0]) / speed)
}

/// Largest wheel speed of a robot whose output point follows `path`
/// exactly, by integrating its heading in time (RK4): the body-frame
/// velocity of the point is `(v - w y_r, w l)`, so `w = (R(-phi) y')_y / l`.
/// Independent of the time law's arc-length formula.
fn peak_wheel_speed(path: &Path, w: &WheelSpeedLimit, phi0: f64, dt: f64) -> f64 {
    let rate = |t: f64, phi: f64| {
        let v = path.sample(t).velocity;
        let (s, c) = phi.sin_cos();
        (-s * v[0] + c * v[1]) / w.forward_offset
    };
    let (mut phi, mut peak) = (phi0, 0.0f64);
    let (t0, t1) = (path.start_time(), path.end_time());
    let mut t = t0;
    while t < t1 {
        let v = path.sample(t).velocity;
        let (s, c) = phi.sin_cos();
        let (bx, by) = (c * v[0] + s * v[1], -s * v[0] + c * v[1]);
        let yaw = by / w.forward_offset;
        let fwd = bx + yaw * w.lateral_offset;
        for side in [1.0, -1.0] {
            peak = peak.max(((fwd + side * w.half_track * yaw) / w.wheel_radius).abs());
        }
        let k1 = rate(t, phi);
        let k2 = rate(t + dt / 2.0, phi + dt / 2.0 * k1);
        let k3 = rate(t + dt / 2.0, phi + dt / 2.0 * k2);
        let k4 = rate(t + dt, phi + dt * k3);
        phi += dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        t += dt;
    }
    peak
}

/// The path's duration is at most 2 % above `optimum` and not below it
/// (by more than the spline's length error on a circle, 1e-3).
fn within_two_percent(path: &Path, optimum: f64) {
    let duration = path.end_time() - path.start_time();
    eprintln!(
        "duration {duration:.4} s, optimum {optimum:.4} s, {:+.2} %",
        100.0 * (duration / optimum - 1.0)
    );
    assert!(
        duration >= optimum * (1.0 - 1e-3),
        "{duration} s vs optimum {optimum} s"
    );
    assert!(
        duration <= optimum * 1.02,
        "{duration} s vs optimum {optimum} s ({:.2} % over)",
        100.0 * (duration / optimum - 1.0)
    );
}

fn circle(radius: f64, turns: f64, n: usize) -> (Vec<f64>, Vec<f64>) {
    (0..=n)
        .map(|i| {
            let a = turns * TAU * i as f64 / n as f64;
            (radius * a.cos(), radius * a.sin())
        })
        .unzip()
}

/// The paper's robot and output point: `r = 0.15`, `b = 0.75`, `l = d + x_r = 0.5`.
fn paper_wheels(max_wheel_speed: f64) -> WheelSpeedLimit {
    WheelSpeedLimit::new(
        &wmr_mpc::model::RobotParams::default(),
        wmr_mpc::feedback::OutputPoint::default(),
        max_wheel_speed,
    )
}

/// A straight line of length `L` from rest to rest under `|u| <= v`,
/// `|u'| <= a` with `L >= v^2 / a`: accelerate at `a` to `v` (time `v/a`,
/// distance `v^2 / 2a`), cruise, brake symmetrically. The minimum time is
/// `T* = (L - v^2/a) / v + 2 v / a = L / v + v / a` (Pontryagin: bang-bang
/// with the speed constraint active in between). The smoothed profile
/// takes `T* + T` (the module docs), within 2 % for `T = 0.2 s`.
#[test]
fn straight_line_is_within_two_percent_of_the_optimum() {
    let x: Vec<f64> = (0..=20).map(f64::from).collect();
    let y = vec![0.0; x.len()];
    let limits = SpeedLimits {
        speed: 1.0,
        acceleration: 0.5,
        ..SpeedLimits::default()
    };
    let path = Path::untimed(&x, &y, None, &limits).unwrap();
    let optimum = 20.0 / 1.0 + 1.0 / 0.5;
    within_two_percent(&path, optimum);
    let duration = path.end_time() - path.start_time();
    assert!(
        duration >= optimum * (1.0 - 1e-9),
        "{duration} s beats the optimum {optimum} s"
    );
    assert!(
        duration <= optimum * 1.02,
        "{duration} s, optimum {optimum} s ({:.2} % over)",
        100.0 * (duration / optimum - 1.0)
    );
    // The smoothing costs exactly its window on a straight line.
    assert!(
        (duration - optimum - limits.smoothing).abs() < 1e-6,
        "{duration}"
    );
    let peak = samples(&path, 0.01)
        .iter()
        .map(|(_, s)| s.speed())
        .fold(0.0, f64::max);
    assert!((peak - 1.0).abs() < 1e-9, "cruise speed {peak}");
}

/// A circle of radius `R` from rest to rest: the bound `u <= sqrt(a_lat R)`
/// is constant along it, so the optimum is the straight line's with
/// `v_c = min(v, sqrt(a_lat R))`: `T* = L / v_c + v_c / a`.
#[test]
fn circle_is_within_two_percent_of_the_optimum() {
    let (radius, turns) = (2.0, 1.5);
    let (x, y) = circle(radius, turns, 120);
    let limits = SpeedLimits {
        speed: 1.5,
        acceleration: 0.5,
        lateral_acceleration: 0.5,
        ..SpeedLimits::default()
    };
    let path = Path::untimed(&x, &y, None, &limits).unwrap();
    let length = turns * TAU * radius;
    assert!(
        (path.length() - length).abs() < 1e-4,
        "length {}",
        path.length()
    );
    let v_c = (0.5f64 * radius).sqrt().min(1.5);
    let optimum = length / v_c + v_c / 0.5;
    within_two_percent(&path, optimum);
}

/// A circle where the wheels bind: with the robot at the steady heading
/// offset `sin(alpha) = l kappa` from the start, the wheel-speed bound is
/// the constant `v_c = r omega / (sqrt(1 - l^2 kappa^2) + b kappa)` (module
/// docs, `y_r = 0`), so again `T* = L / v_c + v_c / a`.
#[test]
fn circle_under_the_wheel_limit_is_within_two_percent_of_the_optimum() {
    let (radius, turns) = (2.0, 1.5);
    let (x, y) = circle(radius, turns, 120);
    let wheels = paper_wheels(6.0);
    let limits = SpeedLimits {
        speed: 2.0,
        acceleration: 0.5,
        lateral_acceleration: f64::INFINITY,
        wheel_speed: Some(wheels),
        ..SpeedLimits::default()
    };
    let kappa = 1.0 / radius;
    let alpha = (wheels.forward_offset * kappa).asin();
    // The path starts heading +y; the robot points alpha to its right.
    let start = Start {
        heading: Some(FRAC_PI_2 - alpha),
        ..Start::default()
    };
    let path = Path::untimed_from(&x, &y, None, &limits, start).unwrap();
    let v_c = wheels.wheel_radius * 6.0 / (alpha.cos() + wheels.half_track * kappa);
    let optimum = path.length() / v_c + v_c / 0.5;
    within_two_percent(&path, optimum);
    let peak = peak_wheel_speed(&path, &wheels, FRAC_PI_2 - alpha, 1e-3);
    assert!(
        (6.0 * 0.99..=6.0 * 1.01).contains(&peak),
        "peak wheel speed {peak} rad/s"
    );
}

/// Waypoints with straights, tight and wide bends: every limit holds within
/// 1 % on the reference sampled every millisecond, and each is reached
/// (within 3 %) somewhere, so the profile is as fast as the limits allow.
#[test]
fn every_limit_holds_on_the_sampled_reference() {
    let x = [0.0, 2.0, 4.0, 5.0, 5.0, 3.5, 2.0, 1.0, 0.5, 0.0];
    let y = [0.0, 0.0, 0.3, 1.5, 3.0, 4.0, 3.2, 3.5, 4.5, 6.0];
    let wheels = paper_wheels(8.5);
    let limits = SpeedLimits {
        speed: 1.2,
        acceleration: 0.6,
        lateral_acceleration: 0.4,
        wheel_speed: Some(wheels),
        smoothing: 0.2,
    };
    let path = Path::untimed(&x, &y, None, &limits).unwrap();
    let s = samples(&path, 1e-3);
    let (mut speed, mut tangential, mut lateral) = (0.0f64, 0.0f64, 0.0f64);
    for (_, r) in &s {
        let (at, an) = tangential_lateral(r);
        speed = speed.max(r.speed());
        tangential = tangential.max(at.abs());
        lateral = lateral.max(an.abs());
    }
    let wheel = peak_wheel_speed(&path, &wheels, 0.0, 1e-3);
    let measured = [
        ("speed", speed, 1.2),
        ("tangential acceleration", tangential, 0.6),
        ("lateral acceleration", lateral, 0.4),
        ("wheel speed", wheel, 8.5),
    ];
    eprintln!("measured maxima (name, value, limit): {measured:?}");
    for (name, value, limit) in measured {
        assert!(
            value <= limit * 1.01,
            "{name} {value} above its limit {limit}"
        );
        assert!(
            value >= limit * 0.97,
            "{name} {value} never near its limit {limit}"
        );
    }
}

/// Per-point speed caps bound the speed where they are set (linear between
/// points).
#[test]
fn speed_caps_hold_at_their_points() {
    let x: Vec<f64> = (0..=12).map(f64::from).collect();
    let y = vec![0.0; x.len()];
    let caps: Vec<f64> = (0..=12)
        .map(|i| if (5..=7).contains(&i) { 0.3 } else { 1.0 })
        .collect();
    let path = Path::untimed(&x, &y, Some(&caps), &SpeedLimits::default()).unwrap();
    let mut slowest_in_zone = 0.0f64;
    for (_, r) in samples(&path, 1e-3) {
        let at = r.position[0];
        if (5.0..=7.0).contains(&at) {
            slowest_in_zone = slowest_in_zone.max(r.speed());
            assert!(r.speed() <= 0.3 * 1.01, "speed {} at x = {at}", r.speed());
        }
        // Linear caps between points: at x in (4, 5) the cap is 1 - 0.7 (x - 4).
        if (4.0..5.0).contains(&at) {
            assert!(r.speed() <= (1.0 - 0.7 * (at - 4.0)) * 1.01, "x = {at}");
        }
    }
    assert!(
        slowest_in_zone > 0.29,
        "the cap is reached: {slowest_in_zone}"
    );
}

/// Time is strictly increasing in the fast profile, the arc length never
/// decreases along the smoothed one, and the accessors for a figure agree.
#[test]
fn time_increases_and_the_profile_is_exposed() {
    let (x, y) = circle(1.0, 0.75, 40);
    let path = Path::untimed(&x, &y, None, &SpeedLimits::default()).unwrap();
    let p = path.profile().expect("an untimed path has a profile");
    let t = p.fast_time();
    assert!(
        t.windows(2).all(|w| w[1] > w[0]),
        "fast profile times strictly increase"
    );
    assert_eq!(t.len(), p.fast_arc_length().len());
    assert_eq!(t.len(), p.fast_speed().len());
    assert_eq!(p.limit_arc_length().len(), p.speed_limit().len());
    let pts = p.samples(0.01);
    assert!(pts.windows(2).all(|w| w[1].time > w[0].time));
    assert!(pts.windows(2).all(|w| w[1].arc_length >= w[0].arc_length));
    let last = pts[pts.len() - 1];
    assert_eq!(
        (last.time, last.arc_length, last.speed),
        (p.end_time(), p.length(), 0.0)
    );
    // The fast profile stays under the limit curve (the eroded one is lower).
    for (&s, &u) in p.fast_arc_length().iter().zip(p.fast_speed()) {
        let j = p
            .limit_arc_length()
            .partition_point(|&g| g < s)
            .min(p.speed_limit().len() - 1);
        assert!(u <= p.speed_limit()[j] * (1.0 + 1e-9), "u {u} at s {s}");
    }
}

/// Velocity and acceleration are the derivatives of the position (central
/// differences), and the acceleration has no jumps (its change over 0.1 ms
/// stays at the jerk bound's size), including where the path leaves and
/// reaches rest.
#[test]
fn reference_is_twice_continuously_differentiable_in_time() {
    let x = [0.0, 1.0, 2.0, 2.5, 2.0, 1.0];
    let y = [0.0, 0.0, 0.5, 1.5, 2.5, 3.0];
    let limits = SpeedLimits::default();
    let path = Path::untimed(&x, &y, None, &limits).unwrap();
    let h = 1e-5;
    let (t0, t1) = (path.start_time() - 0.5, path.end_time() + 0.5);
    let mut worst_jump = 0.0f64;
    let step = 1e-4;
    let mut prev = path.sample(t0).acceleration;
    let n = ((t1 - t0) / step) as usize;
    for k in 1..n {
        let t = t0 + k as f64 * step;
        let (a, b, m) = (path.sample(t - h), path.sample(t + h), path.sample(t));
        assert!(
            ((b.position - a.position) / (2.0 * h) - m.velocity).amax() < 1e-6,
            "t = {t}"
        );
        assert!(
            ((b.velocity - a.velocity) / (2.0 * h) - m.acceleration).amax() < 1e-4,
            "t = {t}"
        );
        worst_jump = worst_jump.max((m.acceleration - prev).norm());
        prev = m.acceleration;
    }
    // Jerk: tangential at most 2 a / T = 5 m/s^3, plus the lateral part's
    // change; a jump of the bang-bang profile would be 0.5 m/s^2 in one step.
    assert!(
        worst_jump < 20.0 * step,
        "largest change of y'' over {step} s: {worst_jump}"
    );
}

/// A new plan given mid-run at the robot's speed starts at that speed with
/// zero acceleration, at the first point, at the given time.
#[test]
fn started_at_a_speed_it_continues_from_it() {
    let x: Vec<f64> = (0..=10).map(|i| 1.0 + 0.5 * i as f64).collect();
    let y: Vec<f64> = x.iter().map(|&x| 2.0 + 0.1 * x).collect();
    let start = Start {
        time: 7.5,
        speed: 0.8,
        heading: None,
    };
    let path = Path::untimed_from(&x, &y, None, &SpeedLimits::default(), start).unwrap();
    let s = path.sample(7.5);
    assert!((s.position - Vector2::new(1.0, 2.1)).norm() < 1e-12);
    assert!((s.speed() - 0.8).abs() < 1e-12, "speed {}", s.speed());
    assert!(
        s.acceleration.norm() < 1e-9,
        "acceleration {}",
        s.acceleration
    );
    let later = path.sample(7.6);
    assert!((later.speed() - 0.8).abs() < 0.05);
    assert_eq!(
        path.sample(7.4).velocity,
        Vector2::zeros(),
        "rest before the start"
    );
    let end = path.sample(path.end_time());
    assert!((end.position - Vector2::new(6.0, 2.6)).norm() < 1e-9);
    assert_eq!(end.velocity, Vector2::zeros());
}

/// A start speed the path cannot take is an error, not a violated limit.
#[test]
fn impossible_starts_are_errors() {
    let (x, y) = ([0.0, 0.1, 0.2], [0.0, 0.0, 0.0]);
    let fast = |speed| Start {
        speed,
        ..Start::default()
    };
    let l = SpeedLimits::default();
    let e = Path::untimed_from(&x, &y, None, &l, fast(0.8))
        .unwrap_err()
        .to_string();
    assert!(e.contains("acceleration limit 0.5"), "{e}");
    let long: Vec<f64> = (0..=10).map(f64::from).collect();
    let e = Path::untimed_from(&long, &[0.0; 11], None, &l, fast(1.5))
        .unwrap_err()
        .to_string();
    assert!(e.contains("exceeds the path's speed limit 1"), "{e}");
    let e = Path::untimed_from(&long, &[0.0; 11], None, &l, fast(-1.0))
        .unwrap_err()
        .to_string();
    assert!(e.contains("start.speed = -1"), "{e}");
    let bad = SpeedLimits {
        smoothing: 0.0,
        ..l
    };
    let e = Path::untimed(&long, &[0.0; 11], None, &bad)
        .unwrap_err()
        .to_string();
    assert!(e.contains("limits.smoothing = 0"), "{e}");
    let err = |limits: SpeedLimits| {
        Path::untimed(&long, &[0.0; 11], None, &limits)
            .unwrap_err()
            .to_string()
    };
    let e = err(SpeedLimits {
        smoothing: 1e300,
        ..l
    });
    assert!(e.contains("cannot be told apart"), "{e}");
    let e = err(SpeedLimits { speed: 1e-300, ..l });
    assert!(e.contains("not finite"), "{e}");
}

/// The heading offset's equation is stiff (rate `1/l`): with the output
/// point 1 cm ahead of the axle and a long path (grid cells of 4 cm), the
/// wheel-speed bound on a circle still settles at its steady value
/// `r omega / (sqrt(1 - l^2 kappa^2) + b kappa)`.
#[test]
fn wheel_bound_with_a_point_near_the_axle_on_a_long_path() {
    let (x, y): (Vec<f64>, Vec<f64>) = (0..=200)
        .map(|i| {
            let a = 0.25 * TAU * i as f64 / 200.0;
            (100.0 * a.cos(), 100.0 * a.sin())
        })
        .unzip();
    let robot = wmr_mpc::model::RobotParams::default();
    let point = wmr_mpc::feedback::OutputPoint {
        x_r: -0.29,
        y_r: 0.0,
    };
    let wheels = WheelSpeedLimit::new(&robot, point, 6.0);
    assert!((wheels.forward_offset - 0.01).abs() < 1e-12);
    let limits = SpeedLimits {
        speed: 5.0,
        lateral_acceleration: f64::INFINITY,
        wheel_speed: Some(wheels),
        ..SpeedLimits::default()
    };
    let path = Path::untimed(&x, &y, None, &limits).unwrap();
    let kappa: f64 = 0.01;
    let v_c = 0.15 * 6.0 / ((1.0 - (0.01 * kappa).powi(2)).sqrt() + 0.75 * kappa);
    let p = path.profile().unwrap();
    let mid = p.sample(0.5 * (p.start_time() + p.end_time()));
    assert!(
        (mid.speed - v_c).abs() < 0.01 * v_c,
        "speed {} vs {v_c}",
        mid.speed
    );
}

/// The same with cells 5000 times the offset (a 20 km arc, the point 1 mm
/// ahead of the axle): the heading offset's stiff equation stays stable.
#[test]
fn wheel_bound_with_cells_far_longer_than_the_offset() {
    let radius = 50_000.0;
    let (x, y): (Vec<f64>, Vec<f64>) = (0..=400)
        .map(|i| {
            let a = 0.4 * i as f64 / 400.0;
            (radius * a.cos(), radius * a.sin())
        })
        .unzip();
    let robot = wmr_mpc::model::RobotParams::default();
    let point = wmr_mpc::feedback::OutputPoint {
        x_r: -0.299,
        y_r: 0.0,
    };
    let wheels = WheelSpeedLimit::new(&robot, point, 6.0);
    let limits = SpeedLimits {
        speed: 5.0,
        wheel_speed: Some(wheels),
        ..SpeedLimits::default()
    };
    let path = Path::untimed(&x, &y, None, &limits).unwrap();
    assert!(path.length() / 4000.0 >= 4999.0 * wheels.forward_offset);
    let kappa = 1.0 / radius;
    let v_c = 0.15 * 6.0 / (1.0 + 0.75 * kappa);
    let p = path.profile().unwrap();
    let mid = p.sample(0.5 * (p.start_time() + p.end_time()));
    assert!(
        (mid.speed - v_c).abs() < 0.01 * v_c,
        "speed {} vs {v_c}",
        mid.speed
    );
}
