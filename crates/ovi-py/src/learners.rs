//! The learners for Python: `fit` (any env, any expert, the config as JSON), the trained
//! `RustPolicy`, and the config and protocol helpers the Python half uses.

use super::*;
#[allow(unused_imports)]
use crate::{bridge::*, envs::*};
use ovi_lab::sweep::manifest::{sha256_hex, Settings};

/// A trained policy network (`ovi.Policy` wraps it with SB3's `predict`).
#[pyclass(module = "ovi._ovi")]
pub(crate) struct RustPolicy {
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
pub(crate) fn default_config_json() -> String {
    serde_json::to_string(&IlConfig::default()).unwrap_or_default()
}

/// Parses and validates a configuration given as JSON; returns the error message or None.
#[pyfunction]
pub(crate) fn check_config_json(config_json: &str) -> Option<String> {
    parse_config(config_json).err()
}

pub(crate) fn parse_config(config_json: &str) -> Result<IlConfig, String> {
    let cfg: IlConfig = serde_json::from_str(config_json).map_err(|e| e.to_string())?;
    cfg.validate().map_err(|e| e.to_string())?;
    Ok(cfg)
}

/// The built-in env ids, and the paper's (those with a protocol).
#[pyfunction]
pub(crate) fn env_ids() -> (Vec<&'static str>, Vec<&'static str>) {
    (ovi_envs::list(), ovi_il::PAPER_ENVS.to_vec())
}

/// The paper's protocol of a built-in env, or None.
#[pyfunction]
#[pyo3(signature = (env_id, protocol="paper"))]
pub(crate) fn paper_protocol(py: Python<'_>, env_id: &str, protocol: &str) -> PyResult<Option<PyObject>> {
    let protocol: ovi_il::ProtocolName = protocol.parse().map_err(PyValueError::new_err)?;
    let Some(d) = ovi_il::env_defaults_for(env_id, protocol) else {
        return Ok(None);
    };
    let dict = PyDict::new_bound(py);
    let _ = dict.set_item("id", d.id);
    let _ = dict.set_item("discretize", d.discretize);
    let _ = dict.set_item("subsample", d.subsample);
    let _ = dict.set_item("r_bad", d.r_bad);
    let _ = dict.set_item("n_max", d.n_max());
    let _ = dict.set_item("spoil_iterations", d.spoil_iterations);
    let _ = dict.set_item("bc_steps", d.bc_steps);
    let _ = dict.set_item("dagger_steps", d.dagger_steps);
    Ok(Some(dict.into_any().unbind()))
}

/// What `fit` needs to know about the protocol (built in `ovi._learners`).
#[derive(FromPyObject)]
pub(crate) struct ProtocolArgs {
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
/// run record as JSON (the fields of `ovi run --json`; `settings` is null when the run's
/// settings cannot be hashed: a Python expert, or offline arrays).
#[pyfunction]
#[pyo3(signature = (algo, env, expert, width, n_traj, seed, config_json, protocol, offline=None))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn fit(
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
    // (source, content hash) of an ovi expert, for the record's settings hash.
    let mut expert_id: Option<(String, String)> = None;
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
            let e = load_rust_expert(k, &arg, &protocol.id)?;
            let source = if k == "shipped" {
                "shipped".to_string()
            } else {
                arg
            };
            expert_id = Some((source, sha256_hex(&e.content_bytes())));
            Box::new(ovi_lab::expert::ExpertAdapter(e))
        }
    };
    let hashable = expert_id.is_some() && offline.is_none();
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
    // `offline_dataset=PATH`: the file's data, as `ovi run --offline-dataset` reads it.
    let (offline, dataset_sha) = match (&cfg.common.offline_dataset, offline) {
        (Some(_), Some(_)) => {
            return Err(PyValueError::new_err(
                "offline_dataset and offline arrays both given: pass one",
            ))
        }
        (Some(path), None) => {
            let f = ovi_lab::dataset::load(path).map_err(|e| PyValueError::new_err(e.to_string()))?;
            (Some(f.data), Some(f.sha256))
        }
        (None, o) => (o, None),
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
    // The settings hash `ovi run` records, when the settings can be named: a paper env with
    // an ovi expert (file or shipped) and no offline arrays; null otherwise.
    let settings = match (&expert_id, ovi_il::env_defaults(&ctx.protocol.id)) {
        (Some((source, sha)), Some(d)) if hashable => Some(
            Settings {
                env: d.id.to_string(),
                n_max: ctx.n_max,
                config: cfg.clone(),
                expert_source: source.clone(),
                expert_sha256: sha.clone(),
                offline_dataset_sha256: dataset_sha,
                expert_return: None,
            }
            .hash(),
        ),
        _ => None,
    };
    // The record of `ovi run --json`, in its field order.
    let record = serde_json::json!({
        "env": ctx.protocol.id,
        "algo": algo.name(),
        "width": width,
        "n_traj": n_traj,
        "seed": seed,
        "settings": settings,
        "offline_draw": ctx.draw.label(),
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
