//! The JSON exchange format for tabular problems and policies.
//!
//! MDP file: `{"horizon": H, "n_states": S, "n_actions": A, "initial": [S],
//! "transitions": [H][S][A][S], "rewards": [H][S][A], "expert": [H][S][A],
//! "q_class": [[H][S][A], …]}` (`q_class` optional). Policy file: `{"policy": [H][S][A]}`.
//! Parsing works on strings (the caller reads files); every shape or value error names the
//! field and the index, and JSON syntax errors carry serde_json's line and column.

use crate::class::FiniteClass;
use crate::error::{Result, TabularError};
use crate::instances::Instance;
use crate::mdp::{FiniteMdp, Policy};
use serde::{Deserialize, Serialize};

type T3 = Vec<Vec<Vec<f64>>>;

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct MdpFile {
    horizon: usize,
    n_states: usize,
    n_actions: usize,
    initial: Vec<f64>,
    transitions: Vec<Vec<Vec<Vec<f64>>>>,
    rewards: T3,
    expert: T3,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    q_class: Option<Vec<T3>>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct PolicyFile {
    policy: T3,
}

/// A parsed tabular problem.
#[derive(Clone, Debug)]
pub struct Problem {
    pub mdp: FiniteMdp,
    pub expert: Policy,
    pub q_class: Option<FiniteClass>,
}

/// Checks the shape of `t` against `dims`, then flattens it. The shape is checked first and
/// the output sized from the data actually present, so dimensions declared in the file
/// never size an allocation by themselves.
fn flatten3(field: &str, t: &T3, dims: [usize; 3]) -> Result<Vec<f64>> {
    check_len(field, "", t.len(), dims[0])?;
    for (i, a) in t.iter().enumerate() {
        check_len(field, &format!("[{i}]"), a.len(), dims[1])?;
        for (j, b) in a.iter().enumerate() {
            check_len(field, &format!("[{i}][{j}]"), b.len(), dims[2])?;
        }
    }
    let mut out = Vec::with_capacity(t.len() * dims[1] * dims[2]);
    for b in t.iter().flatten() {
        out.extend_from_slice(b);
    }
    Ok(out)
}

fn check_len(field: &str, index: &str, found: usize, expected: usize) -> Result<()> {
    if found != expected {
        return Err(TabularError::Shape {
            field: format!("{field}{index}"),
            expected: format!("{expected} entries"),
            found: format!("{found}"),
        });
    }
    Ok(())
}

fn json_err(e: serde_json::Error) -> TabularError {
    TabularError::Json(e.to_string())
}

/// Parses and validates an MDP file.
pub fn parse_problem(text: &str) -> Result<Problem> {
    let f: MdpFile = serde_json::from_str(text).map_err(json_err)?;
    let (hz, ns, na) = (f.horizon, f.n_states, f.n_actions);
    if hz == 0 || ns == 0 || na == 0 {
        return Err(TabularError::param(
            "horizon/n_states/n_actions",
            "must all be at least 1",
        ));
    }
    crate::mdp::check_size(hz, ns, na)?;
    check_len("transitions", "", f.transitions.len(), hz)?;
    let stages = f
        .transitions
        .iter()
        .enumerate()
        .map(|(h, t)| flatten3(&format!("transitions[{h}]"), t, [ns, na, ns]))
        .collect::<Result<Vec<_>>>()?;
    let dense = stages.concat();
    let rewards = flatten3("rewards", &f.rewards, [hz, ns, na])?;
    let mdp = FiniteMdp::from_dense(hz, ns, na, f.initial, &dense, rewards)?;
    let expert = Policy::new(hz, ns, na, flatten3("expert", &f.expert, [hz, ns, na])?)
        .map_err(|e| rename(e, "expert"))?;
    let q_class = match f.q_class {
        None => None,
        Some(members) => {
            let flat = members
                .iter()
                .enumerate()
                .map(|(m, q)| flatten3(&format!("q_class[{m}]"), q, [hz, ns, na]))
                .collect::<Result<Vec<_>>>()?;
            Some(FiniteClass::new(hz, ns, na, flat)?)
        }
    };
    Ok(Problem { mdp, expert, q_class })
}

/// Renames the field of a policy-validation error (`policy` → `expert`).
fn rename(e: TabularError, field: &str) -> TabularError {
    match e {
        TabularError::NotDistribution { index, sum, .. } => TabularError::NotDistribution {
            field: field.into(),
            index,
            sum,
        },
        TabularError::Negative { index, value, .. } => TabularError::Negative {
            field: field.into(),
            index,
            value,
        },
        TabularError::NotFinite { index, .. } => TabularError::NotFinite {
            field: field.into(),
            index,
        },
        other => other,
    }
}

fn nest(flat: &[f64], dims: [usize; 3]) -> T3 {
    flat.chunks(dims[1] * dims[2])
        .map(|a| a.chunks(dims[2]).map(|b| b.to_vec()).collect())
        .collect()
}

/// Serializes a policy as `{"policy": [H][S][A]}`.
pub fn policy_to_json(p: &Policy) -> serde_json::Value {
    serde_json::to_value(PolicyFile {
        policy: policy_nested(p),
    })
    .expect("plain numbers serialize")
}

/// A policy as nested `[H][S][A]` arrays.
pub fn policy_nested(p: &Policy) -> Vec<Vec<Vec<f64>>> {
    nest(p.as_slice(), [p.horizon(), p.n_states(), p.n_actions()])
}

/// Parses `{"policy": [H][S][A]}` and checks it has the shape `(H, S, A)`.
pub fn parse_policy(text: &str, horizon: usize, n_states: usize, n_actions: usize) -> Result<Policy> {
    let f: PolicyFile = serde_json::from_str(text).map_err(json_err)?;
    Policy::new(
        horizon,
        n_states,
        n_actions,
        flatten3("policy", &f.policy, [horizon, n_states, n_actions])?,
    )
}

/// Serializes an instance (its class only if finite) in the MDP file format.
pub fn instance_to_json(inst: &Instance) -> serde_json::Value {
    let m = &inst.mdp;
    let d = [m.horizon(), m.n_states(), m.n_actions()];
    let dense = m.dense_transitions();
    let per_h = m.n_states() * m.n_actions() * m.n_states();
    let q_class = match &inst.class {
        Some(crate::class::ValueClass::Finite(c)) => Some(c.members().iter().map(|q| nest(q, d)).collect()),
        _ => None,
    };
    serde_json::to_value(MdpFile {
        horizon: d[0],
        n_states: d[1],
        n_actions: d[2],
        initial: m.initial().to_vec(),
        transitions: dense
            .chunks(per_h)
            .map(|t| nest(t, [m.n_states(), m.n_actions(), m.n_states()]))
            .collect(),
        rewards: nest(m.rewards(), d),
        expert: nest(inst.expert.as_slice(), d),
        q_class,
    })
    .expect("plain numbers serialize")
}
