//! Weight files: round trip, PyTorch names and shapes, metadata, and clear errors.

use ovi_nn::io::{self, NETS_KEY};
use ovi_nn::{Activation, Mlp, NnError};
use std::collections::BTreeMap;

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("ovi-nn-io-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

fn meta() -> BTreeMap<String, String> {
    BTreeMap::from([
        ("env_id".to_string(), "CartPole-v1".to_string()),
        (
            "training".to_string(),
            r#"{"algo":"ppo","steps":1000000}"#.to_string(),
        ),
    ])
}

#[test]
fn round_trip_single_and_multi() {
    let m = Mlp::torch_default(&[4, 8, 8, 2], Activation::Tanh, 5).unwrap();
    let p = tmp("single.safetensors");
    io::save_mlp(&p, &m, &meta()).unwrap();
    let (back, md) = io::load_mlp(&p).unwrap();
    assert_eq!(back, m);
    assert_eq!(md, meta());
    // No temp file left behind.
    let leftovers: Vec<_> = std::fs::read_dir(p.parent().unwrap())
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp-"))
        .collect();
    assert!(leftovers.is_empty());

    let pi = Mlp::orthogonal(&[6, 64, 64, 3], Activation::Tanh, 2f64.sqrt(), 0.01, 1).unwrap();
    let vf = Mlp::orthogonal(&[6, 64, 64, 1], Activation::Relu, 2f64.sqrt(), 1.0, 2).unwrap();
    let p2 = tmp("multi.safetensors");
    io::save(&p2, &[("policy", &pi), ("value", &vf)], &BTreeMap::new()).unwrap();
    let mut f = io::load(&p2).unwrap();
    assert_eq!(f.get("policy"), Some(&pi));
    assert_eq!(f.take("value").unwrap(), vf);
    assert!(f
        .take("value")
        .unwrap_err()
        .to_string()
        .contains("no network `value`"));
    assert!(
        io::load_mlp(&p2).is_err(),
        "two nets are not one unnamed net"
    );
}

#[test]
fn names_shapes_and_metadata_are_pytorch_style() {
    let m = Mlp::torch_default(&[3, 5, 2], Activation::Relu, 1).unwrap();
    let bytes = io::to_bytes(&[("", &m)], &meta()).unwrap();
    let st = safetensors::SafeTensors::deserialize(&bytes).unwrap();
    let mut names = st.names();
    names.sort();
    assert_eq!(names, vec!["0.bias", "0.weight", "2.bias", "2.weight"]);
    assert_eq!(st.tensor("0.weight").unwrap().shape(), &[5, 3]);
    assert_eq!(st.tensor("2.bias").unwrap().shape(), &[2]);
    let (_, header) = safetensors::SafeTensors::read_metadata(&bytes).unwrap();
    let md = header.metadata().as_ref().unwrap();
    assert_eq!(md["env_id"], "CartPole-v1");
    let arch: serde_json::Value = serde_json::from_str(&md[NETS_KEY]).unwrap();
    assert_eq!(arch["nets"][0]["sizes"], serde_json::json!([3, 5, 2]));
    assert_eq!(arch["nets"][0]["activation"], "relu");
}

#[test]
fn errors_name_the_problem() {
    let m = Mlp::torch_default(&[3, 5, 2], Activation::Tanh, 1).unwrap();
    let p = std::path::Path::new("w.safetensors");
    // Reserved key, bad prefix.
    assert!(io::to_bytes(
        &[("", &m)],
        &BTreeMap::from([(NETS_KEY.to_string(), "x".to_string())])
    )
    .is_err());
    assert!(io::to_bytes(&[("0", &m)], &BTreeMap::new()).is_err());
    assert!(io::to_bytes(&[("a", &m), ("a", &m)], &BTreeMap::new()).is_err());
    // Corrupt bytes.
    let e = io::from_bytes(b"not a file", p).unwrap_err();
    assert!(
        matches!(e, NnError::Format { .. })
            && e.to_string()
                .starts_with("w.safetensors: not a safetensors file"),
        "{e}"
    );
    // A plain safetensors file without ovi metadata.
    let data = vec![0u8; 8];
    let view =
        safetensors::tensor::TensorView::new(safetensors::Dtype::F32, vec![2], &data).unwrap();
    let plain = safetensors::serialize([("0.weight", view)], None).unwrap();
    assert!(io::from_bytes(&plain, p)
        .unwrap_err()
        .to_string()
        .contains("no `ovi_nets`"));
    // Metadata claiming a different architecture than the tensors: the tensor is named.
    let good = io::to_bytes(&[("", &m)], &BTreeMap::new()).unwrap();
    let other = Mlp::torch_default(&[3, 6, 2], Activation::Tanh, 1).unwrap();
    let wrong = io::to_bytes(&[("", &other)], &BTreeMap::new()).unwrap();
    // Splice: the header of `m` with the data of `other` is invalid; instead rebuild a file whose
    // metadata says [3,5,2] but whose tensors are [3,6,2].
    let st = safetensors::SafeTensors::deserialize(&wrong).unwrap();
    let (_, hm) = safetensors::SafeTensors::read_metadata(&good).unwrap();
    let tensors: Vec<(String, safetensors::tensor::TensorView<'_>)> =
        st.tensors().into_iter().collect();
    let mixed = safetensors::serialize(tensors, hm.metadata().clone()).unwrap();
    let e = io::from_bytes(&mixed, p).unwrap_err();
    assert_eq!(
        e.to_string(),
        "w.safetensors: tensor `0.weight`: shape [6, 3], expected [5, 3]"
    );
    // Missing tensor.
    let st = safetensors::SafeTensors::deserialize(&good).unwrap();
    let some: Vec<_> = st
        .tensors()
        .into_iter()
        .filter(|(n, _)| n != "2.bias")
        .collect();
    let e = io::from_bytes(
        &safetensors::serialize(some, hm.metadata().clone()).unwrap(),
        p,
    )
    .unwrap_err();
    assert_eq!(e.to_string(), "w.safetensors: tensor `2.bias`: missing");
    // Extra tensor.
    let mut more: Vec<_> = st.tensors().into_iter().collect();
    let extra = vec![0u8; 4];
    more.push((
        "4.weight".to_string(),
        safetensors::tensor::TensorView::new(safetensors::Dtype::F32, vec![1], &extra).unwrap(),
    ));
    let e = io::from_bytes(
        &safetensors::serialize(more, hm.metadata().clone()).unwrap(),
        p,
    )
    .unwrap_err();
    assert!(
        e.to_string()
            .contains("tensor `4.weight`: not part of any network"),
        "{e}"
    );
    // Missing file names the path.
    let e = io::load("/nonexistent/dir/x.safetensors").unwrap_err();
    assert!(
        e.to_string().starts_with("/nonexistent/dir/x.safetensors:"),
        "{e}"
    );
}
