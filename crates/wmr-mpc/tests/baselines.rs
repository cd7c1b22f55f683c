//! Closed-loop behaviour of the baseline controllers on the full dynamic
//! model, their handling of a NaN state, determinism, and (ignored, rerun
//! with `cargo test -p wmr-mpc --release --test baselines -- --ignored --nocapture`)
//! the grid searches that chose their default gains.
//!
//! Tuning criterion, the same for every controller: the summed IAE
//! (`int |y - y*| dt` of the output point, 30 s each) of two cases with the
//! plant's torque limited to 20 N m: paper-circle (the default scenario) and
//! figure-eight (the default figure-eight reference, robot at rest 0.5 m to
//! the right of its start, heading along it). A run that does not complete
//! scores infinity.

use std::sync::Arc;

use wmr_mpc::control::{
    Controller, FlPd, FlPdSettings, Kanayama, KanayamaSettings, LtvMpc, LtvMpcSettings, Nmpc,
    NmpcSettings, OutputMode, PurePursuit, PurePursuitSettings, ReferencePose, Tracker,
};
use wmr_mpc::feedback::OutputPoint;
use wmr_mpc::metrics::Metrics;
use wmr_mpc::model::{RobotModel, RobotState};
use wmr_mpc::reference::{Reference, ReferenceSpec};
use wmr_mpc::scenario::{InitialState, Scenario};
use wmr_mpc::sim::{ClosedLoop, Outcome, Simulation};

/// Torque limit of the tuning cases (N m).
const TUNING_TORQUE_LIMIT: f64 = 20.0;

fn model() -> RobotModel {
    RobotModel::new(Scenario::default().robot).unwrap()
}

fn point() -> OutputPoint {
    Scenario::default().controller.output_point
}

/// A test case: a scenario (paper-circle unless changed) and its reference.
/// The closed loop is the scenario's (plant, measurement, timing), so the
/// plant-side settings stay those of `Scenario::default()` except the ones
/// set here.
struct Case {
    scenario: Scenario,
    reference: Box<dyn Reference>,
}

impl Case {
    fn paper_circle(torque_limit: Option<f64>) -> Case {
        let mut scenario = Scenario::default();
        scenario.plant.torque_limit = torque_limit;
        Case {
            reference: scenario.build_reference().unwrap(),
            scenario,
        }
    }

    fn figure_eight(torque_limit: Option<f64>) -> Case {
        let mut scenario = Scenario {
            name: "figure-eight".into(),
            reference: ReferenceSpec::FigureEight {
                center: [0.0, 0.0],
                amplitude_x: 2.0,
                amplitude_y: 2.0,
                rate: 0.5,
            }
            .into(),
            ..Scenario::default()
        };
        scenario.plant.torque_limit = torque_limit;
        let reference = scenario.build_reference().unwrap();
        let heading = reference.sample(0.0).heading();
        scenario.initial = InitialState {
            x_c: 0.5 * heading.sin(),
            y_c: -0.5 * heading.cos(),
            phi: heading,
            ..InitialState::default()
        };
        Case {
            reference,
            scenario,
        }
    }

    fn initial(&self) -> RobotState {
        self.scenario.initial.state()
    }

    fn closed_loop(&self) -> ClosedLoop {
        self.scenario.closed_loop().unwrap()
    }

    /// A torque-mode tracker of `controller` on the case's reference.
    fn tracker(&self, controller: Box<dyn Controller>) -> Tracker {
        let reference: Arc<dyn Reference> = Arc::from(self.scenario.build_reference().unwrap());
        Tracker::new(
            controller,
            model(),
            reference,
            OutputMode::Torque,
            self.scenario.controller.mpc.dt,
        )
        .unwrap()
    }

    /// Runs `controller` from a reset in the case's closed loop; gives it back.
    fn run(&self, controller: Box<dyn Controller>) -> (Simulation, Box<dyn Controller>) {
        let mut tracker = self.tracker(controller);
        tracker.reset();
        let sim = self.closed_loop().run(&mut tracker);
        (sim, tracker.into_controller())
    }
}

/// Mean compute time of the controller per step (microseconds).
fn compute_us(sim: &Simulation) -> f64 {
    let total: f64 = sim.records.iter().map(|r| r.compute_us).sum();
    total / sim.records.len().max(1) as f64
}

/// Runs `controller` on the nominal paper circle (no torque limit), prints
/// the metrics and the mean compute time, and returns the metrics.
fn nominal(controller: Box<dyn Controller>) -> Metrics {
    let (sim, controller) = Case::paper_circle(None).run(controller);
    let m = Metrics::of(&sim);
    println!(
        "{}: rmse {:.4} m, iae {:.4} m s, settling {:?} s, last-5-s max {:.3e} m, \
         peak torque {:.2} N m, compute {:.1} us/step, solver p50 {:.1} us",
        controller.name(),
        m.rmse,
        m.iae,
        m.settling_time,
        m.max_error_last_5s,
        m.peak_torque,
        compute_us(&sim),
        m.solve_us_p50.unwrap_or(f64::NAN)
    );
    assert!(m.completed, "{:?}", m.failure);
    m
}

/// Summed IAE of the two tuning cases (infinite if a run fails).
fn tuning_score(mut controller: Box<dyn Controller>) -> f64 {
    let mut score = 0.0;
    for case in [
        Case::paper_circle(Some(TUNING_TORQUE_LIMIT)),
        Case::figure_eight(Some(TUNING_TORQUE_LIMIT)),
    ] {
        let (sim, back) = case.run(controller);
        controller = back;
        let m = Metrics::of(&sim);
        score += if m.completed && m.iae.is_finite() {
            m.iae
        } else {
            f64::INFINITY
        };
    }
    score
}

fn all_controllers() -> Vec<Box<dyn Controller>> {
    let (m, p) = (model(), point());
    vec![
        Box::new(FlPd::new(m, p, FlPdSettings::default()).unwrap()),
        Box::new(Kanayama::new(m, p, KanayamaSettings::default()).unwrap()),
        Box::new(LtvMpc::new(m, p, LtvMpcSettings::default()).unwrap()),
        Box::new(Nmpc::new(m, p, NmpcSettings::default()).unwrap()),
        Box::new(PurePursuit::new(m, p, PurePursuitSettings::default()).unwrap()),
    ]
}

/// FL-PD, paper circle: largest error over the last 5 s below 1e-6 m
/// (measured 1.6e-13 m; IAE 0.494 m s, settling time 1.40 s).
#[test]
fn fl_pd_tracks_paper_circle() {
    let m = nominal(Box::new(
        FlPd::new(model(), point(), FlPdSettings::default()).unwrap(),
    ));
    assert!(m.max_error_last_5s < 1e-6, "{}", m.max_error_last_5s);
}

/// Kanayama, paper circle: largest error over the last 5 s below 1e-6 m
/// (measured 5.5e-14 m; IAE 0.116 m s, settling time 0.50 s).
#[test]
fn kanayama_tracks_paper_circle() {
    let m = nominal(Box::new(
        Kanayama::new(model(), point(), KanayamaSettings::default()).unwrap(),
    ));
    assert!(m.max_error_last_5s < 1e-6, "{}", m.max_error_last_5s);
}

/// LTV-MPC, paper circle: largest error over the last 5 s below 1e-6 m
/// (measured 1.1e-12 m; IAE 0.419 m s, settling time 1.60 s), every QP solved.
#[test]
fn ltv_mpc_tracks_paper_circle() {
    let c = LtvMpc::new(model(), point(), LtvMpcSettings::default()).unwrap();
    let m = nominal(Box::new(c));
    assert!(m.max_error_last_5s < 1e-6, "{}", m.max_error_last_5s);
    assert_eq!(m.qp_status.get("solved"), Some(&m.steps), "every QP solved");
}

/// NMPC, paper circle: largest error over the last 5 s below 1e-4 m
/// (measured 3.3e-6 m, the PANOC tolerance; IAE 0.186 m s, settling time 1.10 s).
#[test]
fn nmpc_tracks_paper_circle() {
    let m = nominal(Box::new(
        Nmpc::new(model(), point(), NmpcSettings::default()).unwrap(),
    ));
    assert!(m.max_error_last_5s < 1e-4, "{}", m.max_error_last_5s);
    assert_eq!(
        m.qp_status.get("solved"),
        Some(&m.steps),
        "every solve converged"
    );
}

/// Pure pursuit, paper circle: largest error over the last 5 s below 1e-4 m
/// (measured 8.6e-6 m; IAE 0.245 m s, settling time 1.20 s).
#[test]
fn pure_pursuit_tracks_paper_circle() {
    let m = nominal(Box::new(
        PurePursuit::new(model(), point(), PurePursuitSettings::default()).unwrap(),
    ));
    assert!(m.max_error_last_5s < 1e-4, "{}", m.max_error_last_5s);
}

/// With the reference heading along the reference velocity (not a feasible
/// unicycle reference while turning), Kanayama's law keeps an offset on the
/// circle (measured 7.5e-2 m over the last 5 s, bound: above 1e-2 m): the
/// reason `feasible` is the default.
#[test]
fn tangent_reference_pose_leaves_an_offset() {
    let settings = KanayamaSettings {
        reference_pose: ReferencePose::Tangent,
        ..KanayamaSettings::default()
    };
    let m = nominal(Box::new(Kanayama::new(model(), point(), settings).unwrap()));
    assert!(m.max_error_last_5s > 1e-2, "{}", m.max_error_last_5s);
}

/// A NaN state gives a command (NaN allowed) without a panic, the closed
/// loop reports it, and the controller recovers on the next finite state.
#[test]
fn nan_state_is_reported_not_a_panic() {
    let case = Case::paper_circle(None);
    for mut c in all_controllers() {
        let mut bad = case.initial();
        bad.q[0] = f64::NAN;
        bad.nu[1] = f64::NAN;
        let reference = case.reference.as_ref();
        c.compute(0.0, &case.initial(), reference);
        let cmd = c.compute(0.05, &bad, reference);
        assert!(
            cmd.tau.iter().any(|x| x.is_nan()),
            "{}: {}",
            c.name(),
            cmd.tau
        );
        let cmd = c.compute(0.1, &case.initial(), reference);
        assert!(
            cmd.tau.iter().all(|x| x.is_finite()),
            "{}: {}",
            c.name(),
            cmd.tau
        );

        // Odometry with a NaN never reaches the controller: the tracker
        // refuses it and the run stops at once.
        let mut cl = case.closed_loop();
        cl.initial = bad;
        let name = c.name();
        let mut tracker = case.tracker(c);
        let sim = cl.run(&mut tracker);
        assert!(
            matches!(sim.outcome, Outcome::NonFinite { step: 0, .. }),
            "{name}: {:?}",
            sim.outcome
        );
    }
}

/// The same run twice gives the same numbers (solver times aside).
#[test]
fn runs_are_deterministic() {
    let case = Case::figure_eight(Some(TUNING_TORQUE_LIMIT));
    for c in all_controllers() {
        let (a, c) = case.run(c);
        let (b, c) = case.run(c);
        assert_eq!(a.outcome, b.outcome);
        assert_eq!(a.records.len(), b.records.len());
        for (x, y) in a.records.iter().zip(&b.records) {
            assert_eq!(x.state, y.state, "{} at t = {}", c.name(), x.t);
            assert_eq!(x.tau_cmd, y.tau_cmd, "{} at t = {}", c.name(), x.t);
        }
    }
}

#[test]
fn names_and_settings_errors() {
    let names: Vec<_> = all_controllers().iter().map(|c| c.name()).collect();
    assert_eq!(
        names,
        ["fl-pd", "kanayama", "ltv-mpc", "nmpc", "pure-pursuit"]
    );
    let (m, p) = (model(), point());
    let err = |e: wmr_mpc::Error| e.to_string();
    let bad = FlPdSettings {
        kd: -1.0,
        ..Default::default()
    };
    assert!(err(FlPd::new(m, p, bad).unwrap_err()).contains("controller.fl_pd.kd = -1"));
    let bad = KanayamaSettings {
        k_y: f64::NAN,
        ..Default::default()
    };
    assert!(err(Kanayama::new(m, p, bad).unwrap_err()).contains("controller.kanayama.k_y = NaN"));
    let bad = LtvMpcSettings {
        horizon: 0,
        ..Default::default()
    };
    assert!(err(LtvMpc::new(m, p, bad).unwrap_err()).contains("controller.ltv_mpc.horizon = 0"));
    let bad = NmpcSettings {
        tolerance: 0.0,
        ..Default::default()
    };
    assert!(err(Nmpc::new(m, p, bad).unwrap_err()).contains("controller.nmpc.tolerance = 0"));
    let bad = PurePursuitSettings {
        lookahead: 0.0,
        ..Default::default()
    };
    assert!(err(PurePursuit::new(m, p, bad).unwrap_err())
        .contains("controller.pure_pursuit.lookahead = 0"));
    // A point on the axle is refused by every controller.
    let axle = OutputPoint {
        x_r: -0.3,
        y_r: 0.0,
    };
    assert!(Kanayama::new(m, axle, KanayamaSettings::default()).is_err());
}

#[test]
fn settings_tables_parse_and_refuse_unknown_keys() {
    let s: KanayamaSettings = toml::from_str("k_x = 2.0\nreference_pose = \"tangent\"").unwrap();
    assert_eq!(s.k_x, 2.0);
    assert_eq!(s.reference_pose, ReferencePose::Tangent);
    assert_eq!(s.k_y, KanayamaSettings::default().k_y);
    assert!(toml::from_str::<NmpcSettings>("horizon = 5\nhorizn = 3").is_err());
    let full = toml::to_string(&LtvMpcSettings::default()).unwrap();
    assert_eq!(
        toml::from_str::<LtvMpcSettings>(&full).unwrap(),
        LtvMpcSettings::default()
    );
    let full = toml::to_string(&PurePursuitSettings::default()).unwrap();
    assert_eq!(
        toml::from_str::<PurePursuitSettings>(&full).unwrap(),
        PurePursuitSettings::default()
    );
    let full = toml::to_string(&FlPdSettings::default()).unwrap();
    assert_eq!(
        toml::from_str::<FlPdSettings>(&full).unwrap(),
        FlPdSettings::default()
    );
}

/// Evaluates `make(point)` for every grid point, prints the table sorted by
/// score and returns the chosen point: among the points within 2 % of the
/// best score, the one of least `cost` (the horizon for the MPCs, so a
/// longer horizon must earn its computation; 0 elsewhere, i.e. the best).
fn grid<P: Copy + std::fmt::Debug>(
    name: &str,
    points: Vec<P>,
    mut make: impl FnMut(P) -> Box<dyn Controller>,
    cost: impl Fn(&P) -> f64,
) -> P {
    let mut scored: Vec<(f64, P)> = points
        .into_iter()
        .map(|p| (tuning_score(make(p)), p))
        .collect();
    scored.sort_by(|a, b| a.0.total_cmp(&b.0));
    println!("{name}: {} points, best first", scored.len());
    for (score, p) in scored.iter().take(10) {
        println!("  IAE {score:8.4}  {p:?}");
    }
    let limit = 1.02 * scored[0].0;
    let chosen = scored
        .iter()
        .filter(|(score, _)| *score <= limit)
        .min_by(|a, b| cost(&a.1).total_cmp(&cost(&b.1)))
        .unwrap();
    println!("chosen: IAE {:.4} {:?}", chosen.0, chosen.1);
    chosen.1
}

/// The Cartesian product of the grid axes.
fn product<const K: usize>(axes: [&[f64]; K]) -> Vec<[f64; K]> {
    let mut points = vec![[0.0; K]];
    for (i, axis) in axes.iter().enumerate() {
        points = points
            .iter()
            .flat_map(|p| {
                axis.iter().map(move |&x| {
                    let mut q = *p;
                    q[i] = x;
                    q
                })
            })
            .collect();
    }
    points
}

/// Wheel-speed gains tried for the kinematic controllers (1/s).
const WHEEL_GAINS: [f64; 4] = [5.0, 10.0, 15.0, 20.0];

#[test]
#[ignore = "grid search, slow"]
fn tune_fl_pd() {
    let kp = [1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0];
    let kd = [1.0, 2.0, 4.0, 6.0, 8.0, 12.0, 16.0];
    let best = grid(
        "fl-pd [kp, kd]",
        product([&kp, &kd]),
        |[kp, kd]| {
            let s = FlPdSettings {
                kp,
                kd,
                ..Default::default()
            };
            Box::new(FlPd::new(model(), point(), s).unwrap())
        },
        |_| 0.0,
    );
    println!("best {best:?}; default {:?}", FlPdSettings::default());
}

#[test]
#[ignore = "grid search, slow"]
fn tune_kanayama() {
    let best = grid(
        "kanayama [k_x, k_y, k_theta, wheel_gain]",
        product([
            &[2.0, 4.0, 8.0, 16.0, 32.0, 64.0],
            &[2.0, 5.0, 10.0, 20.0, 50.0],
            &[2.0, 4.0, 8.0, 16.0],
            &WHEEL_GAINS,
        ]),
        |[k_x, k_y, k_theta, wheel_gain]| {
            let s = KanayamaSettings {
                k_x,
                k_y,
                k_theta,
                wheel_gain,
                ..Default::default()
            };
            Box::new(Kanayama::new(model(), point(), s).unwrap())
        },
        |_| 0.0,
    );
    println!("best {best:?}; default {:?}", KanayamaSettings::default());
}

#[test]
#[ignore = "grid search, slow"]
fn tune_pure_pursuit() {
    let best = grid(
        "pure-pursuit [lookahead, lookahead_time, k_s, wheel_gain]",
        product([
            &[0.02, 0.05, 0.1, 0.2, 0.3],
            &[0.2, 0.3, 0.4, 0.5, 0.6, 0.8],
            &[1.0, 2.0, 4.0, 8.0],
            &[3.0, 5.0, 10.0, 15.0],
        ]),
        |[lookahead, lookahead_time, k_s, wheel_gain]| {
            let s = PurePursuitSettings {
                lookahead,
                lookahead_time,
                k_s,
                wheel_gain,
                ..Default::default()
            };
            Box::new(PurePursuit::new(model(), point(), s).unwrap())
        },
        |_| 0.0,
    );
    println!(
        "best {best:?}; default {:?}",
        PurePursuitSettings::default()
    );
}

#[test]
#[ignore = "grid search, slow"]
fn tune_ltv_mpc() {
    let best = grid(
        "ltv-mpc [horizon, dt, wheel_gain]",
        product([
            &[10.0, 20.0, 30.0, 40.0],
            &[0.05, 0.1],
            &[10.0, 15.0, 20.0, 30.0],
        ]),
        |[n, dt, wheel_gain]| {
            let s = LtvMpcSettings {
                horizon: n as usize,
                dt,
                wheel_gain,
                ..Default::default()
            };
            Box::new(LtvMpc::new(model(), point(), s).unwrap())
        },
        |p| p[0],
    );
    println!("best {best:?}; default {:?}", LtvMpcSettings::default());
}

#[test]
#[ignore = "grid search, slow"]
fn tune_nmpc() {
    let best = grid(
        "nmpc [horizon, dt, terminal factor, wheel_gain]",
        product([
            &[5.0, 10.0, 20.0, 40.0],
            &[0.05, 0.1],
            &[10.0, 100.0, 1000.0],
            &[10.0, 15.0, 20.0, 30.0],
        ]),
        |[n, dt, p, wheel_gain]| {
            let s = NmpcSettings {
                horizon: n as usize,
                dt,
                terminal_position: p,
                terminal_heading: 0.5 * p,
                wheel_gain,
                ..Default::default()
            };
            Box::new(Nmpc::new(model(), point(), s).unwrap())
        },
        |p| p[0],
    );
    println!("best {best:?}; default {:?}", NmpcSettings::default());
}

/// The paper's controller (`fl-mpc`, scenario defaults) on the tuning
/// criterion, for comparison.
#[test]
#[ignore = "slow"]
fn score_fl_mpc() {
    let c = Scenario::default().controller().unwrap();
    println!("fl-mpc: summed IAE {:.4}", tuning_score(c));
}

/// Every controller at its defaults on the three cases: the nominal paper
/// circle and the two tuning cases.
#[test]
#[ignore = "slow"]
fn summary_table() {
    let cases = [
        ("paper-circle", Case::paper_circle(None)),
        (
            "paper-circle 20 N m",
            Case::paper_circle(Some(TUNING_TORQUE_LIMIT)),
        ),
        (
            "figure-eight 20 N m",
            Case::figure_eight(Some(TUNING_TORQUE_LIMIT)),
        ),
    ];
    let mut controllers = all_controllers();
    controllers.push(Box::new(Scenario::default().controller().unwrap()));
    for mut c in controllers {
        for (name, case) in &cases {
            let (sim, back) = case.run(c);
            c = back;
            let m = Metrics::of(&sim);
            println!(
                "{:13} {:20} iae {:7.4} rmse {:.4} settle {:>6} last5 {:.1e} peak {:6.1} \
                 sat {:4} us/step {:7.1} solver p50 {:7.1} {:?}",
                c.name(),
                name,
                m.iae,
                m.rmse,
                m.settling_time.map_or("-".into(), |t| format!("{t:.2}")),
                m.max_error_last_5s,
                m.peak_torque,
                m.saturated_steps,
                compute_us(&sim),
                m.solve_us_p50.unwrap_or(f64::NAN),
                m.qp_status
            );
        }
    }
}

/// The paper's controller tuned on the same criterion as the baselines: the
/// position and velocity weights (with `r = 1`, the horizon, period and bound
/// `a_max` of the paper-circle scenario). The result is the default of
/// `[controller.mpc_tuned]` (`fl-mpc-tuned` on the bench).
#[test]
#[ignore = "grid search, slow"]
fn tune_fl_mpc() {
    use wmr_mpc::mpc::{FlMpc, MpcSettings};
    let q_pos = [1.0, 10.0, 100.0, 1e3, 3e3, 1e4, 3e4, 1e5, 1e6];
    let q_vel = [0.0, 1.0, 3.0, 10.0, 30.0, 100.0, 300.0];
    let best = grid(
        "fl-mpc [q_pos, q_vel]",
        product([&q_pos, &q_vel]),
        |[q_pos, q_vel]| {
            let s = MpcSettings {
                q_pos,
                q_vel,
                ..MpcSettings::default()
            };
            Box::new(FlMpc::new(model(), point(), s).unwrap())
        },
        // Within 2 % of the best, the softest position weight.
        |[q_pos, _]| *q_pos,
    );
    println!("best {best:?}; tuned default {:?}", MpcSettings::tuned());
}
