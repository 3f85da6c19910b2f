//! The training loop: act, step the environment while the learner updates, store, repeat.

use crate::agent::{Acting, Agent, Losses};
use crate::config::{Config, ConfigError, Matmul, Threads};
use crate::matmul::{use_kernel, Workers};
use crate::replay::{Batch, ReplayBuffer, Transition};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// What the environment reports after one step.
#[derive(Clone, Debug, PartialEq)]
pub struct Outcome {
    /// s'.
    pub observation: Vec<f32>,
    /// r.
    pub reward: f64,
    /// The episode ended in a terminal state: the target does not bootstrap from s'.
    pub terminated: bool,
    /// The episode was cut (time limit): the target still bootstraps from s'.
    pub truncated: bool,
}

/// The learner's view of an environment: actions in [-1, 1]^|A|, observations as f32.
///
/// A step is split in two so that the environment can advance (on its own thread) while the
/// learner takes its gradient step; an environment without threads may do all the work in
/// `finish_step`.
pub trait Environment {
    /// Why a call failed.
    type Error;
    /// Starts an episode; `seed` sets its initial-state noise.
    fn reset(&mut self, seed: u64) -> Result<Vec<f32>, Self::Error>;
    /// Hands the environment an action.
    fn start_step(&mut self, action: &[f32]) -> Result<(), Self::Error>;
    /// Waits for the step started last.
    fn finish_step(&mut self) -> Result<Outcome, Self::Error>;
}

/// One finished episode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EpisodeEnd {
    /// Episodes finished so far, this one included.
    pub index: u64,
    /// Undiscounted return.
    pub ret: f64,
    /// Steps.
    pub length: u64,
    /// Mean return of the last 30 episodes, this one included (the report's curve).
    pub running_mean: f64,
}

/// What one `Trainer::step` did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepReport {
    /// Environment steps taken so far.
    pub step: u64,
    /// The last gradient step's measurements, if learning has started.
    pub losses: Option<Losses>,
    /// The episode that this step ended, if any.
    pub episode: Option<EpisodeEnd>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
struct Episode {
    obs: Vec<f32>,
    ret: f64,
    length: u64,
    /// The actions taken so far, to bring a fresh environment back to this point on resume.
    actions: Vec<f32>,
}

/// Why an environment could not be brought back to a checkpoint's mid-episode state.
#[derive(Debug, thiserror::Error)]
pub enum RestoreError<E> {
    /// The environment failed.
    #[error(transparent)]
    Env(E),
    /// Replaying the episode's actions did not reproduce its observation.
    #[error("replaying the interrupted episode ({steps} steps) gave another observation: the environment is not deterministic")]
    Diverged {
        /// Steps replayed.
        steps: u64,
    },
}

/// Episodes averaged by the running mean.
pub const RUNNING_MEAN_EPISODES: usize = 30;
/// Seeds of evaluation episodes are `EVAL_SEED_BASE + i`, apart from training episode seeds.
pub const EVAL_SEED_BASE: u64 = 1_000_000_000;
/// An evaluation episode longer than this ends there (for environments without a time limit).
pub const EVAL_MAX_STEPS: u64 = 100_000;

/// The whole state of a run: everything a checkpoint holds.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Trainer {
    /// The effective configuration.
    #[serde(with = "config_as_toml")]
    pub config: Config,
    agent: Agent,
    buffer: ReplayBuffer,
    rng: ChaCha8Rng,
    steps: u64,
    episodes: u64,
    episode: Option<Episode>,
    recent_returns: VecDeque<f64>,
    #[serde(skip)]
    batch: Batch,
    /// The learner's threads (`threads` of them).
    #[serde(skip)]
    workers: Workers,
    /// This session's thread count, once chosen ([`Trainer::choose_threads`]).
    #[serde(skip)]
    threads: Option<usize>,
}

/// Updates per candidate when `threads = "auto"` measures (about a third of a second for
/// Table 1 on one core).
const AUTO_THREAD_UPDATES: usize = 30;

impl Trainer {
    /// A fresh run for an environment with the given dimensions; `config.matmul = "auto"` is
    /// recorded as the mode it stands for.
    pub fn new(mut config: Config, obs_dim: usize, action_dim: usize) -> Trainer {
        config.matmul = config.matmul.resolved();
        let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
        let agent = Agent::new(&config, obs_dim, action_dim, &mut rng);
        let buffer = ReplayBuffer::new(config.buffer_size, obs_dim, action_dim);
        Trainer {
            config,
            agent,
            buffer,
            rng,
            steps: 0,
            episodes: 0,
            episode: None,
            recent_returns: VecDeque::new(),
            batch: Batch::default(),
            workers: Workers::default(),
            threads: None,
        }
    }

    /// Restores buffers a checkpoint does not hold.
    pub(crate) fn after_load(mut self) -> Trainer {
        self.buffer = self.buffer.reserved();
        // A checkpoint without a resolved mode predates the key, when every product was f32.
        if self.config.matmul == Matmul::Auto {
            self.config.matmul = Matmul::F32;
        }
        self
    }

    /// This session's learner threads: `config.threads`, or for `"auto"` the fastest of
    /// [`crate::bench::thread_candidates`] measured now (random transitions: the run's state is
    /// not touched), chosen once per session (a later change of `config.threads` takes effect
    /// at the next session); with each candidate's updates per second when this call measured
    /// them (else empty).
    pub fn choose_threads(&mut self) -> Result<(usize, Vec<(usize, f64)>), ConfigError> {
        if let Some(n) = self.threads {
            return Ok((n, vec![]));
        }
        let chosen = match self.config.threads {
            Threads::Count(n) => (n, vec![]),
            Threads::Auto(_) => {
                let dims = self.buffer.dims();
                crate::bench::fastest_threads(&self.config, dims, AUTO_THREAD_UPDATES)?
            }
        };
        self.threads = Some(chosen.0);
        Ok(chosen)
    }

    /// The learner.
    pub fn agent(&self) -> &Agent {
        &self.agent
    }

    /// Environment steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Whether `config.total_steps` have been taken.
    pub fn finished(&self) -> bool {
        self.steps >= self.config.total_steps
    }

    /// After loading a checkpoint taken mid-episode: resets `env` with that episode's seed and
    /// replays its actions, so that the run continues bit-identically (the environment must be
    /// deterministic, which is checked against the stored observation).
    pub fn restore_environment<E: Environment>(
        &self,
        env: &mut E,
    ) -> Result<(), RestoreError<E::Error>> {
        let Some(episode) = &self.episode else {
            return Ok(());
        };
        let mut obs = env.reset(self.episode_seed()).map_err(RestoreError::Env)?;
        let action_dim = self.agent.actor().action_dim();
        for action in episode.actions.chunks_exact(action_dim) {
            env.start_step(action).map_err(RestoreError::Env)?;
            obs = env.finish_step().map_err(RestoreError::Env)?.observation;
        }
        match obs == episode.obs {
            true => Ok(()),
            false => Err(RestoreError::Diverged {
                steps: episode.length,
            }),
        }
    }

    /// Mean return of the last 30 episodes, if any finished.
    pub fn running_mean(&self) -> Option<f64> {
        let n = self.recent_returns.len();
        (n > 0).then(|| self.recent_returns.iter().sum::<f64>() / n as f64)
    }

    /// Drops the episode under way (after the environment failed); the next step resets.
    pub fn abandon_episode(&mut self) {
        self.episode = None;
    }

    fn episode_seed(&self) -> u64 {
        (self
            .config
            .seed
            .wrapping_mul(1_000_003)
            .wrapping_add(self.episodes))
            % EVAL_SEED_BASE
    }

    /// One environment step, and `gradient_steps` updates once warm-up is over. The update runs
    /// between `start_step` and `finish_step`, on the transitions stored before this step, on
    /// the session's threads ([`Trainer::choose_threads`]) of the trainer's own pool with the
    /// products of `config.matmul` (panics if this machine cannot run it: check
    /// [`Matmul::kernel`] before).
    pub fn step<E: Environment>(&mut self, env: &mut E) -> Result<StepReport, E::Error> {
        if self.episode.is_none() {
            let obs = env.reset(self.episode_seed())?;
            self.episode = Some(Episode {
                obs,
                ret: 0.0,
                length: 0,
                actions: vec![],
            });
        }
        let action = self.action();
        env.start_step(&action)?;
        let losses = match self.warming_up() || self.buffer.is_empty() {
            true => None,
            false => self.learn(),
        };
        let outcome = env.finish_step()?;
        self.steps += 1;
        Ok(StepReport {
            step: self.steps,
            losses,
            episode: self.record(&action, outcome),
        })
    }

    /// Whether this step is one of the warm-up's (uniformly random actions, no updates).
    fn warming_up(&self) -> bool {
        self.steps < self.config.warmup_steps
    }

    /// The action at the episode's current observation: uniform during warm-up, else the agent's.
    fn action(&mut self) -> Vec<f32> {
        if self.warming_up() {
            return (0..self.agent.actor().action_dim())
                .map(|_| self.rng.random_range(-1.0..=1.0))
                .collect();
        }
        let acting = match self.config.stochastic_acting {
            true => Acting::Sampled,
            false => Acting::Mean,
        };
        let obs = &self.episode.as_ref().expect("episode started").obs;
        self.agent.act(obs, acting, &mut self.rng)
    }

    /// `gradient_steps` updates on minibatches of the buffer, on the learner's threads; the
    /// last one's losses.
    fn learn(&mut self) -> Option<Losses> {
        let kernel = self
            .config
            .matmul
            .kernel()
            .unwrap_or_else(|e| panic!("{e}"));
        let (threads, _) = self.choose_threads().unwrap_or_else(|e| panic!("{e}"));
        let Trainer {
            config,
            agent,
            buffer,
            rng,
            batch,
            workers,
            ..
        } = self;
        workers.install(threads, || {
            let _products = use_kernel(kernel);
            let mut losses = None;
            for _ in 0..config.gradient_steps {
                buffer.sample(config.batch_size, rng, batch);
                losses = Some(agent.update(batch, rng));
            }
            losses
        })
    }

    /// Stores the transition of `action` and books the episode; the episode it ended, if any.
    fn record(&mut self, action: &[f32], outcome: Outcome) -> Option<EpisodeEnd> {
        let episode = self.episode.as_mut().expect("episode started");
        self.buffer.push(Transition {
            obs: &episode.obs,
            action,
            reward: outcome.reward as f32,
            next_obs: &outcome.observation,
            terminated: outcome.terminated,
        });
        episode.ret += outcome.reward;
        episode.length += 1;
        episode.actions.extend_from_slice(action);
        episode.obs = outcome.observation;
        if !(outcome.terminated || outcome.truncated) {
            return None;
        }
        let Episode { ret, length, .. } = self.episode.take().expect("episode started");
        self.episodes += 1;
        self.recent_returns.push_back(ret);
        if self.recent_returns.len() > RUNNING_MEAN_EPISODES {
            self.recent_returns.pop_front();
        }
        Some(EpisodeEnd {
            index: self.episodes,
            ret,
            length,
            running_mean: self.running_mean().expect("one episode finished"),
        })
    }

    /// Returns of `episodes` episodes with the deterministic policy tanh(μ(s)), seeds
    /// `EVAL_SEED_BASE + i`; training state (including the RNG) is untouched.
    pub fn evaluate<E: Environment>(
        &mut self,
        env: &mut E,
        episodes: usize,
    ) -> Result<Vec<f64>, E::Error> {
        let mut returns = Vec::with_capacity(episodes);
        let mut actor = self.agent.actor().clone();
        for i in 0..episodes {
            let mut obs = env.reset(EVAL_SEED_BASE + i as u64)?;
            let mut ret = 0.0;
            for _ in 0..EVAL_MAX_STEPS {
                env.start_step(&actor.mean(&obs, 1))?;
                let outcome = env.finish_step()?;
                ret += outcome.reward;
                obs = outcome.observation;
                if outcome.terminated || outcome.truncated {
                    break;
                }
            }
            returns.push(ret);
        }
        Ok(returns)
    }
}

/// The config travels through checkpoints as its TOML text (its `alpha` is "auto" or a number,
/// which a self-describing format is needed for).
mod config_as_toml {
    use crate::config::Config;
    use serde::{de::Error, Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(config: &Config, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&config.to_toml())
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Config, D::Error> {
        Config::from_toml(&String::deserialize(d)?).map_err(D::Error::custom)
    }
}
