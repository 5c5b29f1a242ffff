//! The embedded online loop: one trial at a time, fixed memory, exact checkpoints.
//!
//! ```text
//! cargo run --release --example online
//! ```
//!
//! A controller on a robot runs Algorithm 1 one trial at a time: ask θ, run
//! the trial, tell its reward. Here the "robot" is a simulated trial that
//! fails now and then (the trial is dropped: its ask is spent, nothing is
//! told). The optimiser is SIR with a fixed `capacity`, so its memory is
//! bounded and, once its buffers have grown to their working size, `ask_into`
//! and `tell` allocate nothing; a global allocator that counts allocations
//! checks that over the second half of the run.
//! Every `EVERY` completed trials the state is written with `save`
//! (postcard, checksum, temporary file + rename). Then the power is cut in
//! the middle of the run: the run resumed from the last checkpoint with
//! `Rlpf::load` redoes the lost trials and asks exactly what the
//! uninterrupted run asks. The example asserts all of it.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use rlpf::{Config, Real, Resampling, Rlpf, Variant};

/// Counts every allocation, so the example can check "no allocation per trial".
struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards to the system allocator unchanged; only counts calls.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        System.alloc(layout)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout)
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        System.realloc(ptr, layout, new_size)
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

const DIM: usize = 2;
const CAPACITY: usize = 512;
const TRIALS: u64 = 5000;
const EVERY: u64 = 100;
/// Trials after which the buffers have their working size (the set has been resampled many times).
const WARM_UP: u64 = TRIALS / 2;
/// Where the power is cut: trials completed when it happens (not on a checkpoint).
const POWER_CUT: u64 = 2_345;

/// The simulated trial: the paper's two-dimensional reward (Section 7), maximal
/// (1000) on the two circles |θ| = 25 and its ridges, and a trial that fails
/// (a sensor glitch) on a deterministic tenth of the parameter space.
fn trial(theta: &[Real; DIM]) -> Result<Real, &'static str> {
    if (theta[0] * 1e4).rem_euclid(10.0) < 1.0 {
        return Err("sensor glitch");
    }
    let r = (theta[0] * theta[0] + theta[1] * theta[1]).sqrt();
    Ok(1000.0 - (r - 25.0).powi(2) - 0.1 * theta[1].abs())
}

fn new_optimizer() -> Result<Rlpf, rlpf::Error> {
    let cfg = Config::new(&[(-50.0, 50.0); DIM])?
        .seed(7)
        .n_explore(400)
        .variant(Variant::Sir {
            resampling: Resampling::Systematic,
            ess_threshold: 0.5,
        })
        .capacity(CAPACITY); // at CAPACITY particles the set is resampled to half
    Rlpf::new(cfg)
}

/// What one run did.
#[derive(Default)]
struct Log {
    asked: Vec<[Real; DIM]>,
    dropped: u64,
    /// Allocations inside ask_into + tell from WARM_UP on.
    steady_allocations: usize,
    steady_trials: u64,
    /// Allocations inside ask_into + tell before WARM_UP (buffers growing).
    warm_up_allocations: usize,
    loop_seconds: f64,
    core_seconds: f64,
    checkpoint_seconds: f64,
    checkpoints: u64,
}

/// Runs trials until `completed` reaches `until` (told or dropped), writing a
/// checkpoint every `EVERY` completed trials; returns early (as a power cut
/// would) when `completed` reaches `cut`.
fn run(opt: &mut Rlpf, until: u64, cut: Option<u64>, path: &std::path::Path, log: &mut Log) {
    let mut theta = [0.0; DIM];
    // Trials completed so far: every ask is one trial, told or dropped.
    let mut completed = opt.trials();
    let start = Instant::now();
    while completed < until {
        if Some(completed) == cut {
            return; // the power is cut: whatever is in memory is lost
        }
        // Steady state: the second half of the run, once every buffer has grown to its size.
        let full = completed >= WARM_UP;
        let clock = Instant::now();
        let before = ALLOCATIONS.load(Ordering::Relaxed);
        opt.ask_into(&mut theta).expect("theta has length DIM");
        let mut counted = ALLOCATIONS.load(Ordering::Relaxed) - before;
        log.core_seconds += clock.elapsed().as_secs_f64();
        log.asked.push(theta);
        match trial(&theta) {
            Ok(reward) => {
                let before = ALLOCATIONS.load(Ordering::Relaxed);
                opt.tell(&theta, reward)
                    .expect("θ was asked, so it is in the bounds");
                counted += ALLOCATIONS.load(Ordering::Relaxed) - before;
            }
            Err(_) => log.dropped += 1, // dropped: the ask is spent, nothing is told
        }
        if full {
            log.steady_allocations += counted;
            log.steady_trials += 1;
        } else {
            log.warm_up_allocations += counted;
        }
        completed += 1;
        if completed % EVERY == 0 {
            let clock = Instant::now();
            opt.save(path).expect("checkpoint written"); // atomic: temp file + rename
            log.checkpoint_seconds += clock.elapsed().as_secs_f64();
            log.checkpoints += 1;
        }
    }
    log.loop_seconds += start.elapsed().as_secs_f64();
}

fn main() -> Result<(), rlpf::Error> {
    let path = std::env::temp_dir().join(format!("rlpf-online-{}.ckpt", std::process::id()));

    // The reference: a run that is never interrupted.
    let mut reference = new_optimizer()?;
    let mut uninterrupted = Log::default();
    run(&mut reference, TRIALS, None, &path, &mut uninterrupted);

    // The same run, with the power cut after POWER_CUT trials ...
    let mut first = Log::default();
    let mut opt = new_optimizer()?;
    run(&mut opt, TRIALS, Some(POWER_CUT), &path, &mut first);
    drop(opt);
    // ... and resumed from the last checkpoint on disk.
    let mut opt = Rlpf::load(&path)?;
    let resumed_at = opt.trials();
    let mut second = Log::default();
    run(&mut opt, TRIALS, None, &path, &mut second);

    let lost = POWER_CUT - resumed_at;
    let mut asked = first.asked[..resumed_at as usize].to_vec();
    asked.extend_from_slice(&second.asked);
    assert!(lost < EVERY, "a hard kill loses fewer than EVERY trials");
    assert_eq!(
        asked, uninterrupted.asked,
        "resumed run asks exactly as the uninterrupted one"
    );
    assert_eq!(opt, reference, "and ends in the same state");
    assert_eq!(
        uninterrupted.steady_allocations, 0,
        "no allocation per trial at capacity"
    );
    assert!(reference.len() <= CAPACITY);

    let (best, reward) = reference.best().expect("trials were told");
    let bytes = reference.to_bytes();
    println!("rlpf online loop: {TRIALS} trials, SIR, capacity {CAPACITY}, d = {DIM}");
    println!(
        "  told {} (dropped {} failed trials), best R = {reward:.3} at θ = ({:.3}, {:.3})",
        reference.told(),
        uninterrupted.dropped,
        best[0],
        best[1]
    );
    let u = &uninterrupted;
    println!(
        "  {:.2} µs per trial in all; ask_into + tell {:.2} µs; a checkpoint {:.0} µs (every {EVERY})",
        1e6 * u.loop_seconds / TRIALS as f64,
        1e6 * u.core_seconds / TRIALS as f64,
        1e6 * u.checkpoint_seconds / u.checkpoints as f64,
    );
    println!(
        "  {} particles in memory, {} resamplings; checkpoint {} bytes (postcard)",
        reference.len(),
        reference.resamplings(),
        bytes.len()
    );
    println!(
        "  allocations in ask_into + tell: {} in the first {WARM_UP} trials (buffers growing), \
         {} in the last {}",
        uninterrupted.warm_up_allocations,
        uninterrupted.steady_allocations,
        uninterrupted.steady_trials
    );
    println!(
        "  power cut after {POWER_CUT} trials: resumed from the checkpoint at {resumed_at} \
         ({lost} trials redone); {} asks identical to the uninterrupted run",
        asked.len()
    );
    std::fs::remove_file(&path).ok();
    Ok(())
}
