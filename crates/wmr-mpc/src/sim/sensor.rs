//! What the controller sees: the true state through seeded Gaussian noise
//! and a delay of whole control periods.
//!
//! At step `n` the sensor takes a sample of the true state (pose and wheel
//! speeds plus noise; the wheel angles are exact) and hands the controller
//! the sample of step `n - delay`; before `delay` samples exist it hands
//! the first one (the measurement of the initial state). The noise is drawn
//! from ChaCha8 seeded with the settings' seed, five standard normals per
//! sample in the order `x, y, phi, omega_r, omega_l` whatever the standard
//! deviations, so one seed gives one sequence. With no noise and no delay
//! the measured state is the true state, bit for bit.

use nalgebra::Vector2;
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};
use rand_distr::StandardNormal;

use super::effects::SensorNoise;
use crate::model::RobotState;

/// The sensor of one run: noise generator and delay line (allocated once).
#[derive(Debug)]
pub struct Sensor {
    noise: SensorNoise,
    rng: ChaCha8Rng,
    /// Ring buffer of the last `delay + 1` samples.
    line: Vec<RobotState>,
    /// `delay + 1`.
    slots: usize,
    /// Samples taken so far.
    taken: usize,
}

impl Sensor {
    /// A sensor with `noise` and a delay of `delay` control periods.
    pub fn new(noise: SensorNoise, delay: usize) -> Self {
        Sensor {
            noise,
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

    /// One noisy sample of `state` (advances the noise generator).
    pub fn sample(&mut self, state: &RobotState) -> RobotState {
        if self.noise.is_off() {
            return *state;
        }
        let mut z = [0.0f64; 5];
        for v in &mut z {
            *v = self.rng.sample(StandardNormal);
        }
        let n = &self.noise;
        let mut m = *state;
        m.q[0] += n.x * z[0];
        m.q[1] += n.y * z[1];
        m.q[2] += n.phi * z[2];
        m.nu += Vector2::new(z[3], z[4]) * n.omega;
        m
    }

    /// The measurement handed to the controller at this step, given the
    /// true `state` now.
    pub fn measure(&mut self, state: &RobotState) -> RobotState {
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
