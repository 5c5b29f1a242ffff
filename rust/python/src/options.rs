//! The keyword options of `RLPF(...)`, converted to the core's `Config`.
//!
//! An option that is not given is left to the core's default (every default
//! lives in the `rlpf` crate, exported here as `DEFAULTS`). Named choices are
//! read through one table per type, which also gives the "must be one of"
//! message and the names that `DEFAULTS` reports. An option that does nothing
//! with the others given (β without the exponential, an ESS threshold
//! without SIR, ...) is refused, saying why.

use std::hash::{BuildHasher, Hasher};

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use rlpf::config::{
    DEFAULT_DECAY, DEFAULT_EPS0_FRACTION, DEFAULT_EXPLORE_PER_DIM, DEFAULT_LOCAL_DECAY,
    DEFAULT_SHARING,
};
use rlpf::{
    Boundary, Config, Covariance, NoiseKind, NoiseScale, Resampling, Schedule, Search, Transform,
    Variant,
};

use crate::conversion::{floats, repr, shape_str};
use crate::errors::{py_err, value_error};

/// A value chosen by name from a fixed table.
pub(crate) trait Named: Sized + Copy + PartialEq + 'static {
    /// The option's name, in errors.
    const OPTION: &'static str;
    /// Every accepted name and its value.
    const TABLE: &'static [(&'static str, Self)];

    fn from_name(value: &str) -> PyResult<Self> {
        Self::TABLE
            .iter()
            .find(|(k, _)| *k == value)
            .map(|(_, v)| *v)
            .ok_or_else(|| {
                let names: Vec<String> =
                    Self::TABLE.iter().map(|(k, _)| format!("'{k}'")).collect();
                value_error(format!(
                    "{} must be one of {}, got '{value}'",
                    Self::OPTION,
                    names.join(", ")
                ))
            })
    }

    /// The name of `self` in the table (`None` for a value with parameters
    /// that no entry has).
    fn name(self) -> Option<&'static str> {
        Self::TABLE
            .iter()
            .find(|(_, v)| *v == self)
            .map(|(k, _)| *k)
    }
}

/// An option read by name through `T`'s table.
pub(crate) struct Wrap<T>(pub(crate) T);

impl<'a, 'py, T: Named> FromPyObject<'a, 'py> for Wrap<T> {
    type Error = PyErr;

    fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        let name: String = obj.extract().map_err(|_| {
            value_error(format!(
                "{} must be a string, got {}",
                T::OPTION,
                repr(&obj)
            ))
        })?;
        T::from_name(&name).map(Wrap)
    }
}

impl Named for Boundary {
    const OPTION: &'static str = "boundary";
    const TABLE: &'static [(&'static str, Self)] = &[
        ("clip", Boundary::Clip),
        ("reflect", Boundary::Reflect),
        ("resample", Boundary::Resample),
    ];
}

impl Named for NoiseKind {
    const OPTION: &'static str = "noise";
    const TABLE: &'static [(&'static str, Self)] = &[
        ("gaussian", NoiseKind::Gaussian),
        ("uniform", NoiseKind::Uniform),
    ];
}

impl Named for NoiseScale {
    const OPTION: &'static str = "noise_scale";
    const TABLE: &'static [(&'static str, Self)] =
        &[("global", NoiseScale::Global), ("local", NoiseScale::Local)];
}

impl Named for Search {
    const OPTION: &'static str = "search";
    const TABLE: &'static [(&'static str, Self)] = &[
        ("particles", Search::Particles),
        ("lineages", Search::Lineages),
    ];
}

impl Named for Covariance {
    const OPTION: &'static str = "covariance";
    const TABLE: &'static [(&'static str, Self)] = &[
        ("full", Covariance::Full),
        ("diagonal", Covariance::Diagonal),
    ];
}

impl Named for Resampling {
    const OPTION: &'static str = "resampling";
    const TABLE: &'static [(&'static str, Self)] = &[
        ("multinomial", Resampling::Multinomial),
        ("stratified", Resampling::Stratified),
        ("systematic", Resampling::Systematic),
        ("residual", Resampling::Residual),
    ];
}

/// The variant by name; its parameters are options of their own.
#[derive(Clone, Copy, PartialEq)]
pub(crate) enum VariantName {
    Sis,
    Sir,
}

impl Named for VariantName {
    const OPTION: &'static str = "variant";
    const TABLE: &'static [(&'static str, Self)] =
        &[("sis", VariantName::Sis), ("sir", VariantName::Sir)];
}

impl VariantName {
    fn of(v: Variant) -> Self {
        match v {
            Variant::Sis => VariantName::Sis,
            Variant::Sir { .. } => VariantName::Sir,
        }
    }
}

/// The transform by name, with its parameters at their defaults.
impl Named for Transform {
    const OPTION: &'static str = "transform";
    const TABLE: &'static [(&'static str, Self)] = &[
        ("identity", Transform::Identity),
        ("shift", Transform::Shift),
        ("power", Transform::POWER),
        ("exp", Transform::EXP),
    ];
}

/// The name of a transform whatever its parameters.
pub(crate) fn transform_name(t: Transform) -> &'static str {
    match t {
        Transform::Identity => "identity",
        Transform::Shift => "shift",
        Transform::Power { .. } => "power",
        Transform::Exp { .. } => "exp",
        Transform::External => "callable",
    }
}

/// g: a name, or a Python callable reward -> weight.
pub(crate) enum TransformArg {
    Named(Transform),
    Callable(Py<PyAny>),
}

impl<'a, 'py> FromPyObject<'a, 'py> for TransformArg {
    type Error = PyErr;

    fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        if let Ok(name) = obj.extract::<String>() {
            return Transform::from_name(&name).map(TransformArg::Named);
        }
        if obj.is_callable() {
            return Ok(TransformArg::Callable(obj.to_owned().unbind()));
        }
        Err(value_error(format!(
            "transform must be 'identity', 'shift', 'power', 'exp' or a callable, got {}",
            repr(&obj)
        )))
    }
}

/// P_explore: a probability (after the initial phase), a callable, or a tuple spec.
pub(crate) enum ScheduleArg {
    Builtin(Schedule),
    Callable(Py<PyAny>),
}

impl<'a, 'py> FromPyObject<'a, 'py> for ScheduleArg {
    type Error = PyErr;

    fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        if obj.is_instance_of::<pyo3::types::PyBool>() {
            return Err(value_error(format!(
                "p_explore must be a probability, a callable n -> probability or a schedule tuple, got {}",
                repr(&obj)
            )));
        }
        if let Ok(p) = obj.extract::<f64>() {
            return Ok(ScheduleArg::Builtin(Schedule::Initial { floor: p }));
        }
        if let Ok(t) = obj.cast::<PyTuple>() {
            let bad = || {
                value_error(format!("p_explore spec must be ('constant', p), ('initial', floor), ('linear', floor, over) or ('exponential', floor, rate), got {}", repr(&obj)))
            };
            let kind: String = t.get_item(0).and_then(|k| k.extract()).map_err(|_| bad())?;
            let f = |i: usize| -> PyResult<f64> {
                t.get_item(i).and_then(|x| x.extract()).map_err(|_| bad())
            };
            let s = match (kind.as_str(), t.len()) {
                ("constant", 2) => Schedule::Constant(f(1)?),
                ("initial", 2) => Schedule::Initial { floor: f(1)? },
                ("linear", 3) => Schedule::Linear {
                    floor: f(1)?,
                    over: t.get_item(2).and_then(|x| x.extract()).map_err(|_| bad())?,
                },
                ("exponential", 3) => Schedule::Exponential {
                    floor: f(1)?,
                    rate: f(2)?,
                },
                _ => return Err(bad()),
            };
            return Ok(ScheduleArg::Builtin(s));
        }
        if obj.is_callable() {
            return Ok(ScheduleArg::Callable(obj.to_owned().unbind()));
        }
        Err(value_error(format!(
            "p_explore must be a probability, a callable n -> probability or a schedule tuple, got {}",
            repr(&obj)
        )))
    }
}

/// Every keyword option of `RLPF(...)`, `None` where not given.
#[derive(Default)]
pub(crate) struct Options<'py> {
    pub(crate) seed: Option<Bound<'py, PyAny>>,
    pub(crate) n_explore: Option<Bound<'py, PyAny>>,
    pub(crate) x0: Option<Bound<'py, PyAny>>,
    pub(crate) p_explore: Option<ScheduleArg>,
    pub(crate) eps0: Option<Bound<'py, PyAny>>,
    pub(crate) decay: Option<f64>,
    pub(crate) transform: Option<TransformArg>,
    pub(crate) beta: Option<f64>,
    pub(crate) relative_beta: Option<bool>,
    pub(crate) power: Option<f64>,
    pub(crate) variant: Option<Wrap<VariantName>>,
    pub(crate) resampling: Option<Wrap<Resampling>>,
    pub(crate) capacity: Option<Bound<'py, PyAny>>,
    pub(crate) ess_threshold: Option<f64>,
    pub(crate) boundary: Option<Wrap<Boundary>>,
    pub(crate) noise: Option<Wrap<NoiseKind>>,
    pub(crate) noise_scale: Option<Wrap<NoiseScale>>,
    pub(crate) search: Option<Wrap<Search>>,
    pub(crate) covariance: Option<Wrap<Covariance>>,
    pub(crate) sigma0: Option<f64>,
    pub(crate) sharing: Option<bool>,
    pub(crate) maximize: Option<bool>,
}

/// The configuration, and the Python callables behind an external schedule
/// and transform.
pub(crate) struct Converted {
    pub(crate) config: Config,
    pub(crate) p_explore: Option<Py<PyAny>>,
    pub(crate) transform: Option<Py<PyAny>>,
}

impl Options<'_> {
    /// The configuration: the core's defaults (or, with `paper`, the
    /// paper's Algorithm 1) with every option given applied.
    pub(crate) fn convert(self, bounds: &Bound<'_, PyAny>, paper: bool) -> PyResult<Converted> {
        let pairs = read_bounds(bounds)?;
        let mut cfg = if paper {
            Config::paper(&pairs)
        } else {
            Config::new(&pairs)
        }
        .map_err(py_err)?;
        // The noise options belong to the particle search: given without a
        // search, they choose it; given with search='lineages', where each
        // lineage adapts its own step size and shape, they would do nothing.
        let noise = [
            ("eps0", self.eps0.is_some()),
            ("decay", self.decay.is_some()),
            ("noise", self.noise.is_some()),
            ("noise_scale", self.noise_scale.is_some()),
        ]
        .into_iter()
        .find_map(|(name, given)| given.then_some(name));
        let search_given = self.search.is_some();
        match (self.search, noise) {
            (Some(Wrap(s)), _) => cfg = cfg.search(s),
            (None, Some(_)) => cfg = cfg.search(Search::Particles),
            (None, None) => {}
        }
        if let (Search::Lineages, Some(name)) = (cfg.search_kind(), noise) {
            return Err(value_error(format!(
                "{name} does nothing with search 'lineages', where each lineage adapts its own step size and shape: pass search='particles', or leave search out"
            )));
        }
        // The options of the lineages' CMA-ES, refused with the particle search.
        let lineage_options = [
            self.covariance.as_ref().map(|Wrap(c)| {
                let name = c.name().unwrap_or("?");
                (
                    format!("covariance='{name}'"),
                    "the shape of each lineage's CMA-ES",
                )
            }),
            self.sigma0.map(|s| {
                (
                    format!("sigma0={s:?}"),
                    "the step size of the first lineage's CMA-ES",
                )
            }),
        ];
        if let (Search::Particles, Some((given, what))) =
            (cfg.search_kind(), lineage_options.iter().flatten().next())
        {
            let chosen = match (search_given, noise) {
                (false, Some(name)) => format!(" (chosen by {name})"),
                _ => String::new(),
            };
            return Err(value_error(format!(
                "{given} does nothing with search 'particles'{chosen}, which perturbs particles with a noise of its own (eps0, noise_scale): it is {what} (search='lineages')"
            )));
        }
        if let Some(Wrap(c)) = self.covariance {
            cfg = cfg.covariance(c);
        }
        if let Some(s) = self.sigma0 {
            cfg = cfg.sigma0(s);
        }
        let d = cfg.bounds().dim();
        cfg = cfg.seed(match &self.seed {
            Some(s) => integer(s, "seed", 0)?,
            None => entropy_seed(),
        });
        if let Some(l) = &self.n_explore {
            cfg = cfg.n_explore(integer(l, "n_explore", 0)?);
        }
        if let Some(x) = &self.x0 {
            let (x, shape) = floats(x, "x0")?;
            if shape != [d] {
                return Err(value_error(format!(
                    "x0 must have shape ({d},), got shape {}",
                    shape_str(&shape)
                )));
            }
            cfg = cfg.x0(&x);
        }
        let mut p_callable = None;
        match self.p_explore {
            Some(ScheduleArg::Builtin(s)) => cfg = cfg.schedule(s),
            Some(ScheduleArg::Callable(f)) => {
                cfg = cfg.schedule(Schedule::External);
                p_callable = Some(f);
            }
            None => {}
        }
        if let Some(e) = &self.eps0 {
            let (e, shape) = floats(e, "eps0")?;
            cfg = match shape.as_slice() {
                [] => cfg.eps0(e[0]),
                [n] if *n == d => cfg.eps0_per_dim(&e),
                s => {
                    return Err(value_error(format!(
                        "eps0 must be a scalar or have shape ({d},), got shape {}",
                        shape_str(s)
                    )))
                }
            };
        }
        if let Some(decay) = self.decay {
            cfg = cfg.decay(decay);
        }
        let (transform, t_callable) = match self.transform {
            Some(TransformArg::Named(t)) => (t, None),
            Some(TransformArg::Callable(f)) => (Transform::External, Some(f)),
            None => (cfg.transform_kind(), None),
        };
        cfg = cfg.transform(with_parameters(
            transform,
            self.beta,
            self.relative_beta,
            self.power,
        )?);
        let variant = match &self.variant {
            Some(Wrap(VariantName::Sis)) => Variant::Sis,
            Some(Wrap(VariantName::Sir)) => Variant::sir(Resampling::default()),
            None => cfg.variant_kind(),
        };
        cfg = cfg.variant(variant_with(
            variant,
            self.resampling.map(|w| w.0),
            self.ess_threshold,
        )?);
        if let Some(c) = &self.capacity {
            let c = integer(c, "capacity", 2)?;
            cfg = cfg.capacity(usize::try_from(c).unwrap_or(usize::MAX));
        }
        if let Some(Wrap(b)) = self.boundary {
            cfg = cfg.boundary(b);
        }
        if let Some(Wrap(n)) = self.noise {
            cfg = cfg.noise(n);
        }
        if let Some(Wrap(s)) = self.noise_scale {
            cfg = cfg.noise_scale(s);
        }
        if let Some(s) = self.sharing {
            cfg = cfg.sharing(s);
        }
        if self.maximize == Some(false) {
            cfg = cfg.minimize();
        }
        Ok(Converted {
            config: cfg,
            p_explore: p_callable,
            transform: t_callable,
        })
    }
}

/// `transform` with the β and power options given; a parameter of another
/// transform is refused.
fn with_parameters(
    t: Transform,
    beta: Option<f64>,
    relative_beta: Option<bool>,
    power: Option<f64>,
) -> PyResult<Transform> {
    let unused = |option: &str, value: String| {
        value_error(format!(
            "{option}={value} does nothing with transform '{}': it is a parameter of transform '{}'",
            transform_name(t),
            if option == "power" { "power" } else { "exp" }
        ))
    };
    match t {
        Transform::Exp {
            beta: b,
            relative: r,
        } => {
            if let Some(p) = power {
                return Err(unused("power", format!("{p:?}")));
            }
            Ok(Transform::Exp {
                beta: beta.unwrap_or(b),
                relative: relative_beta.unwrap_or(r),
            })
        }
        _ if beta.is_some() => Err(unused("beta", format!("{:?}", beta.unwrap_or_default()))),
        _ if relative_beta.is_some() => Err(unused(
            "relative_beta",
            if relative_beta == Some(true) {
                "True"
            } else {
                "False"
            }
            .into(),
        )),
        Transform::Power { p } => Ok(Transform::Power {
            p: power.unwrap_or(p),
        }),
        _ if power.is_some() => Err(unused("power", format!("{:?}", power.unwrap_or_default()))),
        t => Ok(t),
    }
}

/// `variant` with the resampling options given; refused under SIS, which
/// never resamples.
fn variant_with(
    v: Variant,
    resampling: Option<Resampling>,
    ess_threshold: Option<f64>,
) -> PyResult<Variant> {
    match v {
        Variant::Sir {
            resampling: r,
            ess_threshold: e,
        } => Ok(Variant::Sir {
            resampling: resampling.unwrap_or(r),
            ess_threshold: ess_threshold.unwrap_or(e),
        }),
        Variant::Sis => {
            let unused = |option: &str, value: String| {
                value_error(format!(
                    "{option}={value} does nothing with variant 'sis', which never resamples: pass variant='sir'"
                ))
            };
            if let Some(e) = ess_threshold {
                return Err(unused("ess_threshold", format!("{e:?}")));
            }
            if let Some(r) = resampling {
                return Err(unused(
                    "resampling",
                    format!("'{}'", r.name().unwrap_or("?")),
                ));
            }
            Ok(v)
        }
    }
}

/// The box as [(low, high), ...] from a (d, 2) array-like.
fn read_bounds(bounds: &Bound<'_, PyAny>) -> PyResult<Vec<(f64, f64)>> {
    let (b, shape) = floats(bounds, "bounds")?;
    if shape.len() != 2 || shape[1] != 2 {
        return Err(value_error(format!(
            "bounds must have shape (d, 2), got shape {}",
            shape_str(&shape)
        )));
    }
    Ok(b.chunks_exact(2).map(|p| (p[0], p[1])).collect())
}

/// A Python int in [min, 2^64).
fn integer(obj: &Bound<'_, PyAny>, name: &str, min: u64) -> PyResult<u64> {
    let bad = || {
        value_error(format!(
            "{name} must be an integer in [{min}, 2**64 - 1], got {}",
            repr(obj)
        ))
    };
    if obj.is_instance_of::<pyo3::types::PyBool>() {
        return Err(bad());
    }
    obj.extract::<u64>()
        .ok()
        .filter(|&v| v >= min)
        .ok_or_else(bad)
}

fn entropy_seed() -> u64 {
    // RandomState is keyed from the OS's randomness once per process, then stepped per call.
    std::collections::hash_map::RandomState::new()
        .build_hasher()
        .finish()
}

/// The defaults of every option, from the core: what `RLPF(...)` uses for
/// an option not given. Values that depend on the box are given by the
/// rule's parameters (`n_explore_per_dim`, `eps0_fraction`, the two decays).
pub(crate) fn defaults<'py>(py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
    let cfg = Config::new(&[(0.0, 1.0)]).map_err(py_err)?;
    let out = PyDict::new(py);
    let floor = match cfg.schedule_kind() {
        Schedule::Initial { floor } => Some(floor),
        _ => None,
    };
    let (beta, relative) = match Transform::EXP {
        Transform::Exp { beta, relative } => (beta, relative),
        _ => unreachable!("Transform::EXP is an exponential"),
    };
    let power = match Transform::POWER {
        Transform::Power { p } => p,
        _ => unreachable!("Transform::POWER is a power"),
    };
    let ess = match Variant::sir(Resampling::default()) {
        Variant::Sir { ess_threshold, .. } => ess_threshold,
        Variant::Sis => unreachable!("Variant::sir is SIR"),
    };
    let none = py.None();
    out.set_item("seed", &none)?;
    out.set_item("n_explore", &none)?;
    out.set_item("n_explore_per_dim", DEFAULT_EXPLORE_PER_DIM)?;
    out.set_item("x0", &none)?;
    out.set_item("p_explore", floor)?;
    out.set_item("eps0", &none)?;
    out.set_item("eps0_fraction", DEFAULT_EPS0_FRACTION)?;
    out.set_item("decay", &none)?;
    out.set_item("decay_local", DEFAULT_LOCAL_DECAY)?;
    out.set_item("decay_global", DEFAULT_DECAY)?;
    out.set_item("transform", transform_name(cfg.transform_kind()))?;
    out.set_item("beta", beta)?;
    out.set_item("relative_beta", relative)?;
    out.set_item("power", power)?;
    out.set_item("variant", VariantName::of(cfg.variant_kind()).name())?;
    out.set_item("resampling", Resampling::default().name())?;
    out.set_item("capacity", cfg.capacity_limit())?;
    out.set_item("ess_threshold", ess)?;
    out.set_item("boundary", cfg.boundary_kind().name())?;
    out.set_item("noise", cfg.noise_kind().name())?;
    out.set_item("noise_scale", cfg.noise_scale_kind().name())?;
    out.set_item("search", cfg.search_kind().name())?;
    out.set_item("covariance", cfg.covariance_kind().name())?;
    out.set_item("sigma0", cfg.sigma0_value())?;
    out.set_item("sharing", DEFAULT_SHARING)?;
    out.set_item("maximize", cfg.maximizes())?;
    Ok(out)
}
