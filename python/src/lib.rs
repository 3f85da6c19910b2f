//! The native half of the Python package `fmu_sac`: `fmu_env`'s environments and
//! `policy_runtime`'s policies as Python classes over numpy arrays. The gymnasium classes are
//! Python (`fmu_sac/__init__.py`); this file converts, calls, and turns every Rust error into
//! `fmu_sac.FmuError` carrying the one-line message `trainer` prints for it.

use std::path::Path;

use fmu_env::{Binding, EnvSpec, Order, Step};
use numpy::ndarray::Array2;
use numpy::{PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::{Mutex, MutexGuard};

create_exception!(
    _native,
    FmuError,
    PyRuntimeError,
    "An FMU, its binding or a policy file refused what was asked; the message says what."
);

/// The messages of `error` and its sources joined by ": ", leaving out a source that the message
/// before it already contains (as `trainer` prints them).
fn chain(error: &dyn std::error::Error) -> String {
    let mut text = error.to_string();
    let mut previous = text.clone();
    let mut source = error.source();
    while let Some(cause) = source {
        let message = cause.to_string();
        if !previous.contains(&message) {
            text = format!("{text}: {message}");
        }
        previous = message;
        source = cause.source();
    }
    text
}

fn fmu_error(error: impl std::error::Error) -> PyErr {
    FmuError::new_err(chain(&error))
}

fn closed() -> PyErr {
    FmuError::new_err("the environment is closed")
}

/// The binding file at `path`, if given.
fn binding(path: Option<&str>) -> PyResult<Option<Binding>> {
    let load = |path: &str| Binding::from_toml_file(Path::new(path)).map_err(fmu_error);
    path.map(load).transpose()
}

/// An environment's shape as a dict (names, action ranges in FMU units, step size, episode length).
fn spec_dict<'py>(py: Python<'py>, spec: &EnvSpec) -> PyResult<Bound<'py, PyDict>> {
    let dict = PyDict::new(py);
    dict.set_item("observation_names", &spec.observation_names)?;
    dict.set_item("action_names", &spec.action_names)?;
    dict.set_item("action_low", &spec.action_low)?;
    dict.set_item("action_high", &spec.action_high)?;
    dict.set_item("step_size", spec.step_size)?;
    dict.set_item("start_time", spec.start_time)?;
    dict.set_item("max_episode_steps", spec.max_episode_steps)?;
    dict.set_item("model_name", &spec.model_name)?;
    dict.set_item("fmi_version", &spec.fmi_version)?;
    Ok(dict)
}

/// A contiguous 1-D array as a slice, or a `ValueError` naming `what`.
fn slice<'a, T: numpy::Element>(
    array: &'a PyReadonlyArray1<'_, T>,
    what: &str,
) -> PyResult<&'a [T]> {
    array
        .as_slice()
        .map_err(|_| PyValueError::new_err(format!("{what} must be a contiguous 1-D array")))
}

/// One FMU instance (`fmu_env::FmuEnv`), stepped in the calling thread with inputs in FMU units.
#[pyclass(unsendable, module = "fmu_sac._native")]
struct Env {
    env: Option<fmu_env::FmuEnv>,
}

#[pymethods]
impl Env {
    #[new]
    #[pyo3(signature = (path, binding_path=None))]
    fn new(path: &str, binding_path: Option<&str>) -> PyResult<Env> {
        let binding = binding(binding_path)?;
        let env = fmu_env::FmuEnv::load(Path::new(path), binding.as_ref()).map_err(fmu_error)?;
        Ok(Env { env: Some(env) })
    }

    /// The shape: names, action ranges, step size, episode length, model name, FMI version.
    fn spec<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        spec_dict(py, self.env.as_ref().ok_or_else(closed)?.spec())
    }

    /// Starts an episode with `seed`; the first observation (float32).
    fn reset<'py>(&mut self, py: Python<'py>, seed: u64) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let env = self.env.as_mut().ok_or_else(closed)?;
        let observation = env.reset(seed).map_err(fmu_error)?;
        Ok(PyArray1::from_vec(py, observation))
    }

    /// One step with `inputs` in FMU units (float64): (observation, reward, terminated, truncated).
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        inputs: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<(Bound<'py, PyArray1<f32>>, f64, bool, bool)> {
        let env = self.env.as_mut().ok_or_else(closed)?;
        let step = env
            .step_inputs(slice(&inputs, "the action")?)
            .map_err(fmu_error)?;
        let Step {
            observation,
            reward,
            terminated,
            truncated,
            ..
        } = step;
        Ok((
            PyArray1::from_vec(py, observation),
            reward,
            terminated,
            truncated,
        ))
    }

    /// Model Exchange only (else None): the solver's counters since the FMU was loaded (steps,
    /// derivative_calls, state_events, time_events, step_events) and last_event_time.
    fn solver_stats<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let env = self.env.as_ref().ok_or_else(closed)?;
        let Some(stats) = env.solver_stats() else {
            return Ok(None);
        };
        let dict = PyDict::new(py);
        dict.set_item("steps", stats.steps)?;
        dict.set_item("derivative_calls", stats.derivative_calls)?;
        dict.set_item("state_events", stats.state_events)?;
        dict.set_item("time_events", stats.time_events)?;
        dict.set_item("step_events", stats.step_events)?;
        dict.set_item("last_event_time", stats.last_event_time)?;
        Ok(Some(dict))
    }

    /// Frees the FMU instance and its extracted files; later calls raise `FmuError`.
    fn close(&mut self) {
        self.env = None;
    }
}

/// n FMU instances (`fmu_env::VecEnv`), each on its own Rust thread, stepped together with the
/// GIL released.
#[pyclass(module = "fmu_sac._native")]
struct VecEnv {
    /// Behind a lock: Python threads may share the object; the instances step on their own threads.
    env: Mutex<Option<fmu_env::VecEnv>>,
}

impl VecEnv {
    /// The open vector env (a panicked holder of the lock left nothing half-done that matters here).
    fn lock(&self) -> MutexGuard<'_, Option<fmu_env::VecEnv>> {
        self.env.lock().unwrap_or_else(|e| e.into_inner())
    }
}

/// The steps of every instance as arrays: observations (n, obs), rewards, terminated, truncated,
/// and each instance's failure message (None where it stepped).
type VecStep<'py> = (
    Bound<'py, PyArray2<f32>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<bool>>,
    Vec<Option<String>>,
);

/// Rows of equal length as one (rows, width) array, moved, not copied per row.
fn stacked<'py>(
    py: Python<'py>,
    rows: Vec<Vec<f32>>,
    width: usize,
) -> PyResult<Bound<'py, PyArray2<f32>>> {
    let n = rows.len();
    let flat: Vec<f32> = rows.into_iter().flatten().collect();
    let array = Array2::from_shape_vec((n, width), flat)
        .map_err(|e| FmuError::new_err(format!("observations of unequal length: {e}")))?;
    Ok(PyArray2::from_owned_array(py, array))
}

#[pymethods]
impl VecEnv {
    #[new]
    #[pyo3(signature = (path, num_envs, binding_path=None))]
    fn new(
        py: Python<'_>,
        path: &str,
        num_envs: usize,
        binding_path: Option<&str>,
    ) -> PyResult<VecEnv> {
        let binding = binding(binding_path)?;
        let load = || fmu_env::VecEnv::new(Path::new(path), binding.as_ref(), num_envs);
        let env = py.allow_threads(load).map_err(fmu_error)?;
        Ok(VecEnv {
            env: Mutex::new(Some(env)),
        })
    }

    /// The shape shared by every instance (as `Env.spec`).
    fn spec<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        spec_dict(py, self.lock().as_ref().ok_or_else(closed)?.spec())
    }

    /// Resets instance i with `seeds[i]`; the observations as one (n, obs) float32 array.
    fn reset<'py>(&self, py: Python<'py>, seeds: Vec<u64>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let mut guard = self.lock();
        let env = guard.as_mut().ok_or_else(closed)?;
        let width = env.spec().observation_names.len();
        let observations = py.allow_threads(|| env.reset(&seeds)).map_err(fmu_error)?;
        stacked(py, observations, width)
    }

    /// Steps instance i with row i of `inputs` (n, actions) in FMU units, or resets it with
    /// `reset_seeds[i]` where that is not None (a reset shows as a first observation, reward 0,
    /// both flags false), all at once.
    fn step<'py>(
        &self,
        py: Python<'py>,
        inputs: PyReadonlyArray2<'py, f64>,
        reset_seeds: Vec<Option<u64>>,
    ) -> PyResult<VecStep<'py>> {
        let mut guard = self.lock();
        let env = guard.as_mut().ok_or_else(closed)?;
        let width = env.spec().observation_names.len();
        let inputs = inputs.as_array();
        let rows = inputs.rows().into_iter().map(|r| r.to_vec());
        let order = |(inputs, reset): (Vec<f64>, Option<u64>)| {
            reset.map_or(Order::Step(inputs), Order::Reset)
        };
        let orders: Vec<Order> = rows.zip(reset_seeds).map(order).collect();
        let steps = py
            .allow_threads(|| env.advance(orders))
            .map_err(fmu_error)?;
        let rewards = steps.iter().map(|s| s.reward).collect::<Vec<_>>();
        let terminated = steps.iter().map(|s| s.terminated).collect::<Vec<_>>();
        let truncated = steps.iter().map(|s| s.truncated).collect::<Vec<_>>();
        let failures = steps.iter().map(|s| s.failure.clone()).collect();
        let observations = stacked(
            py,
            steps.into_iter().map(|s| s.observation).collect(),
            width,
        )?;
        let array = |v: Vec<bool>| PyArray1::from_vec(py, v);
        Ok((
            observations,
            PyArray1::from_vec(py, rewards),
            array(terminated),
            array(truncated),
            failures,
        ))
    }

    /// Stops the worker threads and frees every instance; later calls raise `FmuError`.
    fn close(&self, py: Python<'_>) {
        let env = self.lock().take();
        py.allow_threads(move || drop(env));
    }
}

/// A policy file's bytes and the validated policy that borrows them.
struct Loaded {
    /// Borrows `bytes`; declared first, so dropped first.
    policy: policy_runtime::Policy<'static>,
    bytes: *mut [u8],
}

// SAFETY: the bytes are owned by `Loaded`, never mutated, and freed only by its `drop`; `Policy`
// is immutable (`act` takes `&self`).
unsafe impl Send for Loaded {}
// SAFETY: as above.
unsafe impl Sync for Loaded {}

impl Drop for Loaded {
    fn drop(&mut self) {
        // SAFETY: `bytes` came from `Box::into_raw` in `Policy::new`; nothing reads it after this.
        drop(unsafe { Box::from_raw(self.bytes) });
    }
}

/// A policy file run by `policy-runtime`: the bits of `trainer eval` and of the C ABI.
#[pyclass(frozen, module = "fmu_sac._native")]
struct Policy {
    loaded: Loaded,
}

#[pymethods]
impl Policy {
    #[new]
    fn new(path: &str) -> PyResult<Policy> {
        let bytes = std::fs::read(path)
            .map_err(|e| FmuError::new_err(format!("cannot read {path}: {e}")))?;
        let bytes = Box::into_raw(bytes.into_boxed_slice());
        // SAFETY: `bytes` stays allocated and unmutated until `Loaded::drop`, after `policy`.
        let borrowed: &'static [u8] = unsafe { &*bytes };
        match policy_runtime::Policy::parse(borrowed) {
            Ok(policy) => Ok(Policy {
                loaded: Loaded { policy, bytes },
            }),
            Err(e) => {
                // SAFETY: nothing borrows the bytes any more.
                drop(unsafe { Box::from_raw(bytes) });
                Err(FmuError::new_err(format!(
                    "{path}: not a valid policy file: {e}"
                )))
            }
        }
    }

    /// Observations the policy reads.
    #[getter]
    fn observation_size(&self) -> usize {
        self.loaded.policy.observation_size()
    }

    /// Actions it gives.
    #[getter]
    fn action_size(&self) -> usize {
        self.loaded.policy.action_size()
    }

    /// The FMU variable of each observation, if the file names them.
    #[getter]
    fn observation_names(&self) -> Option<Vec<String>> {
        Some(
            self.loaded
                .policy
                .observation_names()?
                .map(String::from)
                .collect(),
        )
    }

    /// The FMU variable of each action, if the file names them.
    #[getter]
    fn action_names(&self) -> Option<Vec<String>> {
        Some(
            self.loaded
                .policy
                .action_names()?
                .map(String::from)
                .collect(),
        )
    }

    /// (low, high) of each action in FMU units.
    #[getter]
    fn action_ranges(&self) -> Vec<(f32, f32)> {
        self.loaded.policy.action_ranges().collect()
    }

    /// The actions (FMU units, float32) for one observation (float32, observation_size values).
    fn act<'py>(
        &self,
        py: Python<'py>,
        observation: PyReadonlyArray1<'py, f32>,
    ) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let mut action = vec![0.0; self.action_size()];
        let policy = &self.loaded.policy;
        policy
            .act(slice(&observation, "the observation")?, &mut action)
            .map_err(|e| FmuError::new_err(e.to_string()))?;
        Ok(PyArray1::from_vec(py, action))
    }

    /// The actions (n, actions) for n observations (n, observation_size): row by row, the bits of
    /// `act` (`Policy::act_batch`: blocks of observations at once, for a C-contiguous array);
    /// the GIL is released meanwhile.
    fn act_batch<'py>(
        &self,
        py: Python<'py>,
        observations: PyReadonlyArray2<'py, f32>,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let view = observations.as_array();
        let policy = &self.loaded.policy;
        let mut actions = Array2::<f32>::zeros((view.nrows(), policy.action_size()));
        let run = || match view.as_slice() {
            Some(rows) if view.ncols() == policy.observation_size() => {
                let out = actions.as_slice_mut().expect("a fresh array is contiguous");
                act_in_one_batch(policy, rows, view.nrows(), out)
            }
            _ => act_row_by_row(policy, view, &mut actions),
        };
        py.allow_threads(run).map_err(FmuError::new_err)?;
        Ok(PyArray2::from_owned_array(py, actions))
    }
}

/// `policy.act_batch` over `rows` contiguous observations into `actions`; the first refused
/// row's error as `act_row_by_row` words it.
fn act_in_one_batch(
    policy: &policy_runtime::Policy,
    observations: &[f32],
    rows: usize,
    actions: &mut [f32],
) -> Result<(), String> {
    let batch = policy_runtime::Batch {
        rows,
        observation_stride: policy.observation_size(),
        action_stride: policy.action_size(),
    };
    policy
        .act_batch(observations, actions, batch)
        .map_err(|e| format!("row {}: {}", e.row, e.error))
}

/// `policy.act` on each row of `observations` (any layout or width) into `actions`.
fn act_row_by_row(
    policy: &policy_runtime::Policy,
    observations: numpy::ndarray::ArrayView2<f32>,
    actions: &mut Array2<f32>,
) -> Result<(), String> {
    let rows = observations.rows().into_iter().zip(actions.rows_mut());
    for (i, (observation, mut action)) in rows.enumerate() {
        let observation = observation.to_vec();
        let out = action
            .as_slice_mut()
            .expect("a row of a fresh array is contiguous");
        policy
            .act(&observation, out)
            .map_err(|e| format!("row {i}: {e}"))?;
    }
    Ok(())
}

/// The module `fmu_sac._native`.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Env>()?;
    m.add_class::<VecEnv>()?;
    m.add_class::<Policy>()?;
    m.add("FmuError", m.py().get_type::<FmuError>())?;
    Ok(())
}
