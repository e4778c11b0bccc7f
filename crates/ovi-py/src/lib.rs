//! `ovi._ovi`: the native half of the `ovi` Python package. The pure-Python half
//! (`python/ovi/`) wraps these in Gymnasium classes and the learner API; everything a user
//! passes is checked here or there, and every Rust error becomes a Python exception
//! (`ValueError` for bad arguments, `RuntimeError` otherwise), never a crash.

// PyO3 0.22's `#[pymethods]`/`#[pyfunction]` expansion converts `PyResult` errors into
// `PyErr` (a no-op clippy flags at every fallible method).
#![allow(clippy::useless_conversion)]

use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use ovi_envs::{Action, Env, EnvError, Space};
use ovi_il::{
    Algo, Dataset, EnvContext, EnvFactory, ExpertOracle, IlConfig, IlError, Interrupt, Protocol, RunSpec,
};
use pyo3::exceptions::{PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

mod lab;
mod tabular;

fn value_err(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

fn env_err(e: EnvError) -> PyErr {
    match e {
        EnvError::NeedsReset => PyRuntimeError::new_err(e.to_string()),
        _ => PyValueError::new_err(e.to_string()),
    }
}

/// The exception of an `ovi-il` error: bad settings are `ValueError`s.
fn il_err(e: IlError) -> PyErr {
    match e {
        IlError::Config { .. } | IlError::Invalid(_) => PyValueError::new_err(e.to_string()),
        IlError::Env(EnvError::InvalidAction { .. }) => PyValueError::new_err(e.to_string()),
        _ => PyRuntimeError::new_err(e.to_string()),
    }
}

// ---------------------------------------------------------------------------------------
// Environments

fn space_tuple(py: Python<'_>, s: &Space) -> PyObject {
    match s {
        Space::Discrete(n) => ("discrete", *n).into_py(py),
        Space::Box { low, high } => ("box", low.clone(), high.clone()).into_py(py),
    }
}

fn action_from(space: &Space, action: &Bound<'_, PyAny>) -> PyResult<Action> {
    match space {
        Space::Discrete(_) => {
            let a: i64 = action
                .call_method0("__index__")
                .and_then(|v| v.extract())
                .or_else(|_| action.extract::<i64>())
                .map_err(|_| PyTypeError::new_err("a discrete action must be an integer"))?;
            if a < 0 {
                return Err(PyValueError::new_err(format!(
                    "action {a} is not in the action space {space:?}"
                )));
            }
            Ok(Action::Discrete(a as usize))
        }
        Space::Box { .. } => {
            let v: Vec<f32> = action
                .extract()
                .or_else(|_| {
                    let np = action.py().import_bound("numpy")?;
                    np.call_method1("asarray", (action, "float32"))?
                        .call_method0("ravel")?
                        .call_method0("tolist")?
                        .extract()
                })
                .map_err(|_| PyTypeError::new_err("a continuous action must be a float array"))?;
            Ok(Action::Continuous(v))
        }
    }
}

/// One built-in environment (`ovi.envs.OviEnv` wraps it as a `gymnasium.Env`).
#[pyclass(module = "ovi._ovi")]
struct RustEnv {
    env: Box<dyn Env>,
}

#[pymethods]
impl RustEnv {
    #[new]
    #[pyo3(signature = (env_id, discretize=None))]
    fn new(env_id: &str, discretize: Option<usize>) -> PyResult<Self> {
        if discretize == Some(0) || discretize == Some(1) {
            return Err(PyValueError::new_err("discretize: must be ≥ 2 bins"));
        }
        Ok(RustEnv {
            env: ovi_envs::make_with(env_id, discretize).map_err(env_err)?,
        })
    }

    #[pyo3(signature = (seed=None))]
    fn reset<'py>(&mut self, py: Python<'py>, seed: Option<u64>) -> Bound<'py, PyArray1<f32>> {
        PyArray1::from_vec_bound(py, self.env.reset(seed))
    }

    fn step<'py>(
        &mut self,
        py: Python<'py>,
        action: &Bound<'py, PyAny>,
    ) -> PyResult<(Bound<'py, PyArray1<f32>>, f64, bool, bool)> {
        let a = action_from(&self.env.action_space(), action)?;
        let s = self.env.step(&a).map_err(env_err)?;
        Ok((
            PyArray1::from_vec_bound(py, s.obs),
            s.reward,
            s.terminated,
            s.truncated,
        ))
    }

    /// `("discrete", n)` or `("box", low, high)`.
    #[getter]
    fn observation_space(&self, py: Python<'_>) -> PyObject {
        space_tuple(py, &self.env.observation_space())
    }

    #[getter]
    fn action_space(&self, py: Python<'_>) -> PyObject {
        space_tuple(py, &self.env.action_space())
    }

    #[getter]
    fn id(&self) -> String {
        self.env.id().to_string()
    }
}

/// `num_envs` built-in environments stepped together in Rust with same-step autoreset.
#[pyclass(module = "ovi._ovi")]
struct RustVecEnv {
    venv: ovi_envs::VecEnv,
}

type VecOut<'py> = (
    Bound<'py, PyArray2<f32>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<bool>>,
    Vec<Option<Bound<'py, PyArray1<f32>>>>,
    Vec<Option<(f64, usize)>>,
);

#[pymethods]
impl RustVecEnv {
    #[new]
    #[pyo3(signature = (env_id, num_envs, discretize=None))]
    fn new(env_id: &str, num_envs: usize, discretize: Option<usize>) -> PyResult<Self> {
        if discretize == Some(0) || discretize == Some(1) {
            return Err(PyValueError::new_err("discretize: must be ≥ 2 bins"));
        }
        if num_envs == 0 {
            return Err(PyValueError::new_err("num_envs: must be ≥ 1"));
        }
        Ok(RustVecEnv {
            venv: ovi_envs::VecEnv::new(env_id, discretize, num_envs).map_err(env_err)?,
        })
    }

    #[pyo3(signature = (seed=None))]
    fn reset<'py>(&mut self, py: Python<'py>, seed: Option<u64>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let obs = self.venv.reset(seed);
        let n = self.venv.num_envs();
        PyArray1::from_vec_bound(py, obs).reshape([n, self.venv.obs_dim()])
    }

    fn step<'py>(&mut self, py: Python<'py>, actions: &Bound<'py, PyAny>) -> PyResult<VecOut<'py>> {
        let n = self.venv.num_envs();
        let acts: Vec<Action> = match self.venv.action_space().clone() {
            Space::Discrete(_) => {
                let v: Vec<i64> = actions
                    .extract()
                    .or_else(|_| actions.call_method0("tolist")?.extract())
                    .map_err(|_| PyTypeError::new_err("actions must be integers, one per env"))?;
                v.into_iter()
                    .map(|a| {
                        usize::try_from(a)
                            .map(Action::Discrete)
                            .map_err(|_| PyValueError::new_err(format!("action {a} is negative")))
                    })
                    .collect::<PyResult<_>>()?
            }
            Space::Box { low, .. } => {
                let v: Vec<Vec<f32>> = actions
                    .call_method0("tolist")
                    .and_then(|l| l.extract())
                    .map_err(|_| PyTypeError::new_err("actions must be a (num_envs, dim) float array"))?;
                if v.iter().any(|r| r.len() != low.len()) {
                    return Err(PyValueError::new_err(format!(
                        "each action must have {} values",
                        low.len()
                    )));
                }
                v.into_iter().map(Action::Continuous).collect()
            }
        };
        if acts.len() != n {
            return Err(PyValueError::new_err(format!(
                "{} actions for {n} environments",
                acts.len()
            )));
        }
        let d = self.venv.obs_dim();
        let s = self.venv.step(&acts).map_err(env_err)?;
        let obs = PyArray1::from_slice_bound(py, &s.obs).reshape([n, d])?;
        Ok((
            obs,
            PyArray1::from_slice_bound(py, &s.rewards),
            PyArray1::from_slice_bound(py, &s.terminated),
            PyArray1::from_slice_bound(py, &s.truncated),
            s.final_obs
                .iter()
                .map(|o| o.as_ref().map(|o| PyArray1::from_slice_bound(py, o)))
                .collect(),
            s.episode.clone(),
        ))
    }

    #[getter]
    fn num_envs(&self) -> usize {
        self.venv.num_envs()
    }

    #[getter]
    fn observation_space(&self, py: Python<'_>) -> PyObject {
        space_tuple(py, self.venv.observation_space())
    }

    #[getter]
    fn action_space(&self, py: Python<'_>) -> PyObject {
        space_tuple(py, self.venv.action_space())
    }
}

// ---------------------------------------------------------------------------------------
// The bridge: Python envs and experts seen by ovi-il, with the GIL released around them.

/// The first Python error raised inside a fit, and the Ctrl-C check. Once set, every env
/// step and the interrupt hook fail, so the run unwinds and `fit` re-raises this error.
#[derive(Default)]
struct Bridge {
    err: Mutex<Option<PyErr>>,
    failed: AtomicBool,
    calls: AtomicUsize,
}

impl Bridge {
    fn fail(&self, e: PyErr) {
        if let Ok(mut slot) = self.err.lock() {
            if slot.is_none() {
                *slot = Some(e);
            }
        }
        self.failed.store(true, Ordering::SeqCst);
    }
    fn failed(&self) -> bool {
        self.failed.load(Ordering::SeqCst)
    }
    fn take(&self) -> Option<PyErr> {
        self.err.lock().ok().and_then(|mut s| s.take())
    }
    /// The interrupt hook: fails after a Python error; checks signals every 256 calls.
    fn check(&self) -> Result<(), IlError> {
        if self.failed() {
            return Err(IlError::Interrupted("a Python error".into()));
        }
        if self.calls.fetch_add(1, Ordering::Relaxed) % 256 == 0 {
            if let Err(e) = Python::with_gil(|py| py.check_signals()) {
                self.fail(e);
                return Err(IlError::Interrupted("a signal".into()));
            }
        }
        Ok(())
    }
}

/// A Python env through the adapter `ovi._bridge.FlatEnv` (`reset_flat(seed)` → float32
/// vector, `step_flat(action)` → `(obs, reward, terminated, truncated)`).
struct PyEnv {
    obj: Py<PyAny>,
    obs_dim: usize,
    n_actions: usize,
    bridge: Arc<Bridge>,
}

impl PyEnv {
    fn obs_from(&self, o: &Bound<'_, PyAny>) -> PyResult<Vec<f32>> {
        let a: PyReadonlyArray1<f32> = o.extract()?;
        let v = a.as_slice()?.to_vec();
        if v.len() != self.obs_dim {
            return Err(PyValueError::new_err(format!(
                "the env returned an observation of {} values, its observation space has {}",
                v.len(),
                self.obs_dim
            )));
        }
        Ok(v)
    }
}

impl Env for PyEnv {
    fn reset(&mut self, seed: Option<u64>) -> Vec<f32> {
        if self.bridge.failed() {
            return vec![0.0; self.obs_dim];
        }
        let r = Python::with_gil(|py| {
            let o = self.obj.bind(py).call_method1("reset_flat", (seed,))?;
            self.obs_from(&o)
        });
        r.unwrap_or_else(|e| {
            self.bridge.fail(e);
            vec![0.0; self.obs_dim]
        })
    }

    fn step(&mut self, action: &Action) -> Result<ovi_envs::Step, EnvError> {
        let a = match action {
            Action::Discrete(a) if *a < self.n_actions => *a,
            _ => {
                return Err(EnvError::InvalidAction {
                    action: action.clone(),
                    space: Space::Discrete(self.n_actions),
                })
            }
        };
        if self.bridge.failed() {
            return Err(EnvError::Invalid("stopped by a Python error".into()));
        }
        let r = Python::with_gil(|py| -> PyResult<ovi_envs::Step> {
            let t = self.obj.bind(py).call_method1("step_flat", (a,))?;
            let (o, reward, terminated, truncated): (Bound<'_, PyAny>, f64, bool, bool) = t.extract()?;
            Ok(ovi_envs::Step {
                obs: self.obs_from(&o)?,
                reward,
                terminated,
                truncated,
            })
        });
        r.map_err(|e| {
            self.bridge.fail(e);
            EnvError::Invalid("stopped by a Python error".into())
        })
    }

    fn observation_space(&self) -> Space {
        Space::Box {
            low: vec![f32::NEG_INFINITY; self.obs_dim],
            high: vec![f32::INFINITY; self.obs_dim],
        }
    }

    fn action_space(&self) -> Space {
        Space::Discrete(self.n_actions)
    }

    fn id(&self) -> &str {
        "python"
    }
}

/// A Python expert: `fn(obs: float32 (n, obs_dim)) -> float32 (n, n_actions)` probabilities
/// (the adapter `ovi._bridge.ExpertFn` reshapes and converts).
struct PyExpert {
    f: Py<PyAny>,
    n_actions: usize,
    bridge: Arc<Bridge>,
}

impl PyExpert {
    fn call(&self, obs: &[f32], n: usize, out: &mut [f32]) {
        if !self.bridge.failed() {
            let r = Python::with_gil(|py| -> PyResult<()> {
                let d = obs.len() / n.max(1);
                let arr = PyArray1::from_slice_bound(py, obs).reshape([n, d])?;
                let res = self.f.bind(py).call1((arr,))?;
                let p: PyReadonlyArray2<f32> = res.extract()?;
                if p.shape() != [n, self.n_actions] {
                    return Err(PyValueError::new_err(format!(
                        "the expert returned probabilities of shape {:?}, expected ({n}, {})",
                        p.shape(),
                        self.n_actions
                    )));
                }
                out.copy_from_slice(p.as_slice()?);
                Ok(())
            });
            match r {
                Ok(()) => return,
                Err(e) => self.bridge.fail(e),
            }
        }
        // After a Python error: any valid law, the run is being stopped.
        out.fill(1.0 / self.n_actions as f32);
    }
}

fn argmax(p: &[f32]) -> usize {
    let mut best = 0;
    for (i, &x) in p.iter().enumerate() {
        if x > p[best] {
            best = i;
        }
    }
    best
}

impl ExpertOracle for PyExpert {
    fn n_actions(&self) -> usize {
        self.n_actions
    }
    fn action_probs(&self, obs: &[f32], out: &mut [f32]) {
        self.call(obs, 1, out)
    }
    fn greedy_action(&self, obs: &[f32]) -> usize {
        let mut p = vec![0.0; self.n_actions];
        self.call(obs, 1, &mut p);
        argmax(&p)
    }
    fn action_probs_batch(&self, obs: &[f32], n: usize, out: &mut [f32]) {
        if n > 0 {
            self.call(obs, n, out)
        }
    }
}

/// An ovi expert (file, SB3 zip or shipped) as the learners' oracle.
struct RustExpert(ovi_expert::Expert);

impl ExpertOracle for RustExpert {
    fn n_actions(&self) -> usize {
        self.0.n_actions()
    }
    fn action_probs(&self, obs: &[f32], out: &mut [f32]) {
        self.0.action_probs(obs, out)
    }
    fn greedy_action(&self, obs: &[f32]) -> usize {
        self.0.greedy_action(obs)
    }
    fn action_probs_batch(&self, obs: &[f32], n: usize, out: &mut [f32]) {
        self.0.action_probs_batch(obs, n, out)
    }
    fn greedy_actions_batch(&self, obs: &[f32], n: usize, out: &mut [usize]) {
        self.0.greedy_actions_batch(obs, n, out)
    }
}

fn load_rust_expert(kind: &str, arg: &str, env: &str) -> PyResult<ovi_expert::Expert> {
    match kind {
        "shipped" => ovi_expert::Expert::shipped(arg).map_err(value_err),
        "file" => {
            let path = std::path::Path::new(arg);
            let bytes =
                std::fs::read(path).map_err(|e| PyValueError::new_err(format!("expert {arg}: {e}")))?;
            if bytes.starts_with(b"PK") {
                let m = ovi_sb3::load_sb3_zip(path)
                    .map_err(|e| PyValueError::new_err(format!("expert {arg}: {e}")))?;
                let d = ovi_il::env_defaults(env).ok_or_else(|| {
                    PyValueError::new_err(format!(
                        "expert {arg}: an SB3 zip needs one of the paper's envs ({}), not {env}",
                        ovi_il::PAPER_ENVS.join(", ")
                    ))
                })?;
                ovi_expert::Expert::from_sb3(&m, d.id, d.discretize)
                    .map_err(|e| PyValueError::new_err(format!("expert {arg}: {e}")))
            } else {
                ovi_expert::Expert::from_bytes(&bytes, path)
                    .map_err(|e| PyValueError::new_err(format!("expert {arg}: {e}")))
            }
        }
        _ => Err(PyValueError::new_err(format!("unknown expert kind {kind:?}"))),
    }
}

// ---------------------------------------------------------------------------------------
// Learners

/// A trained policy network (`ovi.Policy` wraps it with SB3's `predict`).
#[pyclass(module = "ovi._ovi")]
struct RustPolicy {
    policy: ovi_il::Policy,
    obs_dim: usize,
    n_actions: usize,
}

impl RustPolicy {
    fn rows<'a>(&self, obs: &'a PyReadonlyArray2<'_, f32>) -> PyResult<(&'a [f32], usize)> {
        let shape = obs.shape();
        if shape[1] != self.obs_dim {
            return Err(PyValueError::new_err(format!(
                "observations of {} values, the policy takes {}",
                shape[1], self.obs_dim
            )));
        }
        Ok((obs.as_slice()?, shape[0]))
    }
}

#[pymethods]
impl RustPolicy {
    /// Greedy actions of `(n, obs_dim)` float32 observations.
    fn greedy<'py>(
        &mut self,
        py: Python<'py>,
        obs: PyReadonlyArray2<'py, f32>,
    ) -> PyResult<Bound<'py, PyArray1<i64>>> {
        let (rows, n) = self.rows(&obs)?;
        let mut out = Vec::with_capacity(n);
        for r in rows.chunks_exact(self.obs_dim.max(1)).take(n) {
            out.push(self.policy.greedy_action(r).map_err(il_err)? as i64);
        }
        Ok(PyArray1::from_vec_bound(py, out))
    }

    /// The logits of `(n, obs_dim)` float32 observations, `(n, n_actions)`.
    fn logits<'py>(
        &mut self,
        py: Python<'py>,
        obs: PyReadonlyArray2<'py, f32>,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let (rows, n) = self.rows(&obs)?;
        if n == 0 {
            return PyArray1::from_vec_bound(py, Vec::<f32>::new()).reshape([0, self.n_actions]);
        }
        let l = self.policy.logits(rows, n).map_err(il_err)?;
        PyArray1::from_vec_bound(py, l).reshape([n, self.n_actions])
    }

    #[getter]
    fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    #[getter]
    fn n_actions(&self) -> usize {
        self.n_actions
    }
}

/// The defaults of every configuration section, as JSON (`{"common": {...}, "ovi": ...}`).
#[pyfunction]
fn default_config_json() -> String {
    serde_json::to_string(&IlConfig::default()).unwrap_or_default()
}

/// Parses and validates a configuration given as JSON; returns the error message or None.
#[pyfunction]
fn check_config_json(config_json: &str) -> Option<String> {
    parse_config(config_json).err()
}

fn parse_config(config_json: &str) -> Result<IlConfig, String> {
    let cfg: IlConfig = serde_json::from_str(config_json).map_err(|e| e.to_string())?;
    cfg.validate().map_err(|e| e.to_string())?;
    Ok(cfg)
}

/// The built-in env ids, and the paper's (those with a protocol).
#[pyfunction]
fn env_ids() -> (Vec<&'static str>, Vec<&'static str>) {
    (ovi_envs::list(), ovi_il::PAPER_ENVS.to_vec())
}

/// The paper's protocol of a built-in env, or None.
#[pyfunction]
fn paper_protocol(py: Python<'_>, env_id: &str) -> Option<PyObject> {
    let d = ovi_il::env_defaults(env_id)?;
    let dict = PyDict::new_bound(py);
    let _ = dict.set_item("id", d.id);
    let _ = dict.set_item("discretize", d.discretize);
    let _ = dict.set_item("subsample", d.subsample);
    let _ = dict.set_item("r_bad", d.r_bad);
    let _ = dict.set_item("n_max", d.n_max());
    let _ = dict.set_item("spoil_iterations", d.spoil_iterations);
    let _ = dict.set_item("bc_steps", d.bc_steps);
    let _ = dict.set_item("dagger_steps", d.dagger_steps);
    Some(dict.into_any().unbind())
}

/// What `fit` needs to know about the protocol (built in `ovi._learners`).
#[derive(FromPyObject)]
struct ProtocolArgs {
    #[pyo3(item)]
    id: String,
    #[pyo3(item)]
    subsample: usize,
    #[pyo3(item)]
    r_bad: Option<f64>,
    #[pyo3(item)]
    n_max: usize,
    #[pyo3(item)]
    spoil_iterations: usize,
    #[pyo3(item)]
    bc_steps: usize,
    #[pyo3(item)]
    dagger_steps: usize,
}

/// One fit. `env` is `("rust", id, discretize)` or `("python", FlatEnv, obs_dim, n_actions)`;
/// `expert` is `("shipped", id)`, `("file", path)` or `("python", ExpertFn)`; `offline` is
/// `(obs (n, obs_dim) float32, actions (n,) int64)` or None. Returns the policy and the
/// run record as JSON (the fields of `ovi run --json`).
#[pyfunction]
#[pyo3(signature = (algo, env, expert, width, n_traj, seed, config_json, protocol, offline=None))]
#[allow(clippy::too_many_arguments)]
fn fit(
    py: Python<'_>,
    algo: &str,
    env: &Bound<'_, PyAny>,
    expert: &Bound<'_, PyAny>,
    width: usize,
    n_traj: usize,
    seed: u64,
    config_json: &str,
    protocol: ProtocolArgs,
    offline: Option<(PyReadonlyArray2<'_, f32>, PyReadonlyArray1<'_, i64>)>,
) -> PyResult<(RustPolicy, String)> {
    let algo: Algo = algo.parse().map_err(value_err)?;
    let cfg = parse_config(config_json).map_err(PyValueError::new_err)?;
    let bridge = Arc::new(Bridge::default());
    let kind: String = env.get_item(0)?.extract()?;
    let factory: EnvFactory = match kind.as_str() {
        "rust" => {
            let id: String = env.get_item(1)?.extract()?;
            let discretize: Option<usize> = env.get_item(2)?.extract()?;
            ovi_envs::make_with(&id, discretize).map_err(env_err)?;
            ovi_il::registry_factory(&id, discretize)
        }
        "python" => {
            let obj: Py<PyAny> = env.get_item(1)?.unbind();
            let obs_dim: usize = env.get_item(2)?.extract()?;
            let n_actions: usize = env.get_item(3)?.extract()?;
            if obs_dim == 0 || n_actions == 0 {
                return Err(PyValueError::new_err(
                    "the env needs a non-empty observation space and at least one action",
                ));
            }
            let b = bridge.clone();
            let f: EnvFactory = Arc::new(move || {
                let obj = Python::with_gil(|py| obj.clone_ref(py));
                Ok(Box::new(PyEnv {
                    obj,
                    obs_dim,
                    n_actions,
                    bridge: b.clone(),
                }) as Box<dyn Env>)
            });
            f
        }
        k => return Err(PyValueError::new_err(format!("unknown env kind {k:?}"))),
    };
    let ekind: String = expert.get_item(0)?.extract()?;
    let oracle: Box<dyn ExpertOracle + Send> = match ekind.as_str() {
        "python" => {
            let f: Py<PyAny> = expert.get_item(1)?.unbind();
            let n_actions: usize = expert.get_item(2)?.extract()?;
            Box::new(PyExpert {
                f,
                n_actions,
                bridge: bridge.clone(),
            })
        }
        k => {
            let arg: String = expert.get_item(1)?.extract()?;
            Box::new(RustExpert(load_rust_expert(k, &arg, &protocol.id)?))
        }
    };
    let offline = match offline {
        None => None,
        Some((obs, actions)) => {
            let (n, d) = (obs.shape()[0], obs.shape()[1]);
            let acts = actions.as_slice()?;
            if acts.len() != n {
                return Err(PyValueError::new_err(format!(
                    "offline: {n} observations but {} actions",
                    acts.len()
                )));
            }
            let actions = acts
                .iter()
                .map(|&a| {
                    usize::try_from(a)
                        .map_err(|_| PyValueError::new_err(format!("offline: action {a} is negative")))
                })
                .collect::<PyResult<Vec<usize>>>()?;
            Some(Dataset {
                obs_dim: d,
                obs: obs.as_slice()?.to_vec(),
                actions,
            })
        }
    };
    let proto = Protocol {
        id: protocol.id,
        subsample: protocol.subsample,
        r_bad: protocol.r_bad,
        n_max: protocol.n_max,
        spoil_iterations: protocol.spoil_iterations,
        bc_steps: protocol.bc_steps,
        dagger_steps: protocol.dagger_steps,
    };
    let b = bridge.clone();
    // Ctrl-C is checked on both paths; on the pure-Rust path the hook only looks at signals.
    let interrupt: Interrupt = Arc::new(move || b.check());
    let spec = RunSpec {
        algo,
        width,
        n_traj,
        seed,
    };
    let result = py.allow_threads(|| -> Result<_, IlError> {
        let t = Instant::now();
        let ctx = EnvContext::build_with(
            proto,
            factory,
            oracle.as_ref(),
            &cfg.common,
            offline,
            Some(interrupt),
        )?;
        let setup_s = t.elapsed().as_secs_f64();
        let t = Instant::now();
        spec.validate(&ctx)?;
        let (trained, outcome) = ovi_il::train_and_evaluate(&ctx, oracle.as_ref(), &spec, &cfg)?;
        let wall_s = t.elapsed().as_secs_f64();
        Ok((ctx, trained, outcome, setup_s, wall_s))
    });
    if let Some(e) = bridge.take() {
        return Err(e);
    }
    let (ctx, trained, o, setup_s, wall_s) = result.map_err(il_err)?;
    // The record of `ovi run --json`, in its field order.
    let record = serde_json::json!({
        "env": ctx.protocol.id,
        "algo": algo.name(),
        "width": width,
        "n_traj": n_traj,
        "seed": seed,
        "return": o.ret,
        "normalized": o.normalized,
        "expert_return": ctx.expert_return,
        "tau_e": ctx.tau_e(n_traj),
        "expert_queries": o.expert_queries,
        "offline_samples": o.offline_samples,
        "env_steps": o.env_steps,
        "dataset_size": o.dataset_size,
        "eval_returns": o.eval_returns,
        "wall_s": wall_s,
        "setup_s": setup_s,
    });
    Ok((
        RustPolicy {
            policy: trained,
            obs_dim: ctx.obs_dim,
            n_actions: ctx.n_actions,
        },
        record.to_string(),
    ))
}

/// The native half of the `ovi` package.
#[pymodule]
fn _ovi(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<RustEnv>()?;
    m.add_class::<RustVecEnv>()?;
    m.add_class::<RustPolicy>()?;
    m.add_class::<tabular::RustMdp>()?;
    m.add_function(wrap_pyfunction!(fit, m)?)?;
    m.add_function(wrap_pyfunction!(lab::sweep, m)?)?;
    m.add_function(wrap_pyfunction!(lab::reproduce, m)?)?;
    m.add_function(wrap_pyfunction!(default_config_json, m)?)?;
    m.add_function(wrap_pyfunction!(check_config_json, m)?)?;
    m.add_function(wrap_pyfunction!(env_ids, m)?)?;
    m.add_function(wrap_pyfunction!(paper_protocol, m)?)?;
    Ok(())
}
