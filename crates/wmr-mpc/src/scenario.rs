//! Scenario files: robot, plant, controller, reference, initial state and
//! duration, in TOML. Unknown keys are refused; [`Scenario::validate`] checks
//! every value; every field has a documented default, so a scenario file only
//! states what differs from the built-in `paper-circle`.

use serde::{Deserialize, Serialize};

use std::sync::Arc;

use crate::control::{
    Controller, FlPd, FlPdSettings, Kanayama, KanayamaSettings, LtvMpc, LtvMpcSettings, Nmpc,
    NmpcSettings, OutputMode, PurePursuit, PurePursuitSettings, Tracker,
};
use crate::error::{finite, non_negative, number, position, positive, Error, Result, MAX_POSITION};
use crate::feedback::{FeedbackLinearization, OutputPoint};
use crate::model::{RobotModel, RobotParams, RobotState};
use crate::mpc::{FlMpc, MpcSettings};
use crate::reference::RefSample;
use crate::reference::{Path, ReadFile, Reference, ReferenceSettings, ReferenceSpec, Start};
use crate::sim::effects::{validate_pulses, validate_slips};
use crate::sim::{
    ClosedLoop, Disturbances, Drive, ForcePulse, Mismatch, Plant, ScheduledPlan, SensorNoise,
    Simulation, WheelSlip,
};
use crate::uncertainty::Uncertainty;

/// Largest number of control steps a scenario may ask for (`duration / dt`).
pub const MAX_STEPS: usize = 10_000_000;

/// How the simulated robot's wheels are driven (`[plant] drive`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DriveKind {
    /// The command is the wheel torques.
    Torque,
    /// The command is wheel-speed set-points (or a twist), tracked by the
    /// drive's PI loops ([`crate::sim::Drive::Velocity`]).
    Velocity,
}

impl DriveKind {
    /// The name used in scenario files.
    pub fn as_str(self) -> &'static str {
        match self {
            DriveKind::Torque => "torque",
            DriveKind::Velocity => "velocity",
        }
    }
}

/// The simulated robot.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlantSettings {
    /// The plant's true parameters. Default: the same as `[robot]` (no mismatch).
    pub params: Option<RobotParams>,
    /// The drive: `"torque"` or `"velocity"`. Default: the one the
    /// controller's output needs (`torque` for `output = "torque"`,
    /// `velocity` for `"wheel-speed"` and `"twist"`); the resolved scenario
    /// states it.
    pub drive: Option<DriveKind>,
    /// Bandwidth `w_b` of the velocity drive's wheel-speed loops (rad/s):
    /// both poles of a wheel's PI loop at `-w_b`. Default 40.
    pub drive_bandwidth: f64,
    /// Torque saturation `|tau_i| <= torque_limit` (N m). Default 20 (a
    /// realistic motor for this robot; the paper's controller never reaches
    /// it on `paper-circle`); `inf` for none.
    pub torque_limit: Option<f64>,
    /// No-load wheel speed of the motors `omega_max` (rad/s): the torque
    /// available falls linearly to zero at this speed (DC motor back EMF;
    /// needs `torque_limit`). Default 40 (6 m/s at the wheel, above the
    /// 19 rad/s the paper's run needs); `inf` for none.
    pub wheel_speed_limit: Option<f64>,
    /// RK4 steps per control period. Default 10 (internal step `h / 10`).
    pub substeps: usize,
    /// Factors on the plant's parameters (`params`, else `[robot]`).
    /// Default all 1 (no mismatch).
    pub mismatch: Mismatch,
    /// Gaussian noise on the measured pose and wheel speeds. Default none.
    pub noise: SensorNoise,
    /// Measurement delay (control periods, at most 1000). Default 0.
    pub delay: usize,
    /// Time constant `T_m` of a first-order motor lag `T_m tau' = tau_sat - tau`
    /// (s). Default none.
    pub motor_lag: Option<f64>,
    /// External force and torque pulses on the platform. Default none.
    pub pulses: Vec<ForcePulse>,
    /// Wheel slip intervals. Default none.
    pub slip: Vec<WheelSlip>,
}

impl Default for PlantSettings {
    fn default() -> Self {
        PlantSettings {
            params: None,
            drive: None,
            drive_bandwidth: 40.0,
            torque_limit: Some(20.0),
            wheel_speed_limit: Some(40.0),
            substeps: 10,
            mismatch: Mismatch::default(),
            noise: SensorNoise::default(),
            delay: 0,
            motor_lag: None,
            pulses: Vec::new(),
            slip: Vec::new(),
        }
    }
}

/// Which controller drives the robot.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
#[non_exhaustive]
pub enum ControllerKind {
    /// Feedback linearization plus MPC, the paper's controller. Default.
    #[default]
    FlMpc,
    /// The same controller with weights tuned on the bench's criterion
    /// (`[controller.mpc_tuned]`, default [`MpcSettings::tuned`]).
    FlMpcTuned,
    /// The paper's controller with the plant's exact wheel limits: one
    /// coupled QP (`constraint_mode = "wheel"`) whose torque rows are the
    /// plant's `torque_limit` and motor envelope (`wheel_speed_limit`),
    /// weights `[controller.mpc_wheel]` ([`WheelWeights`]).
    FlMpcWheel,
    /// Feedback linearization plus PD and feedforward (Coelho & Nunes 2005).
    FlPd,
    /// Kanayama et al. (1990) kinematic tracking law.
    Kanayama,
    /// Linear time-varying MPC on the kinematic error model (Kuhne et al. 2004).
    LtvMpc,
    /// Nonlinear MPC on the kinematic model with a terminal penalty (after Gu & Hu 2006).
    Nmpc,
    /// Geometric pure pursuit.
    PurePursuit,
}

impl ControllerKind {
    /// Every controller of the bench, in table order.
    pub const ALL: &'static [ControllerKind] = &[
        ControllerKind::FlMpc,
        ControllerKind::FlMpcTuned,
        ControllerKind::FlMpcWheel,
        ControllerKind::FlPd,
        ControllerKind::Kanayama,
        ControllerKind::LtvMpc,
        ControllerKind::Nmpc,
        ControllerKind::PurePursuit,
    ];

    /// The name used in scenario files and on the command line.
    pub fn as_str(self) -> &'static str {
        match self {
            ControllerKind::FlMpc => "fl-mpc",
            ControllerKind::FlMpcTuned => "fl-mpc-tuned",
            ControllerKind::FlMpcWheel => "fl-mpc-wheel",
            ControllerKind::FlPd => "fl-pd",
            ControllerKind::Kanayama => "kanayama",
            ControllerKind::LtvMpc => "ltv-mpc",
            ControllerKind::Nmpc => "nmpc",
            ControllerKind::PurePursuit => "pure-pursuit",
        }
    }
}

impl std::fmt::Display for ControllerKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::str::FromStr for ControllerKind {
    type Err = Error;

    fn from_str(s: &str) -> Result<Self> {
        ControllerKind::ALL
            .iter()
            .copied()
            .find(|k| k.as_str() == s)
            .ok_or_else(|| {
                let known: Vec<&str> = ControllerKind::ALL.iter().map(|k| k.as_str()).collect();
                Error::invalid(
                    "controller",
                    s,
                    format!("is not a controller (known: {})", known.join(", ")),
                )
            })
    }
}

/// The weights of `fl-mpc-tuned`: the paper's controller with weights tuned on
/// the bench's criterion ([`MpcSettings::tuned`]); every other setting is
/// taken from `[controller.mpc]`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TunedWeights {
    /// Weight on the squared position error. Default 3162.
    pub q_pos: f64,
    /// Weight on the squared velocity error. Default 2.154.
    pub q_vel: f64,
    /// Weight on the squared input. Default 1.
    pub r: f64,
}

impl Default for TunedWeights {
    fn default() -> Self {
        let t = MpcSettings::tuned();
        TunedWeights {
            q_pos: t.q_pos,
            q_vel: t.q_vel,
            r: t.r,
        }
    }
}

impl TunedWeights {
    /// `mpc` with these weights.
    pub fn apply(&self, mpc: &MpcSettings) -> MpcSettings {
        MpcSettings {
            q_pos: self.q_pos,
            q_vel: self.q_vel,
            r: self.r,
            ..*mpc
        }
    }
}

/// The weights of `fl-mpc-wheel`: the paper's controller in wheel mode
/// with the plant's limits ([`Scenario::wheel_mpc`]); every other
/// setting is taken from `[controller.mpc]`.
///
/// The defaults were found by `wmr-mpc tune --controller fl-mpc-wheel
/// --budget 200` on the tuning scenarios [`crate::tuning::SCENARIOS`]
/// (docs/tuning.md gives the command and the criterion).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WheelWeights {
    /// Weight on the squared position error. Default 7.77e6.
    pub q_pos: f64,
    /// Weight on the squared velocity error. Default 0.0270.
    pub q_vel: f64,
    /// Weight on the squared input. Default 1.
    pub r: f64,
}

impl Default for WheelWeights {
    fn default() -> Self {
        WheelWeights {
            // wmr-mpc tune --controller fl-mpc-wheel --budget 200
            //   --scenarios paper-circle,figure-eight,line-offset,lemniscate,rounded-square (best.toml)
            q_pos: 7773650.302387758,
            q_vel: 0.027045733569217897,
            r: 1.0,
        }
    }
}

impl WheelWeights {
    /// Checks every value; `prefix` is the settings path used in messages.
    pub fn validate(&self, prefix: &str) -> Result<()> {
        non_negative(&format!("{prefix}.q_pos"), self.q_pos)?;
        non_negative(&format!("{prefix}.q_vel"), self.q_vel)?;
        positive(&format!("{prefix}.r"), self.r)
    }
}

/// The controller and its settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerSettings {
    /// Which controller. Default `fl-mpc`.
    pub kind: ControllerKind,
    /// What the controller sends to the drive: `"torque"` (the paper's),
    /// `"wheel-speed"` or `"twist"` set-points. Default `"torque"`.
    pub output: OutputMode,
    /// The controlled output point (body frame). Default `x_r = 0.2, y_r = 0`.
    pub output_point: OutputPoint,
    /// Settings of `fl-mpc`; `mpc.dt` is also the control period of every
    /// controller (the period of the closed loop).
    pub mpc: MpcSettings,
    /// Weights of `fl-mpc-tuned` (its other settings are those of `mpc`).
    pub mpc_tuned: TunedWeights,
    /// Weights of `fl-mpc-wheel` (its other settings are those of `mpc`,
    /// its limits the plant's).
    pub mpc_wheel: WheelWeights,
    /// Settings of `fl-pd`.
    pub fl_pd: FlPdSettings,
    /// Settings of `kanayama`.
    pub kanayama: KanayamaSettings,
    /// Settings of `ltv-mpc`.
    pub ltv_mpc: LtvMpcSettings,
    /// Settings of `nmpc`.
    pub nmpc: NmpcSettings,
    /// Settings of `pure-pursuit`.
    pub pure_pursuit: PurePursuitSettings,
}

/// The state at `t = 0`: pose of the centre of mass and wheel speeds (wheel
/// angles start at zero).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct InitialState {
    /// `x_c` (m), within +-[`MAX_POSITION`]. Default 2.5.
    pub x_c: f64,
    /// `y_c` (m), within +-[`MAX_POSITION`]. Default 0.
    pub y_c: f64,
    /// Heading `phi` (rad). Default `pi/2`.
    pub phi: f64,
    /// Right wheel speed (rad/s). Default 0.
    pub omega_r: f64,
    /// Left wheel speed (rad/s). Default 0.
    pub omega_l: f64,
}

impl Default for InitialState {
    fn default() -> Self {
        InitialState {
            x_c: 2.5,
            y_c: 0.0,
            phi: std::f64::consts::FRAC_PI_2,
            omega_r: 0.0,
            omega_l: 0.0,
        }
    }
}

impl InitialState {
    /// As a robot state.
    pub fn state(&self) -> RobotState {
        let mut s = RobotState::at_rest(self.x_c, self.y_c, self.phi);
        s.nu = nalgebra::Vector2::new(self.omega_r, self.omega_l);
        s
    }
}

/// A complete, reproducible description of one closed-loop run.
///
/// The default is the preset `paper-circle`: the paper's circle
/// `(2 cos t, 2 sin t)` with `Q = 0.1, R = 1`, for 30 s, a plant torque
/// limit of 20 N m (never reached by the paper's controller), the robot at rest
/// with its centre of mass at `(2.5, 0)`, 0.5 m outside the circle, heading
/// `pi/2` along the circle's tangent.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Scenario {
    /// Name, used for the output folder: letters, digits, `-`, `_` and
    /// `.`, not starting with `.`. Default `paper-circle`.
    pub name: String,
    /// Simulated time (s). Default 30.
    pub duration: f64,
    /// The controller's model of the robot.
    pub robot: RobotParams,
    /// The simulated robot.
    pub plant: PlantSettings,
    /// The controller.
    pub controller: ControllerSettings,
    /// The reference trajectory of the output point, and the plans that
    /// replace it during the run (`[[reference.replan]]`).
    pub reference: ReferenceSettings,
    /// The state at `t = 0`.
    pub initial: InitialState,
    /// What a Monte-Carlo sweep draws (`wmr-mpc sweep`). Default nothing.
    pub uncertainty: Uncertainty,
}

impl Default for Scenario {
    fn default() -> Self {
        Scenario {
            name: "paper-circle".into(),
            duration: 30.0,
            robot: RobotParams::default(),
            plant: PlantSettings::default(),
            controller: ControllerSettings::default(),
            reference: ReferenceSettings::default(),
            initial: InitialState::default(),
            uncertainty: Uncertainty::default(),
        }
    }
}

/// The bench's scenario suite (what `wmr-mpc compare` runs by default).
pub const SUITE: &[&str] = &[
    "paper-circle",
    "figure-eight",
    "line-offset",
    "fast-circle",
    "lemniscate",
    "rounded-square",
];

/// Names of every built-in scenario (the files shipped in `scenarios/`).
pub const PRESETS: &[&str] = &[
    "paper-circle",
    "figure-eight",
    "line-offset",
    "fast-circle",
    "lemniscate",
    "rounded-square",
    "paper-circle-robust",
    "paper-circle-robust-plain",
    "fast-circle-wheel",
    "rounded-square-wheel",
    "path-waypoints",
];

/// The text of a shipped scenario file, embedded at build time.
fn shipped_text(name: &str) -> Option<&'static str> {
    Some(match name {
        "paper-circle" => include_str!("../scenarios/paper-circle.toml"),
        "figure-eight" => include_str!("../scenarios/figure-eight.toml"),
        "line-offset" => include_str!("../scenarios/line-offset.toml"),
        "fast-circle" => include_str!("../scenarios/fast-circle.toml"),
        "lemniscate" => include_str!("../scenarios/lemniscate.toml"),
        "rounded-square" => include_str!("../scenarios/rounded-square.toml"),
        "paper-circle-robust" => include_str!("../scenarios/paper-circle-robust.toml"),
        "fast-circle-wheel" => include_str!("../scenarios/fast-circle-wheel.toml"),
        "rounded-square-wheel" => include_str!("../scenarios/rounded-square-wheel.toml"),
        "paper-circle-robust-plain" => {
            include_str!("../scenarios/paper-circle-robust-plain.toml")
        }
        "path-waypoints" => include_str!("../scenarios/path-waypoints.toml"),
        _ => return None,
    })
}

/// The text of a data file next to the shipped scenarios (a path's `file`).
fn shipped_file(name: &str) -> Option<&'static str> {
    Some(match name {
        "path-waypoints.csv" => include_str!("../scenarios/path-waypoints.csv"),
        _ => return None,
    })
}

impl Scenario {
    /// A built-in scenario by name (the shipped file of that name).
    pub fn preset(name: &str) -> Result<Self> {
        let read = |file: &str| {
            shipped_file(file)
                .map(|text| (format!("scenarios/{file}"), text.to_string()))
                .ok_or_else(|| {
                    Error::invalid(
                        "reference.file",
                        format!("{file:?}"),
                        "is not a shipped file",
                    )
                })
        };
        match shipped_text(name) {
            Some(text) => Scenario::parse(text, Some(&read)),
            None => Err(Error::invalid(
                "scenario",
                name,
                format!("is not a built-in scenario (known: {})", PRESETS.join(", ")),
            )),
        }
    }

    /// Parses a scenario from TOML text and validates it. A path reference
    /// given by `file` needs [`Scenario::load`] (there is no folder to read
    /// it from).
    pub fn from_toml(text: &str) -> Result<Self> {
        Scenario::parse(text, None)
    }

    /// Reads a scenario file and the path file it names (`[reference] file`,
    /// relative to the scenario file's folder), which it inlines: the
    /// result, and its [`to_toml`](Self::to_toml), are self-contained.
    pub fn load(path: impl AsRef<std::path::Path>) -> Result<Self> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| Error::Io {
            path: path.display().to_string(),
            reason: e.to_string(),
        })?;
        let folder = path.parent().unwrap_or(std::path::Path::new(""));
        let read = |file: &str| {
            let full = folder.join(file);
            let label = full.display().to_string();
            std::fs::read_to_string(&full)
                .map(|text| (label.clone(), text))
                .map_err(|e| Error::FileUnreadable {
                    field: "reference.file".into(),
                    value: format!("{file:?}"),
                    path: label.clone(),
                    kind: e.kind(),
                    reason: e.to_string(),
                })
        };
        Scenario::parse(&text, Some(&read))
    }

    /// Parses, reads the path file through `read` if given (name as written
    /// to the name to show and the text; without, a `file` is refused by
    /// `validate`), canonicalizes, validates.
    fn parse(text: &str, read: Option<&ReadFile>) -> Result<Self> {
        let mut s: Scenario = toml::from_str(text).map_err(|e| Error::Parse(e.to_string()))?;
        if let Some(read) = read {
            s.reference.resolve(read)?;
        }
        // Canonical form: a drive stated equal to the one the output needs
        // is the default (so that `to_toml`, which states it, round-trips).
        if s.plant.drive.is_some() {
            let stated = s.plant.drive.take();
            if Some(s.drive_kind()) != stated {
                s.plant.drive = stated;
            }
        }
        s.validate()?;
        Ok(s)
    }

    /// The fully resolved scenario as TOML (every default spelled out).
    pub fn to_toml(&self) -> String {
        let mut resolved = self.clone();
        resolved.plant.drive = Some(self.drive_kind());
        toml::to_string(&resolved).unwrap_or_else(|e| format!("# cannot serialize: {e}\n"))
    }

    /// The plant's drive: `plant.drive`, else the one the controller's
    /// output needs.
    pub fn drive_kind(&self) -> DriveKind {
        self.plant
            .drive
            .unwrap_or(if self.controller.output.is_velocity() {
                DriveKind::Velocity
            } else {
                DriveKind::Torque
            })
    }

    /// Number of control steps.
    pub fn steps(&self) -> usize {
        (self.duration / self.controller.mpc.dt).round() as usize
    }

    /// The plant's parameters: `plant.params` (else the robot's) times the
    /// `plant.mismatch` factors.
    pub fn plant_params(&self) -> RobotParams {
        self.plant
            .mismatch
            .apply(&self.plant.params.unwrap_or(self.robot))
    }

    /// Checks every value; the error names the field and the value.
    pub fn validate(&self) -> Result<()> {
        // The name becomes a folder name (`runs/<name>`): no path
        // separator, and no leading '.', which would allow `.`, `..` (the
        // folder itself, its parent) and hidden names.
        if self.name.is_empty()
            || self.name.starts_with('.')
            || !self
                .name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_' || c == '.')
        {
            return Err(Error::invalid(
                "name",
                format!("{:?}", self.name),
                "must be non-empty, use only letters, digits, '-', '_' and '.', \
                 and not start with '.'",
            ));
        }
        positive("duration", self.duration)?;
        let robot = RobotModel::new(self.robot)?;
        self.plant.mismatch.validate("plant.mismatch")?;
        // The values as given first, so that the message shows them, then
        // with the mismatch factors applied.
        if let Some(params) = &self.plant.params {
            params.validate("plant.params")?;
        }
        let plant = self.plant_params();
        plant.validate("plant.params")?;
        self.plant.noise.validate("plant.noise")?;
        if self.plant.delay > 1000 {
            return Err(Error::invalid(
                "plant.delay",
                self.plant.delay,
                "must be at most 1000",
            ));
        }
        if let Some(t) = self.plant.motor_lag {
            positive("plant.motor_lag", t)?;
        }
        validate_pulses("plant.pulses", &self.plant.pulses)?;
        validate_slips("plant.slip", &self.plant.slip)?;
        if let Some(w) = self.plant.wheel_speed_limit {
            if w != f64::INFINITY {
                positive("plant.wheel_speed_limit", w)?;
            }
        }
        if let Some(l) = self.plant.torque_limit {
            if l != f64::INFINITY {
                positive("plant.torque_limit", l)?;
            }
        }
        if self.plant.substeps == 0 || self.plant.substeps > 10_000 {
            return Err(Error::invalid(
                "plant.substeps",
                self.plant.substeps,
                "must be between 1 and 10000",
            ));
        }
        self.validate_drive()?;
        self.controller.mpc.validate("controller.mpc")?;
        let tuned = &self.controller.mpc_tuned;
        non_negative("controller.mpc_tuned.q_pos", tuned.q_pos)?;
        non_negative("controller.mpc_tuned.q_vel", tuned.q_vel)?;
        positive("controller.mpc_tuned.r", tuned.r)?;
        self.controller.mpc_wheel.validate("controller.mpc_wheel")?;
        self.controller.fl_pd.validate("controller.fl_pd")?;
        self.controller.kanayama.validate("controller.kanayama")?;
        self.controller.ltv_mpc.validate("controller.ltv_mpc")?;
        self.controller.nmpc.validate("controller.nmpc")?;
        self.controller
            .pure_pursuit
            .validate("controller.pure_pursuit")?;
        let point = &self.controller.output_point;
        position("controller.output_point.x_r", point.x_r)?;
        position("controller.output_point.y_r", point.y_r)?;
        FeedbackLinearization::new(robot, self.controller.output_point)?;
        // The measuring point on the plant must be regular too.
        let plant_model = RobotModel::new(plant)?;
        FeedbackLinearization::new(plant_model, self.controller.output_point).map_err(|e| {
            Error::Inconsistent {
                fields: "plant.params.d, plant.mismatch.d, controller.output_point.x_r".into(),
                reason: format!("on the plant: {e}"),
            }
        })?;
        let steps = self.duration / self.controller.mpc.dt;
        if steps > MAX_STEPS as f64 {
            return Err(Error::Inconsistent {
                fields: "duration, controller.mpc.dt".into(),
                reason: format!(
                    "{} / {} = {} control steps, more than the limit {MAX_STEPS}",
                    number(self.duration),
                    number(self.controller.mpc.dt),
                    number(steps)
                ),
            });
        }
        if steps < 1.0 {
            return Err(Error::Inconsistent {
                fields: "duration, controller.mpc.dt".into(),
                reason: format!(
                    "duration {} is shorter than one control period {}",
                    number(self.duration),
                    number(self.controller.mpc.dt)
                ),
            });
        }
        self.reference.validate(self.duration)?;
        self.uncertainty.validate("uncertainty")?;
        // Every initial position a sweep can draw stays within the limit.
        let offsets = &self.uncertainty.initial;
        for (name, start, offset) in [
            ("x_c", self.initial.x_c, offsets.x_c),
            ("y_c", self.initial.y_c, offsets.y_c),
        ] {
            let Some(d) = offset else { continue };
            for end in d.support() {
                if !(start + end).is_finite() || (start + end).abs() > MAX_POSITION {
                    return Err(Error::Inconsistent {
                        fields: format!("initial.{name}, uncertainty.initial.{name}"),
                        reason: format!(
                            "{} + {d} reaches {}, beyond the limit +-{MAX_POSITION:e} m",
                            number(start),
                            number(start + end)
                        ),
                    });
                }
            }
        }
        let i = &self.initial;
        position("initial.x_c", i.x_c)?;
        position("initial.y_c", i.y_c)?;
        finite("initial.phi", i.phi)?;
        finite("initial.omega_r", i.omega_r)?;
        finite("initial.omega_l", i.omega_l)?;
        Ok(())
    }

    /// Checks the drive against the controller's output and the plant.
    fn validate_drive(&self) -> Result<()> {
        let output = self.controller.output;
        let inconsistent = |fields: &str, reason: String| {
            Err(Error::Inconsistent {
                fields: fields.into(),
                reason,
            })
        };
        match (self.drive_kind(), output.is_velocity()) {
            (DriveKind::Velocity, false) => {
                return inconsistent(
                    "controller.output, plant.drive",
                    "output = \"torque\" needs drive = \"torque\" (a velocity drive takes \
                     wheel-speed or twist set-points)"
                        .into(),
                )
            }
            (DriveKind::Torque, true) => {
                return inconsistent(
                    "controller.output, plant.drive",
                    format!(
                        "output = \"{}\" needs drive = \"velocity\" (a torque drive takes torques)",
                        output.as_str()
                    ),
                )
            }
            _ => {}
        }
        if self.drive_kind() == DriveKind::Velocity {
            positive("plant.drive_bandwidth", self.plant.drive_bandwidth)?;
            if self.plant.motor_lag.is_some() {
                return inconsistent(
                    "plant.drive, plant.motor_lag",
                    "the motor lag belongs to the torque drive; the velocity drive's \
                     bandwidth models its dynamics"
                        .into(),
                );
            }
            // RK4 on the drive's poles at -w_b is stable (and accurate)
            // only for w_b h / substeps well inside its region.
            let step = self.controller.mpc.dt / self.plant.substeps as f64;
            let product = self.plant.drive_bandwidth * step;
            if product > 1.0 {
                return inconsistent(
                    "plant.drive_bandwidth, plant.substeps, controller.mpc.dt",
                    format!(
                        "bandwidth {} rad/s times the RK4 step {step} s = {product}: must be at \
                         most 1 (raise plant.substeps)",
                        self.plant.drive_bandwidth
                    ),
                );
            }
        }
        if output.is_velocity() && self.controller.mpc.observer.is_some() {
            return inconsistent(
                "controller.output, controller.mpc.observer",
                format!(
                    "the observer models a torque drive; output = \"{}\" is not supported \
                     with it",
                    output.as_str()
                ),
            );
        }
        Ok(())
    }

    /// Builds the controller the scenario names (`controller.kind`).
    pub fn controller(&self) -> Result<Box<dyn Controller>> {
        self.build_controller(self.controller.kind)
    }

    /// Builds controller `kind` with the scenario's settings for it (the
    /// bench runs every controller on one scenario this way).
    pub fn build_controller(&self, kind: ControllerKind) -> Result<Box<dyn Controller>> {
        self.validate()?;
        let model = RobotModel::new(self.robot)?;
        let point = self.controller.output_point;
        let c = &self.controller;
        Ok(match kind {
            ControllerKind::FlMpc => Box::new(FlMpc::new(model, point, c.mpc)?),
            ControllerKind::FlMpcTuned => {
                Box::new(FlMpc::new(model, point, c.mpc_tuned.apply(&c.mpc))?)
            }
            ControllerKind::FlMpcWheel => Box::new(FlMpc::new(model, point, self.wheel_mpc()?)?),
            ControllerKind::FlPd => Box::new(FlPd::new(model, point, c.fl_pd)?),
            ControllerKind::Kanayama => Box::new(Kanayama::new(model, point, c.kanayama)?),
            ControllerKind::LtvMpc => Box::new(LtvMpc::new(model, point, c.ltv_mpc)?),
            ControllerKind::Nmpc => Box::new(Nmpc::new(model, point, c.nmpc)?),
            ControllerKind::PurePursuit => {
                Box::new(PurePursuit::new(model, point, c.pure_pursuit)?)
            }
        })
    }

    /// The MPC settings of `fl-mpc-wheel`: `[controller.mpc]` with the
    /// weights of `[controller.mpc_wheel]`, `constraint_mode = "wheel"`
    /// and the limits `tau_max = plant.torque_limit`, `no_load_speed =
    /// plant.wheel_speed_limit` (when finite; any other limit of
    /// `[controller.mpc.limits]` is kept). A plant without a finite torque
    /// limit is refused: wheel mode needs a limit to be exact about.
    pub fn wheel_mpc(&self) -> Result<MpcSettings> {
        let finite = |x: Option<f64>| x.filter(|v| v.is_finite());
        let Some(tau_max) = finite(self.plant.torque_limit) else {
            return Err(Error::Inconsistent {
                fields: "controller.kind, plant.torque_limit".into(),
                reason: "fl-mpc-wheel takes its limits from the plant: it needs a finite \
                         plant.torque_limit"
                    .into(),
            });
        };
        let w = &self.controller.mpc_wheel;
        let mpc = &self.controller.mpc;
        let s = MpcSettings {
            q_pos: w.q_pos,
            q_vel: w.q_vel,
            r: w.r,
            constraint_mode: crate::mpc::ConstraintMode::Wheel,
            limits: crate::mpc::Limits {
                tau_max: Some(tau_max),
                no_load_speed: finite(self.plant.wheel_speed_limit),
                ..mpc.limits
            },
            ..*mpc
        };
        s.validate("controller.mpc_wheel")?;
        Ok(s)
    }

    /// Builds the reference trajectory.
    pub fn build_reference(&self) -> Result<Box<dyn Reference>> {
        self.reference
            .spec
            .build(&self.robot, self.controller.output_point)
    }

    /// The reference as a [`Path`] when it is one (`kind = "path"`), with
    /// its speed profile ([`Path::profile`]) for a figure; `None` for the
    /// analytic shapes.
    pub fn build_path(&self) -> Result<Option<Path>> {
        match &self.reference.spec {
            ReferenceSpec::Path(p) => p
                .build(&self.robot, self.controller.output_point, Start::default())
                .map(Some),
            _ => Ok(None),
        }
    }

    /// Builds the reference and every replan's
    /// ([`ReferenceSettings::check_replans`]) once: points that pass
    /// validation but that no spline fits (a cusp, an overflow) are found
    /// here, before a run starts, rather than when the run reaches them.
    ///
    /// [`ReferenceSettings::check_replans`]: crate::reference::ReferenceSettings::check_replans
    pub fn check_paths(&self) -> Result<()> {
        self.build_path()?;
        self.reference
            .check_replans(&self.robot, self.controller.output_point)
    }

    /// The robot's control loop for the scenario's controller: controller,
    /// its model, the reference and the output mode ([`Tracker`]).
    pub fn tracker(&self) -> Result<Tracker> {
        self.tracker_for(self.controller.kind)
    }

    /// The same with controller `kind` (the bench runs every controller on
    /// one scenario this way).
    pub fn tracker_for(&self, kind: ControllerKind) -> Result<Tracker> {
        let controller = self.build_controller(kind)?;
        let reference: Arc<dyn Reference> = Arc::from(self.build_reference()?);
        Tracker::new(
            controller,
            RobotModel::new(self.robot)?,
            reference,
            self.controller.output,
            self.controller.mpc.dt,
        )
    }

    /// Builds the closed loop: plant, measurement, initial state, timing.
    pub fn closed_loop(&self) -> Result<ClosedLoop> {
        self.validate()?;
        let plant_model = RobotModel::new(self.plant_params())?;
        let drive = match self.drive_kind() {
            DriveKind::Torque => Drive::Torque,
            DriveKind::Velocity => Drive::Velocity {
                bandwidth: self.plant.drive_bandwidth,
            },
        };
        Ok(ClosedLoop {
            plant: Plant::new(plant_model, self.plant.torque_limit, self.plant.substeps)
                .with_wheel_speed_limit(self.plant.wheel_speed_limit)
                .with_motor_lag(self.plant.motor_lag)
                .with_disturbances(Disturbances::new(&self.plant.pulses, &self.plant.slip))
                .with_drive(drive),
            measure: FeedbackLinearization::new(plant_model, self.controller.output_point)?,
            initial: self.initial.state(),
            noise: self.plant.noise,
            delay: self.plant.delay,
            dt: self.controller.mpc.dt,
            steps: self.steps(),
            replans: self
                .reference
                .replan
                .iter()
                .map(|plan| {
                    let (plan, robot) = (plan.clone(), self.robot);
                    let point = self.controller.output_point;
                    ScheduledPlan {
                        at: plan.at,
                        build: Box::new(move |t: f64, old: &RefSample| {
                            plan.build(&robot, point, t, old)
                        }),
                    }
                })
                .collect(),
        })
    }

    /// Runs the scenario's controller in closed loop.
    pub fn simulate(&self) -> Result<Simulation> {
        self.simulate_with(self.controller.kind)
    }

    /// Runs controller `kind` in the scenario's closed loop.
    pub fn simulate_with(&self, kind: ControllerKind) -> Result<Simulation> {
        let mut tracker = self.tracker_for(kind)?;
        Ok(self.closed_loop()?.run(&mut tracker))
    }
}
