//! A long run: SIR with a capacity over 10⁷ trials keeps memory flat and the
//! CDF exact.
//!
//! Every 10⁵ trials it compares the CDF with a fresh rebuild from the weights
//! g(R_i), and with their exact (compensated) prefix sums: the largest
//! |H(k) − H'(k)| over all k, relative to H'(n). At
//! 10⁵, 10⁶ and 10⁷ trials it prints the resident and the peak resident
//! memory (VmRSS, VmHWM of /proc/self/status). Run by hand, not in CI:
//!
//! ```text
//! cargo run --release --example long_run -- [trials] [capacity] [dim] [batch]
//! ```
//!
//! defaults 10⁷ trials, capacity 1024, d = 2, one ask and one tell per trial
//! (batch > 1 asks and tells `batch` at a time).

use std::time::Instant;

use rlpf::{Cdf, Config, Real, Resampling, Rlpf, Variant};

/// A kB figure of /proc/self/status (Linux), e.g. "VmHWM".
fn status_kb(key: &str) -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with(key))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// (max_k |H(k) − H'(k)|, max_k |H(k) − E(k)|) / H'(n): H' the prefix sums
/// rebuilt from the weights g(R_i) as a fresh `Cdf`, E the same sums
/// compensated (Neumaier), i.e. exact to a few ulps.
fn drift(opt: &Rlpf) -> (Real, Real) {
    let mut fresh = Cdf::with_capacity(opt.len());
    let (mut sum, mut comp) = (0.0 as Real, 0.0 as Real);
    let (mut vs_fresh, mut vs_exact) = (0.0 as Real, 0.0 as Real);
    for i in 0..opt.len() {
        let w = opt.weight(i);
        fresh.push(w);
        let t = sum + w;
        comp += if sum.abs() >= w.abs() {
            (sum - t) + w
        } else {
            (w - t) + sum
        };
        sum = t;
        let h = opt.cdf().cumulative(i + 1);
        vs_fresh = vs_fresh.max((h - fresh.cumulative(i + 1)).abs());
        vs_exact = vs_exact.max((h - (sum + comp)).abs());
    }
    let total = fresh.total();
    (vs_fresh / total, vs_exact / total)
}

/// Two peaks of height 1000 at θ0 = ±25 (the paper's 2D problem, widened to d).
fn reward(theta: &[Real]) -> Real {
    let x = theta[0];
    let rest: Real = theta[1..].iter().map(|t| t * t).sum();
    1000.0 - Real::min((x + 25.0).abs(), (x - 25.0).abs()).powi(2) - rest
}

fn main() -> Result<(), rlpf::Error> {
    let arg = |i: usize, default: u64| -> u64 {
        std::env::args()
            .nth(i)
            .map(|s| s.parse().expect("a whole number"))
            .unwrap_or(default)
    };
    let (trials, capacity, d, batch) = (
        arg(1, 10_000_000),
        arg(2, 1024) as usize,
        arg(3, 2) as usize,
        arg(4, 1).max(1) as usize,
    );
    let cfg = Config::new(&vec![(-50.0, 50.0); d])?
        .seed(1)
        .variant(Variant::Sir {
            resampling: Resampling::Systematic,
            ess_threshold: 0.5,
        })
        .capacity(capacity);
    let mut opt = Rlpf::new(cfg)?;
    println!("SIR, capacity {capacity}, d = {d}, batch {batch}, {trials} trials");
    println!(
        "{:>10} {:>8} {:>9} {:>9} {:>6} {:>11} {:>10} {:>10}",
        "trials", "seconds", "RSS kB", "peak kB", "n", "resamplings", "vs fresh", "vs exact"
    );
    println!("(drifts: the largest over all checks so far, relative to the total)");
    let mut thetas = vec![0.0; batch * d];
    let mut rewards = vec![0.0; batch];
    let (start, mut done) = (Instant::now(), 0u64);
    let (mut max_fresh, mut max_exact) = (0.0 as Real, 0.0 as Real);
    let mut report = 100_000u64;
    while done < trials {
        let m = batch.min((trials - done) as usize);
        opt.ask_batch_into(&mut thetas[..m * d], m)?;
        for (r, t) in rewards.iter_mut().zip(thetas.chunks_exact(d)).take(m) {
            *r = reward(t);
        }
        opt.tell_batch(&thetas[..m * d], &rewards[..m])?;
        let before = done;
        done += m as u64;
        if done / 100_000 > before / 100_000 || done == trials {
            let (fresh, exact) = drift(&opt);
            max_fresh = max_fresh.max(fresh);
            max_exact = max_exact.max(exact);
            if done >= report || done == trials {
                println!(
                    "{:>10} {:>8.1} {:>9} {:>9} {:>6} {:>11} {:>10.1e} {:>10.1e}",
                    done,
                    start.elapsed().as_secs_f64(),
                    status_kb("VmRSS").unwrap_or(0),
                    status_kb("VmHWM").unwrap_or(0),
                    opt.len(),
                    opt.resamplings(),
                    max_fresh,
                    max_exact
                );
                report *= 10;
            }
        }
    }
    let (best, r) = opt.best().expect("told");
    println!("best reward {r:.6} at {:?}", &best[..d.min(4)]);
    Ok(())
}
