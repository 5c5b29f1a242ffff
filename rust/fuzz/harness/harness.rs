// The logic of the fuzz targets `ops` and `restore`, shared with the replay
// test of the root crate (`tests/fuzz_replay.rs`), which runs the committed
// corpus through it without libFuzzer. Included with `include!`, so no inner
// attributes here.
//
// Every failure is a panic with a message: a broken invariant, a rejected
// call that changed the state, or a panic inside rlpf itself.

#[allow(unused_imports)]
use rlpf::{
    Boundary, Config, Covariance, Error, NoiseKind, Real, Resampling, Rlpf, Schedule, Transform,
    Variant,
};

/// Whether to print each step (set `RLPF_FUZZ_TRACE` to debug a failing input).
fn tracing() -> bool {
    static TRACE: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *TRACE.get_or_init(|| std::env::var_os("RLPF_FUZZ_TRACE").is_some())
}

macro_rules! trace {
    ($($arg:tt)*) => {
        if tracing() {
            eprintln!($($arg)*);
        }
    };
}

/// The fuzz input read as a stream of choices; past its end it yields zeros.
pub struct Input<'a> {
    data: &'a [u8],
    pos: usize,
}

// Values that break floating-point code, favoured by `Input::real`.
#[cfg(not(feature = "f32"))]
const EDGES: [Real; 22] = [
    Real::NAN,
    Real::INFINITY,
    Real::NEG_INFINITY,
    0.0,
    -0.0,
    5e-324,
    -5e-324,
    Real::MIN_POSITIVE,
    1e-300,
    -1e-300,
    1e-9,
    1.0,
    -1.0,
    1e9,
    1e300,
    -1e300,
    1e308,
    -1e308,
    Real::MAX,
    Real::MIN,
    Real::EPSILON,
    0.5,
];
// The same edges in f32's range, which ends near 1e-45 and 3.4e38.
#[cfg(feature = "f32")]
const EDGES: [Real; 22] = [
    Real::NAN,
    Real::INFINITY,
    Real::NEG_INFINITY,
    0.0,
    -0.0,
    1e-45,
    -1e-45,
    Real::MIN_POSITIVE,
    1e-35,
    -1e-35,
    1e-9,
    1.0,
    -1.0,
    1e9,
    1e35,
    -1e35,
    3e38,
    -3e38,
    Real::MAX,
    Real::MIN,
    Real::EPSILON,
    0.5,
];

// A huge finite value with room to spare before overflow.
#[cfg(not(feature = "f32"))]
const HUGE: Real = 1e300;
#[cfg(feature = "f32")]
const HUGE: Real = 1e35;

impl<'a> Input<'a> {
    pub fn new(data: &'a [u8]) -> Self {
        Input { data, pos: 0 }
    }

    pub fn is_empty(&self) -> bool {
        self.pos >= self.data.len()
    }

    /// The bytes not read yet.
    pub fn rest(&self) -> &'a [u8] {
        &self.data[self.pos.min(self.data.len())..]
    }

    pub fn u8(&mut self) -> u8 {
        let b = self.data.get(self.pos).copied().unwrap_or(0);
        self.pos += 1;
        b
    }

    pub fn u16(&mut self) -> u16 {
        u16::from_le_bytes([self.u8(), self.u8()])
    }

    pub fn u64(&mut self) -> u64 {
        (0..8).fold(0, |w, i| w | (self.u8() as u64) << (8 * i))
    }

    pub fn bool(&mut self) -> bool {
        self.u8() & 1 == 1
    }

    /// A choice in 0..n (n ≤ 256).
    pub fn below(&mut self, n: usize) -> usize {
        self.u8() as usize % n
    }

    /// A fraction in [0, 1).
    pub fn unit(&mut self) -> Real {
        self.u16() as Real / 65536.0
    }

    /// Any float, edge values favoured: NaN, ±inf, ±0, subnormals, ±1e308, ...
    pub fn real(&mut self) -> Real {
        match self.u8() as usize {
            b if b < EDGES.len() => EDGES[b],
            b if b < 64 => Real::from_bits(self.u64() as _),
            b if b < 80 => -self.unit() * (10 as Real).powi(self.below(40) as i32 - 20),
            _ => (self.u16() as i16) as Real / 64.0,
        }
    }

    /// A probability, sometimes not one.
    pub fn probability(&mut self) -> Real {
        if self.below(8) == 0 {
            self.real()
        } else {
            self.unit()
        }
    }

    /// A reward: any float, or an ordinary value.
    pub fn reward(&mut self) -> Real {
        if self.bool() {
            self.real()
        } else {
            (self.u16() as i16) as Real / 16.0
        }
    }
}

/// An arbitrary configuration, or None when the bounds are invalid
/// (which `Config::new` must say with an error, not a panic).
pub fn config(input: &mut Input<'_>) -> Option<Config> {
    let d = match input.below(8) {
        7 => 1 + input.below(64),
        k => 1 + k,
    };
    let shape = input.below(4);
    let mut bounds = Vec::with_capacity(d);
    for _ in 0..d {
        bounds.push(match shape {
            0 => (input.real(), input.real()),
            1 => {
                // Narrow, wide and far-off boxes: widths 1e-9 to 1e9.
                let half = (10 as Real).powi(input.below(19) as i32 - 9);
                let centre = input.real();
                let centre = if centre.is_finite() && centre.abs() < HUGE {
                    centre
                } else {
                    0.0
                };
                (centre - half, centre + half)
            }
            _ => (-1.0, 1.0),
        });
    }
    let cfg = match Config::new(&bounds) {
        Ok(cfg) => cfg,
        Err(e) => {
            assert!(
                matches!(e, Error::InvalidBounds { .. }),
                "bounds {bounds:?}: {e:?}"
            );
            return None;
        }
    };
    let mut cfg = cfg.seed(input.u64());
    if input.bool() {
        cfg = cfg.n_explore(if input.bool() {
            input.u64()
        } else {
            input.u8() as u64
        });
    }
    cfg = cfg.schedule(match input.below(6) {
        0 => Schedule::default(),
        1 => Schedule::Constant(input.probability()),
        2 => Schedule::Initial {
            floor: input.probability(),
        },
        3 => Schedule::Linear {
            floor: input.probability(),
            over: input.u8() as u64,
        },
        4 => Schedule::Exponential {
            floor: input.probability(),
            rate: input.probability(),
        },
        _ => Schedule::External,
    });
    if input.bool() {
        cfg = cfg.noise(NoiseKind::Uniform);
    }
    match input.below(4) {
        0 => cfg = cfg.eps0(input.real()),
        1 => {
            let n = if input.below(8) == 0 { d + 1 } else { d };
            let eps: Vec<Real> = (0..n).map(|_| input.real().abs()).collect();
            cfg = cfg.eps0_per_dim(&eps);
        }
        _ => {}
    }
    match input.below(3) {
        0 => cfg = cfg.decay(input.real()),
        1 => cfg = cfg.decay(0.9 + 0.1 * input.unit()),
        _ => {}
    }
    cfg = cfg.transform(match input.below(7) {
        0 => Transform::Identity,
        1 => Transform::Shift,
        2 => Transform::Power { p: input.real() },
        3 => Transform::Exp {
            beta: input.real(),
            relative: input.bool(),
        },
        4 => Transform::Exp {
            beta: [1e-300, 1.0, 10.0, 300.0][input.below(4)],
            relative: input.bool(),
        },
        5 => Transform::External,
        _ => Transform::default(),
    });
    cfg = cfg.boundary([Boundary::Clip, Boundary::Reflect, Boundary::Resample][input.below(3)]);
    if input.bool() {
        let resampling = [
            Resampling::Multinomial,
            Resampling::Stratified,
            Resampling::Systematic,
            Resampling::Residual,
        ][input.below(4)];
        let ess_threshold = input.probability();
        cfg = cfg.variant(Variant::Sir {
            resampling,
            ess_threshold,
        });
    }
    match input.below(4) {
        0 => cfg = cfg.capacity(input.below(40)),
        1 => cfg = cfg.capacity(input.u16() as usize),
        _ => {}
    }
    if input.bool() {
        cfg = cfg.minimize();
    }
    // From a bit of the seed rather than a byte of its own, so that every
    // input of the corpus keeps its options and its operations; half of them
    // now run diagonal lineages.
    if cfg.seed_value() & 1 == 1 {
        cfg = cfg.covariance(Covariance::Diagonal);
    }
    // A quarter of them start at a corner of the box (x0); one in sixteen
    // at a point beyond it, which the configuration refuses.
    match cfg.seed_value() >> 1 & 15 {
        0..=3 => {
            let corner = cfg.bounds().low().to_vec();
            cfg = cfg.x0(&corner);
        }
        4 => {
            let b = cfg.bounds();
            let beyond: Vec<Real> = (b.high().iter().zip(b.low()))
                .map(|(h, l)| h + (h - l))
                .collect();
            cfg = cfg.x0(&beyond);
        }
        _ => {}
    }
    // And a quarter of them take a small first step.
    if cfg.seed_value() >> 5 & 3 == 0 {
        cfg = cfg.sigma0(0.01);
    }
    Some(cfg)
}

/// What the caller knows without looking inside: accepted tells, asks, the best.
#[derive(Debug, Default)]
pub struct Model {
    pub told: u64,
    pub trials: u64,
    pub best: Option<(Vec<Real>, Real)>,
}

impl Model {
    fn accept(&mut self, thetas: &[Real], rewards: &[Real], maximize: bool) {
        let d = if rewards.is_empty() {
            1
        } else {
            thetas.len() / rewards.len()
        };
        for (theta, &r) in thetas.chunks_exact(d).zip(rewards) {
            let better = match &self.best {
                None => true,
                Some((_, b)) => {
                    if maximize {
                        r > *b
                    } else {
                        r < *b
                    }
                }
            };
            if better {
                self.best = Some((theta.to_vec(), r));
            }
            self.told += 1;
        }
    }
}

/// The invariants of every state: storage consistent, particles inside Θ,
/// the CDF finite and non-decreasing with a positive total, and (given a
/// model) the counters and the best particle as the caller saw them.
pub fn check(opt: &Rlpf, model: Option<&Model>) {
    check_with(opt, model, true);
}

/// As [`check`]; `modes` says whether to check `modes()` too, which depends
/// on the particles alone (and is most of the checks' cost).
fn check_with(opt: &Rlpf, model: Option<&Model>, modes: bool) {
    let (n, d) = (opt.len(), opt.dim());
    // `==` is false exactly when some field holds a NaN. Only for states the
    // calls made: a restored state may hold a NaN in a field it does not use
    // (the best reward before any tell), which the other checks judge by effect.
    if model.is_some() {
        #[allow(clippy::eq_op)] // the point: NaN != NaN (no field compares by address)
        let equal = *opt == *opt;
        assert!(equal, "the state holds a NaN: {opt:?}");
    }
    let bounds = opt.config().bounds();
    assert_eq!(opt.cdf().len(), n, "CDF length");
    assert_eq!(opt.particles().rewards().len(), n, "reward count");
    assert_eq!(opt.particles().thetas().len(), n * d, "theta storage");
    if let Some(c) = opt.config().capacity_limit() {
        assert!(n <= c, "{n} particles over the capacity {c}");
    }
    for i in 0..n {
        assert!(
            bounds.contains(opt.theta(i)),
            "particle {i}: {:?}",
            opt.theta(i)
        );
        assert!(
            opt.reward(i).is_finite(),
            "particle {i}: reward {}",
            opt.reward(i)
        );
    }
    let mut prev = 0.0;
    for k in 1..=n {
        let h = opt.cdf().cumulative(k);
        assert!(h.is_finite() && h >= prev, "CDF H({k}) = {h} after {prev}");
        prev = h;
    }
    if n > 0 {
        assert!(opt.cdf().total() > 0.0, "CDF total {}", opt.cdf().total());
        let ess = opt.cdf().ess();
        assert!(ess >= 1.0 && ess <= n as Real, "ESS {ess} of {n}");
    }
    match opt.best() {
        Some((theta, r)) => {
            assert!(bounds.contains(theta), "best θ {theta:?}");
            assert!(r.is_finite(), "best reward {r}");
        }
        None => assert_eq!(opt.told(), 0),
    }
    if modes {
        check_modes(opt);
    }
    // The history covers every ask once, in bins of at most `width` asks.
    let h = opt.history();
    assert!(h.width.is_power_of_two() && h.explored.len() <= rlpf::history::BINS);
    assert_eq!(h.sigma.len(), h.explored.len(), "history bins");
    let asked: u64 = (0..h.explored.len()).map(|i| h.asked(i)).sum();
    assert_eq!(asked, opt.trials(), "history covers the trials");
    for (i, (&e, &s)) in h.explored.iter().zip(h.sigma).enumerate() {
        assert!(e <= h.asked(i), "bin {i}: {e} explorations of {}", h.asked(i));
        assert!(s.is_finite() && s >= 0.0, "bin {i}: σ {s}");
    }
    let Some(model) = model else { return };
    assert_eq!(opt.told(), model.told, "accepted tells");
    assert_eq!(opt.trials(), model.trials, "asks");
    if opt.config().capacity_limit().is_none() {
        // Resampling without a capacity keeps the size of the set.
        assert_eq!(n as u64, model.told, "particle count");
    } else {
        assert!(n as u64 <= model.told);
    }
    match (&model.best, opt.best()) {
        (None, None) => {}
        (Some((t, r)), Some((theta, reward))) => {
            assert_eq!((t.as_slice(), *r), (theta, reward), "best particle");
        }
        (want, got) => panic!("best particle: want {want:?}, got {got:?}"),
    }
}

/// The distinct optima: particles of the set, inside the bounds, best first.
fn check_modes(opt: &Rlpf) {
    let options = [
        (None, None),
        (Some(rlpf::MinReward::Fraction(0.5)), Some(1e-9)),
        (Some(rlpf::MinReward::Absolute(Real::MIN)), Some(HUGE)),
    ];
    for (min_reward, radius) in options {
        let modes = opt
            .modes(min_reward, radius)
            .unwrap_or_else(|e| panic!("modes({min_reward:?}, {radius:?}): {e}"));
        if opt.is_empty() {
            continue;
        }
        assert!(
            !modes.is_empty() || min_reward.is_some(),
            "no mode of {} particles",
            opt.len()
        );
        for pair in modes.windows(2) {
            let (a, b) = (pair[0].reward, pair[1].reward);
            assert!(
                if opt.config().maximizes() {
                    a >= b
                } else {
                    a <= b
                },
                "modes not best first"
            );
        }
        for m in &modes {
            assert!(m.index < opt.len() && m.count >= 1, "{m:?}");
            assert_eq!(m.theta.as_slice(), opt.theta(m.index));
            assert!(
                m.reward.is_finite() && m.spread.is_finite() && m.spread >= 0.0,
                "{m:?}"
            );
        }
    }
}

fn check_asks(opt: &Rlpf, thetas: &[Real]) {
    let bounds = opt.config().bounds();
    for row in thetas.chunks_exact(opt.dim()) {
        assert!(bounds.contains(row), "ask outside the bounds: {row:?}");
    }
}

/// A rejected call must leave everything, the generator included, unchanged.
fn unchanged(opt: &Rlpf, before: &Rlpf, e: &Error) {
    assert!(!e.to_string().is_empty());
    // The checkpoint's payload holds the whole state, bit for bit: `==` would
    // miss a zero whose sign flipped, and flag a NaN the state holds in a
    // field it does not use, which a restored state may. (The payload
    // without the frame, whose checksum over every byte is derived from it.)
    let payload = |o: &Rlpf| postcard::to_allocvec(o).expect("a state serialises");
    if payload(opt) != payload(before) {
        trace!("before {before:?}\nafter  {opt:?}");
        panic!("a rejected call ({e}) changed the state");
    }
}

/// θ rows to tell: the last asks, points inside, corners, or anything.
fn thetas_to_tell(input: &mut Input<'_>, opt: &Rlpf, asked: &[Real], m: usize) -> Vec<Real> {
    let (d, b) = (opt.dim(), opt.config().bounds());
    let mut out = Vec::with_capacity(m * d);
    for i in 0..m {
        match input.below(8) {
            0..=3 if asked.len() >= (i + 1) * d => {
                out.extend_from_slice(&asked[i * d..(i + 1) * d])
            }
            4 => out.extend((0..d).map(|j| {
                if input.bool() {
                    b.low()[j]
                } else {
                    b.high()[j]
                }
            })),
            5 => out.extend((0..d).map(|_| input.real())),
            _ => out.extend((0..d).map(|j| b.low()[j] + input.unit() * b.width(j))),
        }
    }
    if m > 0 && input.below(8) == 0 {
        // One component replaced by anything (outside, NaN, inf, ...).
        let k = input.u16() as usize % out.len();
        out[k] = input.real();
    }
    out
}

fn valid_input(opt: &Rlpf, thetas: &[Real], rewards: &[Real]) -> bool {
    let d = opt.dim();
    thetas.len() == rewards.len() * d
        && rewards.iter().all(|r| r.is_finite())
        && thetas
            .chunks_exact(d)
            .all(|t| opt.config().bounds().contains(t))
}

/// Applies the outcome of a tell to the model, checking rejection rules.
fn after_tell(
    opt: &Rlpf,
    before: &Rlpf,
    model: &mut Model,
    thetas: &[Real],
    rewards: &[Real],
    result: rlpf::Result<()>,
) {
    let valid = valid_input(opt, thetas, rewards);
    match result {
        Ok(()) => {
            assert!(valid, "accepted bad input: {thetas:?} {rewards:?}");
            model.accept(thetas, rewards, opt.config().maximizes());
        }
        Err(e) => {
            unchanged(opt, before, &e);
            if valid {
                // Good input is refused only for a weight g(R) that is not
                // finite and > 0, or for a call the configuration lacks.
                assert!(
                    matches!(e, Error::InvalidWeight { .. } | Error::Unsupported { .. }),
                    "valid input refused: {e:?}"
                );
            }
        }
    }
}

fn roundtrip(opt: &Rlpf) -> Rlpf {
    let bytes = opt.to_bytes();
    let back = Rlpf::from_bytes(&bytes).unwrap_or_else(|e| panic!("own checkpoint refused: {e}"));
    // Exact: the same bytes again (reused buffers are not state, so not `==`).
    assert_eq!(back.to_bytes(), bytes, "restore is not exact");
    back
}

/// Fuzz target `ops`: an arbitrary configuration, then up to 200 arbitrary
/// calls of ask / ask(n) / tell / tell(batch) / save / restore.
pub fn run_ops(data: &[u8]) {
    let mut input = Input::new(data);
    let Some(cfg) = config(&mut input) else {
        return;
    };
    let maximize = cfg.maximizes();
    trace!("{cfg:?}");
    let mut opt = match Rlpf::new(cfg) {
        Ok(opt) => opt,
        Err(e) => {
            assert!(
                !matches!(e, Error::Decode { .. } | Error::Io { .. }),
                "{e:?}"
            );
            return;
        }
    };
    assert_eq!(opt.config().maximizes(), maximize);
    let d = opt.dim();
    let mut model = Model::default();
    let mut asked: Vec<Real> = Vec::new();
    let mut steps = 0;
    while !input.is_empty() && steps < 200 {
        steps += 1;
        let before = opt.clone();
        let op = input.below(12);
        trace!("step {steps}: op {op}, {} particles", opt.len());
        match op {
            op @ 0..=1 => {
                let mut theta = vec![0.0; d];
                let result = if op == 0 {
                    opt.ask_into(&mut theta)
                } else {
                    opt.ask_into_with(&mut theta, input.probability())
                };
                match result {
                    Ok(()) => {
                        model.trials += 1;
                        check_asks(&opt, &theta);
                        asked = theta;
                    }
                    Err(e) => unchanged(&opt, &before, &e),
                }
            }
            op @ 2..=3 => {
                let m = if input.below(16) == 0 {
                    input.below(256)
                } else {
                    input.below(9)
                };
                let mut thetas = vec![0.0; m * d];
                let result = if op == 2 {
                    opt.ask_batch_into(&mut thetas, m)
                } else {
                    let k = if input.below(8) == 0 { m + 1 } else { m };
                    let p: Vec<Real> = (0..k).map(|_| input.probability()).collect();
                    opt.ask_batch_into_with(&mut thetas, &p)
                };
                match result {
                    Ok(()) => {
                        model.trials += m as u64;
                        check_asks(&opt, &thetas);
                        asked = thetas;
                    }
                    Err(e) => unchanged(&opt, &before, &e),
                }
            }
            4..=5 => {
                let theta = thetas_to_tell(&mut input, &opt, &asked, 1);
                let reward = input.reward();
                let result = opt.tell(&theta, reward);
                trace!("  tell {theta:?} {reward:?}: {result:?}");
                after_tell(&opt, &before, &mut model, &theta, &[reward], result);
            }
            6..=7 => {
                let m = (asked.len() / d).max(input.below(5));
                let thetas = thetas_to_tell(&mut input, &opt, &asked, m);
                let rewards: Vec<Real> = (0..m).map(|_| input.reward()).collect();
                let result = opt.tell_batch(&thetas, &rewards);
                trace!("  tell_batch {thetas:?} {rewards:?}: {result:?}");
                after_tell(&opt, &before, &mut model, &thetas, &rewards, result);
            }
            8 => {
                let m = input.below(4);
                let thetas = thetas_to_tell(&mut input, &opt, &asked, m);
                let rewards: Vec<Real> = (0..m).map(|_| input.reward()).collect();
                let weights: Vec<Real> = (0..m)
                    .map(|_| {
                        if input.bool() {
                            input.real()
                        } else {
                            1.0 + input.unit()
                        }
                    })
                    .collect();
                let result = opt.tell_weighted(&thetas, &rewards, &weights);
                let ok = result.is_ok();
                after_tell(&opt, &before, &mut model, &thetas, &rewards, result);
                if ok {
                    assert!(weights.iter().all(|w| w.is_finite() && *w > 0.0));
                }
            }
            9 => {
                let m = input.below(4);
                let thetas = thetas_to_tell(&mut input, &opt, &asked, m);
                let rewards: Vec<Real> = (0..m).map(|_| input.reward()).collect();
                let valid = valid_input(&opt, &thetas, &rewards);
                assert_eq!(opt.check_tell(&thetas, &rewards).is_ok(), valid);
                assert!(opt == before, "check_tell changed the state");
            }
            10 => opt = roundtrip(&opt),
            _ => {
                // Wrong lengths are refused and change nothing.
                let mut long = vec![0.0; d + 1];
                let e = opt.ask_into(&mut long).unwrap_err();
                unchanged(&opt, &before, &e);
                let e = opt.tell(&long, 1.0).unwrap_err();
                unchanged(&opt, &before, &e);
                let e = opt
                    .tell_batch(&vec![0.5; 2 * d + 1], &[1.0, 2.0])
                    .unwrap_err();
                unchanged(&opt, &before, &e);
            }
        }
        trace!("  asked {asked:?}");
        // modes() only if the particles changed: it depends on nothing else.
        let changed = opt.particles() != before.particles();
        check_with(&opt, Some(&model), changed);
    }
    check_modes(&opt);
    let _ = roundtrip(&opt);
}

/// FNV-1a 64, the checkpoint's checksum.
pub fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
    })
}

/// `payload` behind a valid header (magic, version, length, checksum), so
/// that arbitrary payloads reach the decoder and the state checks.
pub fn frame(payload: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(22 + payload.len());
    out.extend_from_slice(&rlpf::checkpoint::MAGIC);
    out.extend_from_slice(&rlpf::checkpoint::FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&fnv1a(payload).to_le_bytes());
    out.extend_from_slice(payload);
    out
}

/// A small optimiser with some particles, from the input (for damaged checkpoints).
fn trained(input: &mut Input<'_>) -> Option<Rlpf> {
    let cfg = config(input)?;
    // Small states only: a large capacity preallocates on purpose, which the
    // restore target's allocation limit (meant for decoding) would flag.
    if cfg.capacity_limit().unwrap_or(0) * cfg.bounds().dim() > 4096 {
        return None;
    }
    trace!("trained {cfg:?}");
    let mut opt = Rlpf::new(cfg).ok()?;
    let d = opt.dim();
    let mut theta = vec![0.0; d];
    for _ in 0..input.below(64) {
        let p = input.unit();
        if opt.ask_into_with(&mut theta, p).is_err() {
            break;
        }
        let r = input.reward();
        let _ = opt.tell(&theta, r);
        let _ = opt.tell_weighted(&theta, &[r], &[1.0]);
    }
    Some(opt)
}

/// Fuzz target `restore`: arbitrary bytes, arbitrary payloads behind a valid
/// header, or real checkpoints damaged, must give a decode error or a valid
/// state that keeps working.
pub fn run_restore(data: &[u8]) {
    let mut input = Input::new(data);
    let bytes = match input.below(4) {
        0 => input.rest().to_vec(),
        1 => frame(input.rest()),
        mode => {
            let Some(opt) = trained(&mut input) else {
                return;
            };
            let mut bytes = opt.to_bytes();
            for _ in 0..input.below(4) + 1 {
                let at = input.u16() as usize % bytes.len();
                match input.below(4) {
                    0 => bytes.truncate(at),
                    1 => bytes[at] ^= 1 << input.below(8),
                    2 => bytes[at] = input.u8(),
                    _ => bytes.insert(at, input.u8()),
                }
                if bytes.is_empty() {
                    break;
                }
            }
            if mode == 3 && bytes.len() >= 22 {
                // Damage inside the payload, under a checksum made to match.
                bytes = frame(&bytes[22..]);
            }
            bytes
        }
    };
    restore(&bytes, &mut input);
}

/// Restores `bytes`; a state it accepts must be valid, re-encode exactly and
/// keep working through asks and tells.
pub fn restore(bytes: &[u8], input: &mut Input<'_>) {
    let mut opt = match Rlpf::from_bytes(bytes) {
        Err(e) => {
            assert!(
                matches!(e, Error::Decode { .. }),
                "not a decode error: {e:?}"
            );
            assert!(e.to_string().starts_with("cannot restore state: "), "{e}");
            return;
        }
        Ok(opt) => opt,
    };
    trace!("restored {opt:?}");
    check(&opt, None);
    opt = roundtrip(&opt);
    let d = opt.dim();
    let external = opt.config().transform_kind() == Transform::External;
    for _ in 0..8 {
        let mut thetas = vec![0.0; 3 * d];
        let p: Vec<Real> = (0..3).map(|_| input.unit()).collect();
        let asked = if input.bool() {
            opt.ask_batch_into_with(&mut thetas, &p)
        } else {
            opt.ask_batch_into(&mut thetas, 3)
        }
        .or_else(|_| opt.ask_batch_into_with(&mut thetas, &p));
        if opt.trials() + 3 > rlpf::MAX_COUNT {
            // The last asks an optimiser takes: refused, and nothing changed.
            assert!(matches!(asked, Err(Error::Unsupported { .. })), "{asked:?}");
            break;
        }
        asked.unwrap_or_else(|e| panic!("a restored state cannot ask: {e}"));
        check_asks(&opt, &thetas);
        let rewards: Vec<Real> = (0..3).map(|_| input.reward()).collect();
        let before = opt.clone();
        let result = if external {
            opt.tell_weighted(&thetas, &rewards, &[1.0, 2.0, 0.5])
        } else {
            opt.tell_batch(&thetas, &rewards)
        };
        let mut model = Model::default();
        after_tell(&opt, &before, &mut model, &thetas, &rewards, result);
        check(&opt, None);
    }
    // A restored state is one that valid calls could have left, so the
    // valid calls above leave one whose checkpoint restores exactly.
    let _ = roundtrip(&opt);
}

/// Fuzz target `restore_fields`: a valid checkpoint (of a state built from
/// the input), decoded, with a few of its fields edited (numbers by small
/// deltas, sign flips and extreme values, counts by ±1, vectors one element
/// shorter or longer) and re-encoded under a valid checksum, must be refused
/// or restore to a state that keeps working and checkpoints exactly.
pub fn run_restore_fields(data: &[u8]) {
    let mut input = Input::new(data);
    let Some(opt) = trained(&mut input) else {
        return;
    };
    let (scalars, seqs) = fields::count(&opt);
    let mut plan = fields::Plan::default();
    for _ in 0..input.below(4) + 1 {
        let (at, op) = (input.u16() as usize, input.u8());
        let arg = input.u8();
        if op % 8 == 7 && seqs > 0 {
            plan.seqs.push((at % seqs, op & 8 != 0, arg as usize));
        } else if scalars > 0 {
            plan.scalars.push((at % scalars, op, arg));
        }
    }
    trace!("plan {plan:?}");
    let payload = fields::encode(&opt, &plan);
    restore(&frame(&payload), &mut input);
}

/// The state re-encoded as postcard by a serde serializer that edits chosen
/// values on the way: it follows the state's own `Serialize`, so it needs no
/// copy of the layout and keeps up with every change of it.
pub mod fields {
    use serde::ser::{self, Serialize};

    /// The edits: (scalar index, op, argument) and (sequence index, duplicate
    /// or drop, element).
    #[derive(Debug, Default)]
    pub struct Plan {
        pub scalars: Vec<(usize, u8, u8)>,
        pub seqs: Vec<(usize, bool, usize)>,
    }

    /// The scalars and sequences of `state`'s encoding; checks on the way that
    /// the unedited encoding is postcard's, byte for byte.
    pub fn count<T: Serialize>(state: &T) -> (usize, usize) {
        let mut m = Mutator::new(&[][..], &[][..]);
        state.serialize(&mut m).unwrap();
        assert_eq!(m.out, postcard::to_allocvec(state).unwrap(), "encoding differs from postcard");
        (m.scalars, m.seqs)
    }

    /// `state` encoded with the edits of `plan`.
    pub fn encode<T: Serialize>(state: &T, plan: &Plan) -> Vec<u8> {
        let mut m = Mutator::new(&plan.scalars, &plan.seqs);
        state.serialize(&mut m).unwrap();
        m.out
    }

    #[derive(Debug)]
    pub struct Never;
    impl core::fmt::Display for Never {
        fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
            f.write_str("serialization failed")
        }
    }
    impl std::error::Error for Never {}
    impl ser::Error for Never {
        fn custom<M: core::fmt::Display>(_: M) -> Self {
            Never
        }
    }

    pub struct Mutator<'p> {
        out: Vec<u8>,
        scalars: usize,
        seqs: usize,
        plan: &'p [(usize, u8, u8)],
        seq_plan: &'p [(usize, bool, usize)],
    }

    const EDGES: [f64; 12] = [
        0.0, -0.0, 1.0, -1.0, 5e-324, f64::MIN_POSITIVE, 1e-300, 1e300, f64::MAX, f64::MIN, f64::EPSILON, 0.5,
    ];

    impl<'p> Mutator<'p> {
        fn new(plan: &'p [(usize, u8, u8)], seq_plan: &'p [(usize, bool, usize)]) -> Self {
            Mutator { out: Vec::new(), scalars: 0, seqs: 0, plan, seq_plan }
        }

        /// The edit planned for the next scalar, if any.
        fn edit(&mut self) -> Option<(u8, u8)> {
            let k = self.scalars;
            self.scalars += 1;
            self.plan.iter().find(|p| p.0 == k).map(|p| (p.1, p.2))
        }

        /// An unsigned integer of at most `max`, edited as planned.
        fn int(&mut self, v: u64, max: u64) -> u64 {
            let Some((op, arg)) = self.edit() else { return v };
            let small = (arg % 4) as u64 + 1;
            match op % 7 {
                0 => v.wrapping_add(small) & max,
                1 => v.wrapping_sub(small) & max,
                2 => [0, 1, max, max - 1, max / 2 + 1, (1u64 << 62) & max, (1u64 << 62).wrapping_sub(1) & max][arg as usize % 7],
                3 => v ^ (1 << (arg as u32 % (64 - max.leading_zeros()).max(1))),
                4 => v.wrapping_mul(2) & max,
                5 => v / 2,
                _ => v.wrapping_add(1) & max,
            }
        }

        fn float(&mut self, x: f64) -> f64 {
            let Some((op, arg)) = self.edit() else { return x };
            let k = (arg % 4) as u64 + 1;
            match op % 7 {
                0 => f64::from_bits(x.to_bits().wrapping_add(k)),
                1 => f64::from_bits(x.to_bits().wrapping_sub(k)),
                2 => -x,
                3 => EDGES[arg as usize % EDGES.len()],
                4 => x + [1.0, -1.0, 1e-9, -1e-9, 0.25, -0.25, 1e3, -1e3][arg as usize % 8] * x.abs().max(1.0),
                5 => x * [2.0, 0.5, 1.0 + 1e-12, 1.0 - 1e-12][arg as usize % 4],
                _ => [f64::NAN, f64::INFINITY, f64::NEG_INFINITY][arg as usize % 3],
            }
        }

        fn varint(&mut self, mut v: u128) {
            loop {
                let b = (v & 0x7f) as u8;
                v >>= 7;
                if v == 0 {
                    self.out.push(b);
                    return;
                }
                self.out.push(b | 0x80);
            }
        }

        fn signed(&mut self, v: i64, bits: u32) {
            let max = if bits == 64 { u64::MAX } else { (1u64 << bits) - 1 };
            let z = ((v << 1) ^ (v >> 63)) as u64 & max;
            let z = self.int(z, max);
            self.varint(z as u128);
        }

        fn len(&mut self, len: usize) -> (usize, Option<(bool, usize)>) {
            let k = self.seqs;
            self.seqs += 1;
            match self.seq_plan.iter().find(|p| p.0 == k) {
                Some(&(_, dup, at)) if len > 0 => {
                    (if dup { len + 1 } else { len - 1 }, Some((dup, at % len)))
                }
                _ => (len, None),
            }
        }
    }

    pub struct Compound<'a, 'p> {
        m: &'a mut Mutator<'p>,
        index: usize,
        edit: Option<(bool, usize)>,
    }

    impl Compound<'_, '_> {
        fn element<T: ?Sized + Serialize>(&mut self, value: &T) -> Result<(), Never> {
            let (k, mark) = (self.index, self.m.out.len());
            self.index += 1;
            value.serialize(&mut *self.m)?;
            match self.edit {
                Some((false, at)) if at == k => self.m.out.truncate(mark),
                Some((true, at)) if at == k => {
                    let copy = self.m.out[mark..].to_vec();
                    self.m.out.extend_from_slice(&copy);
                }
                _ => {}
            }
            Ok(())
        }
    }

    macro_rules! compound {
        ($($trait:ident $method:ident),*) => {$(
            impl ser::$trait for Compound<'_, '_> {
                type Ok = ();
                type Error = Never;
                fn $method<T: ?Sized + Serialize>(&mut self, value: &T) -> Result<(), Never> {
                    self.element(value)
                }
                fn end(self) -> Result<(), Never> {
                    Ok(())
                }
            }
        )*};
    }
    compound!(SerializeSeq serialize_element, SerializeTuple serialize_element,
        SerializeTupleStruct serialize_field, SerializeTupleVariant serialize_field);

    impl ser::SerializeMap for Compound<'_, '_> {
        type Ok = ();
        type Error = Never;
        fn serialize_key<T: ?Sized + Serialize>(&mut self, key: &T) -> Result<(), Never> {
            key.serialize(&mut *self.m)
        }
        fn serialize_value<T: ?Sized + Serialize>(&mut self, value: &T) -> Result<(), Never> {
            value.serialize(&mut *self.m)
        }
        fn end(self) -> Result<(), Never> {
            Ok(())
        }
    }

    impl ser::SerializeStruct for Compound<'_, '_> {
        type Ok = ();
        type Error = Never;
        fn serialize_field<T: ?Sized + Serialize>(&mut self, _: &'static str, value: &T) -> Result<(), Never> {
            value.serialize(&mut *self.m)
        }
        fn end(self) -> Result<(), Never> {
            Ok(())
        }
    }

    impl ser::SerializeStructVariant for Compound<'_, '_> {
        type Ok = ();
        type Error = Never;
        fn serialize_field<T: ?Sized + Serialize>(&mut self, _: &'static str, value: &T) -> Result<(), Never> {
            value.serialize(&mut *self.m)
        }
        fn end(self) -> Result<(), Never> {
            Ok(())
        }
    }

    impl<'a, 'p> ser::Serializer for &'a mut Mutator<'p> {
        type Ok = ();
        type Error = Never;
        type SerializeSeq = Compound<'a, 'p>;
        type SerializeTuple = Compound<'a, 'p>;
        type SerializeTupleStruct = Compound<'a, 'p>;
        type SerializeTupleVariant = Compound<'a, 'p>;
        type SerializeMap = Compound<'a, 'p>;
        type SerializeStruct = Compound<'a, 'p>;
        type SerializeStructVariant = Compound<'a, 'p>;

        fn serialize_bool(self, v: bool) -> Result<(), Never> {
            let v = self.int(v as u64, 1) != 0;
            self.out.push(v as u8);
            Ok(())
        }
        fn serialize_i8(self, v: i8) -> Result<(), Never> {
            let v = self.int(v as u8 as u64, 0xff);
            self.out.push(v as u8);
            Ok(())
        }
        fn serialize_i16(self, v: i16) -> Result<(), Never> {
            self.signed(v as i64, 16);
            Ok(())
        }
        fn serialize_i32(self, v: i32) -> Result<(), Never> {
            self.signed(v as i64, 32);
            Ok(())
        }
        fn serialize_i64(self, v: i64) -> Result<(), Never> {
            self.signed(v, 64);
            Ok(())
        }
        fn serialize_u8(self, v: u8) -> Result<(), Never> {
            let v = self.int(v as u64, 0xff);
            self.out.push(v as u8);
            Ok(())
        }
        fn serialize_u16(self, v: u16) -> Result<(), Never> {
            let v = self.int(v as u64, u16::MAX as u64);
            self.varint(v as u128);
            Ok(())
        }
        fn serialize_u32(self, v: u32) -> Result<(), Never> {
            let v = self.int(v as u64, u32::MAX as u64);
            self.varint(v as u128);
            Ok(())
        }
        fn serialize_u64(self, v: u64) -> Result<(), Never> {
            let v = self.int(v, u64::MAX);
            self.varint(v as u128);
            Ok(())
        }
        fn serialize_i128(self, v: i128) -> Result<(), Never> {
            self.varint(((v << 1) ^ (v >> 127)) as u128);
            Ok(())
        }
        fn serialize_u128(self, v: u128) -> Result<(), Never> {
            self.varint(v);
            Ok(())
        }
        fn serialize_f32(self, v: f32) -> Result<(), Never> {
            let v = self.float(v as f64) as f32;
            self.out.extend_from_slice(&v.to_le_bytes());
            Ok(())
        }
        fn serialize_f64(self, v: f64) -> Result<(), Never> {
            let v = self.float(v);
            self.out.extend_from_slice(&v.to_le_bytes());
            Ok(())
        }
        fn serialize_char(self, v: char) -> Result<(), Never> {
            let mut b = [0; 4];
            self.serialize_str(v.encode_utf8(&mut b))
        }
        fn serialize_str(self, v: &str) -> Result<(), Never> {
            self.serialize_bytes(v.as_bytes())
        }
        fn serialize_bytes(self, v: &[u8]) -> Result<(), Never> {
            self.varint(v.len() as u128);
            self.out.extend_from_slice(v);
            Ok(())
        }
        fn serialize_none(self) -> Result<(), Never> {
            self.out.push(0);
            Ok(())
        }
        fn serialize_some<T: ?Sized + Serialize>(self, value: &T) -> Result<(), Never> {
            // An edit of the tag drops the value: Some becomes None.
            if self.int(1, 1) == 0 {
                self.out.push(0);
                return Ok(());
            }
            self.out.push(1);
            value.serialize(self)
        }
        fn serialize_unit(self) -> Result<(), Never> {
            Ok(())
        }
        fn serialize_unit_struct(self, _: &'static str) -> Result<(), Never> {
            Ok(())
        }
        fn serialize_unit_variant(self, _: &'static str, i: u32, _: &'static str) -> Result<(), Never> {
            self.serialize_u32(i)
        }
        fn serialize_newtype_struct<T: ?Sized + Serialize>(self, _: &'static str, value: &T) -> Result<(), Never> {
            value.serialize(self)
        }
        fn serialize_newtype_variant<T: ?Sized + Serialize>(
            self,
            _: &'static str,
            i: u32,
            _: &'static str,
            value: &T,
        ) -> Result<(), Never> {
            self.serialize_u32(i)?;
            value.serialize(self)
        }
        fn serialize_seq(self, len: Option<usize>) -> Result<Compound<'a, 'p>, Never> {
            let (len, edit) = self.len(len.ok_or(Never)?);
            self.varint(len as u128);
            Ok(Compound { m: self, index: 0, edit })
        }
        fn serialize_tuple(self, _: usize) -> Result<Compound<'a, 'p>, Never> {
            Ok(Compound { m: self, index: 0, edit: None })
        }
        fn serialize_tuple_struct(self, _: &'static str, _: usize) -> Result<Compound<'a, 'p>, Never> {
            Ok(Compound { m: self, index: 0, edit: None })
        }
        fn serialize_tuple_variant(
            self,
            _: &'static str,
            i: u32,
            _: &'static str,
            _: usize,
        ) -> Result<Compound<'a, 'p>, Never> {
            self.serialize_u32(i)?;
            Ok(Compound { m: self, index: 0, edit: None })
        }
        fn serialize_map(self, len: Option<usize>) -> Result<Compound<'a, 'p>, Never> {
            self.varint(len.ok_or(Never)? as u128);
            Ok(Compound { m: self, index: 0, edit: None })
        }
        fn serialize_struct(self, _: &'static str, _: usize) -> Result<Compound<'a, 'p>, Never> {
            Ok(Compound { m: self, index: 0, edit: None })
        }
        fn serialize_struct_variant(
            self,
            _: &'static str,
            i: u32,
            _: &'static str,
            _: usize,
        ) -> Result<Compound<'a, 'p>, Never> {
            self.serialize_u32(i)?;
            Ok(Compound { m: self, index: 0, edit: None })
        }
        fn is_human_readable(&self) -> bool {
            false
        }
    }
}
