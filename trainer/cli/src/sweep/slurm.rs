//! The Slurm engine: `trainer sweep --slurm DIR` writes `DIR/sweep.sbatch`, a job array over the
//! plan's unfinished runs (array index = plan index), and submits it with `sbatch`.
//!
//! Requeue-safe: each task runs its run's `trainer fit` fresh, or with `--resume` when the run
//! folder holds a checkpoint. Preemption, `scontrol requeue` and `scancel` send SIGTERM to every
//! process of the job; `trainer fit` then writes its checkpoint and stops (exit status 143), and a
//! requeued task continues from there. For the time limit the script asks for
//! `--signal=B:USR1@<grace>`: Slurm signals the batch shell alone `<grace>` seconds before the
//! limit, the shell sends SIGTERM to `trainer fit` and, once the checkpoint is written, requeues
//! its own task. (Slurm's own SIGTERM at the limit would also make `trainer fit` checkpoint, but
//! the task would end TIMEOUT, not requeued, and KillWait — 30 s by default — may be too short
//! for a large checkpoint.)

use super::collect::{run_state, RunState};
use super::plan::{self, PlanEntry};
use crate::run_dir;
use crate::shell::quote;
use anyhow::{bail, Context};
use clap::Args;
use std::path::Path;
use std::process::Command;

/// The script's file in the sweep folder.
pub const SCRIPT_FILE: &str = "sweep.sbatch";

/// Options of `trainer sweep --slurm DIR`.
#[derive(Args)]
pub struct SlurmOptions {
    /// sbatch --partition.
    #[arg(long, requires = "slurm")]
    pub partition: Option<String>,
    /// sbatch --time of every task (e.g. 4:00:00).
    #[arg(long, requires = "slurm")]
    pub time: Option<String>,
    /// sbatch --cpus-per-task (`threads = "auto"` measures over them; --set threads=N fixes it).
    #[arg(long, requires = "slurm")]
    pub cpus_per_task: Option<u32>,
    /// sbatch --mem (e.g. 8G).
    #[arg(long, requires = "slurm")]
    pub mem: Option<String>,
    /// sbatch --account.
    #[arg(long, requires = "slurm")]
    pub account: Option<String>,
    /// sbatch --qos.
    #[arg(long, requires = "slurm")]
    pub qos: Option<String>,
    /// At most this many tasks at once (`--array=...%N`).
    #[arg(long, requires = "slurm")]
    pub max_running: Option<usize>,
    /// Any other sbatch option, one `#SBATCH` line each (e.g. --sbatch-option=--constraint=avx512).
    #[arg(
        long = "sbatch-option",
        value_name = "OPTION",
        requires = "slurm",
        allow_hyphen_values = true
    )]
    pub sbatch_options: Vec<String>,
    /// Seconds before the time limit at which a task checkpoints and requeues itself.
    #[arg(long, default_value_t = 300, requires = "slurm")]
    pub signal_grace: u32,
    /// Write and print the script, but do not submit it.
    #[arg(long, requires = "slurm")]
    pub dry_run: bool,
}

/// Writes DIR/sweep.sbatch over the plan's unfinished runs and submits it (or prints it).
pub fn submit(dir: &Path, options: &SlurmOptions) -> anyhow::Result<()> {
    let plan = plan::read(dir)?;
    let dir = std::fs::canonicalize(dir)?;
    let pending: Vec<&PlanEntry> = plan
        .iter()
        .filter(|e| !matches!(run_state(e), RunState::Finished(_)))
        .collect();
    if pending.is_empty() {
        println!(
            "every run of {} has finished: nothing to submit (collect with `trainer sweep --collect {}`)",
            plan::path(&dir).display(),
            dir.display()
        );
        return Ok(());
    }
    let script = script(&dir, &pending, options)?;
    let path = dir.join(SCRIPT_FILE);
    std::fs::create_dir_all(dir.join("slurm"))?;
    let temporary = dir.join(format!(".{SCRIPT_FILE}.tmp"));
    std::fs::write(&temporary, &script)
        .with_context(|| format!("write {}", temporary.display()))?;
    std::fs::rename(&temporary, &path).with_context(|| format!("write {}", path.display()))?;
    if options.dry_run {
        print!("{script}");
        eprintln!(
            "wrote {} ({} of {} runs); submit it with `sbatch {}`",
            path.display(),
            pending.len(),
            plan.len(),
            path.display()
        );
        return Ok(());
    }
    let output = Command::new("sbatch")
        .arg("--parsable")
        .arg(&path)
        .output()
        .context("run sbatch (is this a Slurm submit host? --dry-run writes the script only)")?;
    if !output.status.success() {
        bail!(
            "sbatch {} failed ({}): {}",
            path.display(),
            output.status,
            String::from_utf8_lossy(&output.stderr).trim()
        );
    }
    let stdout = String::from_utf8_lossy(&output.stdout);
    let job = stdout.trim().split(';').next().unwrap_or_default();
    println!(
        "submitted Slurm job {job}: {} of {} runs as array tasks {} ({}); collect with `trainer sweep --collect {}`",
        pending.len(),
        plan.len(),
        array_list(&pending),
        path.display(),
        dir.display()
    );
    Ok(())
}

/// `0-3,5,7-9`: the plan indices of `entries` (in order) as an sbatch array list.
fn array_list(entries: &[&PlanEntry]) -> String {
    let mut ranges: Vec<(usize, usize)> = Vec::new();
    for entry in entries {
        match ranges.last_mut() {
            Some((_, end)) if *end + 1 == entry.index => *end = entry.index,
            _ => ranges.push((entry.index, entry.index)),
        }
    }
    let texts: Vec<String> = ranges
        .iter()
        .map(|&(a, b)| {
            if a == b {
                a.to_string()
            } else {
                format!("{a}-{b}")
            }
        })
        .collect();
    texts.join(",")
}

/// A bash array of `words`.
fn bash_array(words: &[String]) -> String {
    let quoted: Vec<String> = words.iter().map(|w| quote(w)).collect();
    format!("({})", quoted.join(" "))
}

/// The `#SBATCH` lines of the user's options; a value with white space or control characters
/// (which would end the directive or inject a line) is refused by name.
fn directives(options: &SlurmOptions) -> anyhow::Result<Vec<String>> {
    let named = [
        ("partition", options.partition.clone()),
        ("time", options.time.clone()),
        (
            "cpus-per-task",
            options.cpus_per_task.map(|n| n.to_string()),
        ),
        ("mem", options.mem.clone()),
        ("account", options.account.clone()),
        ("qos", options.qos.clone()),
    ];
    let mut lines: Vec<String> = named
        .iter()
        .filter_map(|(name, value)| value.as_ref().map(|v| format!("--{name}={v}")))
        .collect();
    for option in &options.sbatch_options {
        if !option.starts_with('-') {
            bail!(
                "--sbatch-option {option:?}: expected an sbatch option such as --constraint=avx512"
            );
        }
        lines.push(option.clone());
    }
    if let Some(bad) = lines
        .iter()
        .find(|l| l.chars().any(|c| c.is_whitespace() || c.is_control()))
    {
        bail!("sbatch option {bad:?}: white space and control characters are not allowed");
    }
    Ok(lines)
}

/// Seconds of a Slurm time limit (`M`, `M:S`, `H:M:S`, `D-H`, `D-H:M`, `D-H:M:S`), if it is one.
fn time_limit_seconds(text: &str) -> Option<u64> {
    let (days, clock) = match text.split_once('-') {
        Some((d, rest)) => (d.parse::<u64>().ok()?, Some(rest)),
        None => (0, None),
    };
    let parts: Vec<u64> = clock
        .unwrap_or(text)
        .split(':')
        .map(|p| p.parse().ok())
        .collect::<Option<_>>()?;
    let within_day = match (clock.is_some(), parts.as_slice()) {
        (false, [m]) => m * 60,
        (false, [m, s]) => m * 60 + s,
        (true, [h]) => h * 3600,
        (true, [h, m]) => h * 3600 + m * 60,
        (_, [h, m, s]) => h * 3600 + m * 60 + s,
        _ => return None,
    };
    Some(days * 86_400 + within_day)
}

/// The sbatch script over `entries` (the plan's runs to submit).
fn script(dir: &Path, entries: &[&PlanEntry], options: &SlurmOptions) -> anyhow::Result<String> {
    check_limits(options)?;
    let mut out = header(dir, entries, options)?;
    for line in directives(options)? {
        out += &format!("#SBATCH {line}\n");
    }
    out += "set -u\ncase \"${SLURM_ARRAY_TASK_ID:?submit this script with sbatch}\" in\n";
    for entry in entries {
        out += &task_case(entry)?;
    }
    out += &TASK_BODY
        .replace("@CHECKPOINT@", run_dir::CHECKPOINT)
        .replace("@LOGS@", &run_dir::LOGS.join(" "))
        .replace("@ABORTED@", run_dir::ABORTED)
        .replace("@LOG@", run_dir::FIT_LOG)
        .replace("@EXIT@", run_dir::FIT_EXIT);
    Ok(out)
}

/// Refuses a throttle of 0 and a time limit within the signal grace.
fn check_limits(options: &SlurmOptions) -> anyhow::Result<()> {
    if options.max_running == Some(0) {
        bail!("--max-running must be at least 1");
    }
    let limit = options.time.as_deref().and_then(time_limit_seconds);
    if let Some(seconds) = limit.filter(|&s| s <= u64::from(options.signal_grace)) {
        bail!(
            "--time {} ({seconds} s) is not longer than --signal-grace {}: every task would stop and requeue itself at once",
            options.time.as_deref().unwrap_or_default(),
            options.signal_grace
        );
    }
    Ok(())
}

/// The sweep folder's name as a job name: anything but letters, digits, `-`, `_` and `.` is `_`.
fn job_name(dir: &Path) -> String {
    let name = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let keep = |c: char| c.is_ascii_alphanumeric() || c == '-' || c == '_' || c == '.';
    name.chars()
        .map(|c| if keep(c) { c } else { '_' })
        .collect()
}

/// The script's comment and its fixed `#SBATCH` lines.
fn header(dir: &Path, entries: &[&PlanEntry], options: &SlurmOptions) -> anyhow::Result<String> {
    let dir_text = dir
        .to_str()
        .context("the sweep folder's path is not UTF-8")?;
    let throttle = options
        .max_running
        .map(|n| format!("%{n}"))
        .unwrap_or_default();
    Ok(format!(
        "#!/bin/bash\n\
         # Written by `trainer sweep --slurm`: {count} runs of {plan} as a Slurm job array (task = plan\n\
         # index). Each task runs `trainer fit` fresh, or with --resume when its run folder holds a\n\
         # checkpoint, so a requeued task continues where it stopped. SIGTERM (preemption, requeue,\n\
         # scancel) makes `trainer fit` write its checkpoint and stop; {grace} s before the time limit\n\
         # Slurm sends USR1 to this script, which stops `trainer fit` the same way and requeues the task.\n\
         #SBATCH --job-name=sweep-{name}\n\
         #SBATCH --array={array}{throttle}\n\
         #SBATCH --output={output}\n\
         #SBATCH --open-mode=append\n\
         #SBATCH --requeue\n\
         #SBATCH --signal=B:USR1@{grace}\n",
        count = entries.len(),
        plan = plan::path(dir).display(),
        name = job_name(dir),
        grace = options.signal_grace,
        array = array_list(entries),
        output = Path::new(dir_text).join("slurm/%A_%a.out").display(),
    ))
}

/// The `case` branch of one run: its folder and its fresh and resumed commands.
fn task_case(entry: &PlanEntry) -> anyhow::Result<String> {
    let run_dir = entry
        .run_dir
        .to_str()
        .context("a run folder's path is not UTF-8")?;
    Ok(format!(
        "{index})  # {name}\n    run_dir={dir}\n    fresh={fresh}\n    resume={resume}\n    ;;\n",
        index = entry.index,
        name = entry.name.replace('\n', " "),
        dir = quote(run_dir),
        fresh = bash_array(&entry.command),
        resume = bash_array(&entry.resume_command),
    ))
}

/// What every task does once it knows its run.
const TASK_BODY: &str = r##"*) echo "trainer sweep: no run $SLURM_ARRAY_TASK_ID in this script" >&2; exit 2 ;;
esac
task="${SLURM_ARRAY_JOB_ID}_${SLURM_ARRAY_TASK_ID}"
mkdir -p "$run_dir" || exit 1
if [ -f "$run_dir/@CHECKPOINT@" ]; then
    command=("${resume[@]}")
else
    command=("${fresh[@]}")
    # an attempt killed before its first checkpoint left logs a fresh start would append to
    stale=()
    for log in @LOGS@; do [ -e "$run_dir/$log" ] && stale+=("$run_dir/$log"); done
    if [ ${#stale[@]} -gt 0 ]; then
        n=1
        while [ -e "$run_dir/@ABORTED@/$n" ]; do n=$((n + 1)); done
        mkdir -p "$run_dir/@ABORTED@/$n" && mv "${stale[@]}" "$run_dir/@ABORTED@/$n/" || exit 1
    fi
fi
rm -f "$run_dir/@EXIT@"
echo "# trainer sweep (slurm task $task, restart ${SLURM_RESTART_COUNT:-0}): ${command[*]}" >>"$run_dir/@LOG@"
time_limit=0
trap 'time_limit=1; kill -TERM "$child" 2>/dev/null' USR1
# Slurm's SIGTERM reaches trainer fit itself; a second one would end it before its checkpoint
trap ':' TERM
"${command[@]}" >>"$run_dir/@LOG@" 2>&1 </dev/null &
child=$!
while kill -0 "$child" 2>/dev/null; do wait "$child"; done
wait "$child"
status=$?
echo "$status" >"$run_dir/@EXIT@"
if [ "$time_limit" = 1 ] && [ "$status" = 143 ]; then
    echo "# trainer sweep: time limit near, checkpoint written; requeueing $task" >>"$run_dir/@LOG@"
    scontrol requeue "$task"
fi
exit "$status"
"##;

#[cfg(test)]
mod tests {
    use super::*;

    fn entry(index: usize) -> PlanEntry {
        PlanEntry {
            index,
            name: format!("defaults/seed{index}"),
            point: "defaults".into(),
            seed: index as u64,
            fmu: "/m.fmu".into(),
            total_steps: 10,
            run_dir: format!("/o/defaults/seed{index}").into(),
            command: vec!["/bin/trainer".into(), "fit".into(), "it's".into()],
            resume_command: vec!["/bin/trainer".into(), "fit".into(), "--resume".into()],
            config: None,
            config_error: None,
        }
    }

    #[test]
    fn array_lists_compress_ranges() {
        let entries: Vec<PlanEntry> = [0, 1, 2, 4, 6, 7].into_iter().map(entry).collect();
        let refs: Vec<&PlanEntry> = entries.iter().collect();
        assert_eq!(array_list(&refs), "0-2,4,6-7");
        assert_eq!(array_list(&refs[3..4]), "4");
    }

    #[test]
    fn slurm_time_limits_parse() {
        for (text, seconds) in [
            ("10", 600),
            ("10:30", 630),
            ("4:00:00", 14_400),
            ("1-2", 93_600),
            ("1-2:30", 95_400),
            ("1-0:0:5", 86_405),
        ] {
            assert_eq!(time_limit_seconds(text), Some(seconds), "{text}");
        }
        assert_eq!(time_limit_seconds("UNLIMITED"), None);
        assert_eq!(time_limit_seconds("1:2:3:4"), None);
    }

    #[test]
    fn words_are_quoted_for_bash() {
        assert_eq!(bash_array(&["a b".into(), "$x".into()]), "('a b' '$x')");
    }

    #[test]
    fn options_that_would_break_the_script_are_refused() {
        let options = |partition: &str, extra: &[&str]| SlurmOptions {
            partition: Some(partition.into()),
            time: None,
            cpus_per_task: Some(2),
            mem: None,
            account: None,
            qos: None,
            max_running: None,
            sbatch_options: extra.iter().map(|s| s.to_string()).collect(),
            signal_grace: 300,
            dry_run: true,
        };
        let good = directives(&options("cpu", &["--constraint=avx512"])).unwrap();
        assert_eq!(
            good,
            [
                "--partition=cpu",
                "--cpus-per-task=2",
                "--constraint=avx512"
            ]
        );
        for (partition, extra) in [
            ("cpu\n#SBATCH --x", &[][..]),
            ("a b", &[]),
            ("cpu", &["constraint"]),
        ] {
            let error = directives(&options(partition, extra))
                .unwrap_err()
                .to_string();
            assert!(error.contains("sbatch"), "{error}");
        }
        let mut short = options("cpu", &[]);
        short.time = Some("5:00".into());
        let error = script(Path::new("/o"), &[], &short)
            .unwrap_err()
            .to_string();
        assert!(
            error.contains("--time 5:00 (300 s) is not longer than --signal-grace 300"),
            "{error}"
        );
        let entries = [entry(3)];
        let text = script(Path::new("/o"), &[&entries[0]], &options("cpu", &[])).unwrap();
        assert!(text.contains("#SBATCH --array=3\n"), "{text}");
        assert!(text.contains("#SBATCH --partition=cpu\n"), "{text}");
        assert!(
            text.contains("fresh=('/bin/trainer' 'fit' 'it'\\''s')"),
            "{text}"
        );
    }
}
