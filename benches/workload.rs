//! The workload of the `ask_tell` benchmarks, shared by the Criterion
//! benchmarks (`core.rs`) and the instruction counts (`trial_cost.rs`).

use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use rlpf::{Config, Covariance, Real, Rlpf, Search};

pub fn sphere(theta: &[Real]) -> Real {
    -theta.iter().map(|x| x * x).sum::<Real>()
}

/// An optimiser on [-5, 5]^d holding exactly n particles: n − 64 uniform
/// random θ told in one batch, then 64 ordinary ask/tell trials. `kind`: the
/// defaults (the lineage search), the lineages with a diagonal covariance,
/// the particle search, or the paper's configuration (`Config::paper`).
pub fn prepared(d: usize, n: usize, kind: &str) -> Rlpf {
    const WARM: usize = 64;
    let bounds = vec![(-5.0, 5.0); d];
    let cfg = match kind {
        "paper" => Config::paper(&bounds).unwrap(),
        "particles" => Config::new(&bounds).unwrap().search(Search::Particles),
        "diagonal" => Config::new(&bounds)
            .unwrap()
            .covariance(Covariance::Diagonal),
        _ => Config::new(&bounds).unwrap(),
    }
    .seed(4);
    let mut opt = Rlpf::new(cfg).unwrap();
    let mut r = Xoshiro256PlusPlus::seed_from_u64(5);
    let m = n - WARM;
    let thetas: Vec<Real> = (0..m * d)
        .map(|_| -5.0 + 10.0 * r.random::<Real>())
        .collect();
    let rewards: Vec<Real> = thetas.chunks_exact(d).map(sphere).collect();
    opt.tell_batch(&thetas, &rewards).unwrap();
    let mut theta = vec![0.0; d];
    for _ in 0..WARM {
        opt.ask_into(&mut theta).unwrap();
        opt.tell(&theta, sphere(&theta)).unwrap();
    }
    assert_eq!(opt.len(), n);
    opt
}

/// A clone of `base` to run a chunk of `k` trials on, with room reserved
/// for them ([`Rlpf::try_reserve`]): the clone has no spare capacity, so its
/// first push would reallocate the set, and a chunk that crosses a size at
/// which the niche table doubles would rehash it (10³ particles at d = 10
/// cross 1024 cells), costs a real run pays once over all its trials, not
/// once per chunk (about 630 instructions a trial at 10³, in every mode).
pub fn fresh(base: &Rlpf, k: u64) -> Rlpf {
    let mut opt = base.clone();
    opt.try_reserve(k as usize).unwrap();
    opt
}

/// `k` trials, one `ask_into` and one `tell` each: what `ask_tell` times.
#[inline(never)]
pub fn trials(opt: &mut Rlpf, theta: &mut [Real], k: u64) {
    for _ in 0..k {
        opt.ask_into(std::hint::black_box(&mut *theta)).unwrap();
        opt.tell(theta, sphere(theta)).unwrap();
    }
}
