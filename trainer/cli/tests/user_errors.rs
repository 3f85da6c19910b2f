//! What a user sees when an FMU or a file does not fit (each error once, naming the file or the
//! variable, with advice that can work), and the binding file a run keeps for `--resume`, `eval`
//! and `export`.

mod common;
#[path = "../../fmu-env/tests/common/mod.rs"]
mod test_fmus;

use common::{failure, pendulum_fmu, scratch, trainer};
use std::path::{Path, PathBuf};
use std::process::Command;
use test_fmus::{description2, first_order2_with, GUID2};

/// The FMI 2.0 first-order test FMU with its only input declared `local`: an FMU without inputs.
fn fmu_without_inputs(dir: &Path) -> PathBuf {
    let description = description2("2.0", GUID2, true).replace(
        r#"name="u" valueReference="0" causality="input""#,
        r#"name="u" valueReference="0" causality="local""#,
    );
    first_order2_with(dir, "no_inputs", &[], &description, &[])
}

const NO_INPUTS: &str = "binding: no actions: the FMU (model `FirstOrder`) has no inputs, and a \
                         controller needs at least one input to drive";

#[test]
fn fit_on_an_fmu_without_inputs_says_a_controller_needs_one() {
    let dir = scratch();
    let fmu = fmu_without_inputs(dir.path());
    let run = dir.path().join("run");
    let stderr = failure(&[
        "fit",
        fmu.to_str().unwrap(),
        "--run-dir",
        run.to_str().unwrap(),
    ]);
    assert_eq!(
        stderr,
        format!("error: load {}: {NO_INPUTS}\n", fmu.display())
    );
}

#[test]
fn inspect_prints_the_variables_before_the_reason_the_binding_failed() {
    let dir = scratch();
    let fmu = fmu_without_inputs(dir.path());
    let output = Command::new(env!("CARGO_BIN_EXE_trainer"))
        .args(["inspect", fmu.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(output.status.code(), Some(1));
    let stdout = String::from_utf8(output.stdout).unwrap();
    assert!(stdout.contains("variables (8)"), "{stdout}");
    assert!(
        stdout
            .lines()
            .any(|l| l.split_whitespace().collect::<Vec<_>>()
                == ["u", "local", "Real", "-3", "1", "0"]),
        "{stdout}"
    );
    assert!(!stdout.contains("binding ("), "{stdout}");
    assert_eq!(
        String::from_utf8(output.stderr).unwrap(),
        format!("error: {NO_INPUTS}\n")
    );
}

#[test]
fn errors_are_printed_once_without_internals() {
    let dir = scratch();
    let fmu = pendulum_fmu();
    let missing = dir.path().join("missing.toml");
    let run = dir.path().join("run");
    let run = run.to_str().unwrap();
    // An I/O error whose cause is also its message's end: said once.
    let stderr = failure(&[
        "fit",
        fmu.to_str().unwrap(),
        "--run-dir",
        run,
        "--binding",
        missing.to_str().unwrap(),
    ]);
    assert_eq!(
        stderr,
        format!(
            "error: cannot read {}: No such file or directory (os error 2)\n",
            missing.display()
        )
    );
    // A refusal inside the FMU's worker thread: no "instance 0", no "Caused by".
    let description = description2("2.0", "{another-guid}", true);
    let wrong_guid = first_order2_with(dir.path(), "wrong_guid", &[], &description, &[]);
    let stderr = failure(&["fit", wrong_guid.to_str().unwrap(), "--run-dir", run]);
    assert_eq!(
        stderr,
        format!(
            "error: load {}: fmi2Instantiate returned NULL: the FMU refused to instantiate (usually a \
             GUID / instantiationToken mismatch between modelDescription.xml, which says \
             `{{another-guid}}`, and the binary)\n",
            wrong_guid.display()
        )
    );
}

/// A binding the pendulum trains with, and without which its runs would not fit: two observations.
const TWO_OBSERVATIONS: &str = "observations = [\"cos_theta\", \"sin_theta\"]\n";

#[test]
fn a_run_keeps_its_binding_for_resume_eval_and_export() {
    let dir = scratch();
    let fmu = pendulum_fmu();
    let fmu = fmu.to_str().unwrap();
    let binding = dir.path().join("two.toml");
    std::fs::write(&binding, TWO_OBSERVATIONS).unwrap();
    let run = dir.path().join("run");
    let run_str = run.to_str().unwrap();
    let short = [
        "--warmup-steps",
        "100",
        "--eval-interval",
        "0",
        "--seed",
        "1",
    ];
    let start = [
        "fit",
        fmu,
        "--run-dir",
        run_str,
        "--total-steps",
        "150",
        "--binding",
        binding.to_str().unwrap(),
    ];
    trainer(&[&start[..], &short[..]].concat());
    assert_eq!(
        std::fs::read_to_string(run.join("binding.toml")).unwrap(),
        TWO_OBSERVATIONS
    );

    // --resume uses the copy; the same file again is fine, another one is refused by name.
    let resume = ["fit", fmu, "--run-dir", run_str, "--resume"];
    trainer(&[&resume[..], &["--total-steps", "200"]].concat());
    trainer(
        &[
            &resume[..],
            &[
                "--total-steps",
                "250",
                "--binding",
                binding.to_str().unwrap(),
            ],
        ]
        .concat(),
    );
    let other = dir.path().join("other.toml");
    std::fs::write(&other, "observations = [\"cos_theta\"]\n").unwrap();
    let stderr = failure(&[&resume[..], &["--binding", other.to_str().unwrap()]].concat());
    assert_eq!(
        stderr,
        format!(
            "error: --resume keeps the run's binding: {} differs from {}, the copy of the one it was started with\n",
            other.display(),
            run.join("binding.toml").display()
        )
    );

    // export --eval-fmu and eval of the exported policy use the run's binding too.
    trainer(&["export", run_str, "--eval-fmu", fmu, "--eval-episodes", "1"]);
    let policy = run.join("policy.bin");
    trainer(&["eval", policy.to_str().unwrap(), fmu, "--episodes", "1"]);
    // An explicit --binding overrides it: the default binding's three observations do not fit.
    let defaults = dir.path().join("defaults.toml");
    std::fs::write(&defaults, "").unwrap();
    let stderr = failure(&[
        "eval",
        policy.to_str().unwrap(),
        fmu,
        "--episodes",
        "1",
        "--binding",
        defaults.to_str().unwrap(),
    ]);
    assert!(stderr.contains("observation"), "{stderr}");
}

#[test]
fn a_run_started_without_a_binding_takes_none_on_resume() {
    let dir = scratch();
    let fmu = pendulum_fmu();
    let fmu = fmu.to_str().unwrap();
    let run = dir.path().join("run");
    let run_str = run.to_str().unwrap();
    trainer(&[
        "fit",
        fmu,
        "--run-dir",
        run_str,
        "--total-steps",
        "120",
        "--warmup-steps",
        "100",
        "--eval-interval",
        "0",
    ]);
    assert!(!run.join("binding.toml").exists());
    let binding = dir.path().join("two.toml");
    std::fs::write(&binding, TWO_OBSERVATIONS).unwrap();
    let stderr = failure(&[
        "fit",
        fmu,
        "--run-dir",
        run_str,
        "--resume",
        "--binding",
        binding.to_str().unwrap(),
    ]);
    assert_eq!(
        stderr,
        format!(
            "error: --resume keeps the run's binding: the run was started without --binding, so {} cannot be added\n",
            binding.display()
        )
    );
}

#[test]
fn a_binding_that_does_not_fit_is_named_with_the_variable() {
    let dir = scratch();
    let fmu = pendulum_fmu();
    let binding = dir.path().join("bogus.toml");
    std::fs::write(&binding, "observations = [\"cos_theta\", \"bogus\"]\n").unwrap();
    let run = dir.path().join("run");
    let stderr = failure(&[
        "fit",
        fmu.to_str().unwrap(),
        "--run-dir",
        run.to_str().unwrap(),
        "--binding",
        binding.to_str().unwrap(),
    ]);
    assert_eq!(
        stderr,
        format!(
            "error: load {} with binding {}: binding: observation `bogus` is not a variable of the \
             FMU (model `Pendulum`)\n",
            fmu.display(),
            binding.display()
        )
    );
}

#[test]
fn a_binding_copy_without_a_checkpoint_is_taken_only_for_the_same_file() {
    let dir = scratch();
    let fmu = pendulum_fmu();
    let fmu = fmu.to_str().unwrap();
    // what a run killed before its first checkpoint leaves
    let run = dir.path().join("run");
    std::fs::create_dir_all(&run).unwrap();
    std::fs::write(run.join("binding.toml"), TWO_OBSERVATIONS).unwrap();
    let run_str = run.to_str().unwrap();
    let short = [
        "--total-steps",
        "110",
        "--warmup-steps",
        "100",
        "--eval-interval",
        "0",
    ];
    let stderr = failure(&[&["fit", fmu, "--run-dir", run_str][..], &short[..]].concat());
    assert_eq!(
        stderr,
        format!(
            "error: {} is there without a checkpoint: remove it, or pass it as --binding\n",
            run.join("binding.toml").display()
        )
    );
    let binding = dir.path().join("two.toml");
    std::fs::write(&binding, TWO_OBSERVATIONS).unwrap();
    let again = [
        "fit",
        fmu,
        "--run-dir",
        run_str,
        "--binding",
        binding.to_str().unwrap(),
    ];
    trainer(&[&again[..], &short[..]].concat());
    assert!(run.join("checkpoint.bin").is_file());
}
