//! A small safe layer over Bullet's robotics C API (the API pybullet itself calls).
//!
//! Every command goes through [`Physics::submit`], which checks the status type and turns
//! failures into messages; nothing here knows about the Hopper task.

use rsbullet_sys as sys;
use rsbullet_sys::EnumSharedMemoryServerStatus as Status;
use std::cell::RefCell;
use std::ffi::{c_char, c_int, CStr, CString};
use std::path::Path;
use std::sync::Once;

/// Bullet's message hook (Bullet3Common/b3Logging.h).
type MessageFunction = unsafe extern "C" fn(*const c_char);

extern "C" {
    fn b3SetCustomPrintfFunc(f: MessageFunction);
    fn b3SetCustomWarningMessageFunc(f: MessageFunction);
    fn b3SetCustomErrorMessageFunc(f: MessageFunction);
}

thread_local! {
    /// What Bullet said during the current command (commands run synchronously on the caller's thread).
    static BULLET_MESSAGES: RefCell<String> = const { RefCell::new(String::new()) };
}

/// Collects Bullet's messages instead of letting it print them on the host's stdout.
unsafe extern "C" fn collect_message(message: *const c_char) {
    if message.is_null() {
        return;
    }
    // SAFETY: Bullet passes a NUL-terminated string.
    let text = unsafe { CStr::from_ptr(message) }.to_string_lossy();
    BULLET_MESSAGES.with(|m| m.borrow_mut().push_str(text.trim()));
    BULLET_MESSAGES.with(|m| m.borrow_mut().push(' '));
}

/// pybullet's CONTROL_MODE_TORQUE.
const CONTROL_MODE_TORQUE: c_int = 1;
/// pybullet's CONTROL_MODE_POSITION_VELOCITY_PD.
const CONTROL_MODE_POSITION_VELOCITY_PD: c_int = 2;

/// World settings applied once after connecting.
pub struct WorldSettings {
    /// Gravity along z [m/s^2] (negative is down).
    pub gravity_z: f64,
    /// Length of one stepSimulation call [s].
    pub time_step: f64,
    /// Bullet substeps per stepSimulation call.
    pub sub_steps: i32,
    /// Constraint solver iterations.
    pub solver_iterations: i32,
    /// Default contact error reduction parameter.
    pub contact_erp: f64,
}

/// What a joint of a multibody is, as b3GetJointInfo tells.
#[derive(Clone, Debug)]
pub struct JointInfo {
    /// Joint name from the model file.
    pub name: String,
    /// Name of the child link.
    pub link_name: String,
    /// Index in the generalised positions (-1 for a fixed joint).
    pub q_index: i32,
    /// Index in the generalised velocities (-1 for a fixed joint).
    pub u_index: i32,
    /// Lower position limit.
    pub lower: f64,
    /// Upper position limit.
    pub upper: f64,
}

/// Position and velocity of one link's centre of mass, in world coordinates.
#[derive(Clone, Copy, Debug, Default)]
pub struct LinkState {
    /// Centre-of-mass position.
    pub position: [f64; 3],
    /// Orientation of the inertial frame (x, y, z, w).
    pub orientation: [f64; 4],
    /// Linear velocity.
    pub velocity: [f64; 3],
}

/// Position and velocity of a one-degree-of-freedom joint.
#[derive(Clone, Copy, Debug, Default)]
pub struct JointState {
    /// Joint position [rad or m].
    pub position: f64,
    /// Joint velocity.
    pub velocity: f64,
}

/// One in-process Bullet physics server (b3ConnectPhysicsDirect), freed on drop.
pub struct Physics {
    client: sys::b3PhysicsClientHandle,
}

fn c_name(chars: &[std::ffi::c_char]) -> String {
    // SAFETY: Bullet NUL-terminates its fixed-size name buffers.
    unsafe { CStr::from_ptr(chars.as_ptr()) }
        .to_string_lossy()
        .into_owned()
}

fn c_path(path: &Path) -> Result<CString, String> {
    CString::new(path.to_string_lossy().as_bytes())
        .map_err(|_| format!("path {} contains NUL", path.display()))
}

impl Physics {
    /// Starts a private physics server in this process.
    pub fn connect() -> Result<Self, String> {
        static HOOKS: Once = Once::new();
        // SAFETY: installs plain function pointers into Bullet's (this library's own, static) logger.
        HOOKS.call_once(|| unsafe {
            b3SetCustomPrintfFunc(collect_message);
            b3SetCustomWarningMessageFunc(collect_message);
            b3SetCustomErrorMessageFunc(collect_message);
        });
        // SAFETY: plain constructor; None means failure.
        let client = unsafe { sys::b3ConnectPhysicsDirect() }
            .ok_or("Bullet: b3ConnectPhysicsDirect failed")?;
        Ok(Self { client })
    }

    /// Submits `command`, checking that the server answers `expected`.
    fn submit(
        &self,
        command: sys::b3SharedMemoryCommandHandle,
        expected: Status,
        what: &str,
    ) -> Result<sys::b3SharedMemoryStatusHandle, String> {
        BULLET_MESSAGES.with(|m| m.borrow_mut().clear());
        // SAFETY: `command` was created for this client and is consumed by the call.
        let status = unsafe { sys::b3SubmitClientCommandAndWaitStatus(self.client, command) };
        if status.is_null() {
            return Err(format!("Bullet: no answer to {what}"));
        }
        // SAFETY: `status` is the live status of the last command.
        let kind = unsafe { sys::b3GetStatusType(status) };
        if kind != expected as c_int {
            let said = BULLET_MESSAGES.with(|m| m.borrow().trim().to_string());
            return Err(format!("Bullet: {what} failed (status {kind}): {said}"));
        }
        Ok(status)
    }

    /// Applies gravity, time step, substeps, solver iterations, contact ERP and deterministic pair order.
    pub fn configure(&self, settings: &WorldSettings) -> Result<(), String> {
        // SAFETY: a physics-parameter command built and submitted on this client.
        unsafe {
            let command = sys::b3InitPhysicsParamCommand(self.client);
            sys::b3PhysicsParamSetGravity(command, 0.0, 0.0, settings.gravity_z);
            sys::b3PhysicsParamSetDefaultContactERP(command, settings.contact_erp);
            sys::b3PhysicsParamSetTimeStep(command, settings.time_step);
            sys::b3PhysicsParamSetNumSolverIterations(command, settings.solver_iterations);
            sys::b3PhysicsParamSetNumSubSteps(command, settings.sub_steps);
            sys::b3PhysicsParameterSetDeterministicOverlappingPairs(command, 1);
            self.submit(
                command,
                Status::CMD_CLIENT_COMMAND_COMPLETED,
                "setting physics parameters",
            )?;
        }
        Ok(())
    }

    /// Reads the body ids a load command created.
    fn body_ids(status: sys::b3SharedMemoryStatusHandle) -> Vec<i32> {
        let mut ids = [0 as c_int; 64];
        // SAFETY: the buffer holds 64 ids and we pass its capacity.
        let n =
            unsafe { sys::b3GetStatusBodyIndices(status, ids.as_mut_ptr(), ids.len() as c_int) };
        ids[..n.clamp(0, 64) as usize].to_vec()
    }

    /// Loads an SDF world file, returning its body ids.
    pub fn load_sdf(&self, path: &Path) -> Result<Vec<i32>, String> {
        let file = c_path(path)?;
        // SAFETY: `file` outlives the synchronous submit.
        let status = unsafe {
            let command = sys::b3LoadSdfCommandInit(self.client, file.as_ptr());
            self.submit(
                command,
                Status::CMD_SDF_LOADING_COMPLETED,
                &format!("loading {}", path.display()),
            )?
        };
        Ok(Self::body_ids(status))
    }

    /// Loads an MJCF file through Bullet's own importer with pybullet's `flags`, returning its body ids.
    pub fn load_mjcf(&self, path: &Path, flags: i32) -> Result<Vec<i32>, String> {
        let file = c_path(path)?;
        // SAFETY: `file` outlives the synchronous submit.
        let status = unsafe {
            let command = sys::b3LoadMJCFCommandInit(self.client, file.as_ptr());
            sys::b3LoadMJCFCommandSetFlags(command, flags);
            self.submit(
                command,
                Status::CMD_MJCF_LOADING_COMPLETED,
                &format!("loading {}", path.display()),
            )?
        };
        Ok(Self::body_ids(status))
    }

    /// changeDynamics(body, link, lateralFriction, restitution).
    pub fn set_friction_and_restitution(
        &self,
        body: i32,
        link: i32,
        friction: f64,
        restitution: f64,
    ) -> Result<(), String> {
        // SAFETY: a change-dynamics command built and submitted on this client.
        unsafe {
            let command = sys::b3InitChangeDynamicsInfo(self.client);
            sys::b3ChangeDynamicsInfoSetLateralFriction(command, body, link, friction);
            sys::b3ChangeDynamicsInfoSetRestitution(command, body, link, restitution);
            self.submit(
                command,
                Status::CMD_CLIENT_COMMAND_COMPLETED,
                "changing dynamics",
            )?;
        }
        Ok(())
    }

    /// The joints of `body`, in index order.
    pub fn joints(&self, body: i32) -> Vec<JointInfo> {
        // SAFETY: read-only queries of the client's cached body info.
        let n = unsafe { sys::b3GetNumJoints(self.client, body) };
        (0..n)
            .map(|j| {
                let mut info = sys::b3JointInfo::default();
                // SAFETY: `info` is a valid out-parameter.
                unsafe { sys::b3GetJointInfo(self.client, body, j, &mut info) };
                JointInfo {
                    name: c_name(&info.m_joint_name),
                    link_name: c_name(&info.m_link_name),
                    q_index: info.m_q_index,
                    u_index: info.m_u_index,
                    lower: info.m_joint_lower_limit,
                    upper: info.m_joint_upper_limit,
                }
            })
            .collect()
    }

    /// pybullet's `disable_motor`: a position motor with gains 0.1 and maximum force 0.
    pub fn disable_motor(&self, body: i32, joint: &JointInfo) -> Result<(), String> {
        if joint.q_index < 0 {
            return Ok(());
        }
        // SAFETY: a joint-control command built and submitted on this client.
        unsafe {
            let command = sys::b3JointControlCommandInit2(
                self.client,
                body,
                CONTROL_MODE_POSITION_VELOCITY_PD,
            );
            sys::b3JointControlSetDesiredPosition(command, joint.q_index, 0.0);
            sys::b3JointControlSetKp(command, joint.u_index, 0.1);
            sys::b3JointControlSetDesiredVelocity(command, joint.u_index, 0.0);
            sys::b3JointControlSetKd(command, joint.u_index, 0.1);
            sys::b3JointControlSetMaximumForce(command, joint.u_index, 0.0);
            self.submit(
                command,
                Status::CMD_DESIRED_STATE_RECEIVED_COMPLETED,
                "disabling a motor",
            )?;
        }
        Ok(())
    }

    /// Torque control: applies `torques[i]` to `joints[i]` for the next stepSimulation.
    pub fn set_torques(
        &self,
        body: i32,
        joints: &[&JointInfo],
        torques: &[f64],
    ) -> Result<(), String> {
        // SAFETY: a joint-control command built and submitted on this client.
        unsafe {
            let command = sys::b3JointControlCommandInit2(self.client, body, CONTROL_MODE_TORQUE);
            for (joint, &torque) in joints.iter().zip(torques) {
                sys::b3JointControlSetDesiredForceTorque(command, joint.u_index, torque);
            }
            self.submit(
                command,
                Status::CMD_DESIRED_STATE_RECEIVED_COMPLETED,
                "setting torques",
            )?;
        }
        Ok(())
    }

    /// resetJointState: sets one joint's position and velocity.
    pub fn reset_joint(
        &self,
        body: i32,
        joint: i32,
        position: f64,
        velocity: f64,
    ) -> Result<(), String> {
        // SAFETY: a pose command built and submitted on this client.
        unsafe {
            let command = sys::b3CreatePoseCommandInit(self.client, body);
            sys::b3CreatePoseCommandSetJointPosition(self.client, command, joint, position);
            sys::b3CreatePoseCommandSetJointVelocity(self.client, command, joint, velocity);
            self.submit(
                command,
                Status::CMD_CLIENT_COMMAND_COMPLETED,
                "resetting a joint",
            )?;
        }
        Ok(())
    }

    /// stepSimulation: one control step (all substeps).
    pub fn step(&self) -> Result<(), String> {
        // SAFETY: a step command built and submitted on this client.
        unsafe {
            let command = sys::b3InitStepSimulationCommand(self.client);
            self.submit(
                command,
                Status::CMD_STEP_FORWARD_SIMULATION_COMPLETED,
                "stepping",
            )?;
        }
        Ok(())
    }

    /// The state of every link of `body` (with velocities) and of the listed joints.
    pub fn read_state(
        &self,
        body: i32,
        links: &mut [LinkState],
        joints: &[i32],
        joint_states: &mut [JointState],
    ) -> Result<(), String> {
        // SAFETY: the status handle is read before any other command is submitted.
        unsafe {
            let command = sys::b3RequestActualStateCommandInit(self.client, body);
            sys::b3RequestActualStateCommandComputeLinkVelocity(command, 1);
            let status = self.submit(
                command,
                Status::CMD_ACTUAL_STATE_UPDATE_COMPLETED,
                "reading the state",
            )?;
            for (i, link) in links.iter_mut().enumerate() {
                let mut s = sys::b3LinkState::default();
                if sys::b3GetLinkState(self.client, status, i as c_int, &mut s) == 0 {
                    return Err(format!("Bullet: no state for link {i}"));
                }
                *link = LinkState {
                    position: s.m_world_position,
                    orientation: s.m_world_orientation,
                    velocity: s.m_world_linear_velocity,
                };
            }
            for (&j, out) in joints.iter().zip(joint_states.iter_mut()) {
                let mut s = sys::b3JointSensorState::default();
                if sys::b3GetJointState(self.client, status, j, &mut s) == 0 {
                    return Err(format!("Bullet: no state for joint {j}"));
                }
                *out = JointState {
                    position: s.m_joint_position,
                    velocity: s.m_joint_velocity,
                };
            }
        }
        Ok(())
    }

    /// Whether link `link` of `body` has a contact point with body `other` (pybullet's getContactPoints).
    pub fn touches(&self, body: i32, link: i32, other: i32) -> Result<bool, String> {
        // SAFETY: the contact data is read before any other command is submitted.
        unsafe {
            let command = sys::b3InitRequestContactPointInformation(self.client);
            sys::b3SetContactFilterBodyA(command, body);
            sys::b3SetContactFilterLinkA(command, link);
            self.submit(
                command,
                Status::CMD_CONTACT_POINT_INFORMATION_COMPLETED,
                "reading contacts",
            )?;
            let mut info: sys::b3ContactInformation = std::mem::zeroed();
            sys::b3GetContactPointInformation(self.client, &mut info);
            let n = info.m_numContactPoints.max(0) as usize;
            if n == 0 || info.m_contactPointData.is_null() {
                return Ok(false);
            }
            let points = std::slice::from_raw_parts(info.m_contactPointData, n);
            Ok(points.iter().any(|p| p.m_bodyUniqueIdB == other))
        }
    }

    /// saveState: an in-memory snapshot of the whole world, restored by [`Physics::restore_state`].
    pub fn save_state(&self) -> Result<i32, String> {
        // SAFETY: a save-state command built and submitted on this client.
        unsafe {
            let command = sys::b3SaveStateCommandInit(self.client);
            let status = self.submit(
                command,
                Status::CMD_SAVE_STATE_COMPLETED,
                "saving the state",
            )?;
            Ok(sys::b3GetStatusGetStateId(status))
        }
    }

    /// restoreState: puts the world back to a snapshot from [`Physics::save_state`].
    pub fn restore_state(&self, state: i32) -> Result<(), String> {
        // SAFETY: a load-state command built and submitted on this client.
        unsafe {
            let command = sys::b3LoadStateCommandInit(self.client);
            sys::b3LoadStateSetStateId(command, state);
            self.submit(
                command,
                Status::CMD_RESTORE_STATE_COMPLETED,
                "restoring the state",
            )?;
        }
        Ok(())
    }

    /// removeState: frees a snapshot.
    pub fn remove_state(&self, state: i32) -> Result<(), String> {
        // SAFETY: a remove-state command built and submitted on this client.
        unsafe {
            let command = sys::b3InitRemoveStateCommand(self.client, state);
            self.submit(
                command,
                Status::CMD_REMOVE_STATE_COMPLETED,
                "removing a state",
            )?;
        }
        Ok(())
    }
}

impl Drop for Physics {
    fn drop(&mut self) {
        // SAFETY: the client is live and never used after this.
        unsafe { sys::b3DisconnectSharedMemory(self.client) };
    }
}
