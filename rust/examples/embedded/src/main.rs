//! The rlpf online loop as bare-metal firmware: Cortex-M4F, no OS, a fixed heap.
//!
//! ```text
//! cd rust/examples/embedded
//! export RUSTC=/usr/bin/rustc RUSTC_BOOTSTRAP=1    # Debian's rustc-web, with rust-web-src
//! /usr/bin/cargo run --release -Zbuild-std=core,alloc                        # with the checkpoint
//! /usr/bin/cargo run --release -Zbuild-std=core,alloc --no-default-features  # without serde
//! /usr/bin/cargo run --release -Zbuild-std=core,alloc --features f32         # rlpf in f32
//! ```
//!
//! A controller on a robot runs Algorithm 1 one trial at a time: ask θ, run the
//! trial, tell its reward. The optimiser is SIR with a fixed capacity, so its
//! memory is bounded. The firmware (under QEMU, machine `netduinoplus2`):
//!
//! 1. runs `TRIALS` trials uninterrupted, recording every ask, the heap's
//!    high-water mark and the instructions each ask + tell takes;
//! 2. with feature `checkpoint` (rlpf's `serde`, the default), runs again from
//!    the same seed, writes a postcard checkpoint into a RAM buffer after
//!    `CHECKPOINT_AT` trials, loses its state at `POWER_CUT` (a power cut),
//!    restores from the buffer, redoes the lost trials and checks that every
//!    ask, and the final state, equal the uninterrupted run's;
//! 3. measures the heap high-water mark over a sweep of dimensions and
//!    capacities, against the bound `heap_bound(d, capacity)`;
//! 4. prints the figures and `PASS` or `FAIL`, and exits QEMU with that status.

#![no_std]
#![no_main]

extern crate alloc;

use core::alloc::{GlobalAlloc, Layout};
use core::mem::MaybeUninit;
use core::sync::atomic::{AtomicUsize, Ordering};

use cortex_m::peripheral::syst::SystClkSource;
use cortex_m::peripheral::SYST;
use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprintln};
use embedded_alloc::LlffHeap;
use rlpf::{Config, Real, Resampling, Rlpf, Search, Variant};

/// The heap: 48 KiB of the STM32F405's 128 KiB SRAM.
const HEAP_SIZE: usize = 48 * 1024;
/// The loop: d, capacity and trials.
const DIM: usize = 2;
const CAPACITY: usize = 64;
const TRIALS: usize = 500;
/// Trials completed when the checkpoint is written, and when the power is cut.
#[cfg(feature = "checkpoint")]
const CHECKPOINT_AT: u64 = 200;
#[cfg(feature = "checkpoint")]
const POWER_CUT: u64 = 270;
/// The RAM buffer that survives the power cut (battery-backed SRAM on a device).
#[cfg(feature = "checkpoint")]
const BACKUP_SIZE: usize = 4096;
/// (d, capacity) of the heap sweep; each runs 6·capacity trials (about ten resamplings).
const SWEEP: [(usize, usize); 5] = [(1, 64), (2, 64), (2, 128), (4, 128), (8, 128)];

/// The bytes of a float of the core: 8 (f64), or 4 with the feature `f32`.
const F: usize = core::mem::size_of::<Real>();

/// The most heap an optimiser of this configuration (SIR with a capacity C,
/// the default local noise scale and sharing) can take, in bytes, for C a
/// power of two and a 32-bit target; the README derives each term from the
/// core's buffers (F bytes a float):
///
/// - θ and R of C particles, twice (the set, and the spare set a resampling
///   gathers into): 2·(Fd + F)·C;
/// - the SIR reward and the CDF's prefix sum: 2·F·C;
/// - the local scale, twice (it is gathered into a spare buffer too), each
///   buffer up to 2C entries, as it doubles from a resampled size: 2·F·2C;
/// - the lineage link and the crowding count (u32): 2·4·C;
/// - the resampling indices (usize), up to 2C entries: 4·2C;
/// - the sharing table, 16-byte slots at most half full: 2C slots, plus the
///   C-slot table it replaces while it grows: 16·3C.
///
/// In all (2Fd + 8F + 64)·C: (16d + 128)·C for f64, (8d + 96)·C for f32;
/// plus `fixed_bytes`.
fn heap_bound(d: usize, capacity: usize) -> usize {
    let per_particle = 2 * (F * d + F) + 2 * F + 2 * F * 2 + 2 * 4 + 4 * 2 + 16 * 3;
    per_particle * capacity + fixed_bytes(d, capacity)
}

/// The heap that does not grow with the particles: the bounds (two vectors
/// of at least 4 entries), ε0 and the best θ, the CDF's block index (one
/// float per 64 particles), the open asks (16 bytes each; 4 in a loop that
/// tells every ask), the sharing cell of the tell in progress (16 bytes,
/// room for 4) and the history of the asks (64 bins of a u64 and a float).
fn fixed_bytes(d: usize, capacity: usize) -> usize {
    2 * F * d.max(4)
        + 2 * F * d
        + F * (capacity / 64)
        + 4 * 16
        + 4 * 16
        + rlpf::history::BINS * (8 + F)
}

/// A heap that records its high-water mark: the most bytes ever in use at once.
struct Tracking {
    heap: LlffHeap,
    peak: AtomicUsize,
}

// SAFETY: forwards every call to the heap unchanged; only reads its usage.
unsafe impl GlobalAlloc for Tracking {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        // SAFETY: the caller's contract, passed on.
        let ptr = unsafe { self.heap.alloc(layout) };
        self.peak.fetch_max(self.heap.used(), Ordering::Relaxed);
        ptr
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: the caller's contract, passed on.
        unsafe { self.heap.dealloc(ptr, layout) }
    }
    // realloc: the default (alloc, copy, dealloc), so the mark sees both blocks.
}

impl Tracking {
    /// Starts a new high-water mark at the bytes in use now, and returns them.
    fn restart(&self) -> usize {
        let used = self.heap.used();
        self.peak.store(used, Ordering::Relaxed);
        used
    }
    fn peak(&self) -> usize {
        self.peak.load(Ordering::Relaxed)
    }
}

#[global_allocator]
static HEAP: Tracking = Tracking {
    heap: LlffHeap::empty(),
    peak: AtomicUsize::new(0),
};

/// Counts what an ask + tell costs. Under `qemu -icount shift=0` every
/// instruction takes 1 ns of virtual time, and SysTick counts that time at
/// the core clock; `calibrate` converts its ticks to instructions by timing a
/// block of exactly 1000 `nop`s.
struct Clock {
    // Owned, so nothing else reconfigures SysTick while it counts.
    _syst: SYST,
}

impl Clock {
    fn new(mut syst: SYST) -> Self {
        syst.set_clock_source(SystClkSource::Core);
        syst.set_reload(0x00FF_FFFF);
        syst.clear_current();
        syst.enable_counter();
        Clock { _syst: syst }
    }
    /// SysTick counts down, 24 bits.
    fn now(&self) -> u32 {
        SYST::get_current()
    }
    fn since(&self, start: u32) -> u32 {
        start.wrapping_sub(self.now()) & 0x00FF_FFFF
    }
    /// Ticks of 1000 instructions (1000 nops, minus an empty measurement).
    fn calibrate(&self) -> u32 {
        let t = self.now();
        let empty = self.since(t);
        let t = self.now();
        // SAFETY: nops only.
        unsafe { core::arch::asm!(".rept 1000", "nop", ".endr", options(nomem, nostack)) };
        self.since(t) - empty
    }
}

/// The stack's high-water mark, by painting: the free stack is filled with a
/// pattern at the start, and the lowest word overwritten is read at the end.
mod stack {
    use core::ptr::addr_of;

    extern "C" {
        // cortex-m-rt's linker script: the stack grows down from _stack_start to _stack_end.
        static _stack_start: u32;
        static _stack_end: u32;
    }
    const PAINT: u32 = 0x5AC3_5AC3;

    /// Fills the stack below the current frame with the pattern.
    pub fn paint() {
        // SAFETY: the words between _stack_end and the stack pointer are unused
        // (no interrupts are enabled), and _stack_end is 4-byte aligned.
        unsafe {
            let mut p = addr_of!(_stack_end) as *mut u32;
            let sp = cortex_m::register::msp::read() as usize;
            while (p as usize) < sp - 16 {
                p.write_volatile(PAINT);
                p = p.add(1);
            }
        }
    }

    /// The most stack used since `paint`, in bytes.
    pub fn high_water() -> usize {
        // SAFETY: reads words of the stack region only, from its bottom up.
        unsafe {
            let mut p = addr_of!(_stack_end) as *const u32;
            let top = addr_of!(_stack_start) as usize;
            while (p as usize) < top && p.read_volatile() == PAINT {
                p = p.add(1);
            }
            top - p as usize
        }
    }

    /// The size of the stack region.
    pub fn size() -> usize {
        // Addresses of linker symbols only: no read.
        addr_of!(_stack_start) as usize - addr_of!(_stack_end) as usize
    }
}

/// R with three decimals, without pulling float formatting into the firmware.
struct Milli(Real);

impl core::fmt::Display for Milli {
    fn fmt(&self, f: &mut core::fmt::Formatter) -> core::fmt::Result {
        let m = (self.0 * 1000.0) as i64;
        let sign = if m < 0 { "-" } else { "" };
        let m = m.unsigned_abs();
        write!(f, "{}{}.{:03}", sign, m / 1000, m % 1000)
    }
}

/// A ring of optima |θ| = 25 in (-50, 50)^d, as the paper's task has.
fn reward(theta: &[Real]) -> Real {
    let r2: Real = theta.iter().map(|x| x * x).sum();
    let off = r2 - 625.0;
    1000.0 - off * off / 2500.0
}

fn new_optimizer(d: usize, capacity: usize) -> Rlpf {
    const BOX: [(Real, Real); 8] = [(-50.0, 50.0); 8];
    let cfg = Config::new(&BOX[..d])
        .expect("valid bounds")
        .seed(7)
        .n_explore(100)
        // The particle search (the paper's), whose heap `heap_bound` derives;
        // the default is the lineages.
        .search(Search::Particles)
        .variant(Variant::Sir {
            resampling: Resampling::Systematic,
            ess_threshold: 0.5,
        })
        .capacity(capacity); // at the capacity the set is resampled to half
    Rlpf::new(cfg).expect("valid configuration")
}

/// One trial: ask, run, tell.
fn trial(opt: &mut Rlpf, theta: &mut [Real]) {
    opt.ask_into(theta).expect("theta has length d");
    let r = reward(theta);
    opt.tell(theta, r).expect("an asked θ lies in the bounds");
}

#[cfg(feature = "checkpoint")]
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
    })
}

#[entry]
fn main() -> ! {
    static mut HEAP_MEM: [MaybeUninit<u8>; HEAP_SIZE] = [MaybeUninit::uninit(); HEAP_SIZE];
    static mut ASKS: [[Real; DIM]; TRIALS] = [[0.0; DIM]; TRIALS];
    #[cfg(feature = "checkpoint")]
    static mut BACKUP: [u8; BACKUP_SIZE] = [0; BACKUP_SIZE];
    // SAFETY: `#[entry]` hands each `static mut` over once, as a `&'static mut`;
    // the heap is initialised once, before any allocation.
    unsafe { HEAP.heap.init(HEAP_MEM.as_mut_ptr() as usize, HEAP_SIZE) };
    let asks: &'static mut [[Real; DIM]; TRIALS] = ASKS;

    stack::paint();
    let cp = cortex_m::Peripherals::take().expect("first take");
    let clock = Clock::new(cp.SYST);
    let mut ok = true;
    let mut check = |pass: bool, what: &str| {
        if !pass {
            hprintln!("check failed: {}", what);
        }
        ok &= pass;
    };

    let nop_ticks = clock.calibrate();
    hprintln!(
        "rlpf firmware: Cortex-M4F, f{} core, heap {} B; SIR, capacity {}, d = {}, {} trials",
        rlpf::real::BITS,
        HEAP_SIZE,
        CAPACITY,
        DIM,
        TRIALS
    );
    hprintln!("clock: 1000 instructions = {} SysTick ticks", nop_ticks);
    // 168 MHz core clock and 1 ns an instruction: 168 ticks, if -icount shift=0 is on.
    check(
        (160..=176).contains(&nop_ticks),
        "SysTick counts instructions (qemu -icount shift=0)",
    );

    // 1. The uninterrupted run.
    let base = HEAP.restart();
    let mut opt = new_optimizer(DIM, CAPACITY);
    let mut theta = [0.0; DIM];
    let mut ticks: u64 = 0;
    for ask in asks.iter_mut() {
        // The core's share of a trial: ask_into and tell, the reward not counted.
        let t = clock.now();
        opt.ask_into(&mut theta).expect("theta has length d");
        ticks += clock.since(t) as u64;
        let r = reward(&theta);
        let t = clock.now();
        opt.tell(&theta, r).expect("an asked θ lies in the bounds");
        ticks += clock.since(t) as u64;
        *ask = theta;
    }
    let loop_peak = HEAP.peak() - base;
    let bound = heap_bound(DIM, CAPACITY);
    let (_, best) = opt.best().expect("trials were told");
    // Instructions: ticks · 1000 / nop_ticks (the two SysTick reads are in the ticks too).
    let per_trial = ticks * 1000 / (nop_ticks.max(1) as u64 * TRIALS as u64);
    hprintln!(
        "loop: told {}, {} particles, {} resamplings, best R = {}",
        opt.told(),
        opt.len(),
        opt.resamplings(),
        Milli(best)
    );
    hprintln!("cost: {} instructions per ask + tell (mean of {})", per_trial, TRIALS);
    hprintln!("heap: high-water {} B in the loop, bound {} B", loop_peak, bound);
    check(loop_peak <= bound, "loop heap within the bound");
    check(opt.len() <= CAPACITY, "the set stays within the capacity");
    check(best > 990.0, "the loop finds the ring of optima");

    // 2. The same run with a power cut, resumed from the checkpoint in RAM.
    #[cfg(feature = "checkpoint")]
    {
        let backup: &'static mut [u8; BACKUP_SIZE] = BACKUP;
        let reference = fnv1a(&opt.to_bytes());
        drop(opt);
        let base = HEAP.restart();
        let mut opt = new_optimizer(DIM, CAPACITY);
        let mut written = 0;
        let mut differ = 0;
        let mut compared = 0;
        let mut resumed_at = 0;
        while opt.trials() < TRIALS as u64 {
            let n = opt.trials();
            if n == CHECKPOINT_AT && written == 0 {
                let bytes = opt.to_bytes();
                check(bytes.len() <= BACKUP_SIZE, "the checkpoint fits the buffer");
                written = bytes.len().min(BACKUP_SIZE);
                backup[..written].copy_from_slice(&bytes[..written]);
            }
            if n == POWER_CUT && resumed_at == 0 {
                drop(opt); // the power is cut: whatever is in memory is lost
                // A checkpoint that does not restore ends the run (the panic handler prints FAIL).
                opt = Rlpf::from_bytes(&backup[..written]).expect("the checkpoint restores");
                resumed_at = opt.trials();
                continue;
            }
            trial(&mut opt, &mut theta);
            if resumed_at > 0 {
                compared += 1;
                let same = theta
                    .iter()
                    .zip(&asks[n as usize])
                    .all(|(a, b)| a.to_bits() == b.to_bits());
                differ += usize::from(!same);
            }
        }
        let same_state = fnv1a(&opt.to_bytes()) == reference;
        let peak = HEAP.peak() - base;
        hprintln!(
            "checkpoint: {} B at trial {}; power cut at trial {}; resumed at trial {}",
            written,
            CHECKPOINT_AT,
            POWER_CUT,
            resumed_at
        );
        hprintln!(
            "resumed: {} asks compared with the uninterrupted run, {} differ; final state {}",
            compared,
            differ,
            if same_state { "identical" } else { "different" }
        );
        hprintln!("heap: high-water {} B with the checkpoints", peak);
        check(resumed_at == CHECKPOINT_AT, "resumed where the checkpoint was written");
        check(
            compared == TRIALS - CHECKPOINT_AT as usize && differ == 0,
            "resumed asks equal the uninterrupted run's",
        );
        check(same_state, "the resumed run ends in the same state");
    }
    #[cfg(not(feature = "checkpoint"))]
    {
        drop(opt);
        hprintln!("checkpoint: not built (feature checkpoint off)");
    }

    // 3. The heap over a sweep of d and capacity.
    for (d, capacity) in SWEEP {
        let base = HEAP.restart();
        let mut opt = new_optimizer(d, capacity);
        let mut theta = [0.0; 8];
        for _ in 0..6 * capacity {
            trial(&mut opt, &mut theta[..d]);
        }
        let peak = HEAP.peak() - base;
        let bound = heap_bound(d, capacity);
        hprintln!(
            "heap: d = {}, capacity {}: high-water {} B, bound {} B; {} B a particle over the fixed {} B ({} resamplings)",
            d,
            capacity,
            peak,
            bound,
            (peak - fixed_bytes(d, capacity)) / capacity,
            fixed_bytes(d, capacity),
            opt.resamplings()
        );
        check(peak <= bound, "sweep heap within the bound");
    }

    hprintln!(
        "stack: high-water {} B of {} B",
        stack::high_water(),
        stack::size()
    );
    hprintln!("{}", if ok { "PASS" } else { "FAIL" });
    debug::exit(if ok {
        debug::EXIT_SUCCESS
    } else {
        debug::EXIT_FAILURE
    });
    loop {}
}

#[panic_handler]
fn panic(info: &core::panic::PanicInfo) -> ! {
    hprintln!("panic: {}", info);
    hprintln!("FAIL");
    debug::exit(debug::EXIT_FAILURE);
    loop {}
}
