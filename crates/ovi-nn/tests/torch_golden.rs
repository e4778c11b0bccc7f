//! Golden numbers from real PyTorch (tools/gen_torch_fixtures.py, torch 2.15 CPU, f32):
//! same weights + same batch → same outputs, loss values, output gradients, parameter
//! gradients, and parameters after 1 and 3 Adam / Adam-L2 / AdamW / clipped-Adam steps,
//! all within 1e-5 (relative to max(1, |value|)).

use ovi_nn::{clip_grad_norm, loss, zero, Activation, Adam, AdamConfig, Mlp, Workspace};
use serde_json::Value;

const TOL: f64 = 1e-5;

fn fixture() -> Value {
    let text = include_str!("fixtures/torch_golden.json");
    serde_json::from_str(text).expect("fixture parses")
}

fn f32s(v: &Value) -> Vec<f32> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number") as f32)
        .collect()
}
fn usizes(v: &Value) -> Vec<usize> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_u64().expect("int") as usize)
        .collect()
}

fn close(what: &str, got: &[f32], want: &[f32]) {
    assert_eq!(got.len(), want.len(), "{what}: length");
    let mut worst = (0.0f64, 0usize);
    for (i, (&g, &w)) in got.iter().zip(want).enumerate() {
        let err = (g as f64 - w as f64).abs() / (w.abs() as f64).max(1.0);
        if err > worst.0 {
            worst = (err, i);
        }
    }
    assert!(
        worst.0 <= TOL,
        "{what}: worst error {:.3e} at {} (got {}, want {})",
        worst.0,
        worst.1,
        got[worst.1],
        want[worst.1]
    );
}

fn net(case: &Value) -> Mlp {
    let sizes = usizes(&case["sizes"]);
    let act = Activation::from_name(case["activation"].as_str().unwrap()).unwrap();
    let mut m = Mlp::zeros(&sizes, act).unwrap();
    m.set_params(&f32s(&case["params"])).unwrap();
    m
}

type LossFn<'a> = Box<dyn Fn(&[f32], &mut [f32]) -> f32 + 'a>;

#[test]
fn forward_losses_and_gradients_match_torch() {
    let fx = fixture();
    for case in fx["cases"].as_array().unwrap() {
        let m = net(case);
        let n = case["n"].as_u64().unwrap() as usize;
        let a = m.output_dim();
        let x = f32s(&case["x"]);
        let label = format!("{:?} {}", m.sizes(), m.activation().name());
        let mut ws = Workspace::new(&m, n);
        let out = m.forward(&x, n, &mut ws).unwrap().to_vec();
        close(&format!("{label} forward"), &out, &f32s(&case["out"]));

        let targets = usizes(&case["targets"]);
        let probs = f32s(&case["probs"]);
        let pi = f32s(&case["pi"]);
        let td = f32s(&case["td_targets"]);
        let old_lp = f32s(&case["old_log_probs"]);
        let adv = f32s(&case["advantages"]);
        let clip = case["clip_range"].as_f64().unwrap() as f32;
        let ent = case["ent_coef"].as_f64().unwrap() as f32;
        let fns: Vec<(&str, LossFn<'_>)> = vec![
            (
                "cross_entropy",
                Box::new(|o, g| loss::cross_entropy(o, n, a, &targets, g).unwrap()),
            ),
            (
                "cross_entropy_soft",
                Box::new(|o, g| loss::cross_entropy_soft(o, n, a, &probs, g).unwrap()),
            ),
            (
                "ovi_linear",
                Box::new(|o, g| loss::ovi_linear_loss(o, n, a, &targets, &pi, g).unwrap()),
            ),
            (
                "mse_selected",
                Box::new(|o, g| loss::mse_selected(o, n, a, &targets, &td, g).unwrap()),
            ),
            (
                "huber_selected",
                Box::new(|o, g| loss::huber_selected(o, n, a, &targets, &td, g).unwrap()),
            ),
            (
                "ppo",
                Box::new(|o, g| {
                    loss::ppo_clipped(o, n, a, &targets, &old_lp, &adv, clip, ent, g)
                        .unwrap()
                        .loss
                }),
            ),
        ];
        let mut checked = 0;
        for (name, f) in &fns {
            let Some(want) = case["losses"].get(*name) else {
                continue;
            };
            let mut d = vec![0.0; n * a];
            let l = f(&out, &mut d);
            close(
                &format!("{label} {name} loss"),
                &[l],
                &[want["loss"].as_f64().unwrap() as f32],
            );
            close(&format!("{label} {name} d_out"), &d, &f32s(&want["d_out"]));
            let mut g = vec![0.0; m.num_params()];
            m.backward(&mut ws, &d, &mut g).unwrap();
            close(
                &format!("{label} {name} param grads"),
                &g,
                &f32s(&want["grads"]),
            );
            checked += 1;
        }
        assert_eq!(
            checked,
            case["losses"].as_object().unwrap().len(),
            "{label}: every fixture loss checked"
        );
    }
}

#[test]
fn optimizer_steps_match_torch() {
    let fx = fixture();
    for case in fx["cases"].as_array().unwrap() {
        let n = case["n"].as_u64().unwrap() as usize;
        let x = f32s(&case["x"]);
        let targets = usizes(&case["targets"]);
        for (name, want) in case["optim"].as_object().unwrap() {
            let mut m = net(case);
            let a = m.output_dim();
            let (cfg, clip) = match name.as_str() {
                "adam" => (AdamConfig::adam(1e-2), None),
                "adam_l2" => (
                    AdamConfig {
                        weight_decay: 0.1,
                        ..AdamConfig::adam(1e-2)
                    },
                    None,
                ),
                "adamw" => (AdamConfig::adamw(1e-2, 0.1), None),
                "adam_clip" => (
                    AdamConfig {
                        eps: 1e-5,
                        ..AdamConfig::adam(1e-2)
                    },
                    Some(0.05f32),
                ),
                other => panic!("unknown optimizer case {other}"),
            };
            let label = format!("{:?} {name}", m.sizes());
            let mut opt = Adam::new(m.num_params(), cfg).unwrap();
            let mut ws = m.workspace(n);
            let mut g = vec![0.0; m.num_params()];
            let mut d = vec![0.0; n * a];
            let mut norms = vec![];
            for step in 1..=3 {
                let out = m.forward(&x, n, &mut ws).unwrap();
                loss::cross_entropy(out, n, a, &targets, &mut d).unwrap();
                zero(&mut g);
                m.backward(&mut ws, &d, &mut g).unwrap();
                if let Some(c) = clip {
                    norms.push(clip_grad_norm(&mut g, c));
                    if step == 1 {
                        close(
                            &format!("{label} clipped grads"),
                            &g,
                            &f32s(&want["clipped_grads_1"]),
                        );
                    }
                }
                opt.step(m.params_mut(), &g).unwrap();
                if step == 1 || step == 3 {
                    close(
                        &format!("{label} params after step {step}"),
                        m.params(),
                        &f32s(&want[format!("params_{step}")]),
                    );
                }
            }
            close(
                &format!("{label} grad norms"),
                &norms,
                &f32s(&want["grad_norms"]),
            );
        }
    }
}

#[test]
fn value_loss_matches_torch() {
    let fx = fixture();
    let v = &fx["value"];
    let m = net(v);
    let n = v["n"].as_u64().unwrap() as usize;
    let mut ws = m.workspace(n);
    let out = m.forward(&f32s(&v["x"]), n, &mut ws).unwrap().to_vec();
    let mut d = vec![0.0; n];
    let l = loss::value_mse(&out, &f32s(&v["returns"]), &mut d).unwrap();
    close("value loss", &[l], &[v["loss"].as_f64().unwrap() as f32]);
    close("value d_out", &d, &f32s(&v["d_out"]));
    let mut g = vec![0.0; m.num_params()];
    m.backward(&mut ws, &d, &mut g).unwrap();
    close("value param grads", &g, &f32s(&v["grads"]));
}
