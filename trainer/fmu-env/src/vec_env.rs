//! [`VecEnv`]: n [`FmuEnv`]s stepped in parallel, each created on and living in its own worker
//! thread (FMU instances are not `Send`); commands and results travel over channels.
//!
//! Each instance sees exactly the calls it would see if stepped alone, so results are
//! bit-identical to stepping n `FmuEnv`s one by one.
//!
//! Failure policy, env side: when an instance's step fails recoverably (an FMI error status or a
//! non-finite output), the worker re-creates the instance at once and answers a [`Step`] with
//! `truncated = true`, `failure = Some(reason)` and the last good observation; the learner must
//! not store that transition and resets that instance. Unrecoverable errors are returned as
//! [`EnvError::Worker`], naming the instance, when there is more than one (with one, as they are).

use std::path::Path;
use std::sync::mpsc::{channel, Receiver, Sender};
use std::thread::JoinHandle;

use crate::binding::Binding;
use crate::env::{EnvSpec, EnvStats, FmuEnv, Step};
use crate::EnvError;

enum Command {
    Reset(u64),
    Step(Action),
    Stats,
}

/// What one instance does in [`VecEnv::advance`].
#[derive(Debug, Clone, PartialEq)]
pub enum Order {
    /// A step with these input values, in FMU units.
    Step(Vec<f64>),
    /// A reset with this seed.
    Reset(u64),
}

/// What one instance is stepped with.
enum Action {
    /// In [-1, 1], scaled onto the input ranges ([`FmuEnv::step`]).
    Normalised(Vec<f32>),
    /// In FMU units, set as given ([`FmuEnv::step_inputs`]).
    Inputs(Vec<f64>),
}

enum Reply {
    Observation(Result<Vec<f32>, EnvError>),
    Step(Result<Step, EnvError>),
    Stats(EnvStats),
}

/// `source` as the error of instance `index` of `n`: tagged with the instance when there are
/// several (with one, the tag would only name an internal).
fn tag(n: usize, index: usize, source: EnvError) -> EnvError {
    if n == 1 {
        return source;
    }
    EnvError::Worker {
        index,
        error: Box::new(source),
    }
}

struct Worker {
    commands: Sender<Command>,
    replies: Receiver<Reply>,
    thread: JoinHandle<()>,
}

/// n FMU instances behind one vectorised API. `Send`, unlike [`FmuEnv`].
pub struct VecEnv {
    workers: Vec<Worker>,
    spec: EnvSpec,
    stepping: bool,
}

impl VecEnv {
    /// Loads `n` instances of the FMU, each on its own thread (each with its own extracted copy).
    pub fn new(fmu: &Path, binding: Option<&Binding>, n: usize) -> Result<VecEnv, EnvError> {
        if n == 0 {
            return Err(EnvError::Usage(
                "a VecEnv needs at least one instance".into(),
            ));
        }
        let mut workers = Vec::with_capacity(n);
        let mut spec = None;
        for index in 0..n {
            let (commands, command_rx) = channel();
            let (reply_tx, replies) = channel();
            let (ready_tx, ready_rx) = channel();
            let fmu = fmu.to_owned();
            let binding = binding.cloned();
            let thread = std::thread::Builder::new()
                .name(format!("fmu-env-{index}"))
                .spawn(move || match FmuEnv::load(&fmu, binding.as_ref()) {
                    Ok(env) => {
                        // The receiver lives until this send is answered; ignore a vanished one.
                        let _ = ready_tx.send(Ok(env.spec().clone()));
                        serve(env, command_rx, reply_tx);
                    }
                    Err(e) => {
                        let _ = ready_tx.send(Err(e));
                    }
                })
                .map_err(|e| EnvError::Usage(format!("cannot start worker thread: {e}")))?;
            let loaded = ready_rx.recv().unwrap_or(Err(EnvError::WorkerGone(index)));
            workers.push(Worker {
                commands,
                replies,
                thread,
            });
            let loaded = loaded.map_err(|source| tag(n, index, source))?;
            spec.get_or_insert(loaded);
        }
        Ok(VecEnv {
            workers,
            spec: spec.expect("n > 0 instances were loaded"),
            stepping: false,
        })
    }

    /// Number of instances.
    pub fn len(&self) -> usize {
        self.workers.len()
    }

    /// Always false: a VecEnv has at least one instance.
    pub fn is_empty(&self) -> bool {
        self.workers.is_empty()
    }

    /// The shape shared by all instances.
    pub fn spec(&self) -> &EnvSpec {
        &self.spec
    }

    /// Resets every instance, instance i with `seeds[i]`.
    pub fn reset(&mut self, seeds: &[u64]) -> Result<Vec<Vec<f32>>, EnvError> {
        self.check_idle()?;
        self.check_len(seeds.len(), "seeds")?;
        for (worker, &seed) in self.workers.iter().zip(seeds) {
            worker.send(Command::Reset(seed));
        }
        self.collect(|reply| match reply {
            Reply::Observation(result) => Some(result),
            _ => None,
        })
    }

    /// Resets instance `index` only (after its episode ended or failed).
    pub fn reset_at(&mut self, index: usize, seed: u64) -> Result<Vec<f32>, EnvError> {
        self.check_idle()?;
        let worker = self.workers.get(index).ok_or_else(|| {
            EnvError::Usage(format!("no instance {index} in a VecEnv of {}", self.len()))
        })?;
        worker.send(Command::Reset(seed));
        match worker.replies.recv() {
            Ok(Reply::Observation(result)) => {
                result.map_err(|source| tag(self.len(), index, source))
            }
            _ => Err(EnvError::WorkerGone(index)),
        }
    }

    /// Steps every instance, instance i with `actions[i]`, and waits for all.
    pub fn step(&mut self, actions: &[Vec<f32>]) -> Result<Vec<Step>, EnvError> {
        self.step_async(actions)?;
        self.step_wait()
    }

    /// Starts a step of every instance and returns at once.
    pub fn step_async(&mut self, actions: &[Vec<f32>]) -> Result<(), EnvError> {
        self.check_idle()?;
        self.check_len(actions.len(), "actions")?;
        for (worker, action) in self.workers.iter().zip(actions) {
            worker.send(Command::Step(Action::Normalised(action.clone())));
        }
        self.stepping = true;
        Ok(())
    }

    /// Instance i steps with `orders[i]`'s input values in FMU units (set as given, as
    /// [`FmuEnv::step_inputs`] does) or resets with its seed, all at once, and waits for all. A
    /// reset comes back as a step with the episode's first observation, reward 0 and both flags
    /// false (gymnasium's next-step autoreset).
    pub fn advance(&mut self, orders: Vec<Order>) -> Result<Vec<Step>, EnvError> {
        self.check_idle()?;
        self.check_len(orders.len(), "orders")?;
        for (worker, order) in self.workers.iter().zip(orders) {
            worker.send(match order {
                Order::Step(inputs) => Command::Step(Action::Inputs(inputs)),
                Order::Reset(seed) => Command::Reset(seed),
            });
        }
        let first_step = |observation| Step {
            observation,
            reward: 0.0,
            terminated: false,
            truncated: false,
            failure: None,
        };
        self.collect(|reply| match reply {
            Reply::Step(result) => Some(result),
            Reply::Observation(result) => Some(result.map(first_step)),
            Reply::Stats(_) => None,
        })
    }

    /// Waits for the step started by [`VecEnv::step_async`].
    pub fn step_wait(&mut self) -> Result<Vec<Step>, EnvError> {
        if !self.stepping {
            return Err(EnvError::Usage("step_wait without step_async".into()));
        }
        self.stepping = false;
        self.collect(|reply| match reply {
            Reply::Step(result) => Some(result),
            _ => None,
        })
    }

    /// Counters of every instance.
    pub fn stats(&mut self) -> Result<Vec<EnvStats>, EnvError> {
        self.check_idle()?;
        for worker in &self.workers {
            worker.send(Command::Stats);
        }
        self.collect(|reply| match reply {
            Reply::Stats(stats) => Some(Ok(stats)),
            _ => None,
        })
    }

    /// Receives one reply per worker (all of them, so the channels stay in step), then returns the
    /// first error, if any, tagged with its instance.
    fn collect<T>(
        &mut self,
        unpack: impl Fn(Reply) -> Option<Result<T, EnvError>>,
    ) -> Result<Vec<T>, EnvError> {
        let n = self.len();
        let replies: Vec<Result<T, EnvError>> = self
            .workers
            .iter()
            .enumerate()
            .map(|(index, worker)| {
                let reply = worker.replies.recv().ok().and_then(&unpack);
                reply
                    .unwrap_or(Err(EnvError::WorkerGone(index)))
                    .map_err(|source| match source {
                        EnvError::WorkerGone(_) => source,
                        source => tag(n, index, source),
                    })
            })
            .collect();
        replies.into_iter().collect()
    }

    fn check_idle(&self) -> Result<(), EnvError> {
        if self.stepping {
            return Err(EnvError::Usage(
                "a step is in flight: call step_wait first".into(),
            ));
        }
        Ok(())
    }

    fn check_len(&self, given: usize, what: &str) -> Result<(), EnvError> {
        if given != self.len() {
            return Err(EnvError::Usage(format!(
                "{given} {what} for a VecEnv of {} instances",
                self.len()
            )));
        }
        Ok(())
    }
}

impl Worker {
    fn send(&self, command: Command) {
        // A worker that is gone shows up as a missing reply, reported by `collect`.
        let _ = self.commands.send(command);
    }
}

impl Drop for VecEnv {
    fn drop(&mut self) {
        for Worker {
            commands, thread, ..
        } in self.workers.drain(..)
        {
            // Closing the command channel ends the worker's loop; a panicked worker is gone already.
            drop(commands);
            let _ = thread.join();
        }
    }
}

/// The worker loop: answers commands until the VecEnv is dropped.
fn serve(mut env: FmuEnv, commands: Receiver<Command>, replies: Sender<Reply>) {
    while let Ok(command) = commands.recv() {
        let reply = match command {
            Command::Reset(seed) => Reply::Observation(env.reset(seed)),
            Command::Step(action) => Reply::Step(step_or_recover(&mut env, &action)),
            Command::Stats => Reply::Stats(env.stats()),
        };
        if replies.send(reply).is_err() {
            return;
        }
    }
}

/// A step; a recoverable failure re-creates the instance and becomes a flagged, truncated step.
fn step_or_recover(env: &mut FmuEnv, action: &Action) -> Result<Step, EnvError> {
    let step = match action {
        Action::Normalised(action) => env.step(action),
        Action::Inputs(inputs) => env.step_inputs(inputs),
    };
    match step {
        Err(failure) if failure.is_recoverable() => {
            env.recover()?;
            Ok(Step {
                observation: env.last_observation().to_vec(),
                reward: 0.0,
                terminated: false,
                truncated: true,
                failure: Some(failure.to_string()),
            })
        }
        result => result,
    }
}
