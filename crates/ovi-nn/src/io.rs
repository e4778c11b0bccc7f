//! Weight files: safetensors with PyTorch `nn.Sequential` names and ovi metadata.
//!
//! A file holds one or more networks. Network `prefix` layer `l` is stored as
//! `{prefix}.{2l}.weight` (`[out, in]`, F32) and `{prefix}.{2l}.bias` (`[out]`), the names
//! `nn.Sequential(Linear, Tanh, Linear, ...)` gives its parameters; with an empty prefix the
//! names are just `0.weight, 0.bias, 2.weight, ...`, so
//! `net.load_state_dict(safetensors.torch.load_file(path))` works in Python. The
//! safetensors `__metadata__` map holds the architecture as JSON under [`NETS_KEY`]
//! (`{"format":"ovi-nn/1","nets":[{"prefix":"","sizes":[4,64,64,2],"activation":"tanh"}]}`)
//! and any caller-supplied string fields (env id, training config, command line, ...).

use crate::error::{NnError, Result};
use crate::mlp::{Activation, Mlp};
use safetensors::tensor::{Dtype, SafeTensors, TensorView};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashMap};
use std::io::Write;
use std::path::Path;

/// The `__metadata__` key holding the architecture JSON.
pub const NETS_KEY: &str = "ovi_nets";
/// Format tag inside the architecture JSON.
pub const FORMAT: &str = "ovi-nn/1";

#[derive(Serialize, Deserialize)]
struct NetsJson {
    format: String,
    nets: Vec<NetJson>,
}

#[derive(Serialize, Deserialize)]
struct NetJson {
    prefix: String,
    sizes: Vec<usize>,
    activation: String,
}

/// The contents of a weight file: named networks plus free-form string metadata.
#[derive(Clone, Debug, PartialEq)]
pub struct NetFile {
    /// `(prefix, network)` in file order.
    pub nets: Vec<(String, Mlp)>,
    /// Every `__metadata__` entry except [`NETS_KEY`].
    pub metadata: BTreeMap<String, String>,
}

impl NetFile {
    /// The network stored under `prefix` (`""` for a single unnamed network).
    pub fn get(&self, prefix: &str) -> Option<&Mlp> {
        self.nets.iter().find(|(p, _)| p == prefix).map(|(_, m)| m)
    }

    /// Moves out the network under `prefix`, or explains which prefixes exist.
    pub fn take(&mut self, prefix: &str) -> Result<Mlp> {
        match self.nets.iter().position(|(p, _)| p == prefix) {
            Some(i) => Ok(self.nets.remove(i).1),
            None => Err(NnError::Value {
                what: "network prefix",
                msg: format!(
                    "no network `{prefix}` in file (has {:?})",
                    self.nets.iter().map(|(p, _)| p.as_str()).collect::<Vec<_>>()
                ),
            }),
        }
    }
}

fn tensor_name(prefix: &str, layer: usize, kind: &str) -> String {
    if prefix.is_empty() {
        format!("{}.{kind}", 2 * layer)
    } else {
        format!("{prefix}.{}.{kind}", 2 * layer)
    }
}

fn valid_prefix(p: &str) -> bool {
    p.is_empty()
        || (p
            .split('.')
            .all(|s| !s.is_empty() && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_'))
            && !p
                .split('.')
                .next()
                .is_some_and(|s| s.chars().all(|c| c.is_ascii_digit())))
}

fn f32_bytes(x: &[f32]) -> Vec<u8> {
    x.iter().flat_map(|v| v.to_le_bytes()).collect()
}

/// Serializes networks and metadata to safetensors bytes.
pub fn to_bytes(nets: &[(&str, &Mlp)], metadata: &BTreeMap<String, String>) -> Result<Vec<u8>> {
    if metadata.contains_key(NETS_KEY) {
        return Err(NnError::Value {
            what: "metadata",
            msg: format!("key `{NETS_KEY}` is reserved"),
        });
    }
    let mut seen = std::collections::BTreeSet::new();
    for (p, _) in nets {
        if !valid_prefix(p) {
            return Err(NnError::Value {
                what: "network prefix",
                msg: format!("`{p}` (use dot-separated identifiers not starting with a digit)"),
            });
        }
        if !seen.insert(*p) {
            return Err(NnError::Value {
                what: "network prefix",
                msg: format!("`{p}` used twice"),
            });
        }
    }
    let arch = NetsJson {
        format: FORMAT.into(),
        nets: nets
            .iter()
            .map(|(p, m)| NetJson {
                prefix: p.to_string(),
                sizes: m.sizes().to_vec(),
                activation: m.activation().name().into(),
            })
            .collect(),
    };
    let mut meta: HashMap<String, String> = metadata.iter().map(|(k, v)| (k.clone(), v.clone())).collect();
    meta.insert(
        NETS_KEY.into(),
        serde_json::to_string(&arch).expect("plain struct serializes"),
    );
    let mut bufs: Vec<(String, Vec<usize>, Vec<u8>)> = Vec::new();
    for (p, m) in nets {
        for (l, lr) in m.layers().iter().enumerate() {
            bufs.push((
                tensor_name(p, l, "weight"),
                vec![lr.fan_out, lr.fan_in],
                f32_bytes(m.weight(l)),
            ));
            bufs.push((tensor_name(p, l, "bias"), vec![lr.fan_out], f32_bytes(m.bias(l))));
        }
    }
    let views = bufs
        .iter()
        .map(|(name, shape, data)| {
            TensorView::new(Dtype::F32, shape.clone(), data)
                .map(|v| (name.clone(), v))
                .map_err(|e| NnError::Value {
                    what: "tensor",
                    msg: format!("{name}: {e}"),
                })
        })
        .collect::<Result<Vec<_>>>()?;
    safetensors::serialize(views, Some(meta)).map_err(|e| NnError::Value {
        what: "safetensors",
        msg: e.to_string(),
    })
}

/// Writes a weight file atomically: a temporary file in the same directory, fsync, rename.
pub fn save(
    path: impl AsRef<Path>,
    nets: &[(&str, &Mlp)],
    metadata: &BTreeMap<String, String>,
) -> Result<()> {
    let path = path.as_ref();
    let bytes = to_bytes(nets, metadata)?;
    let io = |source| NnError::Io {
        path: path.to_path_buf(),
        source,
    };
    let name = path
        .file_name()
        .ok_or_else(|| io(std::io::Error::other("path has no file name")))?;
    let tmp = path.with_file_name(format!(".{}.tmp-{}", name.to_string_lossy(), std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(&bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(io(e));
    }
    Ok(())
}

/// [`save`] for a single network with the plain names `0.weight, 0.bias, ...`.
pub fn save_mlp(path: impl AsRef<Path>, mlp: &Mlp, metadata: &BTreeMap<String, String>) -> Result<()> {
    save(path, &[("", mlp)], metadata)
}

/// Reads a weight file written by [`save`].
pub fn load(path: impl AsRef<Path>) -> Result<NetFile> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).map_err(|source| NnError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    from_bytes(&bytes, path)
}

/// [`load`] of a file holding exactly one network with an empty prefix.
pub fn load_mlp(path: impl AsRef<Path>) -> Result<(Mlp, BTreeMap<String, String>)> {
    let path = path.as_ref();
    let mut f = load(path)?;
    if f.nets.len() != 1 || !f.nets[0].0.is_empty() {
        return Err(NnError::Format {
            path: path.to_path_buf(),
            msg: format!(
                "expected one unnamed network, found {:?}",
                f.nets.iter().map(|(p, _)| p.as_str()).collect::<Vec<_>>()
            ),
        });
    }
    let m = f.take("")?;
    Ok((m, f.metadata))
}

/// Parses safetensors bytes; `origin` names the source in errors. Refuses a file whose
/// architecture metadata disagrees with its tensors (checked before any network is
/// allocated) and any non-finite weight, naming the tensor.
pub fn from_bytes(bytes: &[u8], origin: &Path) -> Result<NetFile> {
    let fmt = |msg: String| NnError::Format {
        path: origin.to_path_buf(),
        msg,
    };
    let (_, header) =
        SafeTensors::read_metadata(bytes).map_err(|e| fmt(format!("not a safetensors file: {e}")))?;
    let st = SafeTensors::deserialize(bytes).map_err(|e| fmt(format!("not a safetensors file: {e}")))?;
    let mut metadata: BTreeMap<String, String> = header
        .metadata()
        .as_ref()
        .map(|m| m.iter().map(|(k, v)| (k.clone(), v.clone())).collect())
        .unwrap_or_default();
    let arch_json = metadata.remove(NETS_KEY).ok_or_else(|| {
        fmt(format!(
            "no `{NETS_KEY}` entry in __metadata__ (not written by ovi-nn)"
        ))
    })?;
    let arch: NetsJson =
        serde_json::from_str(&arch_json).map_err(|e| fmt(format!("`{NETS_KEY}` metadata: {e}")))?;
    if arch.format != FORMAT {
        return Err(fmt(format!(
            "`{NETS_KEY}` metadata: format `{}` is not `{FORMAT}`",
            arch.format
        )));
    }
    // The architecture comes from the file: check that every tensor it names is present
    // with its shape (so the data really is in the file) before allocating any network.
    for net in &arch.nets {
        for (l, w) in net.sizes.windows(2).enumerate() {
            for (kind, shape) in [("weight", vec![w[1], w[0]]), ("bias", vec![w[1]])] {
                let name = tensor_name(&net.prefix, l, kind);
                let t = st.tensor(&name).map_err(|_| NnError::Tensor {
                    path: origin.to_path_buf(),
                    name: name.clone(),
                    msg: "missing".into(),
                })?;
                if t.shape() != shape.as_slice() {
                    return Err(NnError::Tensor {
                        path: origin.to_path_buf(),
                        name,
                        msg: format!("shape {:?}, expected {:?}", t.shape(), shape),
                    });
                }
            }
        }
    }
    let mut expected = std::collections::BTreeSet::new();
    let mut nets = Vec::new();
    for net in &arch.nets {
        let act = Activation::from_name(&net.activation)
            .map_err(|e| fmt(format!("network `{}`: {e}", net.prefix)))?;
        let mut m = Mlp::zeros(&net.sizes, act).map_err(|e| fmt(format!("network `{}`: {e}", net.prefix)))?;
        for l in 0..m.num_layers() {
            let lr = m.layers()[l].clone();
            for (kind, shape) in [
                ("weight", vec![lr.fan_out, lr.fan_in]),
                ("bias", vec![lr.fan_out]),
            ] {
                let name = tensor_name(&net.prefix, l, kind);
                let terr = |msg: String| NnError::Tensor {
                    path: origin.to_path_buf(),
                    name: name.clone(),
                    msg,
                };
                let t = st.tensor(&name).map_err(|_| terr("missing".into()))?;
                if t.dtype() != Dtype::F32 {
                    return Err(terr(format!("dtype {:?}, expected F32", t.dtype())));
                }
                if t.shape() != shape.as_slice() {
                    return Err(terr(format!("shape {:?}, expected {:?}", t.shape(), shape)));
                }
                let dst = if kind == "weight" {
                    m.weight_mut(l)
                } else {
                    m.bias_mut(l)
                };
                if t.data().len() != dst.len() * 4 {
                    return Err(terr(format!(
                        "{} bytes of data, expected {}",
                        t.data().len(),
                        dst.len() * 4
                    )));
                }
                for (i, (d, c)) in dst.iter_mut().zip(t.data().chunks_exact(4)).enumerate() {
                    *d = f32::from_le_bytes([c[0], c[1], c[2], c[3]]);
                    if !d.is_finite() {
                        return Err(terr(format!(
                            "element {i} is {d}: weight files must hold finite values"
                        )));
                    }
                }
                expected.insert(name);
            }
        }
        nets.push((net.prefix.clone(), m));
    }
    let mut names = st.names();
    names.sort();
    if let Some(extra) = names.into_iter().find(|n| !expected.contains(*n)) {
        return Err(NnError::Tensor {
            path: origin.to_path_buf(),
            name: extra.to_string(),
            msg: "not part of any network in the metadata".into(),
        });
    }
    Ok(NetFile { nets, metadata })
}
