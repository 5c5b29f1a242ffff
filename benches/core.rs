//! Criterion benchmarks of the rlpf core: `cargo bench --bench core`.
//!
//! Groups (sizes n = 10^3 … 10^6):
//! - `cdf_append`: amortised cost of one `Cdf::push` while a CDF grows to n;
//! - `cdf_invert`: one inversion of a uniform z, `binary` (`Cdf::invert`) beside
//!   the naive `linear_scan` over the prefix sums (the baseline);
//! - `ask_tell`: one `ask_into` + `tell` on an optimiser holding n particles,
//!   d = 2 and d = 10, with the defaults, the lineage search (IDs `d2/n`,
//!   `d10/n`), with the particle search (`d2-particles/n`, `d10-particles/n`)
//!   and with the paper's configuration, the particle search with the global
//!   noise schedule and no sharing (`d2-paper/n`, `d10-paper/n`); and the
//!   lineages with a diagonal covariance (`d10-diagonal/n`), beside the
//!   defaults at d = 100, n = 10^3 (`d100/1000`, `d100-diagonal/1000`);
//! - `modes/d50`: `modes()` at d = 50 over 2·10^3, 2·10^4 and 2·10^5
//!   particles of a run on the sphere (the approximate search of high
//!   dimensions beyond 4096 particles).
//! - `modes`: one `modes()` over 2·10^4 and 2·10^5 particles of a run on
//!   Himmelblau's function (d = 2), and over 20 θ told 1000 times each with
//!   noisy rewards (`modes/d2-copies/20000`).
//!
//! Every reported time is per element (one push, one inversion, one trial).

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use rlpf::{Cdf, Config, Real, Rlpf};

#[path = "workload.rs"]
mod workload;
use workload::{fresh, prepared, sphere, trials};

const SIZES: [usize; 4] = [1_000, 10_000, 100_000, 1_000_000];
// Pre-drawn uniforms, cycled through so the branch predictor cannot learn one z.
const ZS: usize = 1 << 12;

fn rng(seed: u64) -> Xoshiro256PlusPlus {
    Xoshiro256PlusPlus::seed_from_u64(seed)
}

fn weights(n: usize, seed: u64) -> Vec<Real> {
    let mut r = rng(seed);
    (0..n).map(|_| 0.5 + r.random::<Real>()).collect()
}

fn uniforms(seed: u64) -> Vec<Real> {
    let mut r = rng(seed);
    (0..ZS).map(|_| r.random::<Real>()).collect()
}

/// The baseline: `min{i : P_i ≥ z·P_n}` by a linear scan (offset 0).
fn linear_scan(prefix: &[Real], z: Real) -> usize {
    let target = z * prefix[prefix.len() - 1];
    prefix
        .iter()
        .position(|&p| p >= target)
        .unwrap_or(prefix.len() - 1)
}

fn cdf_append(c: &mut Criterion) {
    let mut group = c.benchmark_group("cdf_append");
    group.throughput(Throughput::Elements(1));
    for n in SIZES {
        let w = weights(n, 1);
        // One iteration is one push; the CDF is built from empty up to n
        // (Vec growth included, i.e. amortised), then dropped outside the timing.
        group.bench_with_input(BenchmarkId::from_parameter(n), &w, |b, w| {
            b.iter_custom(|iters| {
                let mut left = iters as usize;
                let mut total = Duration::ZERO;
                while left > 0 {
                    let m = left.min(w.len());
                    let mut cdf = Cdf::new();
                    let start = Instant::now();
                    for &u in &w[..m] {
                        cdf.push(black_box(u));
                    }
                    total += start.elapsed();
                    black_box(&cdf);
                    left -= m;
                }
                total
            });
        });
    }
    group.finish();
}

fn cdf_invert(c: &mut Criterion) {
    let mut group = c.benchmark_group("cdf_invert");
    group.throughput(Throughput::Elements(1));
    let zs = uniforms(2);
    for n in SIZES {
        let mut cdf = Cdf::with_capacity(n);
        weights(n, 3).into_iter().for_each(|u| cdf.push(u));
        for &z in zs.iter().take(64) {
            assert_eq!(cdf.invert(z), linear_scan(cdf.prefix_sums(), z));
        }
        group.bench_with_input(BenchmarkId::new("binary", n), &cdf, |b, cdf| {
            let mut i = 0;
            b.iter(|| {
                i = (i + 1) & (ZS - 1);
                cdf.invert(black_box(zs[i]))
            });
        });
        // A scan of n/2 elements on average: a fraction of a millisecond per
        // call even at 10^6. (Successive binary searches here are independent,
        // so the CPU overlaps their cache misses; inside `ask_tell` each search
        // is followed by enough work that its misses are exposed, which is why
        // a trial at 10^6 costs far more than this group's 10^6 entry.)
        group.bench_with_input(BenchmarkId::new("linear_scan", n), &cdf, |b, cdf| {
            let mut i = 0;
            b.iter(|| {
                i = (i + 1) & (ZS - 1);
                linear_scan(black_box(cdf.prefix_sums()), black_box(zs[i]))
            });
        });
    }
    group.finish();
}

fn ask_tell(c: &mut Criterion) {
    let mut group = c.benchmark_group("ask_tell");
    group.throughput(Throughput::Elements(1));
    for (d, kind, sizes) in [
        (2, "defaults", &SIZES[..]),
        (2, "particles", &SIZES),
        (2, "paper", &SIZES),
        (10, "defaults", &SIZES),
        (10, "particles", &SIZES),
        (10, "paper", &SIZES),
        (10, "diagonal", &SIZES),
        (100, "defaults", &SIZES[..1]),
        (100, "diagonal", &SIZES[..1]),
    ] {
        for &n in sizes {
            // Built on first use, so a filtered run prepares only what it measures.
            let mut base = None;
            // Every tell adds a particle, and a run of a few seconds at ~100 ns
            // a trial is ~10^7 trials, far more than n: letting the set grow
            // would measure a different n. So the trials run in chunks of n/20
            // on a fresh clone of the prepared optimiser (the set stays within
            // 5% of n, ~0.07 in log2 n). The clone, and the room it reserves
            // for the chunk (`workload::fresh`: costs a real run amortises
            // over all its trials), are outside the timing.
            let chunk = (n / 20) as u64;
            let name = match kind {
                "defaults" => format!("d{d}"),
                _ => format!("d{d}-{kind}"),
            };
            group.bench_function(BenchmarkId::new(name, n), |b| {
                let base: &Rlpf = base.get_or_insert_with(|| prepared(d, n, kind));
                b.iter_custom(|iters| {
                    let mut theta = vec![0.0; d];
                    let mut left = iters;
                    let mut total = Duration::ZERO;
                    while left > 0 {
                        let k = left.min(chunk);
                        let mut opt = fresh(base, k);
                        let start = Instant::now();
                        trials(&mut opt, &mut theta, k);
                        total += start.elapsed();
                        black_box(&opt);
                        left -= k;
                    }
                    total
                });
            });
        }
    }
    group.finish();
}

fn himmelblau(t: &[Real]) -> Real {
    200.0 - (t[0] * t[0] + t[1] - 11.0).powi(2) - (t[0] + t[1] * t[1] - 7.0).powi(2)
}

/// `modes()` over the particles of a real run: clustered on four peaks, with
/// a sparse cloud of exploration particles.
fn modes(c: &mut Criterion) {
    let mut group = c.benchmark_group("modes");
    group.sample_size(10);
    for n in [20_000, 200_000] {
        let mut opt = Rlpf::new(Config::new(&[(-6.0, 6.0), (-6.0, 6.0)]).unwrap().seed(1)).unwrap();
        let mut thetas = vec![0.0; 2 * 1000];
        for _ in 0..n / 1000 {
            opt.ask_batch_into(&mut thetas, 1000).unwrap();
            let rewards: Vec<Real> = thetas.chunks_exact(2).map(himmelblau).collect();
            opt.tell_batch(&thetas, &rewards).unwrap();
        }
        group.bench_function(BenchmarkId::new("d2", n), |b| {
            b.iter(|| black_box(opt.modes(None, None).unwrap()));
        });
    }
    // Repeated trials of the same policies, as noisy returns are re-evaluated:
    // 20 θ told 1000 times each, with noisy rewards.
    let mut opt = Rlpf::new(Config::new(&[(-6.0, 6.0), (-6.0, 6.0)]).unwrap().seed(1)).unwrap();
    let mut r = rng(6);
    let mut thetas = vec![0.0; 2 * 20];
    opt.ask_batch_into(&mut thetas, 20).unwrap();
    for _ in 0..1000 {
        let rewards: Vec<Real> = thetas
            .chunks_exact(2)
            .map(|t| himmelblau(t) + r.random::<Real>())
            .collect();
        opt.tell_batch(&thetas, &rewards).unwrap();
    }
    group.bench_function(BenchmarkId::new("d2-copies", 20_000), |b| {
        b.iter(|| black_box(opt.modes(None, None).unwrap()));
    });
    group.finish();
}

/// `modes()` at d = 50 over the particles of a run on the sphere: beyond
/// [`rlpf::modes::EXACT_LEN`] particles the approximate search (random
/// projections) answers, below it the exact k-d tree.
fn modes_high_dim(c: &mut Criterion) {
    const D: usize = 50;
    let mut group = c.benchmark_group("modes");
    group.sample_size(10);
    for n in [2_000, 20_000, 200_000] {
        let mut opt = None;
        group.bench_function(BenchmarkId::new("d50", n), |b| {
            let opt: &Rlpf = opt.get_or_insert_with(|| {
                let cfg = Config::new(&vec![(-5.0, 5.0); D]).unwrap().seed(2);
                let mut opt = Rlpf::new(cfg).unwrap();
                let mut thetas = vec![0.0; D * 1000];
                for _ in 0..n / 1000 {
                    opt.ask_batch_into(&mut thetas, 1000).unwrap();
                    let rewards: Vec<Real> = thetas.chunks_exact(D).map(sphere).collect();
                    opt.tell_batch(&thetas, &rewards).unwrap();
                }
                opt
            });
            b.iter(|| black_box(opt.modes(None, None).unwrap()));
        });
    }
    group.finish();
}

fn config() -> Criterion {
    Criterion::default()
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(2))
        .sample_size(30)
}

criterion_group! {
    name = benches;
    config = config();
    targets = cdf_append, cdf_invert, ask_tell, modes, modes_high_dim
}
criterion_main!(benches);
