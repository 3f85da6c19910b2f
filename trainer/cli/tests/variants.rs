//! The report's variants and ablations train end to end on the real Pendulum FMU: SAC 2018
//! (value network, fixed temperature), the single critic, and non-stochastic acting.

mod common;
use common::{fit, fit_failure, scratch, SHORT_RUN};

/// 200 updates after the warm-up, a losses.csv row every 10.
const SHORT: &[&str] = &["--total-steps", "500", "--log-interval", "10"];

/// A short run into `run` with `flags`.
fn short(run: &std::path::Path, flags: &[&str]) {
    fit(run, &[SHORT_RUN, SHORT, flags].concat());
}

/// Every losses.csv row: (critic, actor, value, temperature, alpha, entropy) as written.
fn loss_rows(run: &std::path::Path) -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(run.join("losses.csv")).unwrap();
    text.lines()
        .skip(1)
        .map(|l| l.split(',').skip(1).map(str::to_string).collect())
        .collect()
}

#[test]
fn sac2018_logs_a_value_loss_and_keeps_alpha_fixed() {
    let dir = scratch();
    let run = dir.path().join("sac2018");
    short(&run, &["--algorithm", "sac2018", "--alpha", "0.2"]);
    let rows = loss_rows(&run);
    assert_eq!(rows.len(), 20, "one row per 10 updates");
    for row in rows {
        let value: f64 = row[2].parse().expect("value loss logged");
        assert!(value.is_finite());
        assert!(row[3].is_empty(), "no temperature loss with a fixed alpha");
        assert_eq!(row[4], "0.2");
    }
}

#[test]
fn single_critic_and_mean_actions_train_and_learn_alpha() {
    let dir = scratch();
    for (name, flags) in [
        ("single", &["--critics", "1"][..]),
        ("mean", &["--mean-actions"][..]),
    ] {
        let run = dir.path().join(name);
        short(&run, flags);
        let rows = loss_rows(&run);
        let alphas: Vec<f64> = rows.iter().map(|r| r[4].parse().unwrap()).collect();
        assert!(alphas.iter().all(|a| a.is_finite() && *a > 0.0));
        assert!(
            alphas.last() < alphas.first(),
            "{name}: alpha did not move: {alphas:?}"
        );
        assert!(
            rows.iter().all(|r| r[2].is_empty()),
            "{name}: no value network in sac"
        );
    }
}

#[test]
fn bad_configuration_is_refused_with_the_field_name() {
    let dir = scratch();
    for (flags, expected) in [
        (vec!["--set", "batch_sise=3"], "batch_sise"),
        (vec!["--critics", "3"], "critics must be 1 or 2"),
        (vec!["--algorithm", "sac2018"], "fixed temperature"),
        (vec!["--alpha", "hot"], "alpha must be"),
        (vec!["--algorithm", "sac2019"], "unknown variant `sac2019`"),
    ] {
        let stderr = fit_failure(&dir.path().join("bad"), &flags);
        assert!(stderr.contains(expected), "{flags:?}: {stderr}");
    }
}
