//! FMI 3.0 types and arrays, on tests/c/types_fmi3.c: Float32 and every integer type as
//! observations (converted to f32 through f64), Float32 inputs as actions, arrays bound element by
//! element (`u[0]`) or whole by name, an array size given by a structural parameter.

mod common;

use common::types3;
use fmu_env::{Binding, FmuEnv};

/// x0 of the model for `seed`.
fn x0(seed: u64) -> f64 {
    (seed % 1000) as f64 / 1000.0 - 0.5
}

#[test]
fn every_number_type_is_observed_and_float_inputs_are_actions() {
    let dir = tempfile::tempdir().unwrap();
    let mut env = FmuEnv::load(&types3(dir.path(), None), None).unwrap();
    let spec = env.spec().clone();
    assert_eq!(spec.action_names, ["u[0]", "u[1]", "f"]);
    assert_eq!(spec.action_low, [-1.0, -1.0, -2.0]);
    assert_eq!(spec.action_high, [1.0, 1.0, 2.0]);
    let names = [
        "x", "x32", "i8", "i16", "i32", "i64", "u8", "u16", "u32", "u64", "xs[0]", "xs[1]", "xs[2]",
    ];
    assert_eq!(spec.observation_names, names);

    env.reset(250).unwrap();
    // u = (1, 1), f = -2 + (0.5 + 1) / 2 * 4 = 1: x1 = x0 + 0.1 * (1 + 2 + 1).
    let step = env.step(&[1.0, 1.0, 0.5]).unwrap();
    let x = x0(250) + 0.1 * (1.0 + 2.0 * 1.0 + 1.0f32 as f64);
    let steps = 1u64;
    let expected: Vec<f32> = [
        x,
        f64::from(x as f32),
        (10.0 * x).floor(),
        (100.0 * x).floor(),
        (1000.0 * x).floor(),
        -(steps as i64 * 1_000_000_007) as f64,
        (steps % 256) as f64,
        (300 * steps % 65536) as f64,
        (70000 * steps) as f64,
        ((1u64 << 53) + 1 + steps) as f64,
        x,
        2.0 * x,
        3.0 * x,
    ]
    .iter()
    .map(|&v| v as f32)
    .collect();
    assert_eq!(step.observation, expected);
    assert_eq!(step.reward, -x * x);
}

#[test]
fn array_elements_are_bound_one_by_one_and_the_others_keep_their_start() {
    let dir = tempfile::tempdir().unwrap();
    let binding = Binding::from_toml_str(
        r#"
actions = ["u[1]", { name = "f", min = -1.0, max = 1.0 }]
observations = ["u_seen", "f_seen", "xs[2]"]
reward = "xs[1]"
"#,
    )
    .unwrap();
    let mut env = FmuEnv::load(&types3(dir.path(), None), Some(&binding)).unwrap();
    assert_eq!(
        env.spec().observation_names,
        ["u_seen[0]", "u_seen[1]", "f_seen", "xs[2]"]
    );
    env.reset(0).unwrap();
    let step = env.step(&[-1.0, 0.1]).unwrap();
    // u[1] = -1; u[0] is not an action and keeps its start value 0.5.
    assert_eq!(step.observation[..2], [0.5, -1.0]);
    // f: the action scaled to [-1, 1] in f64, set as a Float32.
    let f = (-1.0 + (f64::from(0.1f32) + 1.0) * 0.5 * 2.0) as f32;
    assert_eq!(step.observation[2], f);
    let x = x0(0) + 0.1 * (0.5 - 2.0 + f64::from(f)); // u[0] + 2 u[1] + f
    assert_eq!(step.observation[3], (3.0 * x) as f32);
    assert_eq!(step.reward, 2.0 * x);
}

#[test]
fn array_and_type_errors_name_the_variable() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = types3(dir.path(), None);
    for (toml, expected) in [
        (
            "observations = [\"xs[3]\"]",
            "binding: observation `xs[3]`: `xs` (Float64[3]) has 3 elements, numbered from 0",
        ),
        (
            "observations = [\"x[0]\"]",
            "binding: observation `x[0]`: `x` is not an array (it is an output of type Float64)",
        ),
        (
            "reward = \"xs\"",
            "binding: reward `xs` is an array (Float64[3]); name one element, e.g. `xs[0]`",
        ),
        (
            "actions = [\"x32\"]",
            "binding: action `x32` is an output of type Float32; actions must be float inputs \
             (Real; FMI 3.0: Float64 or Float32, scalars or array elements)",
        ),
        (
            "actions = [\"u[0]\", \"u\"]",
            "binding: action `u[0]` is listed twice",
        ),
    ] {
        let binding = Binding::from_toml_str(toml).unwrap();
        let error = FmuEnv::load(&fmu, Some(&binding)).err().expect(toml);
        assert_eq!(error.to_string(), expected, "{toml}");
    }
}

#[test]
fn inspect_shows_array_sizes_and_the_bound_elements() {
    let dir = tempfile::tempdir().unwrap();
    let inspection = fmu_env::inspect(&types3(dir.path(), None), None).unwrap();
    assert!(inspection.problem.is_none(), "{:?}", inspection.problem);
    let text = inspection.text;
    let row = |name: &str| -> Vec<String> {
        let line = text
            .lines()
            .find(|l| l.split_whitespace().next() == Some(name))
            .unwrap_or_else(|| panic!("no row {name} in\n{text}"));
        line.split_whitespace().map(str::to_owned).collect()
    };
    // the size of `u` is the structural parameter `n`
    assert_eq!(
        row("u"),
        ["u", "input", "Float64[2]", "-1", "1", "0.5", "-0.5"]
    );
    assert_eq!(row("xs")[..3], ["xs", "output", "Float64[3]"]);
    assert_eq!(row("i8")[..3], ["i8", "output", "Int8"]);
    for expected in [
        "action 0       u[0] in [-1, 1]",
        "action 2       f in [-2, 2]",
        "observation 12  xs[2]",
    ] {
        assert!(text.contains(expected), "missing `{expected}` in\n{text}");
    }
}
