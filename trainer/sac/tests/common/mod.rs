//! The toy environment of the sac crate's tests: a tiny deterministic continuous-control task
//! written here (the crate knows no FMI; `trainer/cli/tests` run the real Pendulum FMU).

use sac::{Config, Environment, Outcome, Trainer};
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};

/// A damped point mass pushed by the action, rewarded for staying near the origin: episodes of
/// 40 steps, ending early (terminated) if it leaves [-1.5, 1.5]; the initial position is set by
/// the seed. `push` is how hard the action pushes (0.1 unless an environment should differ).
pub struct PointMass {
    state: [f32; 2],
    steps: u32,
    push: f32,
}

/// Observations: position, velocity and their product.
pub const OBS_DIM: usize = 3;
/// One action: the push.
pub const ACTION_DIM: usize = 1;

impl PointMass {
    /// The task, pushed with gain `push`.
    pub fn new(push: f32) -> PointMass {
        PointMass {
            state: [0.0; 2],
            steps: 0,
            push,
        }
    }

    fn observation(&self) -> Vec<f32> {
        let [x, v] = self.state;
        vec![x, v, x * v]
    }
}

impl Environment for PointMass {
    type Error = std::convert::Infallible;

    fn reset(&mut self, seed: u64) -> Result<Vec<f32>, Self::Error> {
        let x = (seed % 17) as f32 / 8.5 - 1.0;
        self.state = [x, 0.0];
        self.steps = 0;
        Ok(self.observation())
    }

    fn start_step(&mut self, action: &[f32]) -> Result<(), Self::Error> {
        let [x, v] = self.state;
        let v = 0.9 * v + self.push * action[0];
        self.state = [x + 0.1 * v, v];
        self.steps += 1;
        Ok(())
    }

    fn finish_step(&mut self) -> Result<Outcome, Self::Error> {
        let [x, v] = self.state;
        Ok(Outcome {
            observation: self.observation(),
            reward: -(x * x + 0.1 * v * v) as f64,
            terminated: x.abs() > 1.5,
            truncated: self.steps >= 40,
        })
    }
}

/// What a training run leaves: the bits of every update's losses, and the trainer at the end.
pub struct Run {
    /// `Losses` of each step that updated, field by field (`value`, `temperature`: 0 if absent).
    pub losses: Vec<u32>,
    /// The trainer after the last step.
    pub trainer: Trainer,
}

/// Trains `config` on `PointMass::new(0.1)` until `total_steps`; at step `pause_at`, if given,
/// the trainer goes through a checkpoint file into a fresh one, with a fresh environment
/// restored to the interrupted episode.
pub fn train(config: Config, pause_at: Option<u64>) -> Run {
    let mut trainer = Trainer::new(config, OBS_DIM, ACTION_DIM);
    let mut env = PointMass::new(0.1);
    let mut losses = vec![];
    while !trainer.finished() {
        if Some(trainer.steps()) == pause_at {
            trainer = reload(&trainer);
            env = PointMass::new(0.1);
            trainer.restore_environment(&mut env).unwrap();
        }
        let report = trainer.step(&mut env).unwrap();
        if let Some(l) = report.losses {
            let (value, temperature) = (l.value.unwrap_or(0.0), l.temperature.unwrap_or(0.0));
            let fields = [l.critic, l.actor, value, temperature, l.alpha, l.entropy];
            losses.extend(fields.map(f32::to_bits));
        }
    }
    Run { losses, trainer }
}

/// The bits of a run that do not hold its configuration: every update's losses, then the policy.
pub fn bits(run: Run) -> Vec<u32> {
    let params = &run.trainer.agent().actor().network().params;
    let mut bits = run.losses;
    bits.extend(params.iter().map(|p| p.to_bits()));
    bits
}

/// A checkpoint file's path, unique in this process, and the bytes `trainer` saves there.
pub fn checkpoint(trainer: &Trainer) -> (PathBuf, Vec<u8>) {
    static FILES: AtomicUsize = AtomicUsize::new(0);
    let n = FILES.fetch_add(1, Ordering::Relaxed);
    let path = std::env::temp_dir().join(format!("sac-test-{}-{n}.bin", std::process::id()));
    trainer.save(&path).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    (path, bytes)
}

/// `trainer` saved and loaded back (the file removed).
pub fn reload(trainer: &Trainer) -> Trainer {
    let (path, _) = checkpoint(trainer);
    let loaded = Trainer::load(&path).unwrap();
    std::fs::remove_file(&path).unwrap();
    loaded
}
