//! Scenario parsing and validation: defaults, round trips, and a clear error
//! naming the field and value for every bad input.

use wmr_mpc::scenario::Scenario;
use wmr_mpc::Error;

fn shipped(name: &str) -> String {
    let path = format!("{}/scenarios/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

#[test]
fn shipped_paper_circle_equals_the_preset() {
    let s = Scenario::from_toml(&shipped("paper-circle")).unwrap();
    assert_eq!(s, Scenario::preset("paper-circle").unwrap());
    assert_eq!(s, Scenario::default());
}

#[test]
fn every_preset_is_valid_and_named_after_its_file() {
    for name in wmr_mpc::scenario::PRESETS {
        let s = Scenario::preset(name).unwrap();
        assert_eq!(&s.name, name);
        let file = format!("{}/scenarios/{name}.toml", env!("CARGO_MANIFEST_DIR"));
        assert_eq!(s, Scenario::load(file).unwrap());
        assert!(
            s.plant.torque_limit.is_some() || *name == "paper-circle",
            "{name} sets a torque limit"
        );
    }
    assert!(Scenario::preset("nope").is_err());
}

#[test]
fn resolved_config_round_trips() {
    let mut s = Scenario::default();
    s.plant.torque_limit = Some(12.5);
    s.controller.mpc.position_bounds = Some(wmr_mpc::mpc::AxisBounds {
        x: [f64::NEG_INFINITY, 2.2],
        y: [-2.2, 2.2],
    });
    let text = s.to_toml();
    assert_eq!(Scenario::from_toml(&text).unwrap(), s, "{text}");
}

#[test]
fn empty_file_is_the_default() {
    assert_eq!(Scenario::from_toml("").unwrap(), Scenario::default());
}

/// Each bad input, the field its message must name, and a fragment of the value.
const BAD: &[(&str, &str, &str)] = &[
    ("[robot]\nm_c = -1.0", "robot.m_c", "-1"),
    ("[robot]\nr = 0.0", "robot.r", "0"),
    ("[robot]\nb = nan", "robot.b", "NaN"),
    ("[robot]\ni_w = inf", "robot.i_w", "inf"),
    ("[controller.output_point]\nx_r = -0.3", "x_r", "-0.3"),
    (
        "[controller.mpc]\nhorizon = 0",
        "controller.mpc.horizon",
        "0",
    ),
    (
        "[controller.mpc]\nhorizon = 10000000",
        "controller.mpc.horizon",
        "10000000",
    ),
    ("[controller.mpc]\ndt = 0.0", "controller.mpc.dt", "0"),
    ("[controller.mpc]\ndt = -0.05", "controller.mpc.dt", "-0.05"),
    ("[controller.mpc]\na_max = 0.0", "controller.mpc.a_max", "0"),
    (
        "[controller.mpc]\na_max = -1.0",
        "controller.mpc.a_max",
        "-1",
    ),
    ("[controller.mpc]\nr = 0.0", "controller.mpc.r", "0"),
    (
        "[controller.mpc]\nq_pos = -0.1",
        "controller.mpc.q_pos",
        "-0.1",
    ),
    (
        "[controller.mpc]\nposition_bounds = { x = [1.0, -1.0], y = [-1.0, 1.0] }",
        "controller.mpc.position_bounds.x",
        "[1, -1]",
    ),
    ("duration = 0.0", "duration", "0"),
    ("duration = nan", "duration", "NaN"),
    ("duration = 1e9", "duration", "1000000000"),
    ("[plant]\nsubsteps = 0", "plant.substeps", "0"),
    ("[plant]\ntorque_limit = -5.0", "plant.torque_limit", "-5"),
    ("[plant.params]\nm_w = -1.0", "plant.params.m_w", "-1"),
    (
        "[reference]\nkind = \"circle\"\nradius = 0.0",
        "reference.radius",
        "0",
    ),
    (
        "[reference]\nkind = \"circle\"\nrate = 0.0",
        "reference.rate",
        "0",
    ),
    ("[initial]\nphi = nan", "initial.phi", "NaN"),
    ("name = \"\"", "name", "\"\""),
];

#[test]
fn bad_values_name_field_and_value() {
    for (text, field, value) in BAD {
        let err = Scenario::from_toml(text).expect_err(text);
        let msg = err.to_string();
        assert!(
            msg.contains(field),
            "{text:?}: message {msg:?} lacks {field:?}"
        );
        assert!(
            msg.contains(value),
            "{text:?}: message {msg:?} lacks {value:?}"
        );
    }
}

#[test]
fn unknown_keys_and_wrong_types_are_refused() {
    for (text, needle) in [
        ("[robot]\nmass = 3.0", "mass"),
        ("colour = 1", "colour"),
        ("[controller.mpc]\nhorizn = 10", "horizn"),
        ("[reference]\nkind = \"circle\"\nradios = 2.0", "radios"),
        ("[reference]\nkind = \"spiral\"", "spiral"),
        ("[robot]\nm_c = \"heavy\"", "m_c"),
        ("[controller.mpc]\nhorizon = 2.5", "horizon"),
        ("[controller.mpc]\nformulation = \"literally\"", "literally"),
        ("duration = ", "duration"),
    ] {
        let err = Scenario::from_toml(text).expect_err(text);
        assert!(matches!(err, Error::Parse(_)), "{text}: {err:?}");
        let msg = err.to_string();
        assert!(
            msg.contains(needle),
            "{text:?}: message {msg:?} lacks {needle:?}"
        );
    }
}
