//! SAC learns Pendulum through the FMU: the deterministic policy's mean return over 10
//! evaluation episodes is at least -200 after 10k steps with a fixed seed (SB3 2.9.2, same
//! settings, on gymnasium's Pendulum-v1: -137 +- 75 after 10k steps).

mod common;
use common::{fit, scratch};

#[test]
fn pendulum_reaches_minus_200_within_10k_steps() {
    let dir = scratch();
    let run = dir.path().join("pendulum");
    let flags = ["--total-steps", "10000", "--warmup-steps", "1000", "--eval-interval", "10000", "--seed", "0"];
    fit(&run, &flags);
    let evals = std::fs::read_to_string(run.join("evals.csv")).unwrap();
    let last = evals.lines().last().unwrap();
    let fields: Vec<&str> = last.split(',').collect();
    assert_eq!(fields[0], "10000", "no evaluation at step 10000: {evals}");
    let mean: f64 = fields[1].parse().unwrap();
    assert!(mean >= -200.0, "mean evaluation return {mean} < -200 after 10k steps ({last})");
    assert!(run.join("learning_curve.png").is_file());
}
