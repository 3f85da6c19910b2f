//! Update throughput: gradient steps per second with a given configuration, against the
//! machine's sgemm measured in the same run.

use crate::config::{Config, ConfigError};
use crate::matmul::{matmul_with, use_kernel, Kernel, Mat, Output, Workers};
use crate::replay::{Batch, ReplayBuffer};
use crate::sac::Sac;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::time::Instant;

/// The result of [`update_throughput`].
#[derive(Clone, Copy, Debug)]
pub struct UpdateThroughput {
    /// Gradient steps per second of wall time (minibatch sampling included).
    pub updates_per_s: f64,
    /// Gradient steps per second of this process's CPU time (all threads): what a machine
    /// shared with other work would give with the CPU to itself, per core used.
    pub updates_per_cpu_s: f64,
    /// Floating-point operations of one update.
    pub flops_per_update: f64,
    /// Achieved GFLOP per CPU-second of the update.
    pub update_gflops: f64,
    /// The product kernel used.
    pub kernel: Kernel,
    /// GFLOP per CPU-second of the `batch x hidden x hidden` product with that kernel, same threads
    /// (for AMX, counted as the f32 product's flops: 2 per multiply-add of the logical product).
    pub sgemm_gflops: f64,
    /// The same with the `gemm` crate.
    pub gemm_crate_gflops: f64,
}

/// Times `updates` SAC updates on random transitions of the given dimensions, on `threads`
/// threads with the products of `config.matmul` (an error if this machine cannot run them).
pub fn update_throughput(
    config: &Config,
    (obs_dim, action_dim): (usize, usize),
    threads: usize,
    updates: usize,
) -> Result<UpdateThroughput, ConfigError> {
    let kernel = config.matmul.kernel()?;
    let measure = || {
        let timed = timed_updates(config, (obs_dim, action_dim), kernel, updates);
        UpdateThroughput {
            updates_per_s: timed.per_s,
            updates_per_cpu_s: timed.per_cpu_s,
            flops_per_update: timed.flops_per_update,
            update_gflops: timed.per_cpu_s * timed.flops_per_update / 1e9,
            kernel,
            sgemm_gflops: sgemm_gflops(kernel, config.hidden[0], config.batch_size),
            gemm_crate_gflops: sgemm_gflops(Kernel::Gemm, config.hidden[0], config.batch_size),
        }
    };
    Ok(Workers::default().install(threads, measure))
}

/// What [`timed_updates`] measured.
struct Timed {
    per_s: f64,
    per_cpu_s: f64,
    flops_per_update: f64,
}

/// `updates` SAC updates of `config` on random transitions, on the calling thread's pool, after
/// a tenth as many to warm caches and buffers: updates per second of wall and of CPU time.
fn timed_updates(
    config: &Config,
    (obs_dim, action_dim): (usize, usize),
    kernel: Kernel,
    updates: usize,
) -> Timed {
    let _products = use_kernel(kernel);
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let mut sac = Sac::new(config, obs_dim, action_dim, &mut rng);
    let buffer = ReplayBuffer::random(10_000, obs_dim, action_dim, &mut rng);
    let mut batch = Batch::default();
    let mut run = |n: usize, rng: &mut ChaCha8Rng| {
        for _ in 0..n {
            buffer.sample(config.batch_size, rng, &mut batch);
            sac.update(&batch, rng);
        }
    };
    run(updates.div_ceil(10), &mut rng);
    let (start, cpu_start) = (Instant::now(), process_cpu_seconds());
    run(updates, &mut rng);
    Timed {
        per_s: updates as f64 / start.elapsed().as_secs_f64(),
        per_cpu_s: updates as f64 / (process_cpu_seconds() - cpu_start),
        flops_per_update: sac.update_flops(config.batch_size),
    }
}

/// The thread counts `threads = "auto"` chooses between: 1, and every core this process may
/// use (its CPU affinity, as `std::thread::available_parallelism` reads it) when that is more.
pub fn thread_candidates() -> Vec<usize> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    match cores.min(crate::config::MAX_THREADS) {
        1 => vec![1],
        cores => vec![1, cores],
    }
}

/// `threads = "auto"`: of [`thread_candidates`], the count that ran `updates` updates of
/// `config` (random transitions, its own generator: the run's state is not touched) in the
/// least wall time, and each candidate's updates per second. A single candidate is not timed.
pub fn fastest_threads(
    config: &Config,
    dims: (usize, usize),
    updates: usize,
) -> Result<(usize, Vec<(usize, f64)>), ConfigError> {
    let kernel = config.matmul.kernel()?;
    let candidates = thread_candidates();
    if candidates.len() == 1 {
        return Ok((1, vec![]));
    }
    let mut workers = Workers::default();
    let measured: Vec<(usize, f64)> = candidates
        .into_iter()
        .map(|n| {
            let timed = workers.install(n, || timed_updates(config, dims, kernel, updates));
            (n, timed.per_s)
        })
        .collect();
    let fastest = measured.iter().max_by(|a, b| a.1.total_cmp(&b.1));
    Ok((fastest.map_or(1, |m| m.0), measured))
}

/// GFLOP per CPU-second of `[batch x n] x [n x n]` products (the hidden-layer shape) on this
/// machine, with the calling thread's threads (see [`Workers`]).
pub fn sgemm_gflops(kernel: Kernel, n: usize, batch: usize) -> f64 {
    let a = vec![0.5f32; batch * n];
    let b = vec![0.25f32; n * n];
    let mut c = vec![0.0f32; batch * n];
    let mut products = |reps: usize| {
        for _ in 0..reps {
            let (a, b) = (Mat::new(&a, batch, n), Mat::new(&b, n, n).t());
            matmul_with(kernel, &mut c, Output::Overwrite, a, b);
        }
    };
    let reps = 2000;
    products(reps / 10);
    let start = process_cpu_seconds();
    products(reps);
    2.0 * (batch * n * n) as f64 * reps as f64 / (process_cpu_seconds() - start) / 1e9
}

/// CPU time used by this process so far, all threads, in seconds.
pub fn process_cpu_seconds() -> f64 {
    let mut t = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes one timespec; CLOCK_PROCESS_CPUTIME_ID is always available on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut t) };
    t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9
}
