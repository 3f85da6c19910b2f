//! What a user sees when an FMU or a file does not fit (each error once, naming the file or the
//! variable, with advice that can work), and the binding file a run keeps for `--resume`, `eval`
//! and `export`.

mod common;
#[path = "../../fmu-env/tests/common/mod.rs"]
mod test_fmus;

use common::SHORT_RUN;
use common::{fails, failure, fit, fit_command, fit_failure, pendulum_fmu, scratch, trainer};
use std::path::{Path, PathBuf};
use std::process::Command;
use test_fmus::{description2, first_order2_with, GUID2};

/// The FMI 2.0 first-order test FMU with its only input declared `local`: an FMU without inputs.
fn fmu_without_inputs(dir: &Path) -> PathBuf {
    let description = description2("2.0", GUID2).replace(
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
    let stderr = fails(&mut fit_command(&fmu, &dir.path().join("run"), &[]));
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
    let missing = dir.path().join("missing.toml");
    let run = dir.path().join("run");
    // An I/O error whose cause is also its message's end: said once.
    let stderr = fit_failure(&run, &["--binding", missing.to_str().unwrap()]);
    assert_eq!(
        stderr,
        format!(
            "error: cannot read {}: No such file or directory (os error 2)\n",
            missing.display()
        )
    );
    // A refusal inside the FMU's worker thread: no "instance 0", no "Caused by".
    let description = description2("2.0", "{another-guid}");
    let wrong_guid = first_order2_with(dir.path(), "wrong_guid", &[], &description, &[]);
    let stderr = fails(&mut fit_command(&wrong_guid, &run, &[]));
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

/// A run of 150 steps with TWO_OBSERVATIONS as its binding file; returns the run folder and the
/// binding file.
fn run_with_two_observations(dir: &Path) -> (PathBuf, PathBuf) {
    let binding = dir.join("two.toml");
    std::fs::write(&binding, TWO_OBSERVATIONS).unwrap();
    let run = dir.join("run");
    let start = [
        "--total-steps",
        "150",
        "--binding",
        binding.to_str().unwrap(),
    ];
    fit(&run, &[SHORT_RUN, &start[..]].concat());
    assert_eq!(
        std::fs::read_to_string(run.join("binding.toml")).unwrap(),
        TWO_OBSERVATIONS
    );
    (run, binding)
}

#[test]
fn a_resume_takes_the_runs_binding_and_refuses_another() {
    let dir = scratch();
    let (run, binding) = run_with_two_observations(dir.path());
    // --resume uses the copy; the same file again is fine, another one is refused by name.
    fit(&run, &["--resume", "--total-steps", "200"]);
    let same = [
        "--total-steps",
        "250",
        "--binding",
        binding.to_str().unwrap(),
    ];
    fit(&run, &[&["--resume"][..], &same[..]].concat());
    let other = dir.path().join("other.toml");
    std::fs::write(&other, "observations = [\"cos_theta\"]\n").unwrap();
    let stderr = fit_failure(&run, &["--resume", "--binding", other.to_str().unwrap()]);
    assert_eq!(
        stderr,
        format!(
            "error: --resume keeps the run's binding: {} differs from {}, the copy of the one it was started with\n",
            other.display(),
            run.join("binding.toml").display()
        )
    );
}

#[test]
fn export_and_eval_take_the_runs_binding_unless_given_one() {
    let dir = scratch();
    let (run, _) = run_with_two_observations(dir.path());
    let (fmu, run_str) = (pendulum_fmu(), run.to_str().unwrap());
    let fmu = fmu.to_str().unwrap();
    // export --eval-fmu and eval of the exported policy use the run's binding too.
    trainer(&["export", run_str, "--eval-fmu", fmu, "--eval-episodes", "1"]);
    let policy = run.join("policy.bin");
    let eval = ["eval", policy.to_str().unwrap(), fmu, "--episodes", "1"];
    trainer(&eval);
    // An explicit --binding overrides it: the default binding's three observations do not fit.
    let defaults = dir.path().join("defaults.toml");
    std::fs::write(&defaults, "").unwrap();
    let stderr = failure(&[&eval[..], &["--binding", defaults.to_str().unwrap()]].concat());
    assert!(stderr.contains("observation"), "{stderr}");
}

#[test]
fn a_run_started_without_a_binding_takes_none_on_resume() {
    let dir = scratch();
    let run = dir.path().join("run");
    fit(&run, &[SHORT_RUN, &["--total-steps", "120"]].concat());
    assert!(!run.join("binding.toml").exists());
    let binding = dir.path().join("two.toml");
    std::fs::write(&binding, TWO_OBSERVATIONS).unwrap();
    let stderr = fit_failure(&run, &["--resume", "--binding", binding.to_str().unwrap()]);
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
    let stderr = fit_failure(&run, &["--binding", binding.to_str().unwrap()]);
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
    // what a run killed before its first checkpoint leaves
    let run = dir.path().join("run");
    std::fs::create_dir_all(&run).unwrap();
    std::fs::write(run.join("binding.toml"), TWO_OBSERVATIONS).unwrap();
    let short = [SHORT_RUN, &["--total-steps", "110"]].concat();
    let stderr = fit_failure(&run, &short);
    assert_eq!(
        stderr,
        format!(
            "error: {} is there without a checkpoint: remove it, or pass it as --binding\n",
            run.join("binding.toml").display()
        )
    );
    let binding = dir.path().join("two.toml");
    std::fs::write(&binding, TWO_OBSERVATIONS).unwrap();
    fit(
        &run,
        &[&short[..], &["--binding", binding.to_str().unwrap()]].concat(),
    );
    assert!(run.join("checkpoint.bin").is_file());
}
