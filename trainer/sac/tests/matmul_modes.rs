//! Every product mode this machine runs gives the same bits for the same seed, with 1 or 2
//! threads, and across a checkpoint; the modes give different runs (the mode is really used).
//! The environment is a small deterministic system written here (the sac crate knows no FMI;
//! `trainer/cli/tests` run the same checks on the real Pendulum FMU).

use sac::{Config, Environment, Matmul, Outcome, Trainer};

/// A damped point mass pushed by the action, rewarded for staying near the origin; episodes of
/// 40 steps, the initial state set by the seed.
struct PointMass {
    state: [f32; 2],
    steps: u32,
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
        let v = 0.9 * v + 0.1 * action[0];
        self.state = [x + 0.1 * v, v];
        self.steps += 1;
        Ok(())
    }
    fn finish_step(&mut self) -> Result<Outcome, Self::Error> {
        let [x, v] = self.state;
        Ok(Outcome {
            observation: self.observation(),
            reward: -(x * x + 0.1 * v * v) as f64,
            terminated: false,
            truncated: self.steps >= 40,
        })
    }
}

impl PointMass {
    fn new() -> PointMass {
        PointMass {
            state: [0.0; 2],
            steps: 0,
        }
    }
    fn observation(&self) -> Vec<f32> {
        let [x, v] = self.state;
        vec![x, v, x * v]
    }
}

/// The modes this machine runs (f32 always; bf16 and bf16x3 with AMX-BF16).
fn modes() -> Vec<Matmul> {
    let mut modes = vec![Matmul::F32];
    match Matmul::Bf16.kernel() {
        Ok(_) => modes.extend([Matmul::Bf16, Matmul::Bf16x3]),
        Err(e) => eprintln!("bf16 and bf16x3 not checked: {e}"),
    }
    modes
}

fn config(matmul: Matmul, threads: usize) -> Config {
    Config {
        seed: 3,
        total_steps: 160,
        warmup_steps: 60,
        buffer_size: 1000,
        hidden: vec![40, 40],
        batch_size: 48,
        eval_interval: 0,
        threads,
        matmul,
        ..Config::default()
    }
}

/// The bits of every parameter of the policy and of each step's losses, after a run that is
/// checkpointed and resumed (through a file) at `pause_at` if given.
fn run(matmul: Matmul, threads: usize, pause_at: Option<u64>) -> Vec<u32> {
    let mut trainer = Trainer::new(config(matmul, threads), 3, 1);
    assert_eq!(
        trainer.config.matmul,
        matmul.resolved(),
        "the run records its mode"
    );
    let mut env = PointMass::new();
    let mut bits = vec![];
    while !trainer.finished() {
        if Some(trainer.steps()) == pause_at {
            let dir = std::env::temp_dir().join(format!(
                "sac-modes-{}-{matmul}-{threads}",
                std::process::id()
            ));
            std::fs::create_dir_all(&dir).unwrap();
            let path = dir.join("checkpoint.bin");
            trainer.save(&path).unwrap();
            trainer = Trainer::load(&path).unwrap();
            std::fs::remove_dir_all(&dir).unwrap();
            env = PointMass::new();
            trainer.restore_environment(&mut env).unwrap();
        }
        let report = trainer.step(&mut env).unwrap();
        if let Some(l) = report.losses {
            bits.extend([l.critic, l.actor, l.alpha, l.entropy].map(f32::to_bits));
        }
    }
    let params = &trainer.agent().actor().network().params;
    bits.extend(params.iter().map(|p| p.to_bits()));
    bits
}

#[test]
fn each_mode_gives_the_same_bits_across_threads_and_resume() {
    let mut runs = vec![];
    for matmul in modes() {
        let once = run(matmul, 1, None);
        assert_eq!(
            once,
            run(matmul, 1, None),
            "{matmul}: same seed, other bits"
        );
        assert_eq!(
            once,
            run(matmul, 2, None),
            "{matmul}: 2 threads changed the bits"
        );
        assert_eq!(
            once,
            run(matmul, 1, Some(97)),
            "{matmul}: resuming changed the bits"
        );
        runs.push((matmul, once));
    }
    for (i, (a, bits_a)) in runs.iter().enumerate() {
        for (b, bits_b) in &runs[i + 1..] {
            assert_ne!(bits_a, bits_b, "{a} and {b} gave the same run");
        }
    }
}

#[test]
fn auto_is_recorded_as_the_mode_it_stands_for() {
    let trainer = Trainer::new(config(Matmul::Auto, 1), 3, 1);
    assert_eq!(trainer.config.matmul, Matmul::F32);
    assert!(trainer.config.to_toml().contains("matmul = \"f32\""));
}
