//! What the controller sees: the odometry of the true state through seeded
//! Gaussian noise and a delay of whole control periods.
//!
//! At step `n` the sensor takes a sample of the robot's odometry (the pose
//! of `base_link`, the axle midpoint, from the plant's own geometry, and the
//! wheel speeds, plus noise) and hands the controller the sample of step
//! `n - delay`; before `delay` samples exist it hands the first one (the
//! measurement of the initial state). The noise is drawn from ChaCha8 seeded
//! with the settings' seed, five standard normals per sample in the order
//! `x, y, yaw, omega_r, omega_l` whatever the standard deviations, so one
//! seed gives one sequence. With no noise and no delay the odometry is that
//! of the true state.

use nalgebra::Vector2;
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};
use rand_distr::StandardNormal;

use super::effects::SensorNoise;
use crate::control::{Motion, Odometry};
use crate::model::{RobotParams, RobotState};

/// The sensor of one run: noise generator and delay line (allocated once).
#[derive(Debug)]
pub struct Sensor {
    noise: SensorNoise,
    params: RobotParams,
    rng: ChaCha8Rng,
    /// Ring buffer of the last `delay + 1` samples.
    line: Vec<Odometry>,
    /// `delay + 1`.
    slots: usize,
    /// Samples taken so far.
    taken: usize,
}

impl Sensor {
    /// A sensor with `noise` and a delay of `delay` control periods on a
    /// robot whose true parameters are `params`.
    pub fn new(noise: SensorNoise, delay: usize, params: RobotParams) -> Self {
        Sensor {
            noise,
            params,
            rng: ChaCha8Rng::seed_from_u64(noise.seed),
            line: Vec::with_capacity(delay + 1),
            slots: delay + 1,
            taken: 0,
        }
    }

    /// The delay (control periods).
    pub fn delay(&self) -> usize {
        self.slots - 1
    }

    /// One noisy sample of the odometry of `state` (advances the noise
    /// generator).
    pub fn sample(&mut self, state: &RobotState) -> Odometry {
        let mut m = Odometry::of_state(state, &self.params);
        if self.noise.is_off() {
            return m;
        }
        let mut z = [0.0f64; 5];
        for v in &mut z {
            *v = self.rng.sample(StandardNormal);
        }
        let n = &self.noise;
        m.pose.x += n.x * z[0];
        m.pose.y += n.y * z[1];
        m.pose.yaw += n.phi * z[2];
        let nu = state.nu + Vector2::new(z[3], z[4]) * n.omega;
        m.motion = Motion::WheelSpeeds {
            right: nu[0],
            left: nu[1],
        };
        m
    }

    /// The measurement handed to the controller at this step, given the
    /// true `state` now.
    pub fn measure(&mut self, state: &RobotState) -> Odometry {
        let sample = self.sample(state);
        let slots = self.slots;
        if self.line.is_empty() {
            // The first sample fills the line: it is what the controller
            // sees until the delayed samples arrive.
            self.line.resize(slots, sample);
        }
        self.line[self.taken % slots] = sample;
        self.taken += 1;
        // The oldest slot holds the sample of `delay` steps ago.
        self.line[self.taken % slots]
    }
}
