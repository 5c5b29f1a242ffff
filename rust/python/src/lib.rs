//! The PyO3 binding of rlpf: converts options, arrays and errors, and
//! releases the GIL for batch work. The algorithm lives in the `rlpf` crate.

use std::hash::{BuildHasher, Hasher};
use std::path::PathBuf;
use std::sync::{Mutex, MutexGuard};

use numpy::ndarray::Array2;
use numpy::{
    AllowTypeChange, IntoPyArray, PyArray1, PyArray2, PyArrayLikeDyn, PyArrayMethods,
    PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyTuple, PyType};

use rlpf::{
    Boundary, Config, Error, MinReward, Mode, NoiseKind, NoiseScale, Resampling, Rlpf, Schedule,
    Transform, Variant,
};

fn py_err(e: Error) -> PyErr {
    match e {
        Error::Io { .. } => PyOSError::new_err(e.to_string()),
        e => PyValueError::new_err(e.to_string()),
    }
}

fn value_error(msg: String) -> PyErr {
    PyValueError::new_err(msg)
}

/// The RLPF optimiser (see the package docs for the options).
#[pyclass(module = "rlpf._rlpf", name = "RLPF", frozen)]
struct PyRlpf {
    inner: Mutex<Rlpf>,
    // The Python callables behind the External schedule and transform.
    p_explore: Option<Py<PyAny>>,
    transform: Option<Py<PyAny>>,
}

/// Reads an array-like as a contiguous float64 vector with its shape; `name` names it in errors.
fn floats(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<(Vec<f64>, Vec<usize>)> {
    let arr: PyArrayLikeDyn<'_, f64, AllowTypeChange> = obj.extract().map_err(|e| {
        value_error(format!(
            "{name} must be an array of numbers, got {}: {e}",
            repr(obj)
        ))
    })?;
    let shape = arr.shape().to_vec();
    let data = match arr.as_slice() {
        Ok(s) => s.to_vec(),
        Err(_) => arr.as_array().iter().copied().collect(),
    };
    Ok((data, shape))
}

/// One distinct optimum found: `theta`, `reward`, `count` (particles in its
/// basin) and `spread` (their RMS distance to `theta`).
#[pyclass(module = "rlpf._rlpf", name = "Mode", frozen)]
struct PyMode {
    mode: Mode,
}

#[pymethods]
impl PyMode {
    /// θ of the best particle of the basin, shape (d,).
    #[getter]
    fn theta<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.mode.theta)
    }

    /// Its reward, in the caller's sense.
    #[getter]
    fn reward(&self) -> f64 {
        self.mode.reward
    }

    /// Particles in the basin.
    #[getter]
    fn count(&self) -> usize {
        self.mode.count
    }

    /// RMS distance of the basin's particles to theta, in parameter units.
    #[getter]
    fn spread(&self) -> f64 {
        self.mode.spread
    }

    /// The particle's index in `thetas` and `rewards`.
    #[getter]
    fn index(&self) -> usize {
        self.mode.index
    }

    fn __repr__(&self) -> String {
        format!(
            "Mode(theta={:?}, reward={}, count={}, spread={})",
            self.mode.theta, self.mode.reward, self.mode.count, self.mode.spread
        )
    }
}

/// `min_reward` of `modes`: a number (absolute) or a string "p%" (a fraction of the best).
fn parse_min_reward(obj: &Bound<'_, PyAny>) -> PyResult<MinReward> {
    let bad = || {
        value_error(format!(
            "min_reward must be a number or a percentage string such as \"95%\", got {}",
            repr(obj)
        ))
    };
    if let Ok(text) = obj.extract::<String>() {
        let p: f64 = text
            .trim()
            .strip_suffix('%')
            .and_then(|p| p.trim().parse().ok())
            .ok_or_else(bad)?;
        return Ok(MinReward::Fraction(p / 100.0));
    }
    if obj.is_instance_of::<pyo3::types::PyBool>() {
        return Err(bad());
    }
    obj.extract::<f64>()
        .map(MinReward::Absolute)
        .map_err(|_| bad())
}

fn repr(obj: &Bound<'_, PyAny>) -> String {
    obj.repr()
        .map(|r| r.to_string())
        .unwrap_or_else(|_| "<unprintable>".into())
}

fn shape_str(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        s => format!(
            "({})",
            s.iter()
                .map(|x| x.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

fn choice<T: Copy>(name: &str, value: &str, options: &[(&str, T)]) -> PyResult<T> {
    options
        .iter()
        .find(|(k, _)| *k == value)
        .map(|(_, v)| *v)
        .ok_or_else(|| {
            let names: Vec<String> = options.iter().map(|(k, _)| format!("'{k}'")).collect();
            value_error(format!(
                "{name} must be one of {}, got '{value}'",
                names.join(", ")
            ))
        })
}

fn entropy_seed() -> u64 {
    // RandomState is keyed from the OS's randomness once per process, then stepped per call.
    std::collections::hash_map::RandomState::new()
        .build_hasher()
        .finish()
}

/// P_explore: a probability (after the initial phase), a callable, or a tuple spec.
fn parse_schedule(obj: &Bound<'_, PyAny>) -> PyResult<(Schedule, Option<Py<PyAny>>)> {
    if let Ok(p) = obj.extract::<f64>() {
        return Ok((Schedule::Initial { floor: p }, None));
    }
    if let Ok(t) = obj.cast::<PyTuple>() {
        let kind: String = t.get_item(0)?.extract()?;
        let bad = || {
            value_error(format!("p_explore spec must be ('constant', p), ('initial', floor), ('linear', floor, over) or ('exponential', floor, rate), got {}", repr(obj)))
        };
        let f = |i: usize| -> PyResult<f64> {
            t.get_item(i).and_then(|x| x.extract()).map_err(|_| bad())
        };
        let s = match (kind.as_str(), t.len()) {
            ("constant", 2) => Schedule::Constant(f(1)?),
            ("initial", 2) => Schedule::Initial { floor: f(1)? },
            ("linear", 3) => Schedule::Linear {
                floor: f(1)?,
                over: t.get_item(2)?.extract().map_err(|_| bad())?,
            },
            ("exponential", 3) => Schedule::Exponential {
                floor: f(1)?,
                rate: f(2)?,
            },
            _ => return Err(bad()),
        };
        return Ok((s, None));
    }
    if obj.is_callable() {
        return Ok((Schedule::External, Some(obj.clone().unbind())));
    }
    Err(value_error(format!(
        "p_explore must be a probability, a callable n -> probability or a schedule tuple, got {}",
        repr(obj)
    )))
}

fn parse_transform(
    obj: &Bound<'_, PyAny>,
    beta: f64,
    relative_beta: bool,
    power: f64,
) -> PyResult<(Transform, Option<Py<PyAny>>)> {
    if let Ok(name) = obj.extract::<String>() {
        let t = choice(
            "transform",
            &name,
            &[
                ("identity", Transform::Identity),
                ("shift", Transform::Shift),
                ("power", Transform::Power { p: power }),
                (
                    "exp",
                    Transform::Exp {
                        beta,
                        relative: relative_beta,
                    },
                ),
            ],
        )?;
        return Ok((t, None));
    }
    if obj.is_callable() {
        return Ok((Transform::External, Some(obj.clone().unbind())));
    }
    Err(value_error(format!(
        "transform must be 'identity', 'shift', 'power', 'exp' or a callable, got {}",
        repr(obj)
    )))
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
        let ps = self.external_p(py, m)?;
        let mut out = vec![0.0; m * d];
        py.detach(|| {
            let mut opt = self.lock();
            match &ps {
                Some(p) => opt.ask_batch_into_with(&mut out, p),
                None => opt.ask_batch_into(&mut out, m),
            }
        })
        .map_err(py_err)?;
        Ok(Array2::from_shape_vec((m, d), out)
            .expect("m·d elements")
            .into_pyarray(py))
    }
}

#[pymethods]
impl PyRlpf {
    #[new]
    #[pyo3(signature = (
        bounds, *, seed=None, n_explore=None, p_explore=None, eps0=None, decay=None,
        transform=None, beta=rlpf::transform::DEFAULT_BETA, relative_beta=true, power=2.0, variant="sis", resampling="systematic",
        capacity=None, ess_threshold=0.5, boundary="reflect", noise="gaussian", noise_scale="local", sharing=true, maximize=true
    ))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        bounds: &Bound<'_, PyAny>,
        seed: Option<&Bound<'_, PyAny>>,
        n_explore: Option<&Bound<'_, PyAny>>,
        p_explore: Option<&Bound<'_, PyAny>>,
        eps0: Option<&Bound<'_, PyAny>>,
        decay: Option<f64>,
        transform: Option<&Bound<'_, PyAny>>,
        beta: f64,
        relative_beta: bool,
        power: f64,
        variant: &str,
        resampling: &str,
        capacity: Option<&Bound<'_, PyAny>>,
        ess_threshold: f64,
        boundary: &str,
        noise: &str,
        noise_scale: &str,
        sharing: bool,
        maximize: bool,
    ) -> PyResult<Self> {
        let (b, shape) = floats(bounds, "bounds")?;
        if shape.len() != 2 || shape[1] != 2 {
            return Err(value_error(format!(
                "bounds must have shape (d, 2), got shape {}",
                shape_str(&shape)
            )));
        }
        let pairs: Vec<(f64, f64)> = b.chunks_exact(2).map(|p| (p[0], p[1])).collect();
        let mut cfg = Config::new(&pairs).map_err(py_err)?;
        let d = pairs.len();

        let count = |obj: &Bound<'_, PyAny>, name: &str, min: u64| -> PyResult<u64> {
            obj.extract::<u64>()
                .ok()
                .filter(|&v| v >= min)
                .ok_or_else(|| {
                    value_error(format!(
                        "{name} must be an integer >= {min}, got {}",
                        repr(obj)
                    ))
                })
        };
        cfg = cfg.seed(match seed {
            Some(s) => count(s, "seed", 0)?,
            None => entropy_seed(),
        });
        if let Some(l) = n_explore {
            cfg = cfg.n_explore(count(l, "n_explore", 0)?);
        }
        let (schedule, p_callable) = match p_explore {
            Some(p) => parse_schedule(p)?,
            None => (Schedule::default(), None),
        };
        cfg = cfg.schedule(schedule);
        if let Some(e) = eps0 {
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
        if let Some(decay) = decay {
            cfg = cfg.decay(decay);
        }
        let (t, t_callable) = match transform {
            Some(t) => parse_transform(t, beta, relative_beta, power)?,
            // The default, "exp", with the β options as given.
            None => (
                Transform::Exp {
                    beta,
                    relative: relative_beta,
                },
                None,
            ),
        };
        cfg = cfg.transform(t);
        let resampling = choice(
            "resampling",
            resampling,
            &[
                ("multinomial", Resampling::Multinomial),
                ("stratified", Resampling::Stratified),
                ("systematic", Resampling::Systematic),
                ("residual", Resampling::Residual),
            ],
        )?;
        cfg = cfg.variant(choice(
            "variant",
            variant,
            &[
                ("sis", Variant::Sis),
                (
                    "sir",
                    Variant::Sir {
                        resampling,
                        ess_threshold,
                    },
                ),
            ],
        )?);
        if let Some(c) = capacity {
            cfg = cfg.capacity(count(c, "capacity", 2)? as usize);
        }
        cfg = cfg.boundary(choice(
            "boundary",
            boundary,
            &[
                ("clip", Boundary::Clip),
                ("reflect", Boundary::Reflect),
                ("resample", Boundary::Resample),
            ],
        )?);
        cfg = cfg.noise(choice(
            "noise",
            noise,
            &[
                ("gaussian", NoiseKind::Gaussian),
                ("uniform", NoiseKind::Uniform),
            ],
        )?);
        cfg = cfg.noise_scale(choice(
            "noise_scale",
            noise_scale,
            &[("global", NoiseScale::Global), ("local", NoiseScale::Local)],
        )?);
        cfg = cfg.sharing(sharing);
        if !maximize {
            cfg = cfg.minimize();
        }
        Self::wrap(Rlpf::new(cfg).map_err(py_err)?, p_callable, t_callable)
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
                let m: usize = n.extract().map_err(|_| {
                    value_error(format!("n must be a non-negative integer, got {}", repr(n)))
                })?;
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
        // A callable transform: validate first, then call it outside the lock.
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
    fn bounds<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let opt = self.lock();
        let b = opt.config().bounds();
        let data: Vec<f64> = b
            .low()
            .iter()
            .zip(b.high())
            .flat_map(|(&l, &h)| [l, h])
            .collect();
        Array2::from_shape_vec((b.dim(), 2), data)
            .expect("d·2 elements")
            .into_pyarray(py)
    }

    /// θ of every particle, shape (n, d), in tell order.
    #[getter]
    fn thetas<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let opt = self.lock();
        let (n, d) = (opt.len(), opt.dim());
        Array2::from_shape_vec((n, d), opt.particles().thetas().to_vec())
            .expect("n·d elements")
            .into_pyarray(py)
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
        min_reward: Option<&Bound<'_, PyAny>>,
        radius: Option<f64>,
    ) -> PyResult<Vec<PyMode>> {
        let min_reward = min_reward.map(parse_min_reward).transpose()?;
        let modes = py
            .detach(|| self.lock().modes(min_reward, radius))
            .map_err(py_err)?;
        Ok(modes.into_iter().map(|mode| PyMode { mode }).collect())
    }

    /// The local noise scale of each particle, relative to ε_n, shape (n,);
    /// empty with noise_scale="global".
    #[getter]
    fn scales<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.lock().local_scales())
    }

    /// The number of SIR resamplings so far.
    #[getter]
    fn resamplings(&self) -> u64 {
        self.lock().resamplings()
    }

    /// The whole state as bytes, generator included.
    fn to_bytes<'py>(&self, py: Python<'py>) -> Bound<'py, PyBytes> {
        let bytes = self.lock().to_bytes();
        PyBytes::new(py, &bytes)
    }

    /// Restores a state from to_bytes(); pass the same callables if it used any.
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

    /// Reads a checkpoint written by save().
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

// Safe without the GIL: the class is frozen and its state sits behind a Mutex.
#[pymodule(gil_used = false)]
fn _rlpf(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyRlpf>()?;
    m.add_class::<PyMode>()?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("FORMAT_VERSION", rlpf::checkpoint::FORMAT_VERSION)?;
    Ok(())
}
