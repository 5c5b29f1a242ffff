//! Replays the committed fuzz corpus (`rust/fuzz/corpus/`) through the same
//! logic as the libFuzzer targets, without libFuzzer, plus a fixed sweep of
//! pseudo-random inputs; and checks that the checkpoint fixture written by an
//! earlier build is still read exactly, or refused with a clear error.

#[allow(dead_code)]
mod harness {
    include!("../rust/fuzz/harness/harness.rs");
}

use std::path::{Path, PathBuf};

use rlpf::{Config, Error, Real, Resampling, Rlpf, Variant};

fn corpus(target: &str) -> Vec<(PathBuf, Vec<u8>)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("rust/fuzz/corpus")
        .join(target);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|entry| entry.unwrap().path())
        .filter(|p| p.is_file())
        .collect();
    files.sort();
    files
        .into_iter()
        .map(|p| {
            let bytes = std::fs::read(&p).unwrap();
            (p, bytes)
        })
        .collect()
}

fn replay(target: &str, run: fn(&[u8])) {
    let inputs = corpus(target);
    assert!(!inputs.is_empty(), "the {target} corpus is empty");
    for (path, bytes) in inputs {
        // Name the input that fails, then fail with its panic.
        if let Err(panic) = std::panic::catch_unwind(|| run(&bytes)) {
            eprintln!("corpus input {} failed", path.display());
            std::panic::resume_unwind(panic);
        }
    }
}

/// SplitMix64: inputs for the sweep, the same on every run.
fn inputs(seed: u64, count: usize, len: usize) -> impl Iterator<Item = Vec<u8>> {
    let mut s = seed;
    let mut next = move || {
        s = s.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = s;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    };
    (0..count).map(move |i| {
        let n = 1 + (next() as usize) % len.max(1) + i % 3;
        (0..n).map(|_| next() as u8).collect()
    })
}

#[test]
fn ops_corpus_replays() {
    replay("ops", harness::run_ops);
}

#[test]
fn restore_corpus_replays() {
    replay("restore", harness::run_restore);
}

#[test]
fn restore_fields_corpus_replays() {
    replay("restore_fields", harness::run_restore_fields);
}

#[test]
fn restore_fields_sweep() {
    for data in inputs(3, 300, 400) {
        harness::run_restore_fields(&data);
    }
}

#[test]
fn ops_sweep() {
    for data in inputs(1, 300, 600) {
        harness::run_ops(&data);
    }
}

#[test]
fn restore_sweep() {
    for data in inputs(2, 300, 400) {
        harness::run_restore(&data);
    }
}

// ---------------------------------------------------------------- the fixture

/// The checkpoint fixtures, one per format version, oldest first; the last
/// is the version this build writes. Each `.bin` has a `.txt` of what a
/// reader must find in it.
const FIXTURES: [(u16, &str); 12] = [
    (1, "tests/fixtures/checkpoint-v1"),
    (2, "tests/fixtures/checkpoint-v2"),
    (3, "tests/fixtures/checkpoint-v3"),
    (4, "tests/fixtures/checkpoint-v4"),
    (5, "tests/fixtures/checkpoint-v5"),
    (6, "tests/fixtures/checkpoint-v6"),
    (7, "tests/fixtures/checkpoint-v7"),
    (8, "tests/fixtures/checkpoint-v8"),
    (9, "tests/fixtures/checkpoint-v9"),
    (10, "tests/fixtures/checkpoint-v10"),
    (11, "tests/fixtures/checkpoint-v11"),
    (12, "tests/fixtures/checkpoint-v12"),
];

/// Checkpoints of the same run written by f32 builds (feature `f32`), one
/// per format version since the feature, oldest first; the last is the
/// version an f32 build writes. Refused by f64 builds for their width, read
/// by an f32 build of their version, refused by a later one as older.
const F32_FIXTURES: [(u16, &str); 9] = [
    (4, "tests/fixtures/checkpoint-v4-f32"),
    (5, "tests/fixtures/checkpoint-v5-f32"),
    (6, "tests/fixtures/checkpoint-v6-f32"),
    (7, "tests/fixtures/checkpoint-v7-f32"),
    (8, "tests/fixtures/checkpoint-v8-f32"),
    (9, "tests/fixtures/checkpoint-v9-f32"),
    (10, "tests/fixtures/checkpoint-v10-f32"),
    (11, "tests/fixtures/checkpoint-v11-f32"),
    (12, "tests/fixtures/checkpoint-v12-f32"),
];

fn fixture_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(name)
}

/// The run the fixture is a checkpoint of: SIR with a capacity, so that the
/// particles, the effective rewards, the weighting, the noise cache and the
/// generator all carry state.
fn fixture_run() -> Rlpf {
    let cfg = Config::new(&[(-50.0, 50.0), (-50.0, 50.0)])
        .unwrap()
        .seed(20240607)
        .n_explore(40)
        .variant(Variant::Sir {
            resampling: Resampling::Systematic,
            ess_threshold: 0.5,
        })
        .capacity(64);
    let mut opt = Rlpf::new(cfg).unwrap();
    let mut theta = [0.0; 2];
    for _ in 0..300 {
        opt.ask_into(&mut theta).unwrap();
        let r = 1000.0
            - Real::min((theta[0] + 25.0).abs(), (theta[0] - 25.0).abs()).powi(2)
            - theta[1].powi(2);
        opt.tell(&theta, r).unwrap();
    }
    opt
}

/// What a reader of the fixture must find, as `key = value` lines; `asks`
/// are the bits of the next 10 asks, which a build running the same
/// algorithm must reproduce.
fn facts(opt: &Rlpf) -> Vec<(String, String)> {
    let bits = |xs: &[Real]| -> String {
        xs.iter()
            .map(|x| format!("{:016x}", x.to_bits()))
            .collect::<Vec<_>>()
            .join(" ")
    };
    let (best_theta, best_reward) = opt.best().unwrap();
    let rewards: Vec<Real> = (0..opt.len()).map(|i| opt.reward(i)).collect();
    let mut next = opt.clone();
    let mut asks = vec![0.0; 20];
    next.ask_batch_into(&mut asks, 10).unwrap();
    [
        ("particles", opt.len().to_string()),
        ("told", opt.told().to_string()),
        ("trials", opt.trials().to_string()),
        ("resamplings", opt.resamplings().to_string()),
        ("best_theta", bits(best_theta)),
        ("best_reward", bits(&[best_reward])),
        (
            "thetas_fnv1a",
            format!("{:016x}", fnv(opt.particles().thetas())),
        ),
        ("rewards_fnv1a", format!("{:016x}", fnv(&rewards))),
        ("asks", bits(&asks)),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect()
}

fn fnv(xs: &[Real]) -> u64 {
    let bytes: Vec<u8> = xs.iter().flat_map(|x| x.to_le_bytes()).collect();
    harness::fnv1a(&bytes)
}

/// Writes the fixture of the current format version. Run by hand when the
/// version changes, after adding its entry to `FIXTURES` and `F32_FIXTURES`,
/// as `cargo test --test fuzz_replay -- --ignored write_fixture` and again
/// with `--features f32` for the f32 one; keep the old files, so that
/// refusing the old formats stays tested.
#[test]
#[ignore]
fn write_fixture() {
    let (version, stem) = if cfg!(feature = "f32") {
        F32_FIXTURES[F32_FIXTURES.len() - 1]
    } else {
        FIXTURES[FIXTURES.len() - 1]
    };
    assert_eq!(
        version,
        rlpf::checkpoint::FORMAT_VERSION,
        "add the new version to FIXTURES and F32_FIXTURES"
    );
    let opt = fixture_run();
    std::fs::write(fixture_path(&format!("{stem}.bin")), opt.to_bytes()).unwrap();
    let text: String = facts(&opt)
        .iter()
        .map(|(k, v)| format!("{k} = {v}\n"))
        .collect();
    std::fs::write(fixture_path(&format!("{stem}.txt")), text).unwrap();
}

#[test]
fn fixtures_are_read_exactly_or_refused_clearly() {
    assert_eq!(
        FIXTURES[FIXTURES.len() - 1].0,
        rlpf::checkpoint::FORMAT_VERSION,
        "a new format version needs its fixture"
    );
    assert_eq!(
        F32_FIXTURES[F32_FIXTURES.len() - 1].0,
        rlpf::checkpoint::FORMAT_VERSION,
        "a new format version needs its f32 fixture"
    );
    for (version, stem) in FIXTURES.into_iter().chain(F32_FIXTURES) {
        let bytes = std::fs::read(fixture_path(&format!("{stem}.bin"))).unwrap();
        let f32_file = F32_FIXTURES.iter().any(|&(_, s)| s == stem);
        assert_eq!(&bytes[..4], if f32_file { b"RLPS" } else { b"RLPF" });
        assert_eq!(u16::from_le_bytes([bytes[4], bytes[5]]), version, "{stem}");
        let result = Rlpf::from_bytes(&bytes);
        if f32_file != cfg!(feature = "f32") {
            // The other float width: refused, saying so, whatever the version.
            let e = result.expect_err("a checkpoint of the other float width must be refused");
            let other = if f32_file {
                "of an f32 build"
            } else {
                "of an f64 build"
            };
            assert!(e.to_string().contains(other), "{stem}: {e}");
            continue;
        }
        if version != rlpf::checkpoint::FORMAT_VERSION {
            // An older format: refused, saying that the version is the reason.
            let e = result.expect_err("an old format version must be refused, not guessed at");
            assert!(matches!(e, Error::Decode { .. }));
            assert!(e.to_string().contains("older format version"), "{e}");
            continue;
        }
        let opt = result.unwrap_or_else(|e| panic!("{stem}: this build's own format: {e}"));
        harness::check(&opt, None);
        let want: Vec<(String, String)> =
            std::fs::read_to_string(fixture_path(&format!("{stem}.txt")))
                .unwrap()
                .lines()
                .filter_map(|l| l.split_once(" = "))
                .map(|(k, v)| (k.to_string(), v.to_string()))
                .collect();
        let got = facts(&opt);
        // The same algorithm (same bytes from the same run) must also continue with the same asks.
        let same_algorithm = fixture_run().to_bytes() == bytes;
        assert_eq!(got.len(), want.len());
        for ((k, v), (wk, wv)) in got.iter().zip(&want) {
            assert_eq!(k, wk);
            if k != "asks" || same_algorithm {
                assert_eq!(
                    v, wv,
                    "{stem} decodes to another state ({k}): a layout change needs a new FORMAT_VERSION"
                );
            }
        }
    }
}

/// Runs the inputs named in `RLPF_FUZZ_INPUT` (paths, `:`-separated) through
/// the target named by `RLPF_FUZZ_TARGET` (`ops`, `restore` or
/// `restore_fields`): a way to
/// debug a libFuzzer artifact, with `RLPF_FUZZ_TRACE=1` to print each step.
#[test]
#[ignore]
fn run_one_input() {
    let target = std::env::var("RLPF_FUZZ_TARGET").unwrap_or_else(|_| "ops".into());
    let run = match target.as_str() {
        "restore" => harness::run_restore,
        "restore_fields" => harness::run_restore_fields,
        _ => harness::run_ops,
    };
    for path in std::env::var("RLPF_FUZZ_INPUT")
        .unwrap_or_default()
        .split(':')
    {
        if !path.is_empty() {
            run(&std::fs::read(path).unwrap());
        }
    }
}
