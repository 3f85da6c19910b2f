//! The gymnasium Pendulum-v1 task as an FMI 2.0 co-simulation FMU.
//!
//! Dynamics (gymnasium `pendulum.py`), with g = 10, m = 1, l = 1, dt = 0.05:
//! `thetadot' = clip(thetadot + (3g/(2l) sin(theta) + 3/(m l^2) u) dt, -8, 8)`,
//! `theta' = theta + thetadot' dt`, reward `-(wrap(theta)^2 + 0.1 thetadot^2 + 0.001 u^2)`
//! on the state before the step, with `u = clip(torque, -2, 2)`. An episode starts at
//! theta ~ U(-pi, pi), thetadot ~ U(-1, 1) drawn from the `seed` parameter; it never
//! terminates and lasts 200 steps (the DefaultExperiment's 10 s).

use fmi2_export::{Model, ModelDescription, Values, Variable};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;
use std::f64::consts::PI;
use std::path::Path;
use std::sync::OnceLock;

fmi2_export::variables! {
    /// Value references of [`Pendulum::description`]'s variables, numbered in declaration order.
    pub mod vr;
    /// Input: torque command.
    TORQUE: Variable::real_input("torque", "Torque at the pivot [N.m], clipped to [-2, 2]").range(-MAX_TORQUE, MAX_TORQUE).unit("N.m");
    /// Parameter: initial-state seed.
    SEED: Variable::integer_parameter("seed", "Seed of the initial state; advanced by one on every fmi2Reset", 0);
    /// Output: cos(theta).
    COS_THETA: Variable::real_output("cos_theta", "cos(theta), theta the angle from upright");
    /// Output: sin(theta).
    SIN_THETA: Variable::real_output("sin_theta", "sin(theta)");
    /// Output: angular velocity.
    ANGULAR_VELOCITY: Variable::real_output("angular_velocity", "d theta/dt [rad/s], in [-8, 8]").unit("rad/s");
    /// Output: reward of the last step.
    REWARD: Variable::real_output("reward", "Reward of the last step: -(theta^2 + 0.1 thetadot^2 + 0.001 u^2)");
    /// Output: terminated (always false).
    TERMINATED: Variable::boolean_output("terminated", "Episode ended by the task (never: Pendulum only truncates)");
    /// Local: the unwrapped angle.
    THETA: Variable::real_output("theta", "Angle from upright, not wrapped [rad]").unit("rad").local();
}

const GRAVITY: f64 = 10.0;
const MASS: f64 = 1.0;
const LENGTH: f64 = 1.0;
const DT: f64 = 0.05;
const MAX_TORQUE: f64 = 2.0;
const MAX_SPEED: f64 = 8.0;

/// The pendulum's state: angle from upright and angular velocity.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Pendulum {
    theta: f64,
    theta_dot: f64,
}

/// Wraps an angle to [-pi, pi) as gymnasium's `angle_normalize`.
fn wrap(theta: f64) -> f64 {
    (theta + PI).rem_euclid(2.0 * PI) - PI
}

impl Pendulum {
    fn write_outputs(&self, values: &mut Values) {
        values.set_real(vr::COS_THETA, self.theta.cos());
        values.set_real(vr::SIN_THETA, self.theta.sin());
        values.set_real(vr::ANGULAR_VELOCITY, self.theta_dot);
        values.set_real(vr::THETA, self.theta);
    }
}

impl Model for Pendulum {
    type Snapshot = Pendulum;

    fn description() -> &'static ModelDescription {
        static DESCRIPTION: OnceLock<ModelDescription> = OnceLock::new();
        DESCRIPTION.get_or_init(|| ModelDescription {
            model_name: "Pendulum",
            model_identifier: "pendulum",
            description: "Gymnasium Pendulum-v1: swing a torque-limited pendulum up and hold it upright (theta = 0 is upright).",
            version: env!("CARGO_PKG_VERSION"),
            control_step: DT,
            default_stop_time: 200.0 * DT,
            can_get_and_set_state: true,
            variables: vr::variables(),
        })
    }

    fn instantiate(_resources: Option<&Path>) -> Result<Self, String> {
        Ok(Self::default())
    }

    fn initialize(&mut self, values: &mut Values) -> Result<(), String> {
        let mut rng = Pcg64Mcg::seed_from_u64(values.integer(vr::SEED) as u32 as u64);
        self.theta = rng.random_range(-PI..PI);
        self.theta_dot = rng.random_range(-1.0..1.0);
        values.set_real(vr::REWARD, 0.0);
        values.set_boolean(vr::TERMINATED, false);
        self.write_outputs(values);
        Ok(())
    }

    fn step(&mut self, values: &mut Values) -> Result<(), String> {
        let u = values.real(vr::TORQUE).clamp(-MAX_TORQUE, MAX_TORQUE);
        let cost = wrap(self.theta).powi(2) + 0.1 * self.theta_dot.powi(2) + 0.001 * u * u;
        let accel =
            3.0 * GRAVITY / (2.0 * LENGTH) * self.theta.sin() + 3.0 / (MASS * LENGTH * LENGTH) * u;
        self.theta_dot = (self.theta_dot + accel * DT).clamp(-MAX_SPEED, MAX_SPEED);
        self.theta += self.theta_dot * DT;
        values.set_real(vr::REWARD, -cost);
        self.write_outputs(values);
        Ok(())
    }

    fn after_reset(previous: &Values, fresh: &mut Values) {
        fresh.set_integer(vr::SEED, previous.integer(vr::SEED).wrapping_add(1));
    }

    fn save(&self) -> Result<Self::Snapshot, String> {
        Ok(self.clone())
    }

    fn restore(&mut self, snapshot: &Self::Snapshot) -> Result<(), String> {
        *self = snapshot.clone();
        Ok(())
    }
}

fmi2_export::export_fmu!(Pendulum);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_matches_gymnasium_angle_normalize() {
        assert!((wrap(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-12);
        assert!((wrap(-0.5) + 0.5).abs() < 1e-12);
        assert!((wrap(PI) + PI).abs() < 1e-12);
    }
}
