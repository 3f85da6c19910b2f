//! PyBullet's HopperBulletEnv-v0 as an FMI 2.0 co-simulation FMU.
//!
//! The world is built as pybullet_envs builds it (same Bullet C API calls, same order):
//! a static floor from `resources/floor.sdf`, the hopper from `resources/hopper.xml`
//! through Bullet's MJCF importer, default motors disabled, 4 substeps per 0.0165 s
//! control step. An episode starts from a saved world state with the thigh, leg and
//! foot angles drawn from U(-noise_scale, noise_scale) by the `seed` parameter. The
//! task's math lives in [`task`]; the Bullet calls in [`bullet`].

pub mod bullet;
pub mod task;

use bullet::{JointInfo, JointState, LinkState, Physics, WorldSettings};
use fmi2_export::{Model, ModelDescription, Values, Variable};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;
use std::cell::RefCell;
use std::f64::consts::PI;
use std::path::Path;
use std::rc::Rc;
use std::sync::OnceLock;
use task::{Episode, Observation, Reward, JOINTS};

fmi2_export::variables! {
    /// Value references of [`Hopper::description`]'s variables, numbered in declaration order.
    pub mod vr;
    /// Inputs: thigh, leg, foot commands (consecutive).
    COMMANDS[JOINTS]: [
        Variable::real_input("thigh_torque", "Hip motor command; torque = 75 N.m x clip(command, -1, 1)").range(-1.0, 1.0),
        Variable::real_input("leg_torque", "Knee motor command; torque = 75 N.m x clip(command, -1, 1)").range(-1.0, 1.0),
        Variable::real_input("foot_torque", "Ankle motor command; torque = 75 N.m x clip(command, -1, 1)").range(-1.0, 1.0),
    ];
    /// Parameter: seed of the initial joint-angle noise.
    SEED: Variable::integer_parameter("seed", "Seed of the initial joint-angle noise; advanced by one on every fmi2Reset", 0);
    /// Parameter: half-width of the initial joint-angle noise.
    NOISE_SCALE: Variable::real_parameter("noise_scale", "Initial thigh, knee and ankle angles get U(-noise_scale, noise_scale) added [rad]", 0.1).range(0.0, 1.0);
    /// Parameters: thigh, leg, foot angles the noise is added to (consecutive).
    INITIAL_ANGLES[JOINTS]: [
        Variable::real_parameter("initial.thigh_angle", "Hip angle at reset before the noise [rad]", 0.0).range(-PI, PI),
        Variable::real_parameter("initial.leg_angle", "Knee angle at reset before the noise [rad]", 0.0).range(-PI, PI),
        Variable::real_parameter("initial.foot_angle", "Ankle angle at reset before the noise [rad]", 0.0).range(-PI, PI),
    ];
    /// Outputs: the observations, in [`Observation::values`]'s order (consecutive).
    OBSERVATIONS[task::OBSERVATIONS]: [
        Variable::real_output("obs.height_change", "Torso centre-of-mass height minus its height at reset [m]"),
        Variable::real_output("obs.sin_angle_to_target", "sin of the heading error towards the target 1 km ahead"),
        Variable::real_output("obs.cos_angle_to_target", "cos of the heading error towards the target"),
        Variable::real_output("obs.forward_velocity", "0.3 x torso velocity along the heading [m/s]"),
        Variable::real_output("obs.lateral_velocity", "0.3 x torso velocity across the heading [m/s]"),
        Variable::real_output("obs.vertical_velocity", "0.3 x torso vertical velocity [m/s]"),
        Variable::real_output("obs.torso_roll", "Torso roll [rad]"),
        Variable::real_output("obs.torso_pitch", "Torso pitch, positive leaning forward [rad]"),
        Variable::real_output("obs.thigh_position", "Thigh angle relative to its range, -1..1"),
        Variable::real_output("obs.thigh_speed", "0.1 x thigh angular velocity [rad/s]"),
        Variable::real_output("obs.leg_position", "Knee angle relative to its range, -1..1"),
        Variable::real_output("obs.leg_speed", "0.1 x knee angular velocity [rad/s]"),
        Variable::real_output("obs.foot_position", "Ankle angle relative to its range, -1..1"),
        Variable::real_output("obs.foot_speed", "0.1 x ankle angular velocity [rad/s]"),
        Variable::real_output("obs.foot_contact", "1 if the foot touched the floor at the previous step, else 0"),
    ];
    /// Output: reward of the last step.
    REWARD: Variable::real_output("reward", "Reward of the last step: alive + progress + electricity + joints_at_limit");
    /// Output: whether the task ended the episode.
    TERMINATED: Variable::boolean_output("terminated", "The torso fell (height <= 0.8 m or |pitch| >= 1 rad) or the state is not finite");
    /// Outputs: alive, progress, electricity, joints-at-limit reward components (consecutive).
    REWARD_COMPONENTS: [
        Variable::real_output("reward.alive", "+1 while the torso is up, -1 when it fell"),
        Variable::real_output("reward.progress", "Progress towards the target: change of -distance / 0.0165 s"),
        Variable::real_output("reward.electricity", "-2 mean|command x 0.1 joint speed| - 0.1 mean command^2"),
        Variable::real_output("reward.joints_at_limit", "-0.1 per joint beyond 99% of its range"),
    ];
    /// Outputs: torso x, torso z, torso pitch (consecutive).
    TORSO: [
        Variable::real_output("torso.x", "Torso centre of mass, forward position [m]").unit("m"),
        Variable::real_output("torso.z", "Torso centre of mass, height [m]").unit("m"),
        Variable::real_output("torso.pitch", "Torso pitch [rad]").unit("rad"),
    ];
    /// Outputs: thigh, leg, foot joint angles (consecutive).
    JOINT_ANGLES[JOINTS]: [
        Variable::real_output("joint.thigh_angle", "Hip angle [rad], in [-2.618, 0]").unit("rad"),
        Variable::real_output("joint.leg_angle", "Knee angle [rad], in [-2.618, 0]").unit("rad"),
        Variable::real_output("joint.foot_angle", "Ankle angle [rad], in [-0.785, 0.785]").unit("rad"),
    ];
}

/// pybullet's loadMJCF flags: URDF_USE_SELF_COLLISION | ..._EXCLUDE_ALL_PARENTS | URDF_GOOGLEY_UNDEFINED_COLORS.
const MJCF_FLAGS: i32 = 8 | 32 | (1 << 23);
/// The actuated joints, in action order.
const MOTOR_JOINTS: [&str; JOINTS] = ["thigh_joint", "leg_joint", "foot_joint"];

/// The Hopper world and the task's episode state.
pub struct Hopper {
    physics: Physics,
    robot: i32,
    floor: i32,
    links: Vec<LinkState>,
    torso_link: usize,
    foot_link: i32,
    motors: [JointInfo; JOINTS],
    motor_indices: [i32; JOINTS],
    start_state: i32,
    episode: Episode,
    /// Bullet states of snapshots the host freed, removed at the next save.
    released_states: Rc<RefCell<Vec<i32>>>,
}

/// Everything an fmi2GetFMUstate snapshot holds: a Bullet saved state and the episode bookkeeping.
pub struct Snapshot {
    state: i32,
    episode: Episode,
    /// Where the state id goes when the host frees the snapshot, for the model to remove it.
    released_states: Rc<RefCell<Vec<i32>>>,
}

impl Drop for Snapshot {
    fn drop(&mut self) {
        self.released_states.borrow_mut().push(self.state);
    }
}

impl Hopper {
    /// The index of the joint whose `field` ("joint" or "link" name, read by `name_of`) is `name`.
    fn find_joint(
        joints: &[JointInfo],
        field: &str,
        name_of: fn(&JointInfo) -> &str,
        name: &str,
    ) -> Result<usize, String> {
        joints
            .iter()
            .position(|j| name_of(j) == name)
            .ok_or_else(|| format!("hopper.xml has no {field} named '{name}'"))
    }

    /// Reads the links' and the motor joints' states from the world.
    fn read(&mut self) -> Result<[JointState; JOINTS], String> {
        let mut joints = [JointState::default(); JOINTS];
        self.physics.read_state(
            self.robot,
            &mut self.links,
            &self.motor_indices,
            &mut joints,
        )?;
        Ok(joints)
    }

    /// The task's observation of the state last read.
    fn observe(&self, joints: &[JointState; JOINTS]) -> Observation {
        let limits = self.motors.each_ref().map(|m| (m.lower, m.upper));
        task::observe(&self.links, self.torso_link, joints, &limits, &self.episode)
    }

    /// Frees the Bullet states of snapshots the host has freed since.
    fn remove_released_states(&self) -> Result<(), String> {
        let released: Vec<i32> = self.released_states.borrow_mut().drain(..).collect();
        released
            .into_iter()
            .try_for_each(|state| self.physics.remove_state(state))
    }

    fn write_outputs(
        &self,
        values: &mut Values,
        obs: &Observation,
        joints: &[JointState; JOINTS],
        reward: &Reward,
        terminated: bool,
    ) {
        for (i, &x) in obs.values.iter().enumerate() {
            values.set_real(vr::OBSERVATIONS + i as u32, f64::from(x));
        }
        values.set_real(vr::REWARD, reward.total());
        values.set_boolean(vr::TERMINATED, terminated);
        let components = [
            reward.alive,
            reward.progress,
            reward.electricity,
            reward.joints_at_limit,
        ];
        for (i, x) in components.into_iter().enumerate() {
            values.set_real(vr::REWARD_COMPONENTS + i as u32, x);
        }
        let torso = [
            obs.torso_position[0],
            obs.torso_position[2],
            obs.torso_rpy[1],
        ];
        for (i, x) in torso.into_iter().enumerate() {
            values.set_real(vr::TORSO + i as u32, x);
        }
        for (i, j) in joints.iter().enumerate() {
            values.set_real(vr::JOINT_ANGLES + i as u32, j.position);
        }
    }
}

impl Model for Hopper {
    type Snapshot = Snapshot;

    fn description() -> &'static ModelDescription {
        static DESCRIPTION: OnceLock<ModelDescription> = OnceLock::new();
        DESCRIPTION.get_or_init(|| {
            ModelDescription {
                model_name: "Hopper",
                model_identifier: "hopper",
                description: "PyBullet's HopperBulletEnv-v0 on Bullet: a one-legged planar robot that should hop forward without falling.",
                version: env!("CARGO_PKG_VERSION"),
                control_step: task::CONTROL_STEP,
                default_stop_time: 1000.0 * task::CONTROL_STEP,
                can_get_and_set_state: true,
                variables: vr::variables(),
            }
        })
    }

    fn instantiate(resources: Option<&Path>) -> Result<Self, String> {
        let resources = resources
            .ok_or("the Hopper needs its resources folder (fmuResourceLocation was NULL)")?;
        let physics = Physics::connect()?;
        physics.configure(&WorldSettings {
            gravity_z: -9.8,
            time_step: task::CONTROL_STEP,
            sub_steps: 4,
            solver_iterations: 5,
            contact_erp: 0.9,
        })?;
        let floor = *physics
            .load_sdf(&resources.join("floor.sdf"))?
            .first()
            .ok_or("floor.sdf made no body")?;
        physics.set_friction_and_restitution(floor, -1, 0.8, 0.5)?;
        let robot = *physics
            .load_mjcf(&resources.join("hopper.xml"), MJCF_FLAGS)?
            .first()
            .ok_or("hopper.xml made no body")?;
        let joints = physics.joints(robot);
        for joint in &joints {
            physics.disable_motor(robot, joint)?;
        }
        let mut motor_indices = [0i32; JOINTS];
        for (slot, name) in motor_indices.iter_mut().zip(MOTOR_JOINTS) {
            *slot = Self::find_joint(&joints, "joint", |j| &j.name, name)? as i32;
        }
        let motors = motor_indices.map(|i| joints[i as usize].clone());
        let torso_link = Self::find_joint(&joints, "link", |j| &j.link_name, "torso")?;
        let foot_link = Self::find_joint(&joints, "link", |j| &j.link_name, "foot")? as i32;
        let start_state = physics.save_state()?;
        Ok(Self {
            links: vec![LinkState::default(); joints.len()],
            physics,
            robot,
            floor,
            torso_link,
            foot_link,
            motors,
            motor_indices,
            start_state,
            episode: Episode::default(),
            released_states: Rc::default(),
        })
    }

    fn initialize(&mut self, values: &mut Values) -> Result<(), String> {
        let scale = values.real(vr::NOISE_SCALE);
        if !(0.0..=1.0).contains(&scale) {
            return Err(format!("noise_scale {scale} is outside [0, 1]"));
        }
        let mut rng = Pcg64Mcg::seed_from_u64(values.integer(vr::SEED) as u32 as u64);
        self.physics.restore_state(self.start_state)?;
        for (i, (joint, &index)) in self.motors.iter().zip(&self.motor_indices).enumerate() {
            let noise = if scale > 0.0 {
                rng.random_range(-scale..scale)
            } else {
                0.0
            };
            let angle = values.real(vr::INITIAL_ANGLES + i as u32) + noise;
            self.physics.reset_joint(self.robot, index, angle, 0.0)?;
            self.physics.disable_motor(self.robot, joint)?;
        }
        let joints = self.read()?;
        // The first observation defines the reference height.
        self.episode = Episode {
            initial_z: self.links[self.torso_link].position[2],
            potential: 0.0,
            foot_contact: false,
        };
        let obs = self.observe(&joints);
        self.episode.potential = task::potential(&obs);
        self.write_outputs(values, &obs, &joints, &Reward::default(), false);
        Ok(())
    }

    fn step(&mut self, values: &mut Values) -> Result<(), String> {
        let action: [f64; JOINTS] = std::array::from_fn(|i| values.real(vr::COMMANDS + i as u32));
        let torques = action.map(|a| task::TORQUE_PER_COMMAND * a.clamp(-1.0, 1.0));
        let motors = self.motors.each_ref();
        self.physics.set_torques(self.robot, &motors, &torques)?;
        self.physics.step()?;
        let joints = self.read()?;
        let obs = self.observe(&joints);
        let reward = task::reward(&action, &obs, &self.episode);
        self.episode.potential = task::potential(&obs);
        let terminated = task::terminated(&reward, &obs);
        self.episode.foot_contact = self
            .physics
            .touches(self.robot, self.foot_link, self.floor)?;
        self.write_outputs(values, &obs, &joints, &reward, terminated);
        Ok(())
    }

    fn after_reset(previous: &Values, fresh: &mut Values) {
        fresh.set_integer(vr::SEED, previous.integer(vr::SEED).wrapping_add(1));
    }

    fn save(&self) -> Result<Snapshot, String> {
        self.remove_released_states()?;
        Ok(Snapshot {
            state: self.physics.save_state()?,
            episode: self.episode,
            released_states: Rc::clone(&self.released_states),
        })
    }

    fn restore(&mut self, snapshot: &Snapshot) -> Result<(), String> {
        if !Rc::ptr_eq(&snapshot.released_states, &self.released_states) {
            return Err("the FMU state was taken from another instance".into());
        }
        self.physics.restore_state(snapshot.state)?;
        self.episode = snapshot.episode;
        Ok(())
    }
}

fmi2_export::export_fmu!(Hopper);
