//! Property tests of the core crate: the CDF against a linear scan, the
//! shift identity, unbiased resampling, determinism, exact restore and the
//! invariants of `modes()`.

use proptest::prelude::*;
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use rlpf::{Cdf, Config, MinReward, Real, Resampling, Rlpf, Transform, Variant};

/// The paper's lines 10–17, literally: normalise, accumulate, scan.
fn linear_scan(w: &[Real], z: Real) -> usize {
    let total: Real = w.iter().sum();
    let mut h = 0.0;
    for (i, &x) in w.iter().enumerate() {
        h += x / total;
        if h >= z {
            return i;
        }
    }
    w.len() - 1
}

fn reward(theta: &[Real]) -> Real {
    1000.0 - Real::min((theta[0] + 25.0).abs(), (theta[0] - 25.0).abs()).powi(2)
}

fn run(opt: &mut Rlpf, trials: usize) -> Vec<Real> {
    let mut asks = Vec::new();
    let mut theta = vec![0.0; opt.dim()];
    for _ in 0..trials {
        opt.ask_into(&mut theta).unwrap();
        asks.extend_from_slice(&theta);
        opt.tell(&theta, reward(&theta)).unwrap();
    }
    asks
}

fn config(seed: u64, sir: bool) -> Config {
    let cfg = Config::new(&[(-50.0, 50.0), (-50.0, 50.0)])
        .unwrap()
        .seed(seed)
        .n_explore(50);
    if sir {
        cfg.variant(Variant::Sir {
            resampling: Resampling::Systematic,
            ess_threshold: 0.5,
        })
        .capacity(64)
    } else {
        cfg
    }
}

proptest! {
    // A fixed seed: the same cases on every machine and run (PROPTEST_CASES scales them).
    #![proptest_config(ProptestConfig {
        rng_seed: prop::test_runner::RngSeed::Fixed(20260601),
        ..ProptestConfig::default()
    })]

    #[test]
    fn cdf_inversion_matches_linear_scan(
        w in prop::collection::vec((1e-3 as Real)..1e3, 1..200),
        zs in prop::collection::vec((0.0 as Real)..1.0, 1..50),
    ) {
        let mut cdf = Cdf::new();
        w.iter().for_each(|&x| cdf.push(x));
        for z in zs {
            let (fast, slow) = (cdf.invert(z), linear_scan(&w, z));
            // Normalising first (the scan) and scaling the target (the CDF) round
            // differently; they may differ only where z sits on a boundary, within
            // what n additions of the float type can round (the edge is taken in f64).
            if fast != slow {
                let sum = |v: &[Real]| v.iter().map(|&x| f64::from(x)).sum::<f64>();
                let edge = sum(&w[..fast.max(slow)]) / sum(&w);
                let tolerance = 8.0 * w.len() as f64 * f64::from(Real::EPSILON);
                prop_assert!(
                    (edge - f64::from(z)).abs() < tolerance,
                    "z = {z}: {fast} vs {slow}, edge {edge}"
                );
            }
        }
    }

    #[test]
    fn shift_weights_are_reward_minus_running_min(
        rewards in prop::collection::vec(-(1e6 as Real)..1e6, 2..100),
    ) {
        let cfg = Config::new(&[(0.0, 1.0)])
            .unwrap()
            .transform(Transform::Shift)
            .sharing(false); // every particle shares one cell here
        let mut opt = Rlpf::new(cfg).unwrap();
        for &r in &rewards {
            opt.tell(&[0.5], r).unwrap();
        }
        let min = rewards.iter().cloned().fold(Real::INFINITY, Real::min);
        let max = rewards.iter().cloned().fold(Real::NEG_INFINITY, Real::max);
        prop_assume!(max > min); // equal rewards: the floor is the smallest float, not 0.01 · 0
        let delta = 0.01 * (max - min);
        let total: Real = rewards.iter().map(|r| r - min + delta).sum();
        for (i, &r) in rewards.iter().enumerate() {
            let want = (r - min + delta) / total;
            let got = opt.weight(i) / opt.cdf().total();
            let tolerance: Real = if cfg!(feature = "f32") { 1e-5 } else { 1e-9 };
            prop_assert!((got - want).abs() < tolerance, "{i}: {got} vs {want}");
        }
    }

    #[test]
    fn same_seed_same_asks(seed in 0u64..1000, sir in any::<bool>()) {
        let a = run(&mut Rlpf::new(config(seed, sir)).unwrap(), 300);
        let b = run(&mut Rlpf::new(config(seed, sir)).unwrap(), 300);
        prop_assert_eq!(a, b);
    }

    #[test]
    fn modes_are_sorted_separated_inside_and_cover_the_set(
        seed in 0u64..1000,
        trials in 1usize..1500,
        sir in any::<bool>(),
        radius in prop::option::of((0.0 as Real)..30.0),
        fraction in prop::option::of((0.5 as Real)..1.0),
    ) {
        let mut opt = Rlpf::new(config(seed, sir)).unwrap();
        run(&mut opt, trials);
        let modes = opt.modes(fraction.map(MinReward::Fraction), radius).unwrap();
        prop_assert!(!modes.is_empty(), "the best particle is always a mode");
        let rewards: Vec<Real> = (0..opt.len()).map(|i| opt.reward(i)).collect();
        let best = rewards.iter().cloned().fold(Real::NEG_INFINITY, Real::max);
        prop_assert_eq!(modes[0].reward, best);
        for (k, m) in modes.iter().enumerate() {
            prop_assert_eq!(opt.theta(m.index), &m.theta[..]);
            prop_assert_eq!(rewards[m.index], m.reward);
            prop_assert!(opt.config().bounds().contains(&m.theta));
            prop_assert!(m.count >= 1 && m.spread.is_finite() && m.spread >= 0.0);
            if let Some(f) = fraction {
                prop_assert!(m.reward >= best - (1.0 - f) * best.abs());
            }
            for other in &modes[k + 1..] {
                prop_assert!(other.reward <= m.reward);
                if let Some(r) = radius {
                    let d2: Real = m.theta.iter().zip(&other.theta).map(|(a, b)| (a - b) * (a - b)).sum();
                    prop_assert!(d2 >= r * r);
                }
            }
        }
        if fraction.is_none() {
            prop_assert_eq!(modes.iter().map(|m| m.count).sum::<usize>(), opt.len());
        }
    }

    #[test]
    fn restore_continues_bit_identically(seed in 0u64..1000, split in 0usize..300, sir in any::<bool>()) {
        let mut a = Rlpf::new(config(seed, sir)).unwrap();
        run(&mut a, split);
        let mut b = Rlpf::from_bytes(&a.to_bytes()).unwrap();
        prop_assert_eq!(&a, &b);
        prop_assert_eq!(run(&mut a, 100), run(&mut b, 100));
    }
}

#[test]
fn resampling_schemes_are_unbiased() {
    let w = [0.05, 1.0, 0.3, 2.5, 0.15, 1.0];
    let total: Real = w.iter().sum();
    let mut cdf = Cdf::new();
    w.iter().for_each(|&x| cdf.push(x));
    let (m, reps) = (10, 20_000);
    for scheme in [
        Resampling::Multinomial,
        Resampling::Stratified,
        Resampling::Systematic,
        Resampling::Residual,
    ] {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(42);
        let mut counts = [0u64; 6];
        let mut out = Vec::new();
        for _ in 0..reps {
            out.clear();
            scheme.draw(&cdf, m, &mut rng, &mut out);
            assert_eq!(out.len(), m);
            out.iter().for_each(|&i| counts[i] += 1);
        }
        for (i, &c) in counts.iter().enumerate() {
            let expected = m as Real * w[i] / total;
            let mean = c as Real / reps as Real;
            // Multinomial's count variance is m·w(1−w) ≤ 2.5, so its mean over
            // 20 000 repeats has sd ≤ 0.011; 0.05 is over four sd.
            assert!(
                (mean - expected).abs() < 0.05,
                "{scheme:?} particle {i}: {mean} vs {expected}"
            );
        }
    }
}

#[test]
fn capacity_bounds_the_set_and_keeps_the_best() {
    let mut opt = Rlpf::new(config(3, true)).unwrap();
    let mut theta = [0.0; 2];
    let mut best = Real::NEG_INFINITY;
    for _ in 0..5000 {
        opt.ask_into(&mut theta).unwrap();
        let r = reward(&theta);
        best = best.max(r);
        opt.tell(&theta, r).unwrap();
        assert!(opt.len() <= 64);
    }
    assert!(opt.resamplings() > 0);
    assert_eq!(opt.best().unwrap().1, best);
    assert!(best > 999.0);
}

#[test]
fn sis_batch_ask_equals_single_asks() {
    let mut a = Rlpf::new(config(11, false)).unwrap();
    let mut b = Rlpf::new(config(11, false)).unwrap();
    run(&mut a, 100);
    run(&mut b, 100);
    let mut batch = vec![0.0; 2 * 16];
    a.ask_batch_into(&mut batch, 16).unwrap();
    let singles: Vec<Real> = (0..16)
        .flat_map(|_| {
            let mut t = [0.0; 2];
            b.ask_into(&mut t).unwrap();
            t
        })
        .collect();
    assert_eq!(batch, singles);
}

#[test]
fn rejected_batch_changes_nothing() {
    let mut opt = Rlpf::new(config(5, false)).unwrap();
    run(&mut opt, 100);
    let before = opt.clone();
    let thetas = [0.0, 0.0, 1.0, 1.0, 2.0, 2.0];
    assert!(opt.tell_batch(&thetas, &[1.0, Real::NAN, 3.0]).is_err());
    assert!(opt.tell_batch(&[0.0, 0.0, 99.0, 0.0], &[1.0, 2.0]).is_err());
    assert!(opt.tell_batch(&thetas, &[1.0, 2.0]).is_err());
    assert_eq!(opt, before);
}

#[test]
fn identity_rejects_non_positive_rewards() {
    let cfg = Config::new(&[(0.0, 1.0)])
        .unwrap()
        .transform(Transform::Identity);
    let mut opt = Rlpf::new(cfg).unwrap();
    opt.tell(&[0.5], 2.0).unwrap();
    let err = opt.tell(&[0.5], -1.0).unwrap_err();
    assert!(err.to_string().contains("must be finite and > 0"), "{err}");
    assert_eq!(opt.len(), 1);
}

#[test]
fn grs_when_p_explore_is_one() {
    use rlpf::Schedule;
    let cfg = Config::new(&[(0.0, 10.0)])
        .unwrap()
        .seed(1)
        .schedule(Schedule::Constant(1.0));
    let mut opt = Rlpf::new(cfg).unwrap();
    let mut hist = [0usize; 10];
    let mut t = [0.0];
    for _ in 0..20_000 {
        opt.ask_into(&mut t).unwrap();
        // Rewards concentrated near 9.5 would attract exploitation; GRS ignores them.
        opt.tell(&t, if t[0] > 9.0 { 100.0 } else { 0.0 }).unwrap();
        hist[t[0] as usize] += 1;
    }
    for &h in &hist {
        assert!((h as Real - 2000.0).abs() < 200.0, "{hist:?}");
    }
}

#[test]
fn x0_is_the_first_trial_and_survives_a_restore() {
    let b = [(-50.0, 50.0), (0.0, 10.0)];
    let x0 = [12.5, 9.0];
    let searches = [
        Config::new(&b).unwrap(),
        Config::new(&b).unwrap().n_explore(5),
        Config::paper(&b).unwrap(),
    ];
    for cfg in searches {
        let mut opt = Rlpf::new(cfg.clone().x0(&x0).seed(3)).unwrap();
        let mut theta = [0.0; 2];
        opt.ask_into(&mut theta).unwrap();
        assert_eq!(theta, x0);
        opt.tell(&theta, reward(&theta)).unwrap();
        // The second trial is no longer x0, and a restored copy asks what
        // the original asks.
        let copy = Rlpf::from_bytes(&opt.to_bytes()).unwrap();
        assert_eq!(copy.config().x0_value(), Some(&x0[..]));
        let (mut a, mut b) = (opt, copy);
        assert_eq!(run(&mut a, 30), run(&mut b, 30));
        // Without x0 the same seed starts elsewhere.
        let mut other = Rlpf::new(cfg.seed(3)).unwrap();
        other.ask_into(&mut theta).unwrap();
        assert_ne!(theta, x0);
    }
}

#[test]
fn x0_of_the_wrong_length_or_outside_the_box_is_refused() {
    let cfg = || Config::new(&[(-1.0, 1.0), (0.0, 5.0)]).unwrap();
    for (x0, message) in [
        (&[0.0][..], "x0 must have length 2, got 1"),
        (
            &[0.0, 5.5],
            "x0[1] must lie in the bounds [0.0, 5.0], got 5.5",
        ),
        (
            &[Real::NAN, 1.0],
            "x0[0] must lie in the bounds [-1.0, 1.0], got NaN",
        ),
    ] {
        let err = Rlpf::new(cfg().x0(x0)).unwrap_err();
        assert_eq!(err.to_string(), message);
    }
    // On the bounds is inside.
    assert!(Rlpf::new(cfg().x0(&[-1.0, 5.0])).is_ok());
}

#[test]
fn sigma0_is_the_first_runs_step_and_the_restarts_keep_theirs() {
    // A flat reward: the first run stalls and retires, and the next starts
    // with the restarts' σ0 (0.2 of the width, or less in the small regime).
    let b = [(-1.0, 1.0); 2];
    let cfg = Config::new(&b)
        .unwrap()
        .x0(&[0.5, 0.5])
        .sigma0(0.01)
        .seed(2);
    let mut opt = Rlpf::new(cfg.clone()).unwrap();
    let mut theta = [0.0; 2];
    let mut sigmas = Vec::new();
    for _ in 0..3000 {
        opt.ask_into(&mut theta).unwrap();
        opt.tell(&theta, 1.0).unwrap();
        // None while every lineage has retired and none waits.
        if let (_, Some(live)) = opt.lineages().unwrap() {
            sigmas.push(live.0);
        }
    }
    // The founder x0, then its run's first generation (λ0 = 5 at d = 2).
    assert_eq!(sigmas[..5], [0.01; 5]);
    assert!(opt.lineages().unwrap().0 .1 > 1, "no second run retired");
    assert!(sigmas.iter().any(|&s| s > 0.05), "the restarts kept sigma0");
    // A restored copy keeps it; a step of no length is refused.
    let copy = Rlpf::from_bytes(&opt.to_bytes()).unwrap();
    assert_eq!(copy.config().sigma0_value(), 0.01);
    let err = Rlpf::new(cfg.sigma0(0.0)).unwrap_err();
    assert_eq!(
        err.to_string(),
        "sigma0 must be in (0, 1], a fraction of each width, got 0.0"
    );
}
