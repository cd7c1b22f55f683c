//! The ground of the fuzz targets (`fuzz/`, docs/fuzzing.md), briefly, in
//! the normal test suite:
//!
//! * random mutations of a scenario file (a value replaced by one of any
//!   type, a key removed, an unknown key added, a line deleted, the text
//!   cut) never panic, and an error for a changed or added key names it;
//! * random small QPs from random bytes, solved several times by the dual
//!   active-set solver, pass the KKT check and are never called infeasible
//!   when Clarabel solves them (the fuzz target's harness);
//! * the findings of the fuzz target (`fuzz/findings/`), replayed (the
//!   first of them is also written out as a test of the solver's own suite,
//!   `crates/wmr-qp/tests/dual_active_set_degenerate.rs`).

mod fuzz_harness;

use proptest::prelude::*;
use toml::Value;
use wmr_mpc::mpc::AxisBounds;
use wmr_mpc::mpc::ObserverSettings;
use wmr_mpc::scenario::Scenario;
use wmr_mpc::sim::{ForcePulse, WheelSlip};
use wmr_mpc::uncertainty::Distribution;

/// The default scenario with every optional part present (pulses, slips,
/// bounds, observer, uncertainty), so that mutations reach every table.
fn base() -> Value {
    let mut s = Scenario {
        duration: 1.0,
        ..Scenario::default()
    };
    s.plant.pulses.push(ForcePulse {
        start: 0.05,
        force: [5.0, 0.0],
        ..ForcePulse::default()
    });
    s.plant.slip.push(WheelSlip {
        slip: 0.3,
        ..WheelSlip::default()
    });
    s.plant.motor_lag = Some(0.02);
    s.plant.params = Some(s.robot);
    let mpc = &mut s.controller.mpc;
    mpc.position_bounds = Some(AxisBounds {
        x: [-3.0, 3.0],
        y: [-3.0, 3.0],
    });
    mpc.velocity_bounds = Some(AxisBounds {
        x: [-2.0, 2.0],
        y: [f64::NEG_INFINITY, 2.0],
    });
    mpc.observer = Some(ObserverSettings::default());
    s.uncertainty.m_c = Some(Distribution::Uniform([0.8, 1.2]));
    s.uncertainty.initial.phi = Some(Distribution::Normal([0.0, 0.05]));
    s.validate().expect("the base scenario is valid");
    toml::from_str(&s.to_toml()).expect("the base scenario's TOML")
}

/// One step of a path into a TOML value.
#[derive(Clone, Debug)]
enum Seg {
    Key(String),
    Index(usize),
}

/// Paths of every value that is not a table or an array of tables (arrays
/// of numbers and their elements both count).
fn leaves(v: &Value, path: &mut Vec<Seg>, out: &mut Vec<Vec<Seg>>) {
    match v {
        Value::Table(t) => {
            for (k, x) in t {
                path.push(Seg::Key(k.clone()));
                leaves(x, path, out);
                path.pop();
            }
        }
        Value::Array(a) if !a.is_empty() && a.iter().all(Value::is_table) => {
            for (i, x) in a.iter().enumerate() {
                path.push(Seg::Index(i));
                leaves(x, path, out);
                path.pop();
            }
        }
        Value::Array(a) => {
            out.push(path.clone());
            for i in 0..a.len() {
                path.push(Seg::Index(i));
                out.push(path.clone());
                path.pop();
            }
        }
        _ => out.push(path.clone()),
    }
}

/// Paths of every table (for adding a key).
fn tables(v: &Value, path: &mut Vec<Seg>, out: &mut Vec<Vec<Seg>>) {
    match v {
        Value::Table(t) => {
            out.push(path.clone());
            for (k, x) in t {
                path.push(Seg::Key(k.clone()));
                tables(x, path, out);
                path.pop();
            }
        }
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                path.push(Seg::Index(i));
                tables(x, path, out);
                path.pop();
            }
        }
        _ => {}
    }
}

fn get_mut<'a>(v: &'a mut Value, path: &[Seg]) -> &'a mut Value {
    path.iter().fold(v, |v, s| match s {
        Seg::Key(k) => &mut v.as_table_mut().expect("a table")[k.as_str()],
        Seg::Index(i) => &mut v.as_array_mut().expect("an array")[*i],
    })
}

/// The key a path ends in (for an array element, the array's key).
fn key_of(path: &[Seg]) -> &str {
    path.iter()
        .rev()
        .find_map(|s| match s {
            Seg::Key(k) => Some(k.as_str()),
            Seg::Index(_) => None,
        })
        .unwrap_or("")
}

/// Whether `msg` holds `key` as a word (not as part of a longer name).
fn names(msg: &str, key: &str) -> bool {
    let word = |c: char| c.is_ascii_alphanumeric() || c == '_';
    msg.match_indices(key).any(|(i, _)| {
        let before = msg[..i].chars().next_back();
        let after = msg[i + key.len()..].chars().next();
        !before.is_some_and(word) && !after.is_some_and(word)
    })
}

/// A new value of any TOML type.
fn new_value() -> impl Strategy<Value = Value> {
    let special = prop::sample::select(vec![
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        0.0,
        -0.0,
        -1.0,
        1e-300,
        1e300,
        0.5,
        2.0,
        1e6,
    ]);
    prop_oneof![
        3 => special.prop_map(Value::Float),
        2 => (-10.0..10.0f64).prop_map(Value::Float),
        2 => prop::sample::select(vec![0i64, 1, -1, 3, 1000, i64::MAX, i64::MIN]).prop_map(Value::Integer),
        1 => (0i64..40).prop_map(Value::Integer),
        1 => prop::sample::select(vec!["", "x", "circle", "a/b", "fl-pd", "line", "ä"])
            .prop_map(|s| Value::String(s.into())),
        1 => any::<bool>().prop_map(Value::Boolean),
        1 => prop::collection::vec(-5.0..5.0f64, 0..4)
            .prop_map(|v| Value::Array(v.into_iter().map(Value::Float).collect())),
        1 => Just(Value::Table(toml::Table::new())),
    ]
}

/// Runs `text`; an error must name `key` (if given) and be non-empty.
fn check(text: &str, key: Option<&str>) -> Result<(), TestCaseError> {
    if let Err(e) = fuzz_harness::run_scenario(text) {
        let msg = e.to_string();
        prop_assert!(!msg.trim().is_empty());
        if let Some(key) = key {
            prop_assert!(
                names(&msg, key),
                "error does not name {key:?}:\n{msg}\n{text}"
            );
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    #[test]
    fn a_replaced_value_never_panics_and_its_error_names_it(
        pick in any::<prop::sample::Index>(),
        value in new_value(),
    ) {
        let mut root = base();
        let mut all = Vec::new();
        leaves(&root, &mut Vec::new(), &mut all);
        let path = pick.get(&all).clone();
        *get_mut(&mut root, &path) = value;
        let text = toml::to_string(&root).expect("serialize");
        check(&text, Some(key_of(&path)))?;
    }

    #[test]
    fn a_removed_or_unknown_key_never_panics_and_its_error_names_it(
        pick in any::<prop::sample::Index>(),
        add in any::<bool>(),
    ) {
        let mut root = base();
        let mut paths = Vec::new();
        if add {
            tables(&root, &mut Vec::new(), &mut paths);
            let path = pick.get(&paths).clone();
            get_mut(&mut root, &path)
                .as_table_mut()
                .expect("a table")
                .insert("zz_unknown".into(), Value::Integer(1));
            let text = toml::to_string(&root).expect("serialize");
            let result = fuzz_harness::run_scenario(&text);
            prop_assert!(result.is_err(), "an unknown key was accepted:\n{text}");
            check(&text, Some("zz_unknown"))?;
        } else {
            leaves(&root, &mut Vec::new(), &mut paths);
            let path = pick.get(&paths).clone();
            let (last, parent) = path.split_last().expect("a key");
            let key = match last {
                Seg::Key(k) => k.clone(),
                // An array element: remove the element instead.
                Seg::Index(i) => {
                    get_mut(&mut root, parent).as_array_mut().expect("an array").remove(*i);
                    let text = toml::to_string(&root).expect("serialize");
                    return check(&text, Some(key_of(parent)));
                }
            };
            get_mut(&mut root, parent).as_table_mut().expect("a table").remove(&key);
            let text = toml::to_string(&root).expect("serialize");
            check(&text, Some(&key))?;
        }
    }

    #[test]
    fn a_damaged_text_never_panics(
        line in any::<prop::sample::Index>(),
        cut in any::<prop::sample::Index>(),
        duplicate in any::<bool>(),
    ) {
        let text = toml::to_string(&base()).expect("serialize");
        let lines: Vec<&str> = text.lines().collect();
        let i = line.index(lines.len());
        let mut damaged: Vec<&str> = lines.clone();
        if duplicate {
            damaged.insert(i, lines[i]);
        } else {
            damaged.remove(i);
        }
        check(&damaged.join("\n"), None)?;
        let mut at = cut.index(text.len());
        while !text.is_char_boundary(at) {
            at -= 1;
        }
        check(&text[..at], None)?;
    }

    #[test]
    fn random_small_qps_pass_the_kkt_check(bytes in prop::collection::vec(any::<u8>(), 0..400)) {
        fuzz_harness::run_qp(&bytes, true);
    }
}

#[test]
fn the_shipped_scenarios_run_in_the_harness() {
    for name in wmr_mpc::scenario::PRESETS {
        let text = Scenario::preset(name).unwrap().to_toml();
        assert_eq!(fuzz_harness::run_scenario(&text), Ok(5), "{name}");
    }
}

/// Every input the `qp` fuzz target ever crashed on (docs/fuzzing.md)
/// passes the harness now, with the Clarabel check of `Infeasible`.
#[test]
fn the_fuzz_findings_pass() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../fuzz/findings");
    let mut count = 0;
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        let bytes = std::fs::read(&path).unwrap();
        let out = fuzz_harness::run_qp(&bytes, true);
        assert!(out.statuses.iter().sum::<u32>() > 0, "{}", path.display());
        count += 1;
    }
    assert!(count >= 5, "{count} findings");
}
