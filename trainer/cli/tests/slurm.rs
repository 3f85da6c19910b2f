//! `trainer sweep --plan`, `--slurm` and `--collect` through the real binary on the real Pendulum
//! FMU; the Slurm engine on a real single-node Slurm (Debian's slurm-wlm and munge, started by
//! `scripts/local-slurm.sh`), with one array task requeued mid-run that must still end with the
//! same bits as an uninterrupted run of its command. Without root or Slurm the Slurm test prints
//! why and skips.

mod common;

use common::{failure, pendulum_fmu, scratch, trainer};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

/// A sensitivity sweep of three runs: the defaults, gamma = 0.9, and tau = 7 (refused by
/// `trainer fit`, so that run fails), one seed each, on the Pendulum.
fn plan_args<'a>(out: &'a str, fmu: &'a str, steps: &'a str) -> Vec<&'a str> {
    vec![
        "sweep",
        "--fmu",
        fmu,
        "--one-at-a-time",
        "--grid",
        "gamma=0.9",
        "--grid",
        "tau=7",
        "--seeds",
        "1",
        "--steps",
        steps,
        "--out",
        out,
        "--set",
        "warmup_steps=300",
        "--set",
        "hidden=[128,128]",
        "--set",
        "batch_size=128",
        "--set",
        "eval_interval=1000",
        "--set",
        "eval_episodes=2",
    ]
}

/// The plan's lines as JSON.
fn read_plan(out: &Path) -> Vec<serde_json::Value> {
    let text = std::fs::read_to_string(out.join("plan.jsonl")).expect("plan.jsonl written");
    text.lines()
        .map(|l| serde_json::from_str(l).expect("one JSON object per line"))
        .collect()
}

/// An entry's command as strings.
fn command(entry: &serde_json::Value, key: &str) -> Vec<String> {
    entry[key]
        .as_array()
        .expect("a command")
        .iter()
        .map(|w| w.as_str().expect("a word").to_string())
        .collect()
}

/// Runs `trainer sweep --collect dir`, whatever its status.
fn collect(dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_trainer"))
        .args(["sweep", "--collect", dir.to_str().unwrap()])
        .output()
        .expect("run trainer")
}

#[test]
fn plan_lists_every_run_and_collect_says_which_are_missing_or_failed() {
    let dir = scratch();
    let (fmu, out) = (pendulum_fmu(), dir.path().join("sweep"));
    let (fmu_s, out_s) = (fmu.to_str().unwrap(), out.to_str().unwrap());
    let planned = Command::new(env!("CARGO_BIN_EXE_trainer"))
        .args(plan_args(out_s, fmu_s, "400"))
        .arg("--plan")
        .output()
        .unwrap();
    assert!(planned.status.success(), "{planned:?}");
    let stderr = String::from_utf8_lossy(&planned.stderr);
    assert!(
        stderr.contains("warning: run tau-7/seed0 will fail") && stderr.contains("tau"),
        "{stderr}"
    );
    assert_eq!(String::from_utf8_lossy(&planned.stdout).lines().count(), 3);
    let fresh = check_plan(&out);
    same_sweep_same_plan_another_refused(&out, fmu_s);
    collect_before_and_after_one_run(&out, &fresh);
    the_dry_run_writes_the_script(&out);
    let error = failure(&["sweep", "--collect", dir.path().to_str().unwrap()]);
    assert!(
        error.contains("plan.jsonl") && error.contains("--plan"),
        "{error}"
    );
}

/// Checks the plan of `plan_args` in `out`; returns the gamma run's fresh command.
fn check_plan(out: &Path) -> Vec<String> {
    let plan = read_plan(out);
    let names: Vec<&str> = plan.iter().map(|e| e["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["defaults/seed0", "gamma-0.9/seed0", "tau-7/seed0"]);
    let gamma = &plan[1];
    assert_eq!(gamma["index"], 1);
    assert_eq!(gamma["config"]["gamma"].as_f64(), Some(0.9));
    assert_eq!(gamma["config"]["total_steps"], 400);
    assert_eq!(gamma["config"]["hidden"], serde_json::json!([128, 128]));
    assert!(plan[2]["config"].is_null());
    assert!(plan[2]["config_error"].as_str().unwrap().contains("tau"));
    let run_dir = gamma["run_dir"].as_str().unwrap();
    assert_eq!(
        Path::new(run_dir),
        out.canonicalize().unwrap().join("gamma-0.9/seed0")
    );
    assert!(!Path::new(run_dir).exists(), "--plan runs nothing");
    let fresh = command(gamma, "command");
    // the plan names the running executable with its links resolved (a target folder may be a link)
    let same_file = |a: &str, b: &str| {
        Path::new(a).canonicalize().unwrap() == Path::new(b).canonicalize().unwrap()
    };
    assert!(
        same_file(&fresh[0], env!("CARGO_BIN_EXE_trainer")),
        "{}",
        fresh[0]
    );
    assert!(
        fresh.windows(2).any(|w| w == ["--set", "gamma=0.9"]),
        "{fresh:?}"
    );
    let resume = command(gamma, "resume_command");
    assert!(resume.contains(&"--resume".to_string()) && !resume.contains(&"--set".to_string()));
    fresh
}

/// The same sweep again is the same plan; another one is refused and leaves the plan alone.
fn same_sweep_same_plan_another_refused(out: &Path, fmu: &str) {
    let out_s = out.to_str().unwrap();
    let before = std::fs::read(out.join("plan.jsonl")).unwrap();
    trainer(&[plan_args(out_s, fmu, "400"), vec!["--plan"]].concat());
    assert_eq!(std::fs::read(out.join("plan.jsonl")).unwrap(), before);
    let error = failure(&[plan_args(out_s, fmu, "500"), vec!["--plan"]].concat());
    assert!(
        error.contains("holds another sweep's plan (run defaults/seed0 differs)"),
        "{error}"
    );
    assert_eq!(std::fs::read(out.join("plan.jsonl")).unwrap(), before);
}

#[test]
fn a_plan_pins_auto_and_one_planned_when_auto_meant_f32_continues_only_as_f32() {
    let dir = scratch();
    let (fmu, out) = (pendulum_fmu(), dir.path().join("sweep"));
    let (fmu_s, out_s) = (fmu.to_str().unwrap(), out.to_str().unwrap());
    trainer(&[plan_args(out_s, fmu_s, "400"), vec!["--plan"]].concat());
    let plan = read_plan(&out);
    let pinned = ["--set", "matmul=\"bf16\""];
    assert_eq!(plan[0]["config"]["matmul"], "bf16", "auto stands for bf16");
    assert!(command(&plan[0], "command").windows(2).any(|w| w == pinned));
    // the same plan as a build before the pin wrote it: `auto` in the config, no `--set`
    let legacy: String = plan
        .iter()
        .map(|entry| {
            let mut entry = entry.clone();
            let words = command(&entry, "command");
            // (the tau = 7 run has no config, so nothing to pin)
            if let Some(at) = words.windows(2).position(|w| w == pinned) {
                let kept = [&words[..at], &words[at + 2..]].concat();
                entry["command"] = serde_json::json!(kept);
                entry["config"]["matmul"] = "auto".into();
            }
            format!("{entry}\n")
        })
        .collect();
    std::fs::write(out.join("plan.jsonl"), &legacy).unwrap();
    let error = failure(&[plan_args(out_s, fmu_s, "400"), vec!["--plan"]].concat());
    assert!(
        error.contains("trains with matmul = \"f32\", this sweep with \"bf16\"")
            && error.contains("add --set matmul=\"f32\""),
        "{error}"
    );
    assert_eq!(
        std::fs::read_to_string(out.join("plan.jsonl")).unwrap(),
        legacy
    );
    let as_f32 = ["--set", "matmul=\"f32\"", "--plan"];
    trainer(&[plan_args(out_s, fmu_s, "400"), as_f32.to_vec()].concat());
    assert_eq!(read_plan(&out)[1]["config"]["matmul"], "f32");
}

/// Collect says that nothing ran, then, after one entry's `fresh` command ran by hand (any engine
/// may run a plan entry), that one of three finished.
fn collect_before_and_after_one_run(out: &Path, fresh: &[String]) {
    let collected = collect(out);
    assert!(!collected.status.success());
    let table = std::fs::read_to_string(out.join("table.md")).unwrap();
    assert!(table.contains("| gamma=0.9 | 0/1 | — | — |"), "{table}");
    assert!(table.contains("- gamma=0.9 seed 0: not started"), "{table}");
    assert!(String::from_utf8_lossy(&collected.stderr).contains("no run of"));

    let ran = Command::new(&fresh[0]).args(&fresh[1..]).output().unwrap();
    assert!(ran.status.success(), "{ran:?}");
    let collected = collect(out);
    assert!(collected.status.success(), "{collected:?}");
    let stdout = String::from_utf8_lossy(&collected.stdout);
    assert!(
        stdout.contains("1 of 3 runs finished, 2 missing, 0 failed"),
        "{stdout}"
    );
    let row = stdout
        .lines()
        .find(|l| l.starts_with("| gamma=0.9 |"))
        .unwrap();
    let cells: Vec<&str> = row.split('|').map(str::trim).collect();
    assert_eq!(cells[2], "1/1", "{row}");
    assert!(
        cells[3..5].iter().all(|c| !c.contains('—')) && cells[5..7] == ["1 run", "1 run"],
        "its mean cells are measured, an interval over one run says so: {row}"
    );
    assert_eq!(cells[7..9], ["—", "—"], "defaults has not run: {row}");
    assert_eq!(
        &std::fs::read(out.join("curves.png")).unwrap()[..4],
        b"\x89PNG"
    );
}

/// The Slurm script, without Slurm: over the unfinished runs, with the options, valid bash; an
/// option that would inject a line is refused.
fn the_dry_run_writes_the_script(out: &Path) {
    let out_s = out.to_str().unwrap();
    let printed = trainer(&[
        "sweep",
        "--slurm",
        out_s,
        "--dry-run",
        "--partition",
        "debug",
        "--time",
        "10:00",
        "--cpus-per-task",
        "2",
        "--max-running",
        "1",
        "--sbatch-option=--mem=1G",
    ]);
    let script = std::fs::read_to_string(out.join("sweep.sbatch")).unwrap();
    assert_eq!(String::from_utf8_lossy(&printed.stdout), script);
    for line in [
        "#SBATCH --array=0,2%1\n", // run 1 has finished
        "#SBATCH --partition=debug\n",
        "#SBATCH --time=10:00\n",
        "#SBATCH --cpus-per-task=2\n",
        "#SBATCH --mem=1G\n",
        "#SBATCH --requeue\n",
        "#SBATCH --signal=B:USR1@300\n",
    ] {
        assert!(script.contains(line), "{line}: {script}");
    }
    let syntax = Command::new("bash")
        .arg("-n")
        .arg(out.join("sweep.sbatch"))
        .output()
        .unwrap();
    assert!(syntax.status.success(), "bash -n: {syntax:?}");
    let error = failure(&[
        "sweep",
        "--slurm",
        out_s,
        "--dry-run",
        "--partition",
        "a\n#SBATCH --x",
    ]);
    assert!(
        error.contains("white space and control characters"),
        "{error}"
    );
}

/// A single-node Slurm for one test: stopped when dropped.
struct LocalSlurm {
    dir: PathBuf,
    conf: PathBuf,
}

/// scripts/local-slurm.sh.
fn local_slurm_script() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scripts/local-slurm.sh")
}

impl LocalSlurm {
    /// Starts it in `dir`, or says why it cannot.
    fn start(dir: &Path) -> Result<LocalSlurm, String> {
        let port = || {
            let listener = std::net::TcpListener::bind("127.0.0.1:0").map_err(|e| e.to_string())?;
            Ok::<u16, String>(listener.local_addr().map_err(|e| e.to_string())?.port())
        };
        let (ctld, slurmd) = (port()?, port()?);
        let output = Command::new("bash")
            .arg(local_slurm_script())
            .args([
                "start",
                dir.to_str().unwrap(),
                &ctld.to_string(),
                &slurmd.to_string(),
            ])
            .output()
            .map_err(|e| format!("run local-slurm.sh: {e}"))?;
        let slurm = LocalSlurm {
            dir: dir.to_path_buf(),
            conf: dir.join("slurm.conf"),
        };
        if output.status.success() {
            Ok(slurm)
        } else {
            Err(String::from_utf8_lossy(&output.stderr).trim().to_string())
        }
    }

    /// A Slurm client command talking to this Slurm.
    fn command(&self, program: &str) -> Command {
        let mut command = Command::new(program);
        command.env("SLURM_CONF", &self.conf);
        command
    }

    /// stdout of a client command that must succeed.
    fn run(&self, program: &str, args: &[&str]) -> String {
        let output = self.command(program).args(args).output().expect(program);
        assert!(output.status.success(), "{program} {args:?}: {output:?}");
        String::from_utf8_lossy(&output.stdout).into_owned()
    }

    /// The daemons' logs, for failure messages.
    fn logs(&self) -> String {
        ["slurmctld.log", "slurmd.log"]
            .iter()
            .map(|f| std::fs::read_to_string(self.dir.join(f)).unwrap_or_default())
            .collect::<Vec<_>>()
            .join("\n")
    }
}

impl Drop for LocalSlurm {
    fn drop(&mut self) {
        let _ = Command::new("bash")
            .arg(local_slurm_script())
            .args(["stop", self.dir.to_str().unwrap()])
            .status();
    }
}

/// Waits until `done` holds, up to `limit`, panicking with `what` and the Slurm logs otherwise.
fn wait_for(slurm: &LocalSlurm, limit: Duration, what: &str, mut done: impl FnMut() -> bool) {
    let start = Instant::now();
    while !done() {
        assert!(
            start.elapsed() < limit,
            "waited {limit:?} for {what}; squeue: {}\n{}",
            slurm.run("squeue", &[]),
            slurm.logs()
        );
        std::thread::sleep(Duration::from_millis(200));
    }
}

/// Lines of a text file (0 if missing).
fn line_count(path: &Path) -> usize {
    std::fs::read_to_string(path)
        .map(|t| t.lines().count())
        .unwrap_or(0)
}

/// evals.csv without its wall_clock_s column (training seconds differ between runs).
fn evaluations(run_dir: &Path) -> String {
    let text = std::fs::read_to_string(run_dir.join("evals.csv")).expect("evals.csv");
    let lines: Vec<String> = text
        .lines()
        .map(|l| l.rsplit_once(',').expect("several columns").0.to_string())
        .collect();
    assert!(
        lines[0].ends_with("max_return"),
        "wall_clock_s is last: {text}"
    );
    lines.join("\n")
}

/// Runs `entry`'s fresh command with another run folder, `dir`: the uninterrupted run.
fn run_uninterrupted(entry: &serde_json::Value, dir: &Path) {
    let mut fresh = command(entry, "command");
    let at = fresh.iter().position(|w| w == "--run-dir").unwrap() + 1;
    fresh[at] = dir.to_str().unwrap().to_string();
    let ran = Command::new(&fresh[0]).args(&fresh[1..]).output().unwrap();
    assert!(ran.status.success(), "{ran:?}");
}

/// The two run folders hold the same bits: checkpoint, episodes, losses and evaluations.
fn assert_same_run(whole: &Path, interrupted: &Path) {
    let read = |d: &Path, f: &str| std::fs::read(d.join(f)).unwrap();
    for file in ["checkpoint.bin", "episodes.csv", "losses.csv"] {
        assert!(
            read(whole, file) == read(interrupted, file),
            "{file} differs from the uninterrupted run's ({})",
            interrupted.display()
        );
    }
    assert_eq!(evaluations(whole), evaluations(interrupted));
}

/// Checks that the task of `run_dir` was stopped mid-run with a checkpoint and then resumed.
fn assert_stopped_and_resumed(run_dir: &Path, also: Option<&str>) {
    let log = std::fs::read_to_string(run_dir.join("fit.log")).unwrap();
    assert!(
        log.contains("interrupted by SIGTERM at step"),
        "stopped mid-run: {log}"
    );
    if let Some(also) = also {
        assert!(log.contains(also), "{also}: {log}");
    }
    let starts: Vec<&str> = log
        .lines()
        .filter(|l| l.starts_with("# trainer sweep (slurm task"))
        .collect();
    assert_eq!(starts.len(), 2, "{log}");
    assert!(
        starts[0].contains("restart 0") && !starts[0].contains("--resume"),
        "{log}"
    );
    assert!(
        starts[1].contains("restart 1") && starts[1].contains("--resume"),
        "{log}"
    );
}

#[test]
fn slurm_array_runs_the_plan_and_interrupted_tasks_end_with_the_same_bits() {
    let (dir, clock) = (scratch(), Instant::now());
    let slurm = match LocalSlurm::start(&dir.path().join("slurm")) {
        Ok(slurm) => slurm,
        Err(why) => {
            eprintln!("SKIPPED: cannot start a local Slurm: {why}");
            return;
        }
    };
    let elapsed = || clock.elapsed().as_secs_f64();
    let (fmu, out) = (pendulum_fmu(), dir.path().join("sweep"));
    let (fmu_s, out_s) = (fmu.to_str().unwrap(), out.to_str().unwrap());
    trainer(&[plan_args(out_s, fmu_s, "3000"), vec!["--plan"]].concat());
    let plan = read_plan(&out);
    let job = submit(&slurm, &out);
    let run_dirs: Vec<PathBuf> = plan[..2]
        .iter()
        .map(|e| PathBuf::from(e["run_dir"].as_str().unwrap()))
        .collect();
    interrupt_two_tasks(&slurm, &job, &run_dirs);
    eprintln!("{:.1} s: both run again", elapsed());
    wait_for(
        &slurm,
        Duration::from_secs(600),
        "the array to finish",
        || {
            let queued = slurm.run("squeue", &["-h", "-j", &job, "-o", "%i"]);
            queued.trim().is_empty()
        },
    );
    eprintln!("{:.1} s: the array finished", elapsed());
    assert_stopped_and_resumed(&run_dirs[0], None);
    assert_stopped_and_resumed(
        &run_dirs[1],
        Some("time limit near, checkpoint written; requeueing"),
    );
    collect_two_finished_one_failed(&out);
    // the same commands, uninterrupted, in other folders
    for (entry, run_dir) in plan.iter().zip(&run_dirs) {
        let whole = dir.path().join(format!("whole{}", entry["index"]));
        run_uninterrupted(entry, &whole);
        assert_same_run(&whole, run_dir);
    }
    eprintln!("{:.1} s: same bits as the uninterrupted runs", elapsed());
}

/// Submits the plan in `out` as one array over its three runs; returns the job id.
fn submit(slurm: &LocalSlurm, out: &Path) -> String {
    let submitted = slurm
        .command(env!("CARGO_BIN_EXE_trainer"))
        .args([
            "sweep",
            "--slurm",
            out.to_str().unwrap(),
            "--partition",
            "debug",
        ])
        .args(["--cpus-per-task", "1", "--time", "10"])
        .output()
        .unwrap();
    assert!(submitted.status.success(), "{submitted:?}");
    let stdout = String::from_utf8_lossy(&submitted.stdout);
    let job = stdout
        .strip_prefix("submitted Slurm job ")
        .and_then(|rest| rest.split(':').next())
        .unwrap_or_else(|| panic!("{stdout}"))
        .to_string();
    assert!(
        stdout.contains("3 of 3 runs as array tasks 0-2"),
        "{stdout}"
    );
    job
}

/// Once tasks 0 and 1 learn (two 200-step episodes are past the 300 warm-up steps): requeues
/// task 0 as preemption does, and gives task 1 the USR1 that Slurm sends before the time limit
/// (`--signal=B:USR1@300`: to the batch shell only), which must checkpoint and requeue itself;
/// returns when both run again.
fn interrupt_two_tasks(slurm: &LocalSlurm, job: &str, run_dirs: &[PathBuf]) {
    wait_for(
        slurm,
        Duration::from_secs(300),
        "tasks 0 and 1 to learn",
        || {
            run_dirs
                .iter()
                .all(|d| line_count(&d.join("episodes.csv")) >= 3)
        },
    );
    let tasks = [format!("{job}_0"), format!("{job}_1")];
    slurm.run("scontrol", &["requeue", &tasks[0]]);
    slurm.run("scancel", &["--signal=USR1", "--batch", &tasks[1]]);
    // Slurm holds a requeued job back for the credential lifetime (cred_expire=10 in local-slurm.sh)
    wait_for(
        slurm,
        Duration::from_secs(120),
        "both to start again",
        || {
            run_dirs.iter().all(|run_dir| {
                let log = std::fs::read_to_string(run_dir.join("fit.log")).unwrap_or_default();
                log.contains(", restart 1)")
            })
        },
    );
}

/// `trainer sweep --collect`: the two good runs finished, tau = 7 failed.
fn collect_two_finished_one_failed(out: &Path) {
    let collected = collect(out);
    let stdout = String::from_utf8_lossy(&collected.stdout);
    assert!(collected.status.success(), "{collected:?}");
    assert!(
        stdout.contains("2 of 3 runs finished, 0 missing, 1 failed"),
        "{stdout}"
    );
    assert!(
        stdout.contains("- tau=7 seed 0: trainer fit exited with status 1"),
        "{stdout}"
    );
    for point in ["defaults", "gamma=0.9"] {
        let row = stdout
            .lines()
            .find(|l| l.starts_with(&format!("| {point} |")));
        let row = row.unwrap_or_else(|| panic!("{point}: {stdout}"));
        assert!(row.contains("| 1/1 |") && !row.contains('—'), "{row}");
    }
}
