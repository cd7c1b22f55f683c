//! The reference over `ltv-mpc`'s horizon, predicted once and reused.
//!
//! At time `t` the controller needs the reference robot's pose and inputs
//! at the grid `t + k T`, `k = 0..=N`: the reference robot advanced step
//! by step along the reference (RK4 substeps of its heading, module
//! [`super::super::kinematic`]). When the next call comes `s` whole
//! prediction steps later (the control period is a multiple of `T`), the
//! grid points `k >= s` of the last call are the new points `k - s` (up to
//! the rounding of the times): they are shifted, and only the last `s`
//! points are advanced afresh, from the stored reference robot of the last
//! kept point. Point 0 always comes from the controller's own reference
//! robot advanced to `t`, as without reuse.
//!
//! The points are reused only if the reference is the same object as in
//! the last call and still gives bitwise the same samples at every reused
//! time (so a replanned or replaced reference is predicted afresh), the
//! shift `s` is a whole number within `1e-6` and at most `N`; otherwise,
//! and after [`Preview::reset`], the whole horizon is predicted again.
//! Nothing allocates after [`Preview::new`].

use crate::control::kinematic::{PoseRef, ReferenceRobot};
use crate::reference::{RefSample, Reference};

/// The stored prediction of the last call (see the module docs).
#[derive(Clone, Debug)]
pub(super) struct Preview {
    dt: f64,
    /// The reference robot after advancing to each grid time.
    robots: Vec<ReferenceRobot>,
    /// The grid times of the stored points.
    times: Vec<f64>,
    /// The reference's samples at those times.
    samples: Vec<RefSample>,
    /// Address of the reference of the last call; `None`: nothing stored.
    source: Option<usize>,
}

impl Preview {
    /// An empty prediction for `horizon` steps of `dt`, starting from `robot`.
    pub(super) fn new(horizon: usize, dt: f64, robot: ReferenceRobot) -> Self {
        let zero = RefSample {
            position: Default::default(),
            velocity: Default::default(),
            acceleration: Default::default(),
        };
        Preview {
            dt,
            robots: vec![robot; horizon + 1],
            times: vec![0.0; horizon + 1],
            samples: vec![zero; horizon + 1],
            source: None,
        }
    }

    /// Forgets the stored prediction.
    pub(super) fn reset(&mut self) {
        self.source = None;
    }

    /// Advances `robot` (the controller's reference robot) to `t` and writes
    /// the reference at `t + k T` into `poses` (`N + 1` entries, as left by
    /// the last call). Returns how many grid points were advanced afresh
    /// (`N` without reuse).
    pub(super) fn update(
        &mut self,
        poses: &mut [PoseRef],
        robot: &mut ReferenceRobot,
        t: f64,
        reference: &dyn Reference,
    ) -> usize {
        let n = poses.len() - 1;
        let source = (reference as *const dyn Reference).cast::<()>() as usize;
        let first = robot.advance_to(t, reference);
        let keep = match self.shift(t, source, reference) {
            Some(s) => {
                poses.rotate_left(s);
                self.robots.rotate_left(s);
                self.times.rotate_left(s);
                self.samples.rotate_left(s);
                n + 1 - s
            }
            None => 1,
        };
        poses[0] = first;
        self.robots[0] = *robot;
        self.times[0] = t;
        self.samples[0] = reference.sample(t);
        for k in keep..=n {
            let mut probe = self.robots[k - 1];
            let tk = t + k as f64 * self.dt;
            poses[k] = probe.advance_to(tk, reference);
            self.robots[k] = probe;
            self.times[k] = tk;
            self.samples[k] = reference.sample(tk);
        }
        self.source = Some(source);
        n + 1 - keep
    }

    /// The whole number of prediction steps since the stored prediction,
    /// if its points from there on can be reused for `t` (module docs).
    fn shift(&self, t: f64, source: usize, reference: &dyn Reference) -> Option<usize> {
        let n = self.times.len() - 1;
        if self.source != Some(source) {
            return None;
        }
        let d = (t - self.times[0]) / self.dt;
        let s = d.round();
        // NaN fails every comparison.
        if !((d - s).abs() <= 1e-6 && s >= 0.0 && s <= n as f64) {
            return None;
        }
        let s = s as usize;
        let same = (s..=n).all(|k| reference.sample(self.times[k]) == self.samples[k]);
        same.then_some(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::kinematic::ReferencePose;
    use crate::feedback::OutputPoint;
    use crate::model::{RobotModel, RobotParams};
    use crate::reference::Lemniscate;
    use nalgebra::Vector2;

    /// The reference robot's prediction computed from scratch, as without reuse.
    fn fresh(robot: &mut ReferenceRobot, t: f64, dt: f64, out: &mut [PoseRef]) {
        let r = lemniscate();
        out[0] = robot.advance_to(t, &r);
        let mut probe = *robot;
        for (k, p) in out.iter_mut().enumerate().skip(1) {
            *p = probe.advance_to(t + k as f64 * dt, &r);
        }
    }

    fn lemniscate() -> Lemniscate {
        Lemniscate {
            center: Vector2::new(0.0, 0.0),
            amplitude: 2.0,
            rate: 0.4,
        }
    }

    fn robot() -> ReferenceRobot {
        let model = RobotModel::new(RobotParams::default()).unwrap();
        ReferenceRobot::new(&model, OutputPoint::default(), ReferencePose::Feasible)
    }

    /// Largest difference of pose, speed and yaw rate.
    fn diff(a: &[PoseRef], b: &[PoseRef]) -> f64 {
        a.iter().zip(b).fold(0.0f64, |m, (a, b)| {
            let d = [
                (a.pose.p - b.pose.p).amax(),
                (a.pose.phi - b.pose.phi).abs(),
                (a.v - b.v).abs(),
                (a.omega - b.omega).abs(),
            ];
            d.iter().fold(m, |m, x| m.max(*x))
        })
    }

    /// Runs `steps` calls `period` apart; returns the points advanced afresh
    /// per call after the first, checking every call against the scratch
    /// prediction.
    fn run(period: f64, steps: usize) -> Vec<usize> {
        let (n, dt) = (12, 0.05);
        let r = lemniscate();
        let mut preview = Preview::new(n, dt, robot());
        let (mut own, mut scratch) = (robot(), robot());
        let zero = own.advance_to(0.0, &r);
        let (mut a, mut b) = (vec![zero; n + 1], vec![zero; n + 1]);
        let mut fresh_points = Vec::new();
        for k in 0..steps {
            let t = k as f64 * period;
            let advanced = preview.update(&mut a, &mut own, t, &r);
            if k > 0 {
                fresh_points.push(advanced);
            }
            fresh(&mut scratch, t, dt, &mut b);
            let d = diff(&a, &b);
            assert!(d < 1e-12, "period {period}, step {k}: differs by {d:e}");
        }
        fresh_points
    }

    #[test]
    fn a_shifted_prediction_equals_one_from_scratch() {
        // One and two prediction steps per call: 1 and 2 fresh points.
        assert!(run(0.05, 40).iter().all(|&k| k == 1));
        assert!(run(0.1, 20).iter().all(|&k| k == 2));
        // Not a whole number of steps: everything afresh.
        assert!(run(0.03, 20).iter().all(|&k| k == 12));
    }

    #[test]
    fn another_reference_or_a_reset_predicts_afresh() {
        let (n, dt) = (8, 0.05);
        let r = lemniscate();
        let mut other = lemniscate();
        other.rate = 0.5;
        let mut preview = Preview::new(n, dt, robot());
        let mut own = robot();
        let zero = own.advance_to(0.0, &r);
        let mut poses = vec![zero; n + 1];
        assert_eq!(preview.update(&mut poses, &mut own, 0.0, &r), n);
        assert_eq!(preview.update(&mut poses, &mut own, dt, &r), 1);
        assert_eq!(preview.update(&mut poses, &mut own, 2.0 * dt, &other), n);
        // The same object, changed between calls (a reference replaced in place).
        let mut changing = lemniscate();
        assert_eq!(preview.update(&mut poses, &mut own, 3.0 * dt, &changing), n);
        changing.amplitude = 2.5;
        assert_eq!(preview.update(&mut poses, &mut own, 4.0 * dt, &changing), n);
        assert_eq!(preview.update(&mut poses, &mut own, 5.0 * dt, &changing), 1);
        preview.reset();
        assert_eq!(preview.update(&mut poses, &mut own, 6.0 * dt, &changing), n);
        // The same time again: nothing to advance.
        assert_eq!(preview.update(&mut poses, &mut own, 6.0 * dt, &changing), 0);
    }
}
