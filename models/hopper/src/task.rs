//! The HopperBulletEnv-v0 task: observation, reward and termination (pybullet_envs'
//! `WalkerBase.calc_state` and `WalkerBaseBulletEnv.step`), as pure functions of the
//! world state. Where pybullet rounds to float32 (the observation vector, joint
//! positions and speeds) this code rounds too, so the numbers agree bit for bit.

use crate::bullet::{JointState, LinkState};

/// Control step [s]: 4 Bullet substeps of 0.004125 s.
pub const CONTROL_STEP: f64 = 0.0165;
/// Torque per unit command: power 0.75 times the joints' power coefficient 100 [N.m].
pub const TORQUE_PER_COMMAND: f64 = 0.75 * 100.0;
/// The walk target, a kilometre ahead along x.
const TARGET_X: f64 = 1000.0;
/// Observations are clipped to [-5, 5].
const OBSERVATION_LIMIT: f32 = 5.0;

/// Number of observations.
pub const OBSERVATIONS: usize = 15;
/// Number of actuated joints (thigh, leg, foot).
pub const JOINTS: usize = 3;

/// Everything one evaluation of the task's state yields.
#[derive(Clone, Debug, Default)]
pub struct Observation {
    /// The 15 observations (float32, clipped to [-5, 5]).
    pub values: [f32; OBSERVATIONS],
    /// Torso centre of mass (x, y, z) [m].
    pub torso_position: [f64; 3],
    /// Torso roll, pitch, yaw [rad].
    pub torso_rpy: [f64; 3],
    /// Joint position relative to its range, in [-1, 1] inside the limits.
    pub joint_relative: [f32; JOINTS],
    /// Joint speed times 0.1.
    pub joint_speed: [f32; JOINTS],
    /// Distance from the mean link position to the walk target [m].
    pub target_distance: f64,
}

/// The reward of one step, by component (pybullet's `env.rewards`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Reward {
    /// +1 while the torso is above 0.8 m and pitched less than 1 rad, else -1.
    pub alive: f64,
    /// Change of the potential -distance/dt towards the target.
    pub progress: f64,
    /// -2 mean|a qdot 0.1| - 0.1 mean a^2.
    pub electricity: f64,
    /// -0.1 per joint beyond 99% of its range.
    pub joints_at_limit: f64,
}

impl Reward {
    /// The total, summed in pybullet's order.
    pub fn total(&self) -> f64 {
        self.alive + self.progress + self.electricity + self.joints_at_limit
    }
}

/// Roll, pitch, yaw of a quaternion (x, y, z, w), as pybullet's getEulerFromQuaternion.
pub fn euler_from_quaternion(q: [f64; 4]) -> [f64; 3] {
    let [x, y, z, w] = q;
    let (sqx, sqy, sqz, squ) = (x * x, y * y, z * z, w * w);
    let sarg = -2.0 * (x * z - w * y);
    if sarg <= -0.99999 {
        [0.0, -0.5 * std::f64::consts::PI, 2.0 * x.atan2(-y)]
    } else if sarg >= 0.99999 {
        [0.0, 0.5 * std::f64::consts::PI, 2.0 * (-x).atan2(y)]
    } else {
        let roll = (2.0 * (y * z + w * x)).atan2(squ - sqx - sqy + sqz);
        let yaw = (2.0 * (x * y + w * z)).atan2(squ + sqx - sqy - sqz);
        [roll, sarg.asin(), yaw]
    }
}

/// What the task carries from one step to the next besides the world's state.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Episode {
    /// Torso height at reset [m]; the height observation is relative to it.
    pub initial_z: f64,
    /// The potential after the last step, for the next progress reward.
    pub potential: f64,
    /// Whether the foot touched the floor at the last step.
    pub foot_contact: bool,
}

/// `calc_state`: the observation from the link states, the torso link, the joints and their limits.
///
/// The mean position averages the links' centres of mass and the floor at the origin.
pub fn observe(
    links: &[LinkState],
    torso: usize,
    joints: &[JointState; JOINTS],
    limits: &[(f64, f64); JOINTS],
    episode: &Episode,
) -> Observation {
    let (joint_relative, joint_speed) = joint_observations(joints, limits);
    let torso_link = &links[torso];
    let [roll, pitch, yaw] = euler_from_quaternion(torso_link.orientation);
    let (dy, dx) = offset_to_target(links);
    let angle_to_target = dy.atan2(dx) - yaw;
    let [vx, vy, vz] = heading_frame_velocity(torso_link.velocity, yaw);
    let more = [
        torso_link.position[2] - episode.initial_z,
        angle_to_target.sin(),
        angle_to_target.cos(),
        0.3 * vx,
        0.3 * vy,
        0.3 * vz,
        roll,
        pitch,
    ];
    let mut values = [0f32; OBSERVATIONS];
    for (slot, x) in values.iter_mut().zip(more) {
        *slot = x as f32;
    }
    for i in 0..JOINTS {
        values[8 + 2 * i] = joint_relative[i];
        values[9 + 2 * i] = joint_speed[i];
    }
    values[14] = if episode.foot_contact { 1.0 } else { 0.0 };
    for v in &mut values {
        // NaN stays NaN, as np.clip lets it.
        *v = v.clamp(-OBSERVATION_LIMIT, OBSERVATION_LIMIT);
    }
    Observation {
        values,
        torso_position: torso_link.position,
        torso_rpy: [roll, pitch, yaw],
        joint_relative,
        joint_speed,
        target_distance: (dy * dy + dx * dx).sqrt(),
    }
}

/// Each joint's position relative to its range and its speed times 0.1, rounded to float32.
fn joint_observations(
    joints: &[JointState; JOINTS],
    limits: &[(f64, f64); JOINTS],
) -> ([f32; JOINTS], [f32; JOINTS]) {
    let mut relative = [0f32; JOINTS];
    let mut speed = [0f32; JOINTS];
    for i in 0..JOINTS {
        let (lo, hi) = limits[i];
        let mid = 0.5 * (lo + hi);
        relative[i] = (2.0 * (joints[i].position - mid) / (hi - lo)) as f32;
        speed[i] = (0.1 * joints[i].velocity) as f32;
    }
    (relative, speed)
}

/// (dy, dx) from the mean position of the links and the floor to the walk target.
fn offset_to_target(links: &[LinkState]) -> (f64, f64) {
    let parts = (links.len() + 1) as f64;
    let mean_x = links.iter().fold(0.0, |s, l| s + l.position[0]) / parts;
    let mean_y = links.iter().fold(0.0, |s, l| s + l.position[1]) / parts;
    (0.0 - mean_y, TARGET_X - mean_x)
}

/// A velocity in the frame turned by -yaw, as pybullet_envs' rotation matrix product.
fn heading_frame_velocity(v: [f64; 3], yaw: f64) -> [f64; 3] {
    let (c, s) = ((-yaw).cos(), (-yaw).sin());
    [
        c * v[0] + -s * v[1] + 0.0 * v[2],
        s * v[0] + c * v[1] + 0.0 * v[2],
        0.0 * v[0] + 0.0 * v[1] + v[2],
    ]
}

/// The potential whose change is the progress reward: -distance / dt.
pub fn potential(observation: &Observation) -> f64 {
    -observation.target_distance / CONTROL_STEP
}

/// The reward of a step with commands `action`, from the episode before and the observation after.
pub fn reward(action: &[f64; JOINTS], observation: &Observation, before: &Episode) -> Reward {
    let z = f64::from(observation.values[0]) + before.initial_z;
    let alive = if z > 0.8 && observation.torso_rpy[1].abs() < 1.0 {
        1.0
    } else {
        -1.0
    };
    let n = JOINTS as f64;
    let motion = action
        .iter()
        .zip(observation.joint_speed)
        .fold(0.0, |s, (a, v)| s + (a * f64::from(v)).abs())
        / n;
    let stall = action.iter().fold(0.0, |s, a| s + a * a) / n;
    let at_limit = observation
        .joint_relative
        .iter()
        .filter(|r| r.abs() > 0.99)
        .count();
    Reward {
        alive,
        progress: potential(observation) - before.potential,
        electricity: -2.0 * motion + -0.1 * stall,
        joints_at_limit: -0.1 * at_limit as f64,
    }
}

/// Whether the episode ends: the torso fell (alive < 0) or an observation is not finite.
pub fn terminated(reward: &Reward, observation: &Observation) -> bool {
    reward.alive < 0.0 || observation.values.iter().any(|v| !v.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn euler_of_a_pitch_rotation_is_the_pitch() {
        let angle: f64 = 0.3;
        let q = [0.0, (angle / 2.0).sin(), 0.0, (angle / 2.0).cos()];
        let [r, p, y] = euler_from_quaternion(q);
        assert!(r.abs() < 1e-12 && y.abs() < 1e-12);
        assert!((p - angle).abs() < 1e-12);
    }

    #[test]
    fn electricity_and_limits_follow_the_formula() {
        let obs = Observation {
            joint_speed: [0.5, -0.25, 0.0],
            joint_relative: [0.995, 0.0, -1.2],
            ..Default::default()
        };
        let before = Episode {
            initial_z: 1.25,
            potential: potential(&obs),
            foot_contact: false,
        };
        let r = reward(&[1.0, 2.0, 0.0], &obs, &before);
        let expected = -2.0 * (0.5 + 0.5 + 0.0) / 3.0 - 0.1 * (1.0 + 4.0) / 3.0;
        assert!((r.electricity - expected).abs() < 1e-12);
        assert_eq!(r.joints_at_limit, -0.2);
        assert_eq!(r.progress, 0.0);
    }
}
