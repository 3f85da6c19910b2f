//! `trainer curves` on real run folders of the Pendulum FMU: the table holds each run's
//! evaluation and running mean at the asked steps (the numbers of its evals.csv), the PNG is
//! drawn, and a folder without logs is refused by name.

mod common;
use common::{failure, fit, scratch, trainer};

#[test]
fn curves_tabulate_and_draw_runs_and_refuse_a_folder_without_logs() {
    let dir = scratch();
    let runs: Vec<_> = ["a", "b"].iter().map(|n| dir.path().join(n)).collect();
    for (seed, run) in ["1", "2"].iter().zip(&runs) {
        let args = [
            "--warmup-steps",
            "300",
            "--eval-interval",
            "400",
            "--set",
            "eval_episodes=2",
        ];
        fit(
            run,
            &[&args[..], &["--seed", seed, "--total-steps", "800"]].concat(),
        );
    }
    let png = dir.path().join("curves.png");
    let (a, b, out) = (
        runs[0].to_str().unwrap(),
        runs[1].to_str().unwrap(),
        png.to_str().unwrap(),
    );
    let stdout =
        String::from_utf8(trainer(&["curves", a, b, "--at", "400,800,1200", "--out", out]).stdout)
            .unwrap();
    let evals = std::fs::read_to_string(runs[0].join("evals.csv")).unwrap();
    let at_800: Vec<f64> = evals
        .lines()
        .find(|l| l.starts_with("800,"))
        .unwrap()
        .split(',')
        .map(|v| v.parse().unwrap())
        .collect();
    let row = stdout
        .lines()
        .find(|l| l.starts_with("| a |"))
        .expect("a row for run a");
    let cells: Vec<&str> = row.split('|').map(str::trim).collect();
    assert!(
        cells[3].starts_with(&format!("{:.1} ± {:.1} / ", at_800[1], at_800[2])),
        "{row}"
    );
    assert_eq!(
        cells[4], "",
        "a step the run has not reached is blank: {row}"
    );
    assert!(stdout.lines().any(|l| l.starts_with("| b |")), "{stdout}");
    assert!(
        std::fs::metadata(&png).unwrap().len() > 1000,
        "the PNG is drawn"
    );
    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let stderr = failure(&["curves", a, empty.to_str().unwrap()]);
    assert!(
        stderr.contains("run folder") && stderr.contains("evals.csv"),
        "{stderr}"
    );
}
