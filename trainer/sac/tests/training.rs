//! The training loop's bits on the toy task of `common`: a run resumed from a checkpoint (at an
//! episode's end, mid-episode, during warm-up) ends in the same checkpoint bytes as the run
//! that never stopped; the seed decides the run; an evaluation leaves training untouched;
//! damaged checkpoints and environments that replay differently are refused.

mod common;

use common::{checkpoint, train, PointMass};
use sac::training::RestoreError;
use sac::{Algorithm, Alpha, CheckpointError, Config, Trainer};

fn config(seed: u64) -> Config {
    Config {
        seed,
        total_steps: 150,
        warmup_steps: 50,
        buffer_size: 1000,
        hidden: vec![24, 24],
        batch_size: 32,
        eval_interval: 0,
        ..Config::default()
    }
}

/// The variants: SAC, SAC 2018, and SAC with one critic acting with tanh(μ).
fn variants() -> [Config; 3] {
    [
        config(3),
        Config {
            algorithm: Algorithm::Sac2018,
            alpha: Alpha::Fixed(0.2),
            ..config(3)
        },
        Config {
            critics: 1,
            stochastic_acting: false,
            ..config(3)
        },
    ]
}

#[test]
fn a_resumed_run_ends_in_the_same_bits_as_one_that_never_stopped() {
    for config in variants() {
        let whole = train(config.clone(), None);
        let (_, whole_bytes) = checkpoint(&whole.trainer);
        // 80: an episode's end (40 steps each); 97: mid-episode; 30: during warm-up
        for pause in [80, 97, 30] {
            let resumed = train(config.clone(), Some(pause));
            let what = format!(
                "{:?}, {} critics, resumed at {pause}",
                config.algorithm, config.critics
            );
            assert_eq!(resumed.losses, whole.losses, "{what}: losses");
            assert!(
                checkpoint(&resumed.trainer).1 == whole_bytes,
                "{what}: final state"
            );
        }
    }
}

fn run_bits(config: Config) -> Vec<u32> {
    common::bits(train(config, None))
}

#[test]
fn the_seed_decides_the_bits() {
    for config in variants() {
        let bits = run_bits(config.clone());
        assert_eq!(
            bits,
            run_bits(config.clone()),
            "{:?}: same seed, other bits",
            config.algorithm
        );
        let other = Config {
            seed: 4,
            ..config.clone()
        };
        assert_ne!(
            bits,
            run_bits(other),
            "{:?}: seeds 3 and 4 gave the same run",
            config.algorithm
        );
    }
}

#[test]
fn an_evaluation_leaves_the_training_untouched() {
    let mut trainer = Trainer::new(config(3), common::OBS_DIM, common::ACTION_DIM);
    let mut env = PointMass::new(0.1);
    while !trainer.finished() {
        if trainer.steps() == 97 {
            let returns = trainer.evaluate(&mut PointMass::new(0.1), 2).unwrap();
            assert_eq!(returns.len(), 2);
            assert!(
                returns.iter().all(|r| r.is_finite() && *r <= 0.0),
                "{returns:?}"
            );
        }
        trainer.step(&mut env).unwrap();
    }
    let (_, bytes) = checkpoint(&trainer);
    assert!(bytes == checkpoint(&train(config(3), None).trainer).1);
}

#[test]
fn damaged_checkpoints_are_refused_with_the_reason() {
    let trainer = Trainer::new(config(3), common::OBS_DIM, common::ACTION_DIM);
    let (path, bytes) = checkpoint(&trainer);
    let refusal = |damaged: &[u8]| {
        std::fs::write(&path, damaged).unwrap();
        match Trainer::load(&path) {
            Err(CheckpointError::Format { reason, .. }) => reason,
            other => panic!("loaded or failed otherwise: {:?}", other.map(|_| ())),
        }
    };
    assert!(refusal(b"not a checkpoint").contains("bad magic"));
    let mut longer = bytes.clone();
    longer.extend([0, 0, 0]);
    assert!(refusal(&longer).contains("3 trailing bytes"));
    assert!(!refusal(&bytes[..bytes.len() - 1]).is_empty());
    std::fs::remove_file(&path).unwrap();
    let missing = Trainer::load(&path).map(|_| ());
    assert!(
        matches!(missing, Err(CheckpointError::Io { .. })),
        "{missing:?}"
    );
}

#[test]
fn an_environment_that_replays_differently_is_detected() {
    let mut trainer = Trainer::new(config(3), common::OBS_DIM, common::ACTION_DIM);
    let mut env = PointMass::new(0.1);
    for _ in 0..57 {
        trainer.step(&mut env).unwrap();
    }
    let trainer = common::reload(&trainer);
    trainer
        .restore_environment(&mut PointMass::new(0.1))
        .unwrap();
    match trainer.restore_environment(&mut PointMass::new(0.2)) {
        Err(RestoreError::Diverged { .. }) => {}
        other => panic!("{:?}", other.map_err(|e| e.to_string())),
    }
}
