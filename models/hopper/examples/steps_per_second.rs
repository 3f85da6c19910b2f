//! Control steps per second of the Hopper FMU (random actions, with and without resets),
//! beside pybullet's HopperBulletEnv-v0 measured in the same run.
//!
//! `cargo run --release -p hopper-fmu --example steps_per_second [seconds]`

use fmi2_export::testing::TestInstance;
use fmi2_export::types::Fmi2Status;
use hopper::{vr, Hopper};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;
use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

const DT: f64 = 0.0165;

/// Steps per second for `seconds`, resetting at termination when `resets`.
fn measure(seconds: f64, resets: bool) -> f64 {
    let resources = Path::new(env!("CARGO_MANIFEST_DIR")).join("resources");
    let mut h = TestInstance::<Hopper>::new(Some(&resources)).expect("instantiates");
    let mut rng = Pcg64Mcg::seed_from_u64(0);
    let mut episode = 0;
    assert_eq!(h.initialize(&[(vr::SEED, episode)], &[]), Fmi2Status::Ok);
    let (mut steps, mut k) = (0u64, 0u64);
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs_f64(seconds) {
        for i in 0..3 {
            h.set_real(vr::COMMANDS + i, rng.random_range(-1.0..1.0));
        }
        assert_eq!(h.do_step(k as f64 * DT, DT), Fmi2Status::Ok);
        steps += 1;
        k += 1;
        if resets && h.get_boolean(vr::TERMINATED) {
            episode += 1;
            h.reset();
            h.initialize(&[(vr::SEED, episode)], &[]);
            k = 0;
        }
    }
    steps as f64 / start.elapsed().as_secs_f64()
}

fn pybullet(seconds: f64) -> Option<(f64, f64)> {
    let script =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../benchmarks/pybullet_hopper_steps.py");
    let out = Command::new("python3")
        .arg(script)
        .arg(seconds.to_string())
        .output()
        .ok()?;
    let text = String::from_utf8_lossy(&out.stdout);
    let line = text.lines().find(|l| l.starts_with('{'))?;
    let number = |key: &str| -> Option<f64> {
        let rest = &line[line.find(key)? + key.len() + 3..];
        rest.split([',', '}']).next()?.trim().parse().ok()
    };
    Some((number("with_resets")?, number("without_resets")?))
}

fn main() {
    let seconds: f64 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(3.0);
    let ours = (measure(seconds, true), measure(seconds, false));
    println!("Hopper control steps per second, random actions, {seconds} s each, one thread");
    println!("{:<34} {:>14} {:>16}", "", "with resets", "without resets");
    println!(
        "{:<34} {:>14.0} {:>16.0}",
        "hopper.fmu (in-process FMI calls)", ours.0, ours.1
    );
    match pybullet(seconds) {
        Some(anchor) => {
            println!(
                "{:<34} {:>14.0} {:>16.0}",
                "pybullet HopperBulletEnv-v0", anchor.0, anchor.1
            );
            println!(
                "{:<34} {:>13.1}x {:>15.1}x",
                "ratio",
                ours.0 / anchor.0,
                ours.1 / anchor.1
            );
        }
        None => {
            println!("pybullet anchor unavailable (pip install -r tests/python/requirements.txt)")
        }
    }
}
