//! Closed-loop behaviour of the baseline controllers on the full dynamic
//! model, their handling of a NaN state and determinism. Their default
//! gains come from `wmr-mpc tune` (tests/tuning.rs checks them,
//! docs/tuning.md gives the commands).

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

/// Torque limit of the figure-eight case (N m).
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
/// (measured 1.5e-13 m; IAE 0.509 m s, settling time 1.95 s).
#[test]
fn fl_pd_tracks_paper_circle() {
    let m = nominal(Box::new(
        FlPd::new(model(), point(), FlPdSettings::default()).unwrap(),
    ));
    assert!(m.max_error_last_5s < 1e-6, "{}", m.max_error_last_5s);
}

/// Kanayama, paper circle: largest error over the last 5 s below 1e-6 m
/// (measured 7.4e-14 m; IAE 0.149 m s, settling time 0.70 s).
#[test]
fn kanayama_tracks_paper_circle() {
    let m = nominal(Box::new(
        Kanayama::new(model(), point(), KanayamaSettings::default()).unwrap(),
    ));
    assert!(m.max_error_last_5s < 1e-6, "{}", m.max_error_last_5s);
}

/// LTV-MPC, paper circle: largest error over the last 5 s below 1e-6 m
/// (measured 8.6e-14 m; IAE 0.348 m s, settling time 1.10 s), every QP solved.
#[test]
fn ltv_mpc_tracks_paper_circle() {
    let c = LtvMpc::new(model(), point(), LtvMpcSettings::default()).unwrap();
    let m = nominal(Box::new(c));
    assert!(m.max_error_last_5s < 1e-6, "{}", m.max_error_last_5s);
    assert_eq!(m.qp_status.get("solved"), Some(&m.steps), "every QP solved");
}

/// NMPC, paper circle: largest error over the last 5 s below 1e-4 m
/// (measured 5.4e-6 m, near the PANOC tolerance; IAE 0.246 m s, settling time
/// 1.15 s; all 600 solves converged).
#[test]
fn nmpc_tracks_paper_circle() {
    let m = nominal(Box::new(
        Nmpc::new(model(), point(), NmpcSettings::default()).unwrap(),
    ));
    assert!(m.max_error_last_5s < 1e-4, "{}", m.max_error_last_5s);
    // The iteration cap is above what the stiff terminal weights need.
    assert_eq!(
        m.qp_status.get("solved"),
        Some(&m.steps),
        "{:?}",
        m.qp_status
    );
}

/// Pure pursuit, paper circle: largest error over the last 5 s below 1e-4 m
/// (measured 2.5e-5 m; IAE 0.350 m s, settling time 1.70 s).
#[test]
fn pure_pursuit_tracks_paper_circle() {
    let m = nominal(Box::new(
        PurePursuit::new(model(), point(), PurePursuitSettings::default()).unwrap(),
    ));
    assert!(m.max_error_last_5s < 1e-4, "{}", m.max_error_last_5s);
}

/// With the reference heading along the reference velocity (not a feasible
/// unicycle reference while turning), Kanayama's law keeps an offset on the
/// circle (measured 3.9e-2 m over the last 5 s, bound: above 1e-2 m): the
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
