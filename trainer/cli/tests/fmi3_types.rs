//! An FMI 3.0 FMU with Float32, every integer type and arrays (tests/c/types_fmi3.c of fmu-env),
//! through `trainer inspect` and a short `trainer fit`, `export` and `eval`.

mod common;
#[path = "../../fmu-env/tests/common/mod.rs"]
mod test_fmus;

use common::{fit_command, scratch, succeeds, trainer, SHORT_RUN};

#[test]
fn inspect_fit_export_and_eval_an_fmi3_fmu_of_every_type() {
    let dir = scratch();
    let fmu_path = test_fmus::types3(dir.path(), None);
    let fmu = fmu_path.to_str().unwrap();
    let inspect = String::from_utf8(trainer(&["inspect", fmu]).stdout).unwrap();
    for expected in [
        "Float64[2]",
        "UInt64",
        "action 0       u[0] in [-1, 1]",
        "action 2       f in [-2, 2]",
        "observation 1   x32",
        "observation 9   u64",
        "observation 12  xs[2]",
    ] {
        assert!(
            inspect.contains(expected),
            "missing `{expected}` in\n{inspect}"
        );
    }

    let run = dir.path().join("run");
    let run_str = run.to_str().unwrap();
    // 50 updates after the warm-up
    let steps = [SHORT_RUN, &["--total-steps", "350"]].concat();
    succeeds(&mut fit_command(&fmu_path, &run, &steps));
    let record = std::fs::read_to_string(run.join("environment.toml")).unwrap();
    for expected in [
        r#"observation_names = ["x", "x32", "i8", "i16", "i32", "i64", "u8", "u16", "u32", "u64", "xs[0]", "xs[1]", "xs[2]"]"#,
        r#"action_names = ["u[0]", "u[1]", "f"]"#,
    ] {
        assert!(
            record.contains(expected),
            "missing `{expected}` in\n{record}"
        );
    }
    trainer(&["export", run_str]);
    let policy = run.join("policy.bin");
    let eval = String::from_utf8(
        trainer(&[
            "eval",
            policy.to_str().unwrap(),
            fmu,
            "--episodes",
            "2",
            "--json",
        ])
        .stdout,
    )
    .unwrap();
    assert!(eval.contains("\"length\":20"), "{eval}");
}
