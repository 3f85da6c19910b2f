//! act() latency of the shipped Hopper policy (15-256-256-3), in one run: the runtime's scalar,
//! AVX and (where the CPU has it) AVX-512 row kernels and the columns kernel of a packed policy
//! (`Policy::pack`, what the C ABI runs on AVX-512 CPUs), one observation and batches of 256 (per
//! observation), the C ABI called from Rust, candle's CPU forward, and `benches/c/act_bench.c`
//! calling the static library from C. Per-call time of 2000 batches of 20 calls, minimum and
//! median; the Rust rows take their batches in turn, so that a burst of load on the machine hits
//! every row alike. `cargo bench -p policy-ffi --bench act_table`.

#[path = "../../runtime/tests/support/candle_actor.rs"]
mod candle_actor;
#[path = "../tests/support/compile.rs"]
mod compile;
#[path = "../tests/support/lib_dir.rs"]
mod lib_dir;

use std::hint::black_box;
use std::path::Path;
use std::process::Command;
use std::time::Instant;

use candle_actor::CandleActor;
use policy_ffi::{policy_act, policy_free, policy_load_bytes, PolicyHandle, POLICY_OK};
use policy_runtime::{Batch, Kernel, Packed, Policy, PolicyDef};

const BATCHES: usize = 2000;
const CALLS: usize = 20;

/// One row of the table: its name and the per-call seconds of each batch.
struct Row {
    name: String,
    times: Vec<f64>,
}

impl Row {
    fn min(&self) -> f64 {
        self.times[0]
    }

    fn median(&self) -> f64 {
        self.times[self.times.len() / 2]
    }
}

/// A row to time: its name, the observations one call computes, and the call.
type Call<'a> = (String, usize, Box<dyn FnMut() + 'a>);

/// Times `calls` in turn, batch by batch; each closure is one call, its time divided by its
/// observations.
fn interleaved(mut calls: Vec<Call<'_>>) -> Vec<Row> {
    let mut times = vec![Vec::with_capacity(BATCHES); calls.len()];
    for _ in 0..BATCHES {
        for ((_, observations, call), times) in calls.iter_mut().zip(&mut times) {
            let start = Instant::now();
            for _ in 0..CALLS {
                call();
            }
            let calls = (CALLS * *observations) as f64;
            times.push(start.elapsed().as_secs_f64() / calls);
        }
    }
    calls
        .into_iter()
        .zip(times)
        .map(|((name, _, _), mut times)| {
            times.sort_by(f64::total_cmp);
            Row { name, times }
        })
        .collect()
}

/// `bytes` copied so that the largest layer's weights start on a 64-byte line, as
/// `policy_load_*` place them; the copy and where the policy starts in it.
fn line_aligned(bytes: &[u8]) -> (Vec<u8>, usize) {
    let policy = Policy::parse(bytes).unwrap();
    let largest = policy.layers().max_by_key(|l| l.weights.len()).unwrap();
    let at = largest.weights.as_ptr().addr() - bytes.as_ptr().addr();
    let mut copy: Vec<u8> = Vec::with_capacity(bytes.len() + 63);
    let start = (64 - (copy.as_ptr().addr() + at) % 64) % 64;
    copy.resize(start, 0);
    copy.extend_from_slice(bytes);
    (copy, start)
}

/// Builds and runs `benches/c/act_bench.c` against the static library; its rows.
fn c_rows(policy_file: &Path) -> Vec<Row> {
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR"));
    let binary = Path::new(env!("CARGO_TARGET_TMPDIR")).join("act_bench");
    let path = |p: &Path| p.display().to_string();
    let mut args: Vec<String> = ["-std=c11", "-O2", "-Wall", "-Wextra", "-Werror"]
        .map(String::from)
        .into();
    args.push(format!("-I{}", manifest.join("include").display()));
    args.extend([
        path(&manifest.join("benches/c/act_bench.c")),
        "-o".into(),
        path(&binary),
    ]);
    args.push(path(&lib_dir::cargo_lib_dir().join("libpolicy_ffi.a")));
    args.extend(["-lpthread", "-ldl", "-lm"].map(String::from));
    compile::compile("gcc", &args);
    let output = Command::new(&binary).arg(policy_file).output().unwrap();
    assert!(output.status.success(), "act_bench failed");
    String::from_utf8(output.stdout)
        .unwrap()
        .lines()
        .map(|line| {
            let fields: Vec<&str> = line.split('|').collect();
            let micros = |i: usize| fields[i].parse::<f64>().unwrap() * 1e-6;
            // Two points stand for the distribution: what `min` and `median` read.
            Row {
                name: fields[0].to_string(),
                times: vec![micros(1), micros(2), micros(2)],
            }
        })
        .collect()
}

fn main() {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/hopper/policies/hopper-sac.fpol");
    let file = std::fs::read(&path).unwrap();
    let (aligned, start) = line_aligned(&file);
    let policy = Policy::parse(&aligned[start..]).unwrap();
    let unaligned = Policy::parse(&file).unwrap();
    let candle = CandleActor::new(&PolicyDef::from_policy(&policy));
    let avx = Kernel::avx().expect("this bench compares the AVX kernel");
    let observation: Vec<f32> = (0..15).map(|i| 0.1 * i as f32 - 0.7).collect();
    let handle = load(&file);
    let ffi = || {
        let mut action = [0.0f32; 3];
        // SAFETY: a live handle and buffers of the lengths passed.
        let status =
            unsafe { policy_act(handle, observation.as_ptr(), 15, action.as_mut_ptr(), 3) };
        assert_eq!(status, POLICY_OK);
        black_box(action);
    };
    let mut buffer = vec![0.0f32; policy.packed_len()];
    let packed = policy.pack(&mut buffer).unwrap();
    let batch = batch_of(&observation, 256);
    // each kernel this CPU runs, the packed policy and batches, then AVX on weights off the line
    let mut calls: Vec<Call<'_>> = Kernel::available()
        .map(|kernel| {
            let row = format!("runtime, {} kernel", kernel.name());
            (row, 1, act(kernel, policy, &observation))
        })
        .collect();
    calls.extend(avx512_calls((policy, &packed), &observation, &batch));
    calls.extend([
        (
            "runtime, avx kernel, weights not line-aligned".into(),
            1,
            act(avx, unaligned, &observation),
        ),
        ("Rust -> C ABI policy_act".into(), 1, Box::new(ffi)),
        (
            "candle-core CPU".into(),
            1,
            Box::new(|| {
                black_box(candle.act(black_box(&observation)));
            }),
        ),
    ]);
    let mut rows = interleaved(calls);
    rows.extend(c_rows(&path));
    // SAFETY: the handle from policy_load_bytes, freed once.
    assert_eq!(unsafe { policy_free(handle) }, POLICY_OK);

    print_table(&rows);
}

/// One `act` of `policy` on `kernel`.
fn act<'a>(kernel: Kernel, policy: Policy<'a>, observation: &'a [f32]) -> Box<dyn FnMut() + 'a> {
    Box::new(move || {
        let mut action = [0.0f32; 3];
        policy
            .act_with(kernel, black_box(observation), &mut action)
            .unwrap_or_else(|e| panic!("{}: {e}", kernel.name()));
        black_box(action);
    })
}

/// The C bench's batch: `rows` copies of the observation, shifted by 0.001 every row.
fn batch_of(observation: &[f32], rows: usize) -> Vec<f32> {
    let size = observation.len();
    (0..rows * size)
        .map(|i| observation[i % size] + 0.001 * (i / size) as f32)
        .collect()
}

/// The policy loaded through the C ABI.
fn load(file: &[u8]) -> *mut PolicyHandle {
    let mut handle: *mut PolicyHandle = std::ptr::null_mut();
    // SAFETY: a buffer of its length and a writable handle pointer.
    let loaded = unsafe { policy_load_bytes(file.as_ptr(), file.len(), &mut handle) };
    assert_eq!(loaded, POLICY_OK);
    handle
}

/// The rows only AVX-512 CPUs have (none elsewhere): the packed policy's columns kernel, one
/// observation and a batch, and the lanes kernel's batch.
fn avx512_calls<'a>(
    (policy, packed): (Policy<'a>, &'a Packed<'a, 'a>),
    observation: &'a [f32],
    observations: &'a [f32],
) -> Vec<Call<'a>> {
    let Some(avx512) = Kernel::avx512() else {
        eprintln!("no avx512 or columns kernel rows: this CPU has no AVX-512F");
        return Vec::new();
    };
    let rows = observations.len() / observation.len();
    let batch = Batch {
        rows,
        observation_stride: observation.len(),
        action_stride: 3,
    };
    let (mut actions, mut packed_actions) = (vec![0.0f32; rows * 3], vec![0.0f32; rows * 3]);
    let single = move || {
        let mut action = [0.0f32; 3];
        let result = packed.act_with(avx512, black_box(observation), &mut action);
        black_box((result.unwrap(), action));
    };
    let lanes = move || {
        let obs = black_box(observations);
        policy
            .act_batch_with(avx512, obs, &mut actions, batch)
            .unwrap();
        black_box(&actions);
    };
    let columns = move || {
        let obs = black_box(observations);
        packed
            .act_batch_with(avx512, obs, &mut packed_actions, batch)
            .unwrap();
        black_box(&packed_actions);
    };
    vec![
        (
            "runtime, packed policy, columns kernel (avx512)".into(),
            1,
            Box::new(single),
        ),
        (
            format!("runtime, act_batch of {rows}, lanes kernel (avx512, per observation)"),
            rows,
            Box::new(lanes),
        ),
        (
            format!(
                "runtime, packed act_batch of {rows}, columns kernel (avx512, per observation)"
            ),
            rows,
            Box::new(columns),
        ),
    ]
}

/// The rows as the README's markdown table, each against the first row's median.
fn print_table(rows: &[Row]) {
    let anchor = rows[0].median();
    println!("| act(), Hopper policy 15-256-256-3, per observation | min µs | median µs | scalar / row (median) |");
    println!("|---|---|---|---|");
    for row in rows {
        println!(
            "| {} | {:.2} | {:.2} | {:.2} |",
            row.name,
            row.min() * 1e6,
            row.median() * 1e6,
            anchor / row.median()
        );
    }
}
