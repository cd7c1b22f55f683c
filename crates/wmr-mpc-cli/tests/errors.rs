//! Bad input of every kind, end to end through the command line: one test
//! per case, each checking exit code 2, a message that names the field (or
//! option, or path) and the value, no panic, and no output or staging
//! folder left behind.
//!
//! The case list is also the table of `docs/errors.md`:
//! `errors_doc_lists_every_case` fails when the document and the messages
//! the binary prints differ; regenerate it with
//!
//! ```sh
//! cargo test -p wmr-mpc-cli --test errors -- --ignored write_errors_doc
//! ```

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// How a case calls the binary. Every call runs in a fresh folder holding
/// the fixtures of [`make_fixtures`], so that paths are relative and the
/// messages do not depend on where the test runs.
enum Input {
    /// `wmr-mpc run bad.toml --out out` with `bad.toml` holding this text.
    Toml(&'static str),
    /// The same with raw bytes (not necessarily UTF-8).
    Bytes(&'static [u8]),
    /// These arguments.
    Args(&'static [&'static str]),
    /// `wmr-mpc run bad.toml --out out` with `bad.toml` holding [`PATH_TOML`]
    /// (a path reference read from `path.csv`) and `path.csv` these bytes.
    Csv(&'static [u8]),
}

/// A scenario whose reference is the path in `path.csv`.
const PATH_TOML: &str = "[reference]\nkind = \"path\"\nfile = \"path.csv\"\n";

/// One row of the table.
struct Case {
    /// The test's name.
    id: &'static str,
    /// What is wrong, in a few words.
    what: &'static str,
    input: Input,
    /// Fragments the message must hold (the field and the value).
    needles: &'static [&'static str],
}

/// Declares the cases and one `#[test]` per case.
macro_rules! cases {
    ($($id:ident: $what:expr, $input:expr, [$($needle:expr),* $(,)?];)*) => {
        const CASES: &[Case] = &[$(Case {
            id: stringify!($id),
            what: $what,
            input: $input,
            needles: &[$($needle),*],
        }),*];
        $(
            #[test]
            fn $id() {
                check(case(stringify!($id)));
            }
        )*
    };
}

use Input::{Args, Bytes, Csv, Toml};

cases! {
    // TOML syntax and structure: reported by the `toml` crate with line,
    // column and the offending key.
    toml_syntax_error: "TOML syntax error",
        Toml("[robot\nm_c = 30.0\n"), ["line 1, column 7", "unclosed table"];
    duplicate_key: "the same key twice",
        Toml("duration = 1.0\nduration = 2.0\n"), ["line 2", "duration = 2.0", "duplicate key"];
    unknown_top_level_key: "unknown key at the top level",
        Toml("colour = \"red\"\n"), ["line 1", "unknown field `colour`"];
    unknown_robot_key: "unknown key in `[robot]`",
        Toml("[robot]\nmass = 30.0\n"), ["line 2", "unknown field `mass`"];
    unknown_plant_key: "unknown key in `[plant]`",
        Toml("[plant]\nfriction = 0.1\n"), ["line 2", "unknown field `friction`"];
    unknown_plant_params_key: "unknown key in `[plant.params]`",
        Toml("[plant.params]\nmass = 30.0\n"), ["line 2", "unknown field `mass`"];
    unknown_mpc_key: "unknown key in `[controller.mpc]`",
        Toml("[controller.mpc]\nhorizn = 20\n"), ["line 2", "unknown field `horizn`"];
    unknown_observer_key: "unknown key in `[controller.mpc.observer]`",
        Toml("[controller.mpc.observer]\ngain = 1.0\n"), ["line 2", "unknown field `gain`"];
    unknown_baseline_key: "unknown key in `[controller.fl_pd]`",
        Toml("[controller.fl_pd]\nki = 1.0\n"), ["line 2", "unknown field `ki`"];
    unknown_reference_key: "unknown key in `[reference]`",
        Toml("[reference]\nkind = \"circle\"\nradious = 3.0\n"), ["line 3", "unknown field `radious`"];
    reference_key_of_another_kind: "a key of another reference kind",
        Toml("[reference]\nkind = \"line\"\nradius = 2.0\n"),
        ["unknown field `radius` for reference kind `line`"];
    unknown_pulse_key: "unknown key in `[[plant.pulses]]`",
        Toml("[[plant.pulses]]\nforce = [1.0, 0.0]\nimpulse = 3.0\n"),
        ["line 3", "unknown field `impulse`"];
    unknown_uncertainty_key: "unknown key in `[uncertainty.initial]`",
        Toml("[uncertainty.initial]\ntheta = { uniform = [0.0, 0.1] }\n"),
        ["line 2", "unknown field `theta`"];
    unknown_initial_key: "unknown key in `[initial]`",
        Toml("[initial]\nz_c = 1.0\n"), ["line 2", "unknown field `z_c`"];
    missing_reference_kind: "`[reference]` without `kind`",
        Toml("[reference]\nradius = 3.0\n"), ["missing field `kind`"];
    bounds_missing_axis: "a bound box without `y`",
        Toml("[controller.mpc]\nposition_bounds = { x = [0.0, 1.0] }\n"),
        ["line 2", "position_bounds", "missing field `y`"];

    // Unknown enum values: the message lists the known ones.
    unknown_controller_kind: "unknown controller",
        Toml("[controller]\nkind = \"lqr\"\n"), ["line 2", "unknown variant `lqr`", "fl-mpc"];
    unknown_reference_kind: "unknown reference kind",
        Toml("[reference]\nkind = \"spiral\"\n"), ["line 2", "unknown variant `spiral`", "circle"];
    unknown_solver: "unknown QP solver",
        Toml("[controller.mpc]\nsolver = \"osqp\"\n"), ["line 2", "unknown variant `osqp`"];
    unknown_formulation: "unknown MPC formulation",
        Toml("[controller.mpc]\nformulation = \"dual\"\n"), ["line 2", "unknown variant `dual`"];
    unknown_coupling: "unknown mass coupling",
        Toml("[robot]\ncoupling = \"exact\"\n"), ["line 2", "unknown variant `exact`"];
    unknown_reference_pose: "unknown reference pose of a baseline",
        Toml("[controller.kanayama]\nreference_pose = \"exact\"\n"),
        ["line 2", "unknown variant `exact`"];
    unknown_wheel: "unknown wheel of a slip",
        Toml("[[plant.slip]]\nwheel = \"front\"\nslip = 0.5\n"), ["line 2", "unknown variant `front`"];
    unknown_distribution: "unknown distribution",
        Toml("[uncertainty]\nm_c = { beta = [1.0, 2.0] }\n"), ["line 2", "unknown field `beta`", "`uniform` or `normal`"];
    two_distributions: "two distributions for one factor",
        Toml("[uncertainty]\nm_c = { uniform = [0.9, 1.1], normal = [1.0, 0.1] }\n"),
        ["line 2", "m_c", "one of `uniform = [low, high]` or `normal = [mean, std]`"];

    // Wrong types and lengths.
    string_for_number: "a string for a number",
        Toml("[robot]\nm_c = \"heavy\"\n"), ["line 2", "m_c", "invalid type: string \"heavy\""];
    string_for_number_in_reference: "a string for a number in `[reference]`",
        Toml("[reference]\nkind = \"circle\"\nradius = \"big\"\n"),
        ["line 3", "radius", "invalid type: string \"big\""];
    short_array: "a point with one coordinate",
        Toml("[reference]\nkind = \"circle\"\ncenter = [1.0]\n"),
        ["line 3", "center", "invalid length 1"];
    short_weight_array: "two weights where three are needed",
        Toml("[controller.ltv_mpc]\nq = [1.0, 1.0]\n"), ["line 2", "q = [1.0, 1.0]", "invalid length 2"];
    long_array: "a point with three coordinates",
        Toml("[reference]\nkind = \"circle\"\ncenter = [1.0, 2.0, 3.0]\n"),
        ["line 3", "center", "invalid length 3", "length 2"];
    long_weight_array: "four weights where three are needed",
        Toml("[controller.ltv_mpc]\nq = [1.0, 1.0, 1.0, 1.0]\n"), ["line 2", "q = ", "invalid length 4"];
    long_input_weight_array: "three input weights of `nmpc`",
        Toml("[controller.nmpc]\nr = [0.1, 0.1, 0.1]\n"), ["line 2", "r = ", "invalid length 3"];
    long_force_array: "a force with three components",
        Toml("[[plant.pulses]]\nforce = [1.0, 2.0, 3.0]\n"), ["line 2", "force", "invalid length 3"];
    long_bounds_array: "a bound interval with three values",
        Toml("[controller.mpc]\nposition_bounds = { x = [0.0, 1.0, 2.0], y = [0.0, 1.0] }\n"),
        ["line 2", "position_bounds", "invalid length 3"];
    long_distribution_array: "a uniform distribution with three values",
        Toml("[uncertainty]\nm_c = { uniform = [0.9, 1.1, 1.2] }\n"),
        ["line 2", "uniform", "invalid length 3"];
    negative_count: "a negative horizon",
        Toml("[controller.mpc]\nhorizon = -1\n"), ["line 2", "horizon", "integer `-1`"];
    fractional_count: "a fractional horizon",
        Toml("[controller.mpc]\nhorizon = 2.5\n"), ["line 2", "horizon", "floating point `2.5`"];
    integer_for_bool: "an integer for a boolean",
        Toml("[controller.mpc]\nterminal = 1\n"), ["line 2", "terminal", "integer `1`"];
    integer_overflow: "an integer beyond 64 bits",
        Toml("[plant]\nsubsteps = 99999999999999999999\n"),
        ["line 2", "substeps", "99999999999999999999"];

    // Values out of range, NaN and infinity.
    bad_name: "a name with a path separator",
        Toml("name = \"a/b\"\n"), ["name = \"a/b\""];
    dot_name: "the name `..` (the parent folder)",
        Toml("name = \"..\"\n"), ["name = \"..\"", "not start with '.'"];
    hidden_name: "a name starting with `.`",
        Toml("name = \".hidden\"\n"), ["name = \".hidden\"", "not start with '.'"];
    nan_duration: "NaN duration",
        Toml("duration = nan\n"), ["duration = NaN"];
    infinite_duration: "infinite duration",
        Toml("duration = inf\n"), ["duration = inf"];
    shorter_than_one_period: "a run shorter than one control period",
        Toml("duration = 0.01\n"), ["duration", "0.01", "shorter than one control period"];
    too_many_steps: "`duration / dt` above 10^7 steps",
        Toml("duration = 1e6\n[controller.mpc]\ndt = 0.01\n"),
        ["duration, controller.mpc.dt", "100000000 control steps"];
    tiny_period: "a control period of 1e-300 s",
        Toml("[controller.mpc]\ndt = 1e-300\n"),
        ["duration, controller.mpc.dt", "30 / 1e-300 = 3e301 control steps"];
    tiny_duration: "a duration of 1e-300 s",
        Toml("duration = 1e-300\n"), ["duration 1e-300 is shorter than one control period 0.05"];
    negative_mass: "negative platform mass",
        Toml("[robot]\nm_c = -30.0\n"), ["robot.m_c = -30"];
    nan_length: "NaN centre-of-mass offset",
        Toml("[robot]\nd = nan\n"), ["robot.d = NaN"];
    inertia_not_positive_definite: "inertia too small for the coupling",
        Toml("[robot]\ni_c = 0.001\nd = 3.0\ncoupling = \"literature\"\n"),
        ["robot.i_c", "robot.d", "robot.coupling", "not positive definite"];
    inertia_singular_in_floating_point: "parameters too far apart in scale",
        Toml("[robot]\ni_c = 1e19\n"),
        ["robot.i_c", "S'MS", "singular in floating point"];
    singular_output_point: "output point on the wheel axle",
        Toml("[controller.output_point]\nx_r = -0.3\n"), ["x_r = -0.3", "d = 0.3", "singular"];
    singular_output_point_on_plant: "output point on the plant's wheel axle",
        Toml("[plant.params]\nd = 0.0\n[controller.output_point]\nx_r = 0.0\n"),
        ["plant.params.d", "controller.output_point.x_r", "d = 0", "singular"];
    horizon_zero: "horizon 0",
        Toml("[controller.mpc]\nhorizon = 0\n"), ["controller.mpc.horizon = 0"];
    horizon_huge: "horizon 10^7",
        Toml("[controller.mpc]\nhorizon = 10000000\n"), ["controller.mpc.horizon = 10000000"];
    dt_zero: "control period 0",
        Toml("[controller.mpc]\ndt = 0.0\n"), ["controller.mpc.dt = 0"];
    negative_weight: "negative position weight",
        Toml("[controller.mpc]\nq_pos = -0.1\n"), ["controller.mpc.q_pos = -0.1"];
    zero_input_weight: "input weight 0",
        Toml("[controller.mpc]\nr = 0.0\n"), ["controller.mpc.r = 0"];
    zero_acceleration_bound: "acceleration bound 0",
        Toml("[controller.mpc]\na_max = 0.0\n"), ["controller.mpc.a_max = 0"];
    zero_soft_penalty: "soft-row penalty 0",
        Toml("[controller.mpc]\nsoft_linear = 0.0\n"), ["controller.mpc.soft_linear = 0"];
    empty_position_box: "position bounds with min = max",
        Toml("[controller.mpc]\nposition_bounds = { x = [1.0, 1.0], y = [-1.0, 1.0] }\n"),
        ["controller.mpc.position_bounds.x = [1, 1]"];
    reversed_velocity_box: "velocity bounds with min > max",
        Toml("[controller.mpc]\nvelocity_bounds = { x = [-1.0, 1.0], y = [1.0, -1.0] }\n"),
        ["controller.mpc.velocity_bounds.y = [1, -1]"];
    infinite_box: "position bounds `[inf, inf]`",
        Toml("[controller.mpc]\nposition_bounds = { x = [inf, inf], y = [-1.0, 1.0] }\n"),
        ["controller.mpc.position_bounds.x = [inf, inf]"];
    nan_box: "NaN in velocity bounds",
        Toml("[controller.mpc]\nvelocity_bounds = { x = [nan, 1.0], y = [-1.0, 1.0] }\n"),
        ["controller.mpc.velocity_bounds.x = [NaN, 1]"];
    observer_bandwidth: "observer bandwidth 0",
        Toml("[controller.mpc.observer]\nbandwidth = 0.0\n"),
        ["controller.mpc.observer.bandwidth = 0"];
    observer_delay: "observer delay above 100",
        Toml("[controller.mpc.observer]\ndelay = 200\n"), ["controller.mpc.observer.delay = 200"];
    substeps_zero: "0 integration substeps",
        Toml("[plant]\nsubsteps = 0\n"), ["plant.substeps = 0"];
    reference_radius_zero: "circle of radius 0",
        Toml("[reference]\nkind = \"circle\"\nradius = 0.0\n"), ["reference.radius = 0"];
    reference_rate_zero: "circle at rate 0",
        Toml("[reference]\nkind = \"circle\"\nrate = 0.0\n"), ["reference.rate = 0"];
    reference_too_fast: "a circle at 1e300 rad/s",
        Toml("[reference]\nkind = \"circle\"\nrate = 1e300\n"),
        ["reference.radius, reference.rate", "acceleration", "inf"];
    reference_centre_nan: "NaN centre",
        Toml("[reference]\nkind = \"lemniscate\"\ncenter = [nan, 0.0]\n"),
        ["reference.center[0] = NaN"];
    initial_heading_infinite: "infinite initial heading",
        Toml("[initial]\nphi = inf\n"), ["initial.phi = inf"];

    // Finite values so large that the tracking error could not be.
    initial_position_huge: "initial position 1e308 m",
        Toml("[initial]\nx_c = 1e308\n"), ["initial.x_c = 1e308", "within +-1e6 m"];
    reference_centre_huge: "a reference centre at 1e154 m",
        Toml("[reference]\nkind = \"circle\"\ncenter = [1e154, 0.0]\n"),
        ["reference.center[0] = 1e154", "within +-1e6 m"];
    reference_radius_huge: "a circle of radius 10^7 m",
        Toml("[reference]\nkind = \"circle\"\nradius = 1e7\n"),
        ["reference.radius = 10000000", "at most 1e6 m"];
    output_point_far: "an output point 1e300 m ahead",
        Toml("[controller.output_point]\nx_r = 1e300\n"),
        ["controller.output_point.x_r = 1e300", "within +-1e6 m"];
    push_huge: "a push of 1e200 N",
        Toml("[[plant.pulses]]\nforce = [1e200, 0.0]\n"),
        ["plant.pulses[0].force[0] = 1e200", "within +-1e6 N"];
    push_torque_huge: "a yaw torque of 1e7 N m",
        Toml("[[plant.pulses]]\ntorque = -1e7\n"),
        ["plant.pulses[0].torque = -10000000", "within +-1e6 N m"];
    uncertainty_uniform_overflow: "a uniform distribution whose draws overflow",
        Toml("[uncertainty.initial]\nx_c = { uniform = [-1.7e308, 1.7e308] }\n"),
        ["uncertainty.initial.x_c = { uniform = [-1.7e308, 1.7e308] }", "overflow"];
    uncertainty_normal_overflow: "a normal distribution whose draws overflow",
        Toml("[uncertainty]\nm_c = { normal = [1.0, 1e308] }\n"),
        ["uncertainty.m_c = { normal = [1, 1e308] }", "overflow"];
    uncertainty_initial_beyond: "an initial offset that can leave the position limit",
        Toml("[uncertainty.initial]\ny_c = { uniform = [0.0, 2e6] }\n"),
        ["initial.y_c, uncertainty.initial.y_c", "reaches 2000000"];

    // Settings of the baseline controllers.
    ltv_mpc_horizon: "`ltv-mpc` horizon 0",
        Toml("[controller.ltv_mpc]\nhorizon = 0\n"), ["controller.ltv_mpc.horizon = 0"];
    ltv_mpc_weight: "`ltv-mpc` negative state weight",
        Toml("[controller.ltv_mpc]\nq = [1.0, -1.0, 0.5]\n"), ["controller.ltv_mpc.q[1] = -1"];
    nmpc_tolerance: "`nmpc` tolerance 0",
        Toml("[controller.nmpc]\ntolerance = 0.0\n"), ["controller.nmpc.tolerance = 0"];
    nmpc_memory: "`nmpc` L-BFGS memory 1000",
        Toml("[controller.nmpc]\nlbfgs_memory = 1000\n"), ["controller.nmpc.lbfgs_memory = 1000"];
    kanayama_gain: "`kanayama` negative gain",
        Toml("[controller.kanayama]\nk_x = -1.0\n"), ["controller.kanayama.k_x = -1"];
    pure_pursuit_lookahead: "`pure-pursuit` look-ahead 0",
        Toml("[controller.pure_pursuit]\nlookahead = 0.0\n"),
        ["controller.pure_pursuit.lookahead = 0"];
    fl_pd_gain: "`fl-pd` NaN gain",
        Toml("[controller.fl_pd]\nkp = nan\n"), ["controller.fl_pd.kp = NaN"];

    // Robustness effects and the plant.
    plant_mass: "negative plant mass",
        Toml("[plant.params]\nm_c = -1.0\n[plant.mismatch]\nm_c = 2.0\n"),
        ["plant.params.m_c = -1"];
    mismatch_factor: "mismatch factor 0",
        Toml("[plant.mismatch]\ni_c = 0.0\n"), ["plant.mismatch.i_c = 0"];
    torque_limit: "negative torque limit",
        Toml("[plant]\ntorque_limit = -5.0\n"), ["plant.torque_limit = -5"];
    motor_lag: "motor lag 0",
        Toml("[plant]\nmotor_lag = 0.0\n"), ["plant.motor_lag = 0"];
    delay: "measurement delay above 1000",
        Toml("[plant]\ndelay = 2000\n"), ["plant.delay = 2000"];
    noise: "negative noise level",
        Toml("[plant.noise]\nx = -0.1\n"), ["plant.noise.x = -0.1"];
    noise_seed: "noise seed above 2^63 - 1",
        Toml("[plant.noise]\nseed = 9223372036854775808\n"),
        ["plant.noise.seed = 9223372036854775808"];
    pulse_duration: "force pulse of duration 0",
        Toml("[[plant.pulses]]\nduration = 0.0\nforce = [10.0, 0.0]\n"),
        ["plant.pulses[0].duration = 0"];
    pulse_force: "infinite force",
        Toml("[[plant.pulses]]\nforce = [inf, 0.0]\n"), ["plant.pulses[0].force[0] = inf"];
    slip: "wheel slip above 1",
        Toml("[[plant.slip]]\nslip = 0.5\n[[plant.slip]]\nslip = 1.5\n"),
        ["plant.slip[1].slip = 1.5"];

    // The Monte-Carlo uncertainty.
    uncertainty_factor: "a factor that can draw negative values",
        Toml("[uncertainty]\nm_c = { uniform = [-1.0, 2.0] }\n"),
        ["uncertainty.m_c = { uniform = [-1, 2] }"];
    uncertainty_reversed: "uniform with low > high",
        Toml("[uncertainty.initial]\nx_c = { uniform = [0.1, -0.1] }\n"),
        ["uncertainty.initial.x_c = { uniform = [0.1, -0.1] }"];
    uncertainty_std: "negative standard deviation",
        Toml("[uncertainty]\ni_c = { normal = [1.0, -0.1] }\n"),
        ["uncertainty.i_c.normal[1] = -0.1"];
    success_tube: "success tube 0",
        Toml("[uncertainty.success]\ntube = 0.0\n"), ["uncertainty.success.tube = 0"];

    // Files.
    missing_file: "no such scenario file or preset",
        Args(&["run", "nope.toml", "--out", "out"]), ["nope.toml", "No such file"];
    directory_as_scenario: "a directory as scenario",
        Args(&["run", "adir", "--out", "out"]), ["adir", "Is a directory"];
    not_utf8: "a scenario file that is not UTF-8",
        Bytes(b"name = \"\xff\xfe\"\n"), ["bad.toml", "valid UTF-8"];

    // Output folders.
    out_under_a_file: "`--out` below a regular file",
        Args(&["run", "tiny.toml", "--out", "regular/out"]),
        ["regular/out", "regular is not a folder"];
    out_is_a_file: "`--out` is a regular file",
        Args(&["run", "tiny.toml", "--out", "regular"]), ["regular", "exists and is not a folder"];
    out_is_another_folder: "`--out` is a folder that wmr-mpc did not write",
        Args(&["run", "tiny.toml", "--out", "notrun"]),
        ["notrun", "not a wmr-mpc output folder", ".wmr-mpc.json"];
    out_parent_component: "`--out` with a `..` component",
        Args(&["run", "tiny.toml", "--out", "new/../notrun"]),
        ["new/../notrun", "`..` is not accepted"];
    out_dots_only: "`--out` named `...`",
        Args(&["run", "tiny.toml", "--out", "..."]), ["...", "is not a folder name"];
    out_working_directory: "`--out .` (the working directory)",
        Args(&["run", "tiny.toml", "--out", "."]), ["output folder .", "working directory"];
    out_root: "`--out /`",
        Args(&["run", "tiny.toml", "--out", "/"]), ["output folder /", "root folder"];
    out_staging_name: "`--out` named like a staging folder",
        Args(&["run", "tiny.toml", "--out", "runs/.r.old-7"]), [".r.old-7", "reserved"];
    out_not_writable: "`--out` where no folder can be created (Linux `/proc`)",
        Args(&["run", "tiny.toml", "--out", "/proc/wmr-mpc-errors-out"]),
        ["/proc/wmr-mpc-errors-out", "staging folder"];
    compare_out_is_another_folder: "`compare --out` is a folder that wmr-mpc did not write",
        Args(&["compare", "--scenarios", "tiny.toml", "--controllers", "fl-pd", "--out", "notrun"]),
        ["notrun", "not a wmr-mpc output folder"];
    compare_out_parent_component: "`compare --out` with a `..` component",
        Args(&["compare", "--scenarios", "tiny.toml", "--controllers", "fl-pd", "--out", "new/../notrun"]),
        ["new/../notrun", "`..` is not accepted"];
    sweep_out_parent_component: "`sweep --out` with a `..` component",
        Args(&["sweep", "short.toml", "--runs", "2", "--out", "new/../notrun"]),
        ["new/../notrun", "`..` is not accepted"];
    bench_out_is_a_folder: "`bench --out` is a folder",
        Args(&["bench", "--quick", "--out", "adir"]), ["output file adir", "is a folder"];
    bench_out_missing_folder: "`bench --out` in a folder that does not exist",
        Args(&["bench", "--quick", "--out", "nodir/bench.md"]),
        ["nodir/bench.md", "its folder nodir does not exist"];
    bench_out_trailing_separator: "`bench --out` ending with `/`",
        Args(&["bench", "--quick", "--out", "nodir/"]),
        ["output file nodir/", "ends with a path separator"];

    // Command-line arguments.
    unknown_subcommand: "unknown subcommand",
        Args(&["frobnicate"]), ["unrecognized subcommand 'frobnicate'"];
    unknown_option: "unknown option",
        Args(&["run", "--fast"]), ["unexpected argument '--fast'"];
    compare_unknown_controller: "unknown controller in `compare --controllers`",
        Args(&["compare", "--scenarios", "tiny.toml", "--controllers", "fl-mpc,lqr", "--out", "out"]),
        ["--controllers = lqr", "is not a controller"];
    compare_unknown_scenario: "unknown scenario in `compare --scenarios`",
        Args(&["compare", "--scenarios", "tiny.toml,nope", "--out", "out"]),
        ["nope", "No such file"];
    compare_same_scenario_name: "two scenarios of one name in `compare --scenarios`",
        Args(&["compare", "--scenarios", "tiny.toml,./tiny.toml", "--controllers", "fl-pd", "--out", "out"]),
        ["tiny.toml and ./tiny.toml", "both named \"tiny\""];
    compare_controller_twice: "a controller twice in `compare --controllers`",
        Args(&["compare", "--scenarios", "tiny.toml", "--controllers", "fl-pd,kanayama,fl-pd", "--out", "out"]),
        ["--controllers: fl-pd is given twice"];
    compare_jobs_zero: "`compare --jobs 0`",
        Args(&["compare", "--scenarios", "tiny.toml", "--jobs", "0", "--out", "out"]),
        ["--jobs = 0"];
    compare_jobs_huge: "`compare --jobs 100000`",
        Args(&["compare", "--scenarios", "tiny.toml", "--jobs", "100000", "--out", "out"]),
        ["--jobs = 100000", "at most 256"];
    sweep_runs_zero: "`sweep --runs 0`",
        Args(&["sweep", "tiny.toml", "--runs", "0", "--out", "out"]), ["--runs = 0"];
    sweep_runs_huge: "`sweep --runs 2^64 - 1`",
        Args(&["sweep", "short.toml", "--runs", "18446744073709551615", "--out", "out"]),
        ["--runs = 18446744073709551615", "between 1 and 1000000"];
    sweep_runs_negative: "`sweep --runs -1`",
        Args(&["sweep", "tiny.toml", "--runs=-1", "--out", "out"]), ["'-1'", "--runs"];
    sweep_jobs_zero: "`sweep --jobs 0`",
        Args(&["sweep", "tiny.toml", "--jobs", "0", "--out", "out"]), ["--jobs = 0"];
    sweep_jobs_huge: "`sweep --jobs 1000`",
        Args(&["sweep", "short.toml", "--jobs", "1000", "--out", "out"]),
        ["--jobs = 1000", "at most 256"];
    sweep_seed: "`sweep --seed` above 2^63 - 1",
        Args(&["sweep", "tiny.toml", "--seed", "9223372036854775808", "--out", "out"]),
        ["--seed = 9223372036854775808"];
    sweep_unknown_controller: "unknown controller in `sweep --controller`",
        Args(&["sweep", "tiny.toml", "--controller", "lqr", "--out", "out"]),
        ["--controller = lqr", "is not a controller"];
    sweep_without_scenario: "`sweep` without a scenario",
        Args(&["sweep", "--runs", "2"]), ["required", "<SCENARIO>"];
    sweep_success_after_end: "success judged after the end of the run",
        Args(&["sweep", "tiny.toml", "--runs", "2", "--out", "out"]),
        ["uncertainty.success.after = 15", "duration 0.2"];

    // Path references (`[reference] kind = "path"`): the file, its rows and
    // columns, inline points, the limits.
    path_file_missing: "a path file that does not exist",
        Toml("[reference]\nkind = \"path\"\nfile = \"nope.csv\"\n"),
        ["reference.file = \"nope.csv\"", "No such file"];
    path_file_unreadable: "a directory as path file",
        Toml("[reference]\nkind = \"path\"\nfile = \"adir\"\n"),
        ["reference.file = \"adir\"", "Is a directory"];
    path_file_empty: "an empty path file",
        Csv(b""), ["path.csv", "the file is empty"];
    path_file_not_utf8: "a path file that is not UTF-8",
        Csv(b"x,y\n\xff,1\n"), ["reference.file = \"path.csv\"", "valid UTF-8"];
    path_one_point: "a path of one point",
        Csv(b"x,y\n1,2\n"), ["path.csv: 1 point", "at least 2"];
    path_one_inline_point: "inline points: only one",
        Toml("[reference]\nkind = \"path\"\npoints = [[1.0, 2.0]]\n"),
        ["reference.points: 1 point", "at least 2"];
    path_nan: "NaN in a path file",
        Csv(b"x,y\n0,0\n1,nan\n"), ["path.csv, row 2 (line 3), column 2 (y) = NaN", "finite"];
    path_infinite_inline: "an infinite inline coordinate",
        Toml("[reference]\nkind = \"path\"\npoints = [[0.0, 0.0], [inf, 1.0]]\n"),
        ["reference.points[1][0] = inf", "finite"];
    path_far_point: "a path point beyond 1e6 m",
        Csv(b"x,y\n0,0\n1e7,0\n"), ["path.csv, row 2 (line 3), column 1 (x) = 10000000", "within +-1e6 m"];
    path_far_inline_point: "an inline path point beyond 1e6 m",
        Toml("[reference]\nkind = \"path\"\npoints = [[0.0, 0.0, -2e6], [1.0, 1.0, 0.0]]\n"),
        ["reference.points[0][2] = -2000000", "within +-1e6 m"];
    path_not_a_number: "a value that is not a number",
        Csv(b"x,y\n0,0\n1,one\n"), ["path.csv, row 2 (line 3), column 2 (y) = \"one\"", "not a number"];
    path_time_not_increasing: "timestamps not strictly increasing",
        Csv(b"t,x,y\n0,0,0\n1,1,0\n0.5,2,0\n"),
        ["path.csv, row 3 (line 4), column 1 (t) = 0.5", "strictly increasing", "t = 1"];
    path_duplicate_point: "a point repeating the one before",
        Csv(b"x,y\n0,0\n1,1\n1,1\n2,0\n"), ["path.csv, row 3 (line 4) = (1, 1)", "repeats"];
    path_cusp: "points no spline fits (a cusp)",
        Csv(b"x,y\n0,0\n1,0\n0,0\n"), ["invalid scenario bad.toml: path.csv, rows 2 and 3 (lines 3 and 4) = (1, 0) and (0, 0)", "a cusp"];
    path_unknown_column: "an unknown column",
        Csv(b"x,y,z\n0,0,0\n1,1,1\n"), ["path.csv, header, column 3 = \"z\"", "not a path column"];
    path_missing_column: "a header without `y`",
        Csv(b"t,x\n0,0\n1,1\n"), ["path.csv: no column `y`"];
    path_speed_with_time: "speed caps on a timed path",
        Csv(b"t,x,y,speed\n0,0,0,1\n1,1,0,1\n"), ["path.csv, header, column 4 = speed", "untimed"];
    path_row_length: "a row with a value too many",
        Csv(b"x,y\n0,0\n1,1,1\n"), ["path.csv, row 2 (line 3) = 3 values", "2 columns"];
    path_inline_row_length: "an inline row with a value too few",
        Toml("[reference]\nkind = \"path\"\npoints = [[0.0, 0.0, 0.0], [1.0, 1.0]]\n"),
        ["reference.points[1] = 2 values", "t, x, y need 3"];
    path_zero_speed_limit: "a zero speed limit",
        Toml("[reference]\nkind = \"path\"\npoints = [[0.0, 0.0], [1.0, 0.0]]\n[reference.limits]\nspeed = 0.0\n"),
        ["reference.limits.speed = 0", "positive"];
    path_negative_acceleration: "a negative acceleration limit",
        Toml("[reference]\nkind = \"path\"\npoints = [[0.0, 0.0], [1.0, 0.0]]\n[reference.limits]\nacceleration = -0.5\n"),
        ["reference.limits.acceleration = -0.5", "positive"];
    path_zero_speed_cap: "a zero speed cap at a point",
        Csv(b"x,y,speed\n0,0,1\n1,0,0\n"), ["path.csv, row 2 (line 3), column 3 (speed) = 0", "impossible"];
    path_limits_on_timed: "limits on a timed path",
        Toml("[reference]\nkind = \"path\"\npoints = [[0.0, 0.0, 0.0], [1.0, 1.0, 0.0]]\n[reference.limits]\nspeed = 1.0\n"),
        ["reference.limits, reference.columns", "timed"];
    path_points_and_file: "both `points` and `file`",
        Toml("[reference]\nkind = \"path\"\nfile = \"path.csv\"\npoints = [[0.0, 0.0], [1.0, 0.0]]\n"),
        ["both `points` and `file`"];

    // Output modes and drives (`[controller] output`, `[plant] drive`).
    unknown_output_mode: "an unknown output mode",
        Toml("[controller]\noutput = \"voltage\"\n"), ["unknown variant `voltage`", "twist"];
    twist_on_torque_drive: "twist set-points to a torque drive",
        Toml("[controller]\noutput = \"twist\"\n[plant]\ndrive = \"torque\"\n"),
        ["controller.output, plant.drive", "twist", "velocity"];
    torque_on_velocity_drive: "torques to a velocity drive",
        Toml("[plant]\ndrive = \"velocity\"\n"), ["controller.output, plant.drive", "torque"];
    velocity_drive_with_motor_lag: "a motor lag on the velocity drive",
        Toml("[controller]\noutput = \"wheel-speed\"\n[plant]\nmotor_lag = 0.02\n"),
        ["plant.motor_lag"];
    drive_bandwidth_too_high: "a drive bandwidth the substeps cannot integrate",
        Toml("[controller]\noutput = \"twist\"\n[plant]\ndrive_bandwidth = 400.0\n"),
        ["plant.drive_bandwidth", "raise plant.substeps"];

    // Replans (`[[reference.replan]]`): when, and what.
    replan_without_at: "a replan without `at`",
        Toml("[reference]\nkind = \"circle\"\n[[reference.replan]]\nkind = \"circle\"\nradius = 1.0\n"),
        ["reference.replan[0] needs `at`"];
    replan_after_the_end: "a replan after the end of the run",
        Toml("duration = 5.0\n[reference]\nkind = \"circle\"\n[[reference.replan]]\nat = 8.0\nkind = \"circle\"\n"),
        ["reference.replan[0].at = 8", "before the end of the run (5 s)"];
    replan_out_of_order: "replans out of time order",
        Toml("[reference]\nkind = \"circle\"\n[[reference.replan]]\nat = 10.0\nkind = \"circle\"\n[[reference.replan]]\nat = 5.0\nkind = \"circle\"\n"),
        ["reference.replan[1].at = 5", "after 10 s"];
    replan_bad_point: "an infinite point in a replan's path",
        Toml("[reference]\nkind = \"circle\"\n[[reference.replan]]\nat = 5.0\nkind = \"path\"\npoints = [[0.0, 0.0], [inf, 1.0]]\n"),
        ["reference.replan[0].points[1][0] = inf", "finite"];
    replan_cusp: "a replan's path no spline fits (a cusp)",
        Toml("duration = 2.0\n[reference]\nkind = \"circle\"\n[[reference.replan]]\nat = 1.0\nkind = \"path\"\npoints = [[0.0, 0.0], [1.0, 0.0], [0.0, 0.0]]\n"),
        ["invalid scenario bad.toml: reference.replan[0]: path points", "a cusp", "between points 1 and 2"];
    replan_at_in_reference: "`at` in `[reference]` itself",
        Toml("[reference]\nkind = \"circle\"\nat = 3.0\n"),
        ["`at` belongs to a `[[reference.replan]]` entry"];
    path_neither_points_nor_file: "neither `points` nor `file`",
        Toml("[reference]\nkind = \"path\"\n"), ["needs `points", "or `file"];
}

/// A valid scenario of 4 steps.
const TINY: &str = "name = \"tiny\"\nduration = 0.2\n";

/// A valid scenario of 4 steps that a sweep accepts.
const SHORT: &str = "name = \"short\"\nduration = 0.2\n[uncertainty.success]\nafter = 0.1\n";

/// The fixtures every case finds in its folder: valid scenarios, a
/// directory, a regular file and a folder that is not a run folder.
const FIXTURES: &[&str] = &["adir", "notrun", "regular", "short.toml", "tiny.toml"];

fn make_fixtures(dir: &Path) {
    std::fs::write(dir.join("tiny.toml"), TINY).unwrap();
    std::fs::write(dir.join("short.toml"), SHORT).unwrap();
    std::fs::create_dir(dir.join("adir")).unwrap();
    std::fs::write(dir.join("regular"), "not a folder\n").unwrap();
    std::fs::create_dir(dir.join("notrun")).unwrap();
    std::fs::write(dir.join("notrun/keep.txt"), "keep\n").unwrap();
}

fn case(id: &str) -> &'static Case {
    CASES.iter().find(|c| c.id == id).expect("a declared case")
}

/// A fresh folder with the fixtures, for one run of one case.
fn folder(tag: &str, id: &str) -> PathBuf {
    let dir =
        std::env::temp_dir().join(format!("wmr-mpc-errors-{}-{tag}-{id}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    make_fixtures(&dir);
    dir
}

/// Runs `case` in `dir`.
fn run(case: &Case, dir: &Path) -> Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_wmr-mpc"));
    cmd.current_dir(dir).env("RUST_BACKTRACE", "0");
    match case.input {
        Toml(text) => {
            std::fs::write(dir.join("bad.toml"), text).unwrap();
            cmd.args(["run", "bad.toml", "--out", "out"]);
        }
        Bytes(bytes) => {
            std::fs::write(dir.join("bad.toml"), bytes).unwrap();
            cmd.args(["run", "bad.toml", "--out", "out"]);
        }
        Args(args) => {
            cmd.args(args);
        }
        Csv(bytes) => {
            std::fs::write(dir.join("bad.toml"), PATH_TOML).unwrap();
            std::fs::write(dir.join("path.csv"), bytes).unwrap();
            cmd.args(["run", "bad.toml", "--out", "out"]);
        }
    }
    cmd.output().expect("run wmr-mpc")
}

/// Everything in `dir`, recursively, as paths relative to it.
fn listing(dir: &Path) -> Vec<String> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            out.push(p.strip_prefix(dir).unwrap().display().to_string());
            if p.is_dir() {
                stack.push(p);
            }
        }
    }
    out.sort();
    out
}

/// The message as the document shows it: stderr with the process id of a
/// staging folder's name replaced.
fn message(o: &Output) -> String {
    let text = String::from_utf8_lossy(&o.stderr);
    let mut out = String::new();
    let mut rest = text.as_ref();
    while let Some(i) = rest.find(".tmp-") {
        out.push_str(&rest[..i + 5]);
        rest = &rest[i + 5..];
        let digits = rest.bytes().take_while(u8::is_ascii_digit).count();
        if digits > 0 {
            out.push_str("<pid>");
        }
        rest = &rest[digits..];
    }
    out.push_str(rest);
    out.trim_end().to_string()
}

/// Checks one case: exit code 2, the fragments, no panic, nothing left.
fn check(case: &Case) {
    if matches!(case.input, Args(a) if a.iter().any(|s| s.starts_with("/proc/")))
        && !Path::new("/proc/self").exists()
    {
        eprintln!("{}: skipped (no /proc)", case.id);
        return;
    }
    let dir = folder("case", case.id);
    let o = run(case, &dir);
    let msg = message(&o);
    let all = format!("{}{msg}", String::from_utf8_lossy(&o.stdout));
    assert_eq!(o.status.code(), Some(2), "{}: {all}", case.id);
    assert!(!all.contains("panicked"), "{}: {all}", case.id);
    for n in case.needles {
        assert!(msg.contains(n), "{}: message lacks {n:?}:\n{msg}", case.id);
    }
    // Nothing but the fixtures (and the scenario file) is left: no output
    // folder, no staging folder, the non-run folder untouched.
    let mut expected: Vec<String> = FIXTURES.iter().map(|s| s.to_string()).collect();
    expected.push("notrun/keep.txt".into());
    if !matches!(case.input, Args(_)) {
        expected.push("bad.toml".into());
    }
    if matches!(case.input, Csv(_)) {
        expected.push("path.csv".into());
    }
    expected.sort();
    assert_eq!(listing(&dir), expected, "{}: files left behind", case.id);
    if let Args(args) = case.input {
        // Absolute paths other than the root: none was created.
        for a in args.iter().filter(|a| a.starts_with('/') && a.len() > 1) {
            let p = Path::new(a);
            assert!(!p.exists(), "{}: {a} was created", case.id);
            if let (Some(parent), Some(name)) = (p.parent(), p.file_name()) {
                let staging = format!(".{}.tmp-", name.to_string_lossy());
                let left = std::fs::read_dir(parent).is_ok_and(|d| {
                    d.flatten()
                        .any(|e| e.file_name().to_string_lossy().starts_with(&staging))
                });
                assert!(
                    !left,
                    "{}: staging folder left in {}",
                    case.id,
                    parent.display()
                );
            }
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// `text` as the content of a table cell: one code span per line, joined
/// by line breaks, with `|` escaped.
fn cell(text: &str) -> String {
    text.lines()
        .map(str::trim_end)
        .filter(|l| !l.trim().is_empty())
        .map(|l| format!("`` {} ``", l.replace('|', "\\|")))
        .collect::<Vec<_>>()
        .join("<br>")
}

/// Bytes as text, non-printable ones escaped.
fn printable(bytes: &[u8]) -> String {
    bytes
        .iter()
        .map(|&b| match b {
            b'\n' | b' '..=b'~' => char::from(b).to_string(),
            _ => format!("\\x{b:02x}"),
        })
        .collect()
}

fn input_cell(input: &Input) -> String {
    match input {
        Toml(text) => cell(text),
        Bytes(bytes) => cell(&printable(bytes)),
        Args(args) => cell(&format!("wmr-mpc {}", args.join(" "))),
        Csv([]) => cell(&format!("{PATH_TOML}path.csv: (empty)")),
        Csv(bytes) => cell(&format!("{PATH_TOML}path.csv:\n{}", printable(bytes))),
    }
}

/// The rows of the table, from the messages the binary prints now.
fn table_rows() -> Vec<String> {
    CASES
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let dir = folder("doc", c.id);
            let o = run(c, &dir);
            std::fs::remove_dir_all(&dir).ok();
            format!(
                "| {} | {} (`{}`) | {} | {} |",
                i + 1,
                c.what,
                c.id,
                input_cell(&c.input),
                cell(&message(&o))
            )
        })
        .collect()
}

const DOC: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/errors.md");
const START: &str = "<!-- table: generated by crates/wmr-mpc-cli/tests/errors.rs -->";
const END: &str = "<!-- end of table -->";

/// The table of `docs/errors.md` (between the markers).
fn doc_rows(doc: &str) -> Vec<String> {
    let start = doc.find(START).expect("docs/errors.md: start marker") + START.len();
    let end = doc.find(END).expect("docs/errors.md: end marker");
    doc[start..end]
        .lines()
        .filter(|l| l.starts_with("| ") && !l.starts_with("| #"))
        .map(str::to_string)
        .collect()
}

#[test]
fn errors_doc_lists_every_case() {
    if !Path::new("/proc/self").exists() {
        eprintln!("skipped: the table is made on Linux");
        return;
    }
    let doc = std::fs::read_to_string(DOC).expect("read docs/errors.md");
    let rows = table_rows();
    let documented = doc_rows(&doc);
    for (row, doc_row) in rows.iter().zip(&documented) {
        assert_eq!(
            doc_row, row,
            "docs/errors.md differs from the binary's messages; regenerate it with \
             `cargo test -p wmr-mpc-cli --test errors -- --ignored write_errors_doc`"
        );
    }
    assert_eq!(
        documented.len(),
        rows.len(),
        "docs/errors.md lists {} cases, the test {}; regenerate it",
        documented.len(),
        rows.len()
    );
}

#[test]
fn cases_are_many_and_distinct() {
    assert!(CASES.len() >= 35);
    let mut ids: Vec<_> = CASES.iter().map(|c| c.id).collect();
    ids.sort();
    ids.dedup();
    assert_eq!(ids.len(), CASES.len());
    assert!(CASES.iter().all(|c| !c.needles.is_empty()));
}

/// Rewrites the table of `docs/errors.md` from the cases and the messages
/// the binary prints now (the text around the table is kept).
#[test]
#[ignore = "writes docs/errors.md"]
fn write_errors_doc() {
    let doc = std::fs::read_to_string(DOC).expect("read docs/errors.md");
    let start = doc.find(START).expect("start marker") + START.len();
    let end = doc.find(END).expect("end marker");
    let mut table = String::from(
        "\n\n| # | bad input (test) | input | message (stderr) |\n|---|---|---|---|\n",
    );
    for row in table_rows() {
        table.push_str(&row);
        table.push('\n');
    }
    table.push('\n');
    let new = format!("{}{table}{}", &doc[..start], &doc[end..]);
    std::fs::write(DOC, new).expect("write docs/errors.md");
}
