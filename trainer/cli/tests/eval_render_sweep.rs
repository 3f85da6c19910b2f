//! `trainer eval`, `render` and `sweep` through the real binary on the real Pendulum and Hopper
//! FMUs (`cargo xtask fmu` first), with policy files from policy-runtime's encoder.

mod common;
mod fixtures;

use common::{failure, scratch, trainer};
use fixtures::{eval_json, fmu, policy_bytes, write, HOPPER, PENDULUM};
use std::path::Path;

/// Checks the JSON shape and the statistics; returns the episodes' (seed, return, length).
fn check_shape(text: &str, first_seed: u64, episodes: usize) -> Vec<(u64, f64, u64)> {
    assert_eq!(
        text.lines().count(),
        1,
        "--json prints exactly one line: {text}"
    );
    let value: serde_json::Value = serde_json::from_str(text).expect("one JSON object");
    let object = value.as_object().expect("a JSON object");
    let mut keys: Vec<&str> = object.keys().map(String::as_str).collect();
    keys.sort();
    assert_eq!(keys, ["episodes", "mean", "std"], "{text}");
    let rows: Vec<(u64, f64, u64)> = value["episodes"]
        .as_array()
        .expect("episodes is an array")
        .iter()
        .map(|e| {
            assert_eq!(e.as_object().unwrap().len(), 3, "{e}");
            (
                e["seed"].as_u64().unwrap(),
                e["return"].as_f64().unwrap(),
                e["length"].as_u64().unwrap(),
            )
        })
        .collect();
    assert_eq!(rows.len(), episodes);
    let seeds: Vec<u64> = rows.iter().map(|r| r.0).collect();
    assert_eq!(
        seeds,
        (first_seed..first_seed + episodes as u64).collect::<Vec<_>>(),
        "episode i uses seed S + i"
    );
    let n = rows.len() as f64;
    let mean = rows.iter().map(|r| r.1).sum::<f64>() / n;
    let std = (rows.iter().map(|r| (r.1 - mean).powi(2)).sum::<f64>() / n).sqrt();
    assert!(
        (value["mean"].as_f64().unwrap() - mean).abs() <= 1e-9 * mean.abs().max(1.0),
        "{text}"
    );
    assert!(
        (value["std"].as_f64().unwrap() - std).abs() <= 1e-9 * std.max(1.0),
        "{text}"
    );
    rows
}

#[test]
fn pendulum_eval_is_bit_reproducible_and_prints_one_json_object() {
    let dir = scratch();
    let policy = write(dir.path(), "pendulum.policy", &policy_bytes(&PENDULUM, 1));
    let first = eval_json(&policy, "pendulum.fmu", &["--episodes", "3", "--seed", "5"]);
    let second = eval_json(&policy, "pendulum.fmu", &["--episodes", "3", "--seed", "5"]);
    assert_eq!(first, second, "two evaluations gave different bits");
    let rows = check_shape(&first, 5, 3);
    assert!(
        rows.iter().all(|r| r.2 == 200),
        "Pendulum episodes are 200 steps: {first}"
    );
    assert!(
        rows[0].1 != rows[1].1 && rows[1].1 != rows[2].1,
        "seeds change the initial state: {first}"
    );
    let short = eval_json(
        &policy,
        "pendulum.fmu",
        &["--episodes", "1", "--seed", "5", "--max-steps", "50"],
    );
    assert_eq!(
        check_shape(&short, 5, 1)[0].2,
        50,
        "--max-steps cuts the episode"
    );

    let fmu = fmu("pendulum.fmu");
    let table = trainer(&[
        "eval",
        policy.to_str().unwrap(),
        fmu.to_str().unwrap(),
        "--episodes",
        "3",
        "--seed",
        "5",
    ]);
    let table = String::from_utf8(table.stdout).unwrap();
    assert!(
        table.contains("seed") && table.contains("mean") && table.contains("std"),
        "{table}"
    );
    assert_eq!(
        table.lines().count(),
        5,
        "header, 3 episodes, statistics: {table}"
    );
}

#[test]
fn hopper_eval_is_bit_reproducible() {
    let dir = scratch();
    let policy = write(dir.path(), "hopper.policy", &policy_bytes(&HOPPER, 2));
    let first = eval_json(&policy, "hopper.fmu", &["--episodes", "3"]);
    assert_eq!(
        first,
        eval_json(&policy, "hopper.fmu", &["--episodes", "3"]),
        "two evaluations gave different bits"
    );
    let rows = check_shape(&first, 0, 3);
    assert!(rows.iter().all(|r| (1..=1000).contains(&r.2)), "{first}");
}

/// `trainer eval POLICY FMU` plus `extra` fails with an error that contains each of `expected`.
fn eval_fails_naming(policy: &Path, fmu: &Path, extra: &[&str], expected: &[&str]) {
    let mut args = vec!["eval", policy.to_str().unwrap(), fmu.to_str().unwrap()];
    args.extend_from_slice(extra);
    let error = failure(&args);
    for text in expected {
        assert!(
            error.contains(text),
            "{args:?}: expected '{text}' in:\n{error}"
        );
    }
}

#[test]
fn eval_names_what_does_not_fit() {
    let dir = scratch();
    let (pendulum, hopper) = (fmu("pendulum.fmu"), fmu("hopper.fmu"));
    let hopper_policy = write(dir.path(), "hopper.policy", &policy_bytes(&HOPPER, 2));
    eval_fails_naming(
        &hopper_policy,
        &pendulum,
        &["--json"],
        &[
            "takes 15 observations and gives 3 actions",
            "3 observations (cos_theta, sin_theta, angular_velocity) and 1 actions (torque)",
        ],
    );
    let wrong_range = fixtures::Shape {
        low: -1.0,
        high: 1.0,
        ..PENDULUM
    };
    let policy = write(dir.path(), "range.policy", &policy_bytes(&wrong_range, 1));
    let range = "action 0 (`torque`): the policy scales to [-1, 1], the FMU's range is [-2, 2]";
    eval_fails_naming(&policy, &pendulum, &[], &[range]);
    let renamed = fixtures::Shape {
        observations: &["cos_theta", "sin_theta", "omega"],
        ..PENDULUM
    };
    let policy = write(dir.path(), "names.policy", &policy_bytes(&renamed, 1));
    let names = "observation 2 of the policy is `omega`, of the FMU `angular_velocity`";
    eval_fails_naming(&policy, &pendulum, &[], &[names]);
    let mut corrupt = policy_bytes(&PENDULUM, 1);
    corrupt[40] ^= 1; // the lowest bit of the first weight: still a number, but the CRC-32 no longer matches
    let policy = write(dir.path(), "corrupt.policy", &corrupt);
    let corrupt = ["not a valid policy file", "checksum mismatch"];
    eval_fails_naming(&policy, &pendulum, &[], &corrupt);
    let zero = "--episodes and --max-steps must be at least 1";
    eval_fails_naming(&policy, &pendulum, &["--episodes", "0"], &[zero]);
    let absent = dir.path().join("absent.policy");
    eval_fails_naming(&absent, &hopper, &[], &["absent.policy"]);
}

/// `trainer render` of `policy` on `fmu` with `extra` flags, the charts at `out`: what it prints.
fn render(policy: &Path, fmu: &Path, out: &Path, extra: &[&str]) -> String {
    let mut args = vec![
        "render",
        policy.to_str().unwrap(),
        fmu.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    String::from_utf8(trainer(&args).stdout).unwrap()
}

/// The PNG at `path`, decoded: its width, height and how many different pixels it has.
fn decode_png(path: &Path) -> (u32, u32, usize) {
    let file = std::io::BufReader::new(std::fs::File::open(path).unwrap());
    let mut reader = png::Decoder::new(file).read_info().expect("a PNG");
    let mut pixels = vec![0; reader.output_buffer_size()];
    let frame = reader
        .next_frame(&mut pixels)
        .expect("PNG pixels that decode");
    let pixel_size = frame.line_size / frame.width as usize;
    let distinct: std::collections::HashSet<&[u8]> = pixels[..frame.buffer_size()]
        .chunks_exact(pixel_size)
        .collect();
    (frame.width, frame.height, distinct.len())
}

/// The CSV at `path`: its header and rows.
fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut reader = csv::Reader::from_path(path).expect("the series CSV");
    let header = reader.headers().unwrap().iter().map(String::from).collect();
    let rows = reader
        .records()
        .map(|r| r.unwrap().iter().map(String::from).collect());
    (header, rows.collect())
}

/// The charted series are the episode `trainer eval` scores: the rewards sum to its return bit
/// for bit over its length, the first observation is the FMU's after `reset(seed)`, and every
/// FMU input is the policy file's action for the observation in the same row.
#[test]
fn render_charts_the_pendulum_episode_that_eval_scores() {
    let dir = scratch();
    let bytes = policy_bytes(&PENDULUM, 1);
    let policy = write(dir.path(), "pendulum.policy", &bytes);
    let (pendulum, png) = (fmu("pendulum.fmu"), dir.path().join("charts.png"));
    let size = ["--width", "800", "--height", "600", "--seed", "4"];
    let printed = render(&policy, &pendulum, &png, &size);
    let (width, height, colours) = decode_png(&png);
    assert_eq!((width, height), (800, 600), "the size asked");
    assert!(colours > 3, "the charts have lines: {colours} colours");
    assert!(
        !dir.path().join("charts.gif").exists(),
        "the Pendulum has no drawing"
    );

    let (header, rows) = read_csv(&dir.path().join("charts.csv"));
    let columns = "step time cos_theta sin_theta angular_velocity torque reward return";
    assert_eq!(header.join(" "), columns);
    let evaluation = eval_json(&policy, "pendulum.fmu", &["--episodes", "1", "--seed", "4"]);
    let (_, ret, length) = check_shape(&evaluation, 4, 1)[0];
    assert_eq!(
        rows.len() as u64,
        length + 1,
        "a row per moment: the reset, every step"
    );
    let number = |field: &str| field.parse::<f64>().expect("a number");
    let mut sum = 0.0;
    for row in &rows[..rows.len() - 1] {
        sum += number(&row[6]);
    }
    assert_eq!(
        sum.to_bits(),
        ret.to_bits(),
        "the rewards charted sum to eval's {ret}"
    );
    assert_eq!(number(&rows[rows.len() - 2][7]), ret);
    assert!(rows.last().unwrap()[5..].iter().all(String::is_empty));
    assert!(printed.contains(&format!("return {ret:.3}")), "{printed}");

    let observation =
        |row: &[String]| -> Vec<f32> { row[2..5].iter().map(|v| v.parse().unwrap()).collect() };
    let mut env = fmu_env::FmuEnv::load(&pendulum, None).unwrap();
    assert_eq!(
        observation(&rows[0]),
        env.reset(4).unwrap(),
        "o_0 is reset(4)'s"
    );
    let runtime = policy_runtime::Policy::parse(&bytes).unwrap();
    let mut torque = [0f32];
    for row in &rows[..rows.len() - 1] {
        runtime.act(&observation(row), &mut torque).unwrap();
        assert_eq!(number(&row[5]), f64::from(torque[0]), "row {}", row[0]);
    }
}

/// The Hopper, known by its modelIdentifier, also gets its drawing: a GIF beside the charts,
/// one frame every `--frame-every` steps of the episode `trainer eval` scores.
#[test]
fn render_draws_the_hopper_as_an_animated_gif_beside_its_charts() {
    let dir = scratch();
    let policy = write(dir.path(), "hopper.policy", &policy_bytes(&HOPPER, 2));
    let (hopper, png) = (fmu("hopper.fmu"), dir.path().join("episode.png"));
    let printed = render(&policy, &hopper, &png, &["--seed", "1"]);
    let (width, height, _) = decode_png(&png);
    assert_eq!(
        (width, height),
        (960, 1200),
        "240 pixels for each of 3 observation panels, the inputs and the rewards"
    );

    let gif_path = dir.path().join("episode.gif");
    let mut decoder = gif::DecodeOptions::new()
        .read_info(std::fs::File::open(&gif_path).unwrap())
        .expect("a GIF");
    assert_eq!((decoder.width(), decoder.height()), (480, 270));
    let mut frames = 0;
    let mut first_and_last = Vec::new();
    while let Some(frame) = decoder.read_next_frame().expect("a valid frame") {
        frames += 1;
        first_and_last.truncate(1);
        first_and_last.push(frame.buffer.to_vec());
    }
    assert!(printed.contains(&format!("{frames} frames")), "{printed}");
    assert_ne!(first_and_last[0], first_and_last[1], "the hopper moved");
    let evaluation = eval_json(&policy, "hopper.fmu", &["--episodes", "1", "--seed", "1"]);
    let length = check_shape(&evaluation, 1, 1)[0].2 as usize;
    assert_eq!(
        frames,
        length / 2 + 1,
        "one frame every 2 steps of the {length} steps, and the initial state"
    );
    let (header, rows) = read_csv(&dir.path().join("episode.csv"));
    assert_eq!(
        header.len(),
        2 + 15 + 3 + 2,
        "the policy's observations, not the drawing's"
    );
    assert_eq!(rows.len(), length + 1);
}

#[test]
fn render_names_what_it_cannot_do() {
    let dir = scratch();
    let policy = write(dir.path(), "pendulum.policy", &policy_bytes(&PENDULUM, 1));
    let (pendulum, gif) = (fmu("pendulum.fmu"), dir.path().join("episode.gif"));
    let args = [
        "render",
        policy.to_str().unwrap(),
        pendulum.to_str().unwrap(),
    ];
    let with = |extra: &[&str]| failure(&[&args[..], extra].concat());
    let error = with(&["--out", gif.to_str().unwrap()]);
    assert!(
        error.contains("episode.gif must name a .png file"),
        "{error}"
    );
    let error = with(&["--frame-every", "0"]);
    assert!(
        error.contains("--frame-every must be at least 1"),
        "{error}"
    );
    let error = with(&["--width", "100"]);
    assert!(error.contains("100 is not in 400..=8192"), "{error}");
}

/// The short Pendulum sweep's arguments: 2 gammas x 2 taus x 1 seed; tau = 7 is outside [0, 1], so
/// those two runs fail.
fn short_sweep_args<'a>(pendulum: &'a str, out: &'a str) -> Vec<&'a str> {
    let mut args = vec!["sweep", "--fmu", pendulum, "--out", out];
    args.extend(["--grid", "gamma=0.9,0.99", "--grid", "tau=0.01,7"]);
    args.extend(["--seeds", "1", "--steps", "400", "--parallel", "2"]);
    for setting in [
        "warmup_steps=200",
        "hidden=[32,32]",
        "batch_size=32",
        "eval_interval=400",
        "eval_episodes=1",
    ] {
        args.extend(["--set", setting]);
    }
    args
}

/// The summary table has a full row for each finished point and names each failed run.
fn check_sweep_table(table: &str) {
    for point in ["gamma=0.9 tau=0.01", "gamma=0.99 tau=0.01"] {
        let row = table
            .lines()
            .find(|l| l.starts_with(&format!("| {point} |")))
            .unwrap_or_else(|| panic!("{point}: {table}"));
        assert!(row.contains("| 1/1 |") && !row.contains('—'), "{row}");
    }
    for point in ["gamma=0.9 tau=7", "gamma=0.99 tau=7"] {
        assert!(
            table.contains(&format!("| {point} | 0/1 | — | — |")),
            "{table}"
        );
        assert!(
            table.contains(&format!("- {point} seed 0: trainer fit exited")),
            "{table}"
        );
    }
}

/// The run folders: the failed run's log says why, a finished run has its episodes and config.
fn check_sweep_runs(out: &Path) {
    let log = std::fs::read_to_string(out.join("gamma-0.9_tau-7/seed0/fit.log")).unwrap();
    assert!(
        log.contains("tau and gamma must lie in [0, 1]"),
        "the failed run's log says why: {log}"
    );
    let finished = out.join("gamma-0.99_tau-0.01/seed0");
    let episodes = std::fs::read_to_string(finished.join("episodes.csv")).unwrap();
    assert_eq!(
        episodes.lines().count(),
        3,
        "two 200-step episodes: {episodes}"
    );
    let config = std::fs::read_to_string(finished.join("config.toml")).unwrap();
    assert!(
        config.contains("hidden = [32, 32]") && config.contains("total_steps = 400"),
        "{config}"
    );
    assert!(
        config.contains("threads = 1"),
        "runs side by side learn on one thread each: {config}"
    );
}

#[test]
fn sweep_runs_the_grid_in_parallel_and_reports_failed_runs() {
    let dir = scratch();
    let (pendulum, out) = (fmu("pendulum.fmu"), dir.path().join("sweep"));
    let (fmu_arg, out_arg) = (pendulum.to_str().unwrap(), out.to_str().unwrap());
    let printed = String::from_utf8(trainer(&short_sweep_args(fmu_arg, out_arg)).stdout).unwrap();
    let table = std::fs::read_to_string(out.join("table.md")).expect("table.md written");
    assert!(printed.contains(&table), "the table is printed too");
    check_sweep_table(&table);
    check_sweep_runs(&out);
    let png = std::fs::read(out.join("curves.png")).expect("curves.png written");
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let repeated = [
        "sweep",
        "--fmu",
        fmu_arg,
        "--grid",
        "gamma=0.9",
        "--grid",
        "gamma=0.99",
        "--steps",
        "400",
        "--out",
        out_arg,
    ];
    assert!(failure(&repeated).contains("--grid repeats the key `gamma`"));
}

/// Runs scripts/sweep-archive.sh with `args`; its output, and whether it succeeded.
fn sweep_archive(args: &[&Path]) -> (String, bool) {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scripts/sweep-archive.sh");
    let output = std::process::Command::new("bash")
        .arg(script)
        .args(args)
        .output()
        .expect("run bash");
    let text = String::from_utf8_lossy(&output.stdout).into_owned()
        + &String::from_utf8_lossy(&output.stderr);
    (text, output.status.success())
}

/// The table's rows of the points that finished.
fn finished_rows(table: &str) -> Vec<&str> {
    let points = ["| gamma=0.9 tau=0.01 |", "| gamma=0.99 tau=0.01 |"];
    let rows: Vec<&str> = table
        .lines()
        .filter(|l| points.iter().any(|p| l.starts_with(p)))
        .collect();
    assert_eq!(rows.len(), 2, "{table}");
    rows
}

#[test]
fn finished_runs_kept_without_checkpoints_are_collected_and_not_run_again() {
    let dir = scratch();
    let (pendulum, out) = (fmu("pendulum.fmu"), dir.path().join("sweep"));
    let (fmu_arg, out_arg) = (pendulum.to_str().unwrap(), out.to_str().unwrap());
    trainer(&short_sweep_args(fmu_arg, out_arg));
    let table = std::fs::read_to_string(out.join("table.md")).unwrap();
    let archive = dir.path().join("archive");
    let (said, ok) = sweep_archive(&[Path::new("save"), &out, &archive]);
    assert!(ok && said.contains("2 finished runs copied"), "{said}");
    let kept = archive.join("gamma-0.99_tau-0.01/seed0");
    assert!(kept.join("evals.csv").exists() && !kept.join("checkpoint.bin").exists());
    // a machine without the work tree: the run folders are gone, the archive comes back
    std::fs::remove_dir_all(&out).unwrap();
    let (said, ok) = sweep_archive(&[Path::new("restore"), &archive, &out]);
    assert!(ok && said.contains("2 finished runs copied"), "{said}");
    let collected = trainer(&["sweep", "--collect", out_arg]);
    let restored = std::fs::read_to_string(out.join("table.md")).unwrap();
    assert_eq!(finished_rows(&restored), finished_rows(&table));
    assert!(String::from_utf8_lossy(&collected.stdout).contains("2 of 4 runs finished"));
    // the sweep goes on: the kept runs are not run again, the others are
    let episodes = std::fs::read_to_string(out.join("gamma-0.99_tau-0.01/seed0/episodes.csv"));
    let again = trainer(&short_sweep_args(fmu_arg, out_arg));
    let stderr = String::from_utf8_lossy(&again.stderr);
    assert!(
        stderr.contains("2 runs of 400 steps (2 finished before)"),
        "{stderr}"
    );
    let after = std::fs::read_to_string(out.join("gamma-0.99_tau-0.01/seed0/episodes.csv"));
    assert_eq!(
        after.unwrap(),
        episodes.unwrap(),
        "a kept run was run again"
    );
    let kept = out.join("gamma-0.99_tau-0.01/seed0");
    assert!(!kept.join("checkpoint.bin").exists() && !kept.join("fit.log").exists());
    let fresh = failure(&["fit", fmu_arg, "--run-dir", kept.to_str().unwrap()]);
    assert!(
        fresh.contains("holds a finished run kept without its checkpoint"),
        "{fresh}"
    );
    // nothing is overwritten, and another sweep's archive is refused
    let (said, ok) = sweep_archive(&[Path::new("save"), &out, &archive]);
    assert!(ok && said.contains("0 finished runs copied") && said.contains("2 already there"));
    let plan = std::fs::read_to_string(archive.join("plan.jsonl")).unwrap();
    std::fs::write(
        archive.join("plan.jsonl"),
        plan.replace("\"seed\":0", "\"seed\":5"),
    )
    .unwrap();
    let (said, ok) = sweep_archive(&[Path::new("restore"), &archive, &out]);
    assert!(!ok && said.contains("describes another sweep"), "{said}");
}
