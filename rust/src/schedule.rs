//! P_explore(n), the exploration probability of Algorithm 1, lines 4–7.
//!
//! At trial n (1-based) the step explores (θ ~ U(Θ)) with probability
//! P_explore(n) and exploits (particle filter sampling) otherwise. The paper
//! recommends a high probability first, then a minimum; `P_explore ≡ 1` is
//! global random sampling (GRS). Every schedule but `Constant` starts with
//! the initial phase of L = `n_explore` trials of pure exploration:
//!
//! | schedule | P_explore(n), n > L |
//! |---|---|
//! | `Constant(p)` | p (also for n ≤ L) |
//! | `Initial { floor }` | floor |
//! | `Linear { floor, over }` | from 1 down to floor, linearly over `over` trials |
//! | `Exponential { floor, rate }` | floor + (1 − floor)·rate^(n−L) |
//!
//! An ask with no particles told yet always explores: there is nothing to
//! exploit.
//!
//! # Example
//! ```
//! use rlpf::Schedule;
//! let s = Schedule::Linear { floor: 0.1, over: 100 };
//! assert_eq!(s.p_explore(5, 10), 1.0);
//! assert!((s.p_explore(60, 10) - 0.55).abs() < 1e-12);
//! assert_eq!(s.p_explore(500, 10), 0.1);
//! ```

use crate::error::{Error, Result};
use crate::real::{self, Real};

/// The exploration probability function P_explore(n).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Schedule {
    /// P_explore ≡ p (p = 1 is GRS).
    Constant(Real),
    /// 1 for the first L trials, then `floor`.
    Initial {
        /// P_explore after the initial phase.
        floor: Real,
    },
    /// 1 for the first L trials, then linear decay to `floor` over `over` trials.
    Linear {
        /// The final P_explore.
        floor: Real,
        /// Trials from 1 down to the floor.
        over: u64,
    },
    /// 1 for the first L trials, then `floor + (1 − floor)·rate^(n−L)`.
    Exponential {
        /// The limit of P_explore.
        floor: Real,
        /// The factor per trial, in (0, 1).
        rate: Real,
    },
    /// The caller passes P_explore(n) with each ask (a Python callable, say).
    External,
}

/// The default P_explore after the initial phase. The paper reduces it "to
/// minimum" (its Figure 3 exploits only, after 400 random trials); a small
/// floor keeps the search global forever. On the paper's 1D task 0.1 left as
/// much spread across runs as random sampling; 0.02 does not (see the README).
pub const DEFAULT_FLOOR: Real = 0.02;

impl Default for Schedule {
    /// The initial exploration phase, then explore with probability
    /// [`DEFAULT_FLOOR`].
    fn default() -> Self {
        Schedule::Initial {
            floor: DEFAULT_FLOOR,
        }
    }
}

/// `p` is a probability in [0, 1]; `name` names it in the error.
pub(crate) fn check_probability(name: &'static str, p: Real) -> Result<()> {
    if (0.0..=1.0).contains(&p) {
        Ok(())
    } else {
        Err(Error::InvalidOption {
            name,
            value: p,
            expected: "a probability in [0, 1]",
        })
    }
}

impl Schedule {
    pub(crate) fn validate(&self) -> Result<()> {
        match *self {
            Schedule::Constant(p) => check_probability("p_explore", p),
            Schedule::Initial { floor } => check_probability("p_explore", floor),
            Schedule::Linear { floor, over } => {
                check_probability("p_explore", floor)?;
                if over == 0 {
                    return Err(Error::InvalidOption {
                        name: "over",
                        value: 0.0,
                        expected: "at least 1",
                    });
                }
                Ok(())
            }
            Schedule::Exponential { floor, rate } => {
                check_probability("p_explore", floor)?;
                if !(rate > 0.0 && rate < 1.0) {
                    return Err(Error::InvalidOption {
                        name: "rate",
                        value: rate,
                        expected: "in (0, 1)",
                    });
                }
                Ok(())
            }
            Schedule::External => Ok(()),
        }
    }

    /// P_explore(n) for trial `n` (1-based) with an initial phase of `l` trials.
    /// `External` has no value of its own; it reports 1.
    pub fn p_explore(&self, n: u64, l: u64) -> Real {
        if n <= l && !matches!(self, Schedule::Constant(_)) {
            return 1.0;
        }
        let k = n.saturating_sub(l) as Real;
        match *self {
            Schedule::Constant(p) => p,
            Schedule::Initial { floor } => floor,
            Schedule::Linear { floor, over } => {
                let t = (k / over as Real).min(1.0);
                floor + (1.0 - floor) * (1.0 - t)
            }
            Schedule::Exponential { floor, rate } => floor + (1.0 - floor) * real::pow(rate, k),
            Schedule::External => 1.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn initial_phase_then_floor() {
        let s = Schedule::Initial { floor: 0.05 };
        assert_eq!(s.p_explore(1, 400), 1.0);
        assert_eq!(s.p_explore(400, 400), 1.0);
        assert_eq!(s.p_explore(401, 400), 0.05);
    }

    #[test]
    fn decays_reach_floor_monotonically() {
        for s in [
            Schedule::Linear {
                floor: 0.2,
                over: 50,
            },
            Schedule::Exponential {
                floor: 0.2,
                rate: 0.9,
            },
        ] {
            let mut prev = 1.0;
            for n in 1..1000 {
                let p = s.p_explore(n, 10);
                assert!(p <= prev && p >= 0.2, "{s:?} at {n}: {p}");
                prev = p;
            }
            assert!((prev - 0.2).abs() < 1e-9);
        }
    }

    #[test]
    fn invalid_values_are_rejected() {
        assert!(Schedule::Constant(1.5).validate().is_err());
        assert!(Schedule::Initial { floor: Real::NAN }.validate().is_err());
        assert!(Schedule::Linear {
            floor: 0.1,
            over: 0
        }
        .validate()
        .is_err());
        assert!(Schedule::Exponential {
            floor: 0.1,
            rate: 1.0
        }
        .validate()
        .is_err());
        assert!(Schedule::Constant(1.0).validate().is_ok());
    }
}
