//! A Model Exchange FMU (fmu-env's tests/c/oscillator.c) through `trainer inspect`, a short `trainer
//! fit` with evaluations, `export` by each lever over the evaluated actors, and `eval`; a broken one
//! (NaN derivatives) through `trainer eval`, its error naming the model and the time.

mod common;
#[path = "../../fmu-env/tests/common/mod.rs"]
mod test_fmus;

use common::{fit_command, scratch, succeeds, trainer};

#[test]
fn inspect_fit_export_by_each_lever_and_eval_a_model_exchange_fmu() {
    let dir = scratch();
    let fmu_path = test_fmus::model_exchange2(dir.path(), "oscillator", "oscillator", &[]);
    let fmu = fmu_path.to_str().unwrap();
    let inspect = String::from_utf8(trainer(&["inspect", fmu]).stdout).unwrap();
    for expected in [
        "  interface      ModelExchange",
        "  solver         esdirk34",
    ] {
        assert!(
            inspect.contains(expected),
            "missing `{expected}` in\n{inspect}"
        );
    }
    let run = dir.path().join("run");
    let run_str = run.to_str().unwrap();
    let steps = [
        "--warmup-steps",
        "200",
        "--total-steps",
        "500",
        "--eval-interval",
        "100",
        "--set",
        "eval_episodes=2",
    ];
    succeeds(&mut fit_command(&fmu_path, &run, &steps));
    let actors: Vec<_> = std::fs::read_dir(run.join("actors")).unwrap().collect();
    assert_eq!(actors.len(), 5, "one actor per evaluation");
    for (lever, sidecar_key) in [
        (
            &["--checkpoint", "robust"][..],
            "\"checkpoint\": \"robust\"",
        ),
        (
            &["--checkpoint", "best", "--average", "3"][..],
            "\"averaged_steps\": [",
        ),
    ] {
        let out = dir.path().join("lever.fpol");
        let out_str = out.to_str().unwrap();
        trainer(&[&["export", run_str, "-o", out_str][..], lever].concat());
        let sidecar = std::fs::read_to_string(out.with_extension("json")).unwrap();
        assert!(sidecar.contains(sidecar_key), "{sidecar}");
        let eval =
            String::from_utf8(trainer(&["eval", out_str, fmu, "--episodes", "2", "--json"]).stdout)
                .unwrap();
        assert!(eval.contains("\"length\":200"), "{eval}");
    }
}

#[test]
fn a_model_exchange_failure_names_the_model_and_the_time() {
    let dir = scratch();
    let good = test_fmus::model_exchange2(dir.path(), "time_events", "good", &[]);
    let broken =
        test_fmus::model_exchange2(dir.path(), "time_events", "broken", &["NAN_DERIVATIVES"]);
    let run = dir.path().join("run");
    let steps = [
        "--warmup-steps",
        "50",
        "--total-steps",
        "60",
        "--eval-interval",
        "0",
    ];
    succeeds(&mut fit_command(&good, &run, &steps));
    trainer(&["export", run.to_str().unwrap()]);
    let policy = run.join("policy.bin");
    let error = common::failure(&["eval", policy.to_str().unwrap(), broken.to_str().unwrap()]);
    assert!(
        error.contains("TimeEvents (Model Exchange) at t = 0.5"),
        "{error}"
    );
    assert!(
        error.contains("derivative of continuous state 0 is NaN"),
        "{error}"
    );
}
