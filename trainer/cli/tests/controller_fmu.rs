//! The controller FMU (`trainer export-fmu`, `trainer export RUN --fmu`): closed loops in which
//! our own Rust stack is the master (plant and controller FMU through fmu-env, both stepped in
//! FMU units as `trainer eval` steps the plant) give `trainer eval`'s returns bit for bit; the
//! library links only libc/libm; a C master runs it valgrind-clean and gets `policy_act`'s bits;
//! a mismatched, corrupt or missing policy is refused with a logged reason; bad requests are
//! refused by name.

mod c_policy;
mod common;
mod fixtures;

use c_policy::{episode, CPolicy};
use common::{failure, fit, scratch, trainer, SHORT_RUN};
use fixtures::{episodes, eval_json, fmu, policy_bytes, shipped, write, PENDULUM};
use fmu_env::model::ModelInfo;
use fmu_env::{ActionBinding, Binding, FmuEnv};
use std::path::{Path, PathBuf};
use std::process::Command;

/// HopperBulletEnv-v0's episode limit, as `trainer eval` cuts episodes.
const MAX_STEPS: usize = 1000;

/// `trainer export-fmu POLICY --out OUT` plus `extra`; returns OUT.
fn export_fmu(policy: &Path, out: &Path, extra: &[&str]) -> PathBuf {
    let mut args = vec![
        "export-fmu",
        policy.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    trainer(&args);
    out.to_path_buf()
}

/// The shipped Hopper policy as a controller FMU sampled at the Hopper's 0.0165 s.
fn hopper_controller(dir: &Path) -> PathBuf {
    let out = dir.join("hopper-controller.fmu");
    export_fmu(
        &shipped("hopper-sac.fpol"),
        &out,
        &["--sample-period", "0.0165"],
    )
}

/// The controller FMU as an fmu-env environment: its inputs (the plant's observations, in FMU
/// units through `step_inputs`) are the actions, its outputs (the plant's actions) the
/// observations. Its inputs declare no range and `step_inputs` needs none: the binding gives
/// them f32's (the values the policy computes in); the reward is a constant.
fn controller_env(controller: &Path, plant: &fmu_env::EnvSpec) -> FmuEnv {
    let nominal = f64::from(f32::MAX);
    let inputs = plant
        .observation_names
        .iter()
        .map(|name| ActionBinding::Range {
            name: name.clone(),
            min: Some(-nominal),
            max: Some(nominal),
        });
    let binding = Binding {
        actions: Some(inputs.collect()),
        reward: Some("0".into()),
        ..Binding::default()
    };
    FmuEnv::load(controller, Some(&binding)).unwrap()
}

/// Plant and controller FMU both through fmu-env, the controller stepped first (a sequential
/// master): the plant's observation in, the controller's outputs, one sample period later, the
/// plant's inputs.
fn closed_loop_episodes(plant: &Path, controller: &Path, seeds: u64) -> Vec<(u64, String, u64)> {
    let mut plant = FmuEnv::load(plant, None).unwrap();
    let mut controller = controller_env(controller, plant.spec());
    let run = |seed| {
        controller.reset(0).unwrap();
        let (ret, length) = episode(&mut plant, seed, MAX_STEPS, |observation| {
            let inputs: Vec<f64> = observation.iter().map(|&o| f64::from(o)).collect();
            controller.step_inputs(&inputs).unwrap().observation
        });
        (
            seed,
            serde_json::Value::from(ret).to_string(),
            length as u64,
        )
    };
    (0..seeds).map(run).collect()
}

#[test]
fn hopper_closed_loop_with_our_master_equals_the_golden_evaluation_bit_for_bit() {
    let dir = scratch();
    let plant = fmu("hopper.fmu");
    let controller = dir.path().join("hopper-controller.fmu");
    // --plant: the policy is checked against the plant, whose step becomes the sample period
    export_fmu(
        &shipped("hopper-sac.fpol"),
        &controller,
        &["--plant", plant.to_str().unwrap()],
    );
    let measured = closed_loop_episodes(&plant, &controller, 10);
    let golden = std::fs::read(shipped("hopper-sac.golden.json")).unwrap();
    let golden: serde_json::Value = serde_json::from_slice(&golden).unwrap();
    assert_eq!(measured, episodes(&golden));
}

#[test]
fn export_run_with_fmu_gives_a_pendulum_controller_equal_to_trainer_eval() {
    let dir = scratch();
    let run = dir.path().join("run");
    fit(&run, &[SHORT_RUN, &["--total-steps", "600"]].concat());
    let controller = dir.path().join("pendulum-controller.fmu");
    trainer(&[
        "export",
        run.to_str().unwrap(),
        "--fmu",
        controller.to_str().unwrap(),
    ]);
    let plant = fmu("pendulum.fmu");
    let evaluation = eval_json(
        &run.join("policy.bin"),
        "pendulum.fmu",
        &["--episodes", "3"],
    );
    let evaluation: serde_json::Value = serde_json::from_str(&evaluation).unwrap();
    assert_eq!(
        closed_loop_episodes(&plant, &controller, 3),
        episodes(&evaluation)
    );
}

/// Unzips `fmu` into `dir` and returns the GUID of its modelDescription.xml.
fn unzip(fmu: &Path, dir: &Path) -> String {
    let mut archive = zip::ZipArchive::new(std::fs::File::open(fmu).unwrap()).unwrap();
    archive.extract(dir).unwrap();
    let xml = std::fs::read_to_string(dir.join("modelDescription.xml")).unwrap();
    ModelInfo::parse(&xml).unwrap().guid
}

#[test]
fn controller_library_needs_only_libc_and_libm() {
    let dir = scratch();
    unzip(&hopper_controller(dir.path()), dir.path());
    let library = dir.path().join("binaries/linux64/policy_controller.so");
    let output = Command::new("ldd")
        .arg(&library)
        .output()
        .expect("ldd runs");
    let text = String::from_utf8(output.stdout).unwrap();
    assert!(output.status.success(), "{text}");
    let needed: Vec<&str> = text
        .lines()
        .filter_map(|l| l.split_whitespace().next())
        .collect();
    let allowed = |lib: &&str| {
        ["linux-vdso.so", "libc.so", "libm.so", "/lib64/ld-linux"]
            .iter()
            .any(|ok| lib.starts_with(ok))
    };
    assert!(
        needed.iter().all(allowed),
        "ldd {}:\n{text}",
        library.display()
    );
}

/// tests/c/controller_master.c compiled into `dir`.
fn c_master(dir: &Path) -> PathBuf {
    let source = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/c/controller_master.c");
    let binary = dir.join("controller_master");
    let output = Command::new("cc")
        .args(["-std=c99", "-Wall", "-Wextra", "-Werror", "-O1", "-g", "-o"])
        .arg(&binary)
        .arg(&source)
        .arg("-ldl")
        .output()
        .expect("cc runs");
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    binary
}

/// The C master under valgrind memcheck: (exit code, stdout); any memcheck error or leaked
/// byte fails.
fn c_master_under_valgrind(
    master: &Path,
    unzipped: &Path,
    guid: &str,
    steps: usize,
) -> (i32, String) {
    let log = unzipped.join("valgrind.log");
    let output = Command::new("valgrind")
        .args([
            "--leak-check=full",
            "--show-leak-kinds=all",
            "--errors-for-leak-kinds=all",
        ])
        .args(["--error-exitcode=99", "--track-origins=yes"])
        .arg(format!("--log-file={}", log.display()))
        .arg(master)
        .arg(unzipped)
        .args([guid, "15", "3", "0.0165", &steps.to_string()])
        .output()
        .expect("valgrind runs");
    let report = std::fs::read_to_string(&log).unwrap();
    let code = output.status.code().unwrap_or(-1);
    assert_ne!(code, 99, "memcheck errors:\n{report}");
    assert!(report.contains("ERROR SUMMARY: 0 errors"), "{report}");
    assert!(
        report.contains("All heap blocks were freed -- no leaks are possible"),
        "{report}"
    );
    (code, String::from_utf8(output.stdout).unwrap())
}

#[test]
fn c_master_runs_1000_steps_valgrind_clean_and_gets_policy_act_bits() {
    let dir = scratch();
    let unzipped = dir.path().join("fmu");
    let guid = unzip(&hopper_controller(dir.path()), &unzipped);
    let (code, stdout) = c_master_under_valgrind(&c_master(dir.path()), &unzipped, &guid, 1000);
    assert_eq!(code, 0, "{stdout}");
    // the master's inputs at its last step, k = 999, through the C ABI of policy-ffi
    let k = 999;
    let observation: Vec<f32> = (0..15)
        .map(|i| ((7 * k + 3 * i) % 11 - 5) as f32 / 4.0)
        .collect();
    let mut action = [0.0f32; 3];
    CPolicy::load(&shipped("hopper-sac.fpol")).act(&observation, &mut action);
    let expected: Vec<String> = action
        .iter()
        .map(|&a| format!("{:016x}", f64::from(a).to_bits()))
        .collect();
    let line = stdout
        .lines()
        .find(|l| l.starts_with("outputs"))
        .expect("an outputs line");
    assert_eq!(line, format!("outputs {}", expected.join(" ")), "{stdout}");
}

#[test]
fn mismatched_corrupt_or_missing_policies_are_refused_with_a_logged_reason() {
    let dir = scratch();
    let master = c_master(dir.path());
    let controller = hopper_controller(dir.path());
    // another valid policy of the same shape, and the shipped one with one byte flipped
    let other = policy_bytes(&fixtures::HOPPER, 3);
    let mut corrupt = std::fs::read(shipped("hopper-sac.fpol")).unwrap();
    corrupt[100] ^= 0x40;
    let cases: [(&str, Option<Vec<u8>>, &str); 3] = [
        ("another policy", Some(other), "GUID mismatch"),
        ("a corrupt policy", Some(corrupt), "checksum mismatch"),
        ("no policy", None, "cannot read resources/policy.fpol"),
    ];
    for (i, (case, bytes, reason)) in cases.into_iter().enumerate() {
        let unzipped = dir.path().join(format!("case{i}"));
        let guid = unzip(&controller, &unzipped);
        let file = unzipped.join("resources/policy.fpol");
        match bytes {
            Some(bytes) => std::fs::write(&file, bytes).unwrap(),
            None => std::fs::remove_file(&file).unwrap(),
        }
        let (code, stdout) = c_master_under_valgrind(&master, &unzipped, &guid, 1);
        assert_eq!(code, 2, "{case}: fmi2Instantiate must refuse:\n{stdout}");
        assert!(
            stdout.contains("fmi2Instantiate: ") && stdout.contains(reason),
            "{case}: the logged reason should say '{reason}':\n{stdout}"
        );
    }
}

/// A valid one-layer Pendulum-shaped policy without the names section.
fn unnamed_policy() -> Vec<u8> {
    use policy_runtime::{Activation, LayerDef, PolicyDef};
    let layer = LayerDef {
        inputs: 3,
        outputs: 1,
        weights: vec![0.5, -0.25, 0.125],
        bias: vec![0.0],
        activation: Activation::Tanh,
    };
    let def = PolicyDef {
        layers: vec![layer],
        action_low: vec![-2.0],
        action_high: vec![2.0],
        normalisation: None,
        names: None,
    };
    def.encode().unwrap()
}

#[test]
fn bad_requests_are_refused_by_name_and_nothing_is_overwritten() {
    let dir = scratch();
    let pendulum = fmu("pendulum.fmu");
    let hopper_policy = write(
        dir.path(),
        "hopper.fpol",
        &policy_bytes(&fixtures::HOPPER, 1),
    );
    let pendulum_policy = write(dir.path(), "pendulum.fpol", &policy_bytes(&PENDULUM, 1));
    let existing = write(dir.path(), "existing.fmu", b"the user's file");
    let no_names = write(dir.path(), "unnamed.fpol", &unnamed_policy());
    let garbage = write(dir.path(), "garbage.fpol", b"FPOL but not really");
    let out = dir.path().join("new.fmu");
    let p = |path: &Path| path.to_str().unwrap().to_string();
    let period = |value: &str| vec!["--sample-period".to_string(), value.to_string()];
    let library = [period("0.05"), vec!["--library".into(), p(&garbage)]].concat();
    // (policy, --out, the other arguments, what the error names)
    let cases = [
        (&pendulum_policy, &existing, period("0.05"), "exists"),
        (&pendulum_policy, &out, vec![], "--plant"),
        (
            &hopper_policy,
            &out,
            vec!["--plant".into(), p(&pendulum)],
            "does not fit the plant",
        ),
        (&pendulum_policy, &out, period("0"), "--sample-period"),
        (&pendulum_policy, &out, period("NaN"), "--sample-period"),
        (&garbage, &out, period("0.05"), "not a valid policy file"),
        (&no_names, &out, period("0.05"), "no variable names"),
        (&pendulum_policy, &out, library, "controller library"),
    ];
    for (policy, target, extra, expected) in cases {
        let (policy, target) = (p(policy), p(target));
        let mut all = vec!["export-fmu", &policy, "--out", &target];
        all.extend(extra.iter().map(String::as_str));
        let stderr = failure(&all);
        assert!(
            stderr.contains(expected),
            "{all:?}: expected '{expected}' in:\n{stderr}"
        );
        assert!(!out.exists(), "{all:?} left {}", out.display());
    }
    assert_eq!(std::fs::read(&existing).unwrap(), b"the user's file");
}
