//! `ovi.tabular`: exact finite-horizon MDPs from numpy arrays (`ovi-tabular`'s `FiniteMdp`),
//! policy evaluation, optimal values, occupancies.

use numpy::{
    PyArray1, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray3, PyReadonlyArrayDyn, PyUntypedArrayMethods,
};
use ovi_tabular::mdp::{self, FiniteMdp, Policy};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

fn tab_err(e: ovi_tabular::TabularError) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// A finite-horizon MDP: `initial` (S,), `transitions` (H, S, A, S), `rewards` (H, S, A).
#[pyclass(module = "ovi._ovi")]
pub struct RustMdp {
    mdp: FiniteMdp,
}

type Arr<'py> = Bound<'py, numpy::PyArrayDyn<f64>>;

fn shaped<'py>(py: Python<'py>, v: Vec<f64>, shape: &[usize]) -> PyResult<Arr<'py>> {
    PyArray1::from_vec_bound(py, v).reshape(shape.to_vec())
}

impl RustMdp {
    fn policy(&self, pi: &PyReadonlyArray3<'_, f64>) -> PyResult<Policy> {
        let (h, s, a) = (self.mdp.horizon(), self.mdp.n_states(), self.mdp.n_actions());
        if pi.shape() != [h, s, a] {
            return Err(PyValueError::new_err(format!(
                "policy of shape {:?}, the MDP needs ({h}, {s}, {a})",
                pi.shape()
            )));
        }
        let p = Policy::new(h, s, a, pi.as_array().iter().copied().collect()).map_err(tab_err)?;
        self.mdp.check_policy(&p, "policy").map_err(tab_err)?;
        Ok(p)
    }
}

#[pymethods]
impl RustMdp {
    #[new]
    fn new(
        initial: PyReadonlyArray1<'_, f64>,
        transitions: PyReadonlyArrayDyn<'_, f64>,
        rewards: PyReadonlyArray3<'_, f64>,
    ) -> PyResult<Self> {
        let t = transitions.shape().to_vec();
        if t.len() != 4 {
            return Err(PyValueError::new_err(format!(
                "transitions must have shape (H, S, A, S), not {t:?}"
            )));
        }
        let (h, s, a) = (t[0], t[1], t[2]);
        if h == 0 || s == 0 || a == 0 || t[3] != s {
            return Err(PyValueError::new_err(format!(
                "transitions must have shape (H, S, A, S) with H, S, A ≥ 1, not {t:?}"
            )));
        }
        if rewards.shape() != [h, s, a] {
            return Err(PyValueError::new_err(format!(
                "rewards of shape {:?}, expected ({h}, {s}, {a})",
                rewards.shape()
            )));
        }
        let tr: Vec<f64> = transitions.as_array().iter().copied().collect();
        let mdp = FiniteMdp::from_dense(
            h,
            s,
            a,
            initial.as_array().to_vec(),
            &tr,
            rewards.as_array().iter().copied().collect(),
        )
        .map_err(tab_err)?;
        Ok(RustMdp { mdp })
    }

    /// `(Q^π (H, S, A), V^π (H+1, S))` by backward induction.
    fn evaluate<'py>(
        &self,
        py: Python<'py>,
        policy: PyReadonlyArray3<'py, f64>,
    ) -> PyResult<(Arr<'py>, Arr<'py>)> {
        let p = self.policy(&policy)?;
        let v = mdp::evaluate(&self.mdp, &p);
        let (h, s, a) = (self.mdp.horizon(), self.mdp.n_states(), self.mdp.n_actions());
        Ok((shaped(py, v.q, &[h, s, a])?, shaped(py, v.v, &[h + 1, s])?))
    }

    /// `(Q* (H, S, A), V* (H+1, S))`.
    fn optimal<'py>(&self, py: Python<'py>) -> PyResult<(Arr<'py>, Arr<'py>)> {
        let v = mdp::optimal_values(&self.mdp);
        let (h, s, a) = (self.mdp.horizon(), self.mdp.n_states(), self.mdp.n_actions());
        Ok((shaped(py, v.q, &[h, s, a])?, shaped(py, v.v, &[h + 1, s])?))
    }

    /// `J^π = E_{x_1~ν0}[V^π_1(x_1)]`.
    fn expected_return(&self, policy: PyReadonlyArray3<'_, f64>) -> PyResult<f64> {
        Ok(mdp::expected_return(&self.mdp, &self.policy(&policy)?))
    }

    /// State occupancies `d^π_h(s)`, `(H, S)`.
    fn occupancy<'py>(&self, py: Python<'py>, policy: PyReadonlyArray3<'py, f64>) -> PyResult<Arr<'py>> {
        let d = mdp::occupancy(&self.mdp, &self.policy(&policy)?);
        shaped(py, d, &[self.mdp.horizon(), self.mdp.n_states()])
    }

    /// Runs a tabular algorithm (`ovi tabular run`'s: ovi, q-ovi, raovi, spoil, bc, dagger)
    /// with `expert` (H, S, A) as the oracle and `q_class` (M, H, S, A) as the value class
    /// where the algorithm needs one; the same seed stream as `ovi tabular run --seed`.
    /// Returns `(policy (H, S, A), expert_queries, env_steps)`.
    #[pyo3(signature = (algo, expert, seed=0, k=None, eta=None, tau_e=None, alpha=None, q_class=None))]
    #[allow(clippy::too_many_arguments)]
    fn run<'py>(
        &self,
        py: Python<'py>,
        algo: &str,
        expert: PyReadonlyArray3<'py, f64>,
        seed: u64,
        k: Option<usize>,
        eta: Option<f64>,
        tau_e: Option<usize>,
        alpha: Option<f64>,
        q_class: Option<PyReadonlyArrayDyn<'py, f64>>,
    ) -> PyResult<(Arr<'py>, u64, u64)> {
        let algorithm: ovi_tabular::Algorithm = algo
            .parse()
            .map_err(|e: ovi_tabular::UnknownAlgorithm| PyValueError::new_err(e.to_string()))?;
        let p = params(algorithm, k, eta, tau_e, alpha)?;
        let expert = self.policy(&expert)?;
        let (h, s, a) = (self.mdp.horizon(), self.mdp.n_states(), self.mdp.n_actions());
        let q_class = match q_class {
            None => None,
            Some(q) => {
                let shape = q.shape().to_vec();
                if shape.len() != 4 || shape[1..] != [h, s, a] {
                    return Err(PyValueError::new_err(format!(
                        "q_class of shape {shape:?}, expected (M, {h}, {s}, {a})"
                    )));
                }
                let flat: Vec<f64> = q.as_array().iter().copied().collect();
                let members = flat.chunks(h * s * a).map(|c| c.to_vec()).collect();
                Some(ovi_tabular::FiniteClass::new(h, s, a, members).map_err(tab_err)?)
            }
        };
        let problem = ovi_tabular::format::Problem {
            mdp: self.mdp.clone(),
            expert,
            q_class,
        };
        let mut rng = ovi_tabular::SimRng::derive(seed, &[0x0074_6162]);
        let o = py
            .allow_threads(|| algorithm.run(&problem, &p, &mut rng))
            .map_err(tab_err)?;
        Ok((
            shaped(py, o.policy.as_slice().to_vec(), &[h, s, a])?,
            o.expert_queries,
            o.env_steps,
        ))
    }

    /// `(H, S, A)`.
    #[getter]
    fn shape(&self) -> (usize, usize, usize) {
        (self.mdp.horizon(), self.mdp.n_states(), self.mdp.n_actions())
    }
}

/// The parameters of `ovi tabular run` (`None` = the algorithm's default), checked as the
/// CLI checks its flags.
fn params(
    algo: ovi_tabular::Algorithm,
    k: Option<usize>,
    eta: Option<f64>,
    tau_e: Option<usize>,
    alpha: Option<f64>,
) -> PyResult<ovi_tabular::AlgorithmParams> {
    if tau_e == Some(0) {
        return Err(PyValueError::new_err("tau_e must be at least 1"));
    }
    if let Some(k) = k.filter(|&k| k == 0) {
        return Err(PyValueError::new_err(format!("k must be at least 1, got {k}")));
    }
    if let Some(e) = eta.filter(|e| !(e.is_finite() && *e >= 0.0)) {
        return Err(PyValueError::new_err(format!(
            "eta must be finite and ≥ 0, got {e}"
        )));
    }
    if eta.is_some() && !algo.takes_eta() {
        return Err(PyValueError::new_err(
            "raovi uses the FTRL schedule η_k = sqrt(log A/(k Q_max²)); eta does not apply",
        ));
    }
    if let Some(a) = alpha.filter(|a| !(0.0..=1.0).contains(a)) {
        return Err(PyValueError::new_err(format!("alpha must be in [0, 1], got {a}")));
    }
    Ok(ovi_tabular::AlgorithmParams { k, eta, tau_e, alpha })
}
