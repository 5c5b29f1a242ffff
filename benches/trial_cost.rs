//! The instructions of one trial (an `ask_into` and a `tell`), counted by
//! Callgrind on the workload of the Criterion `ask_tell` benchmarks: 40
//! chunks of n/20 trials, each on a fresh clone of an optimiser prepared
//! with n particles, as `ask_tell` runs them. Instruction counts do not move
//! with the load of a shared machine, where the times do. Run by hand:
//!
//! ```text
//! cargo build --release --example trial_cost
//! valgrind --tool=callgrind --toggle-collect='*workload*trials*' \
//!     target/release/examples/trial_cost [defaults|diagonal|particles|paper] [n] [d]
//! ```
//!
//! and divide the instructions collected by the 2·n trials it prints.

#[path = "workload.rs"]
mod workload;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let kind = args.get(1).map_or("defaults", String::as_str);
    let n: usize = args.get(2).map_or(1000, |a| a.parse().expect("n"));
    let d: usize = args.get(3).map_or(10, |a| a.parse().expect("d"));
    let base = workload::prepared(d, n, kind);
    let mut theta = vec![0.0; d];
    let chunk = (n / 20) as u64;
    for _ in 0..40 {
        let mut opt = workload::fresh(&base, chunk);
        workload::trials(&mut opt, &mut theta, chunk);
        std::hint::black_box(&opt);
    }
    println!("{kind}, n = {n}, d = {d}: {} trials counted", 40 * chunk);
}
