//! `rlpf.RLPF`: the ask/tell object over the core's `Rlpf`.

use std::path::PathBuf;
use std::sync::{Mutex, MutexGuard};

use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyTuple, PyType};

use rlpf::{Rlpf, Schedule, Transform};

use crate::conversion::{floats, matrix, repr, shape_str, zeros};
use crate::errors::{py_err, value_error};
use crate::mode::{MinRewardArg, PyMode};
use crate::options::{Options, ScheduleArg, TransformArg, Wrap};

/// RLPF(bounds, *, seed=None, ...): the RLPF optimiser, asked and told.
///
/// bounds is a (d, 2) array-like of [low, high]. Rewards are maximised
/// (maximize=False minimises costs). Every option not given takes the core's
/// default, listed in rlpf.DEFAULTS:
///
/// - seed=None: int in [0, 2**64); None draws one from the OS (read it back
///   as opt.seed).
/// - n_explore=None: L, the initial phase of pure exploration; None is 1
///   with the lineages (their first trial, the box's centre, where the
///   first run starts), 10·d with the particle search.
/// - x0=None: the first trial asked, shape (d,), inside the bounds: a start
///   you know, such as a policy trained before. With the lineages the first
///   run starts there once it is told (as CMA-ES from its x0); with
///   n_explore it is the first of the initial draws. None is the box's
///   centre with the lineages' default phase, a uniform draw otherwise.
/// - p_explore=0.02: P_explore after the initial phase; or a callable
///   n -> probability (one Python call per ask); or a tuple ("constant", p),
///   ("initial", floor), ("linear", floor, over), ("exponential", floor, rate).
/// - eps0=None: the noise scale in parameter units, scalar or per dimension;
///   None is 5% of each dimension's width.
/// - noise_scale="local": each particle carries its own noise scale, adapted
///   by the 1/5th success rule; or "global", the paper's single schedule
///   ε_n = ε0·λ^(n−L−1).
/// - sharing=True: divide each particle's weight by the particles already
///   told in its cell of width eps0 (fitness sharing).
/// - decay=None: λ in ε_n = ε0·λ^(n−L−1); None is 1 with the local noise
///   scale and 0.999 with the global one.
/// - transform="exp": g, one of "identity" (g = R, needs R > 0), "shift"
///   (R − min R + 1% of the spread), "power" ((1 + R)^power for R >= 0),
///   "exp" (exp(β(R − max R))), or a callable reward -> weight > 0, which
///   receives rewards in the maximised sense (−cost when maximize=False).
/// - beta=20.0, relative_beta=True: β of "exp"; relative means
///   β = beta / (reward spread), which makes the default scale-free.
/// - power=2.0: the exponent of "power" (the paper's (1 + R)²), in (0, 100].
/// - variant="sis": the paper's SIS, or "sir" with resampling.
/// - resampling="systematic": "multinomial", "stratified", "systematic" or
///   "residual" (SIR only: its resampling and the parents of ask(n)).
/// - capacity=None: SIR only; on reaching it the set is resampled to half.
/// - ess_threshold=0.5: SIR only; resample when ESS < ess_threshold·n.
/// - boundary="reflect": "clip", "reflect" or "resample" for noisy θ outside Θ.
/// - noise="gaussian": or "uniform".
/// - search="lineages": exploitation samples the lineage of the best tip,
///   each lineage a CMA-ES that adapts its own step size and shape, retired
///   when it has converged and restarted BIPOP-style from the best point
///   exploration found; or "particles": a particle drawn in proportion to
///   g(R) (the paper's). eps0, decay, noise and noise_scale belong to the
///   particle search: given without search, they choose "particles"; with
///   search="lineages" they are refused.
/// - covariance="full": the shape of each lineage's covariance C: "full"
///   learns every correlation (2d² numbers a run, O(d²) an ask); "diagonal"
///   one variance per coordinate, learned (d + 2)/3 times as fast (sep-CMA-ES,
///   Ros & Hansen 2008: C and its factor 2d numbers a run, O(d) an ask), for
///   large d or few generations. Lineages only: refused with
///   search="particles".
/// - sigma0=0.2: the first lineage's step size σ0, a fraction of each
///   width in (0, 1]; the restarts keep 0.2 (and its BIPOP range). With x0,
///   a small sigma0 searches near a start you trust while the restarts stay
///   global. Lineages only: refused with search="particles".
/// - maximize=True: False minimises costs; rewards and best are then costs.
///
/// An option that does nothing with the others (beta without "exp", power
/// without "power", resampling or ess_threshold without "sir") is refused.
/// RLPF.paper(bounds, ...) is the paper's Algorithm 1 as published.
#[pyclass(module = "rlpf._rlpf", name = "RLPF", frozen)]
pub(crate) struct PyRlpf {
    inner: Mutex<Rlpf>,
    // The Python callables behind the External schedule and transform.
    p_explore: Option<Py<PyAny>>,
    transform: Option<Py<PyAny>>,
}

impl PyRlpf {
    fn lock(&self) -> MutexGuard<'_, Rlpf> {
        // A panic cannot leave the state half-changed (every change commits after validation).
        self.inner.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn wrap(
        inner: Rlpf,
        p_explore: Option<Py<PyAny>>,
        transform: Option<Py<PyAny>>,
    ) -> PyResult<Self> {
        let cfg = inner.config();
        if (cfg.schedule_kind() == Schedule::External) != p_explore.is_some() {
            return Err(value_error("p_explore: this state uses a callable P_explore; pass the same callable as p_explore (and none otherwise)".into()));
        }
        if (cfg.transform_kind() == Transform::External) != transform.is_some() {
            return Err(value_error("transform: this state uses a callable transform; pass the same callable as transform (and none otherwise)".into()));
        }
        Ok(PyRlpf {
            inner: Mutex::new(inner),
            p_explore,
            transform,
        })
    }

    /// P_explore(n) of the callable for the next `m` trials; None for built-in schedules.
    fn external_p(&self, py: Python<'_>, m: usize) -> PyResult<Option<Vec<f64>>> {
        let Some(f) = &self.p_explore else {
            return Ok(None);
        };
        // Never call Python while holding the lock: the callable may release the GIL.
        let first = self.lock().trials() + 1;
        (0..m as u64)
            .map(|j| {
                let n = first + j;
                let p: f64 = f.bind(py).call1((n,))?.extract().map_err(|_| {
                    value_error(format!("p_explore({n}) must return a probability"))
                })?;
                Ok(p)
            })
            .collect::<PyResult<Vec<f64>>>()
            .map(Some)
    }

    fn ask_rows<'py>(&self, py: Python<'py>, m: usize) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let d = self.lock().dim();
        // The largest numpy array holds isize::MAX bytes.
        let len = m
            .checked_mul(d)
            .filter(|&l| l <= isize::MAX as usize / 8)
            .ok_or_else(|| {
                value_error(format!(
                    "n must be at most {} for dimension {d}, got {m}",
                    isize::MAX as usize / 8 / d
                ))
            })?;
        let mut out = zeros("ask(n)", len)?;
        let ps = self.external_p(py, m)?;
        py.detach(|| {
            let mut opt = self.lock();
            match &ps {
                Some(p) => opt.ask_batch_into_with(&mut out, p),
                None => opt.ask_batch_into(&mut out, m),
            }
        })
        .map_err(py_err)?;
        matrix(py, m, d, out)
    }

    /// The optimiser after `to_bytes()` and back: a copy with its own state.
    fn duplicate(&self, py: Python<'_>) -> PyResult<Self> {
        let inner = self.lock().clone();
        let f = |o: &Option<Py<PyAny>>| o.as_ref().map(|f| f.clone_ref(py));
        Self::wrap(inner, f(&self.p_explore), f(&self.transform))
    }
}

#[pymethods]
impl PyRlpf {
    #[new]
    #[pyo3(signature = (
        bounds, *, seed=None, n_explore=None, x0=None, p_explore=None, eps0=None, decay=None,
        transform=None, beta=None, relative_beta=None, power=None, variant=None, resampling=None,
        capacity=None, ess_threshold=None, boundary=None, noise=None, noise_scale=None, search=None,
        covariance=None, sigma0=None, sharing=None, maximize=None
    ))]
    #[pyo3(
        text_signature = "(bounds, *, seed=None, n_explore=None, x0=None, p_explore=0.02, eps0=None, decay=None, transform='exp', beta=20.0, relative_beta=True, power=2.0, variant='sis', resampling='systematic', capacity=None, ess_threshold=0.5, boundary='reflect', noise='gaussian', noise_scale='local', search='lineages', covariance='full', sigma0=0.2, sharing=True, maximize=True)"
    )]
    #[allow(clippy::too_many_arguments)]
    fn new<'py>(
        bounds: &Bound<'py, PyAny>,
        seed: Option<Bound<'py, PyAny>>,
        n_explore: Option<Bound<'py, PyAny>>,
        x0: Option<Bound<'py, PyAny>>,
        p_explore: Option<ScheduleArg>,
        eps0: Option<Bound<'py, PyAny>>,
        decay: Option<f64>,
        transform: Option<TransformArg>,
        beta: Option<f64>,
        relative_beta: Option<bool>,
        power: Option<f64>,
        variant: Option<Wrap<crate::options::VariantName>>,
        resampling: Option<Wrap<rlpf::Resampling>>,
        capacity: Option<Bound<'py, PyAny>>,
        ess_threshold: Option<f64>,
        boundary: Option<Wrap<rlpf::Boundary>>,
        noise: Option<Wrap<rlpf::NoiseKind>>,
        noise_scale: Option<Wrap<rlpf::NoiseScale>>,
        search: Option<Wrap<rlpf::Search>>,
        covariance: Option<Wrap<rlpf::Covariance>>,
        sigma0: Option<f64>,
        sharing: Option<bool>,
        maximize: Option<bool>,
    ) -> PyResult<Self> {
        let c = Options {
            seed,
            n_explore,
            x0,
            p_explore,
            eps0,
            decay,
            transform,
            beta,
            relative_beta,
            power,
            variant,
            resampling,
            capacity,
            ess_threshold,
            boundary,
            noise,
            noise_scale,
            search,
            covariance,
            sigma0,
            sharing,
            maximize,
        }
        .convert(bounds, false)?;
        Self::wrap(
            Rlpf::new(c.config).map_err(py_err)?,
            c.p_explore,
            c.transform,
        )
    }

    /// RLPF.paper(bounds, *, seed=None, n_explore=None, maximize=True): the
    /// paper's Algorithm 1 as published, in one call: the global noise
    /// schedule ε_n = ε0·λ^(n−L−1) (ε0 5% of each width, λ = 0.999),
    /// exploitation over every particle, no sharing; the other options at
    /// their defaults.
    #[classmethod]
    #[pyo3(signature = (bounds, *, seed=None, n_explore=None, maximize=None))]
    fn paper<'py>(
        _cls: &Bound<'py, PyType>,
        bounds: &Bound<'py, PyAny>,
        seed: Option<Bound<'py, PyAny>>,
        n_explore: Option<Bound<'py, PyAny>>,
        maximize: Option<bool>,
    ) -> PyResult<Self> {
        let c = Options {
            seed,
            n_explore,
            maximize,
            ..Options::default()
        }
        .convert(bounds, true)?;
        Self::wrap(
            Rlpf::new(c.config).map_err(py_err)?,
            c.p_explore,
            c.transform,
        )
    }

    /// With search="lineages": a dict of the lineages founded and retired so
    /// far, and of the running lineage (the one exploitation samples; while
    /// none runs, the best founder; None while there is none) the step size σ
    /// (a fraction of each width), population λ, tip reward and "mean", the
    /// mean of its search distribution (the tip, for a founder); None with
    /// search="particles".
    #[getter]
    fn lineages<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, pyo3::types::PyDict>>> {
        let Some(((founded, retired), live)) = self.lock().lineages() else {
            return Ok(None);
        };
        let out = pyo3::types::PyDict::new(py);
        out.set_item("founded", founded)?;
        out.set_item("retired", retired)?;
        out.set_item("sigma", live.as_ref().map(|l| l.0))?;
        out.set_item("population", live.as_ref().map(|l| l.1))?;
        out.set_item("reward", live.as_ref().map(|l| l.2))?;
        out.set_item("mean", live.map(|l| PyArray1::from_vec(py, l.3)))?;
        Ok(Some(out))
    }

    /// What the asks did, over the trials, in at most 64 bins of equal width
    /// (a power of two): a dict of "width", the trials per bin; "asked", the
    /// asks per bin (width, but for the last bin); "explored", the asks that
    /// drew θ uniformly; "sigma", with search="lineages", the step size σ of
    /// the last lineage drawn from in each bin (a fraction of each width; 0
    /// if none, and always 0 with search="particles"). Arrays: int64, float64.
    #[getter]
    fn history<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
        let opt = self.lock();
        let h = opt.history();
        let asked: Vec<i64> = (0..h.explored.len()).map(|i| h.asked(i) as i64).collect();
        let explored: Vec<i64> = h.explored.iter().map(|&c| c as i64).collect();
        let (width, sigma) = (h.width, h.sigma.to_vec());
        drop(opt);
        let out = pyo3::types::PyDict::new(py);
        out.set_item("width", width)?;
        out.set_item("asked", PyArray1::from_vec(py, asked))?;
        out.set_item("explored", PyArray1::from_vec(py, explored))?;
        out.set_item("sigma", PyArray1::from_vec(py, sigma))?;
        Ok(out)
    }

    /// ask() -> θ of shape (d,); ask(n) -> n θ of shape (n, d).
    #[pyo3(signature = (n=None))]
    fn ask<'py>(
        &self,
        py: Python<'py>,
        n: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        match n {
            None => {
                let ps = self.external_p(py, 1)?;
                let mut opt = self.lock();
                let mut theta = vec![0.0; opt.dim()];
                match ps {
                    Some(p) => opt.ask_into_with(&mut theta, p[0]),
                    None => opt.ask_into(&mut theta),
                }
                .map_err(py_err)?;
                Ok(PyArray1::from_vec(py, theta).into_any())
            }
            Some(n) => {
                let bad =
                    || value_error(format!("n must be a non-negative integer, got {}", repr(n)));
                if n.is_instance_of::<pyo3::types::PyBool>() {
                    return Err(bad());
                }
                let m: u64 = n.extract().map_err(|_| bad())?;
                let m = usize::try_from(m).unwrap_or(usize::MAX);
                Ok(self.ask_rows(py, m)?.into_any())
            }
        }
    }

    /// tell(theta, reward) for one particle, or tell(thetas, rewards) for a batch.
    fn tell(
        &self,
        py: Python<'_>,
        theta: &Bound<'_, PyAny>,
        reward: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        // Fast path for the common single tell: a contiguous float64 θ and a number, no copies.
        if self.transform.is_none() {
            if let (Ok(arr), Ok(r)) = (theta.cast::<PyArray1<f64>>(), reward.extract::<f64>()) {
                let arr = arr.readonly();
                if let Ok(t) = arr.as_slice() {
                    let mut opt = self.lock();
                    if t.len() == opt.dim() {
                        return opt.tell(t, r).map_err(py_err);
                    }
                }
            }
        }
        let (thetas, shape) = floats(theta, "theta")?;
        let d = self.lock().dim();
        let (rewards, rshape) = floats(reward, "reward")?;
        let batch = match (shape.as_slice(), rshape.as_slice()) {
            ([n], []) if *n == d => false,
            ([m, n], [k]) if *n == d && m == k => true,
            ([_], []) | ([_, _], [_]) => {
                return Err(value_error(format!(
                    "theta must have shape ({d},) with a scalar reward, or (m, {d}) with rewards of shape (m,); got theta shape {} and reward shape {}",
                    shape_str(&shape),
                    shape_str(&rshape)
                )))
            }
            _ => {
                return Err(value_error(format!(
                    "theta must have shape ({d},) or (m, {d}) and reward a scalar or shape (m,); got theta shape {} and reward shape {}",
                    shape_str(&shape),
                    shape_str(&rshape)
                )))
            }
        };
        let Some(g) = &self.transform else {
            return if batch {
                py.detach(|| self.lock().tell_batch(&thetas, &rewards))
                    .map_err(py_err)
            } else {
                self.lock().tell(&thetas, rewards[0]).map_err(py_err)
            };
        };
        // A callable transform: validate first, then call it outside the lock
        // on the rewards in the maximised sense the core weighs.
        let maximize = {
            let opt = self.lock();
            opt.check_tell(&thetas, &rewards).map_err(py_err)?;
            opt.config().maximizes()
        };
        let weights = rewards
            .iter()
            .map(|&r| {
                let r = if maximize { r } else { -r };
                g.bind(py)
                    .call1((r,))?
                    .extract::<f64>()
                    .map_err(|_| value_error(format!("transform({r:?}) must return a number")))
            })
            .collect::<PyResult<Vec<f64>>>()?;
        py.detach(|| self.lock().tell_weighted(&thetas, &rewards, &weights))
            .map_err(py_err)
    }

    fn __len__(&self) -> usize {
        self.lock().len()
    }

    /// The number of dimensions d.
    #[getter]
    fn dim(&self) -> usize {
        self.lock().dim()
    }

    /// The number of asks so far (the paper's trial counter n).
    #[getter]
    fn trials(&self) -> u64 {
        self.lock().trials()
    }

    /// Tells accepted so far (a particle each, before any resampling).
    #[getter]
    fn told(&self) -> u64 {
        self.lock().told()
    }

    /// Whether rewards are maximised (False: costs are minimised).
    #[getter]
    fn maximize(&self) -> bool {
        self.lock().config().maximizes()
    }

    /// The seed this optimiser was created with.
    #[getter]
    fn seed(&self) -> u64 {
        self.lock().config().seed_value()
    }

    /// Θ as a (d, 2) array of [low, high].
    #[getter]
    fn bounds<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let opt = self.lock();
        let b = opt.config().bounds();
        let data: Vec<f64> = b
            .low()
            .iter()
            .zip(b.high())
            .flat_map(|(&l, &h)| [l, h])
            .collect();
        matrix(py, b.dim(), 2, data)
    }

    /// θ of every particle, shape (n, d), in tell order.
    #[getter]
    fn thetas<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let opt = self.lock();
        matrix(py, opt.len(), opt.dim(), opt.particles().thetas().to_vec())
    }

    /// R of every particle, shape (n,), in the caller's sense (costs when maximize=False).
    #[getter]
    fn rewards<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let opt = self.lock();
        PyArray1::from_vec(py, (0..opt.len()).map(|i| opt.reward(i)).collect())
    }

    /// The normalised importance weights w_i = g(R_i) / Σ g(R_j), shape (n,).
    #[getter]
    fn weights<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let opt = self.lock();
        let total = opt.cdf().total();
        PyArray1::from_vec(py, (0..opt.len()).map(|i| opt.weight(i) / total).collect())
    }

    /// (θ, R) of the best particle ever told, or None before the first tell.
    #[getter]
    fn best<'py>(&self, py: Python<'py>) -> Option<(Bound<'py, PyArray1<f64>>, f64)> {
        let opt = self.lock();
        opt.best().map(|(t, r)| (PyArray1::from_slice(py, t), r))
    }

    /// The distinct optima found so far, best first (nearest-better clustering
    /// of the particles; see the package docs).
    #[pyo3(signature = (*, min_reward=None, radius=None))]
    fn modes(
        &self,
        py: Python<'_>,
        min_reward: Option<MinRewardArg>,
        radius: Option<f64>,
    ) -> PyResult<Vec<PyMode>> {
        let min_reward = min_reward.map(|m| m.0);
        // Without the GIL, on a copy: the lock is held only to take it, so
        // other threads keep asking and telling meanwhile. A pending signal
        // (Ctrl-C) stops the clustering and is raised here.
        let mut interrupt = None;
        let modes = py.detach(|| {
            let snapshot = self.lock().clone();
            snapshot.modes_until(min_reward, radius, &mut || match Python::attach(|py| {
                py.check_signals()
            }) {
                Ok(()) => false,
                Err(e) => {
                    interrupt = Some(e);
                    true
                }
            })
        });
        if let Some(e) = interrupt {
            return Err(e);
        }
        let modes = modes.map_err(py_err)?.unwrap_or_default();
        Ok(modes.into_iter().map(|mode| PyMode { mode }).collect())
    }

    /// The local noise scale of each particle, relative to ε_n, shape (n,);
    /// empty with noise_scale="global".
    #[getter]
    fn scales<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.lock().local_scales())
    }

    /// P_explore as RLPF(p_explore=...) takes it: the floor after the initial
    /// phase, a schedule tuple, or the callable.
    #[getter]
    fn p_explore<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        if let Some(f) = &self.p_explore {
            return Ok(f.bind(py).clone());
        }
        let schedule = self.lock().config().schedule_kind();
        Ok(match schedule {
            Schedule::Initial { floor } => floor.into_pyobject(py)?.into_any(),
            Schedule::Constant(p) => ("constant", p).into_pyobject(py)?.into_any(),
            Schedule::Linear { floor, over } => {
                ("linear", floor, over).into_pyobject(py)?.into_any()
            }
            Schedule::Exponential { floor, rate } => {
                ("exponential", floor, rate).into_pyobject(py)?.into_any()
            }
            Schedule::External => py.None().into_bound(py),
        })
    }

    /// g as RLPF(transform=...) takes it: its name, or the callable.
    #[getter]
    fn transform<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        if let Some(f) = &self.transform {
            return Ok(f.bind(py).clone());
        }
        let t = self.lock().config().transform_kind();
        Ok(crate::options::transform_name(t)
            .into_pyobject(py)?
            .into_any())
    }

    /// The number of SIR resamplings so far.
    #[getter]
    fn resamplings(&self) -> u64 {
        self.lock().resamplings()
    }

    /// An independent copy with the same state, generator included: both
    /// continue exactly as the original would.
    fn copy(&self, py: Python<'_>) -> PyResult<Self> {
        self.duplicate(py)
    }

    fn __copy__(&self, py: Python<'_>) -> PyResult<Self> {
        self.duplicate(py)
    }

    fn __deepcopy__(&self, py: Python<'_>, _memo: &Bound<'_, PyAny>) -> PyResult<Self> {
        self.duplicate(py)
    }

    /// The whole state as bytes, generator included.
    fn to_bytes<'py>(&self, py: Python<'py>) -> Bound<'py, PyBytes> {
        let bytes = self.lock().to_bytes();
        PyBytes::new(py, &bytes)
    }

    /// Restores a state from to_bytes(); pass the same callables if it used any.
    /// Bytes that do not restore raise CheckpointError (a ValueError).
    #[classmethod]
    #[pyo3(signature = (data, p_explore=None, transform=None))]
    fn from_bytes(
        _cls: &Bound<'_, PyType>,
        data: &[u8],
        p_explore: Option<Py<PyAny>>,
        transform: Option<Py<PyAny>>,
    ) -> PyResult<Self> {
        Self::wrap(
            Rlpf::from_bytes(data).map_err(py_err)?,
            p_explore,
            transform,
        )
    }

    /// Writes to_bytes() to `path` atomically (temporary file, fsync, rename).
    fn save(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        let bytes = self.lock().to_bytes();
        py.detach(|| rlpf::checkpoint::write_atomic(&path, &bytes))
            .map_err(py_err)
    }

    /// Reads a checkpoint written by save(). A missing file raises
    /// FileNotFoundError, a refused one PermissionError, other file errors
    /// OSError, and bytes that do not restore CheckpointError.
    #[classmethod]
    #[pyo3(signature = (path, p_explore=None, transform=None))]
    fn load(
        _cls: &Bound<'_, PyType>,
        py: Python<'_>,
        path: PathBuf,
        p_explore: Option<Py<PyAny>>,
        transform: Option<Py<PyAny>>,
    ) -> PyResult<Self> {
        let inner = py.detach(|| Rlpf::load(&path)).map_err(py_err)?;
        Self::wrap(inner, p_explore, transform)
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyTuple>> {
        let py = slf.py();
        let this = slf.get();
        let ctor = slf.get_type().getattr("from_bytes")?;
        let opt = |o: &Option<Py<PyAny>>| {
            o.as_ref()
                .map(|f| f.clone_ref(py).into_bound(py))
                .unwrap_or_else(|| py.None().into_bound(py))
        };
        let args = (
            this.to_bytes(py),
            opt(&this.p_explore),
            opt(&this.transform),
        )
            .into_pyobject(py)?;
        (ctor, args).into_pyobject(py)
    }

    fn __repr__(&self) -> String {
        let opt = self.lock();
        format!(
            "RLPF(dim={}, particles={}, trials={})",
            opt.dim(),
            opt.len(),
            opt.trials()
        )
    }
}
