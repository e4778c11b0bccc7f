//! Reads a PyTorch zip-format checkpoint (`torch.save` since 1.6) holding a state dict
//! of `f32` tensors: `<prefix>/data.pkl` describes the dict, `<prefix>/data/<key>` hold
//! the raw little-endian storages.

use std::io::{Cursor, Read};

use crate::error::{Result, Sb3Error};
use crate::pickle::{self, TensorRef, Value};

/// Largest archive entry read (256 MiB, some 64M float32 weights: far above any MlpPolicy).
pub const MAX_ENTRY_BYTES: u64 = 256 << 20;

/// One named tensor of a state dict, materialised as contiguous row-major `f32`.
#[derive(Debug, Clone, PartialEq)]
pub struct Tensor {
    pub shape: Vec<usize>,
    pub data: Vec<f32>,
}

/// A tensor's elements, in one of the dtypes a `torch.save`d dict may hold here.
#[derive(Debug, Clone, PartialEq)]
pub enum TensorData {
    /// `FloatStorage` (float32).
    F32(Vec<f32>),
    /// `LongStorage` (int64).
    I64(Vec<i64>),
}

/// One named tensor of any supported dtype, contiguous row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct AnyTensor {
    pub shape: Vec<usize>,
    pub data: TensorData,
}

/// Reads every tensor of a `torch.save`d state dict, in the dict's order.
/// `archive` names the checkpoint in errors (e.g. `policy.pth`).
pub fn read_state_dict(bytes: &[u8], archive: &str) -> Result<Vec<(String, Tensor)>> {
    read_tensor_dict(bytes, archive)?
        .into_iter()
        .map(|(name, t)| match t.data {
            TensorData::F32(data) => Ok((name, Tensor { shape: t.shape, data })),
            TensorData::I64(_) => Err(Sb3Error::Tensor {
                archive: archive.to_string(),
                name,
                msg: "dtype LongStorage is not supported (only float32 / FloatStorage)".into(),
            }),
        })
        .collect()
}

/// Reads a `torch.save`d dict of tensors (`{name: tensor}`, e.g. a state dict or the
/// authors' offline datasets `{"states": float32, "actions": int64}`), in the dict's order.
pub fn read_tensor_dict(bytes: &[u8], archive: &str) -> Result<Vec<(String, AnyTensor)>> {
    let mut zip = zip::ZipArchive::new(Cursor::new(bytes)).map_err(|source| Sb3Error::Zip {
        archive: archive.to_string(),
        source,
    })?;
    // The top folder is whatever name torch chose (`archive`, or the file stem).
    let pkl_name = zip
        .file_names()
        .filter_map(|n| n.ok().map(|n| n.into_owned()))
        .find(|n| n == "data.pkl" || n.ends_with("/data.pkl"))
        .ok_or_else(|| Sb3Error::MissingEntry {
            archive: archive.to_string(),
            entry: "<prefix>/data.pkl".to_string(),
        })?;
    let prefix = &pkl_name[..pkl_name.len() - "data.pkl".len()];
    if let Some(order) = read_entry_opt(&mut zip, &format!("{prefix}byteorder"), archive)? {
        if order.trim_ascii() != b"little" {
            return Err(Sb3Error::Unsupported(format!(
                "{archive}: byteorder {:?} (only little-endian)",
                String::from_utf8_lossy(&order)
            )));
        }
    }
    let pkl = read_entry(&mut zip, &pkl_name, archive)?;
    let entry_label = format!("{archive}/{pkl_name}");
    let root = pickle::load(&pkl, &entry_label)?;
    let Value::Dict(items) = root else {
        return Err(Sb3Error::Pickle {
            entry: entry_label,
            offset: pkl.len(),
            msg: "top-level object is not a dict (not a state dict)".into(),
        });
    };
    let mut out = Vec::with_capacity(items.len());
    for (k, v) in items {
        let Value::Str(name) = k else {
            return Err(Sb3Error::Layout(format!(
                "{entry_label}: state dict key is not a string: {k:?}"
            )));
        };
        let Value::Tensor(t) = v else {
            return Err(Sb3Error::Tensor {
                archive: archive.to_string(),
                name,
                msg: "value is not a tensor".into(),
            });
        };
        let storage = read_entry(&mut zip, &format!("{prefix}data/{}", t.key), archive)?;
        let tensor = materialise(&t, &storage).map_err(|msg| Sb3Error::Tensor {
            archive: archive.to_string(),
            name: name.clone(),
            msg,
        })?;
        out.push((name, tensor));
    }
    Ok(out)
}

fn read_entry_opt<R: Read + std::io::Seek>(
    zip: &mut zip::ZipArchive<R>,
    name: &str,
    archive: &str,
) -> Result<Option<Vec<u8>>> {
    let mut f = match zip.by_name(name) {
        Ok(f) => f,
        Err(zip::result::ZipError::FileNotFound) => return Ok(None),
        Err(source) => {
            return Err(Sb3Error::Zip {
                archive: format!("{archive} (entry {name})"),
                source,
            })
        }
    };
    // The declared size is only a hint (it comes from the file), so cap the reservation,
    // and stop reading past MAX_ENTRY_BYTES (a deflate bomb inflates without bound).
    let mut buf = Vec::with_capacity((f.size() as usize).min(1 << 24));
    (&mut f)
        .take(MAX_ENTRY_BYTES + 1)
        .read_to_end(&mut buf)
        .map_err(|e| Sb3Error::Zip {
            archive: format!("{archive} (entry {name})"),
            source: e.into(),
        })?;
    if buf.len() as u64 > MAX_ENTRY_BYTES {
        return Err(Sb3Error::Unsupported(format!(
            "{archive}: entry {name} inflates to more than {MAX_ENTRY_BYTES} bytes (the limit)"
        )));
    }
    Ok(Some(buf))
}

/// Reads one archive entry fully.
pub(crate) fn read_entry<R: Read + std::io::Seek>(
    zip: &mut zip::ZipArchive<R>,
    name: &str,
    archive: &str,
) -> Result<Vec<u8>> {
    read_entry_opt(zip, name, archive)?.ok_or_else(|| Sb3Error::MissingEntry {
        archive: archive.to_string(),
        entry: name.to_string(),
    })
}

/// Checks `t` against its storage bytes and copies it out; errors are messages that
/// the caller wraps with the tensor's name.
fn materialise(t: &TensorRef, storage: &[u8]) -> std::result::Result<AnyTensor, String> {
    let (elem, name) = match t.dtype.as_str() {
        "FloatStorage" => (4u64, "float32"),
        "LongStorage" => (8u64, "int64"),
        other => {
            return Err(format!(
                "dtype {other} is not supported (only float32 / FloatStorage and int64 / LongStorage)"
            ))
        }
    };
    if storage.len() as u64 != t.storage_numel.saturating_mul(elem) {
        return Err(format!(
            "storage {} has {} bytes, the pickle declares {} {name} elements",
            t.key,
            storage.len(),
            t.storage_numel
        ));
    }
    let mut numel: u64 = 1;
    for &d in &t.size {
        numel = numel
            .checked_mul(d)
            .ok_or_else(|| "element count overflows".to_string())?;
    }
    // Row-major contiguity: stride[i] == product of size[i+1..] (dims of size 1 may
    // carry any stride, as PyTorch allows).
    let mut expect: u64 = 1;
    for (&d, &s) in t.size.iter().zip(&t.stride).rev() {
        if d != 1 && s != expect {
            return Err(format!(
                "non-contiguous tensor (size {:?}, stride {:?})",
                t.size, t.stride
            ));
        }
        expect = expect.saturating_mul(d);
    }
    let end = t
        .offset
        .checked_add(numel)
        .filter(|&e| e <= t.storage_numel)
        .ok_or_else(|| {
            format!(
                "offset {} + {} elements exceeds storage of {}",
                t.offset, numel, t.storage_numel
            )
        })?;
    let bytes = &storage[(t.offset * elem) as usize..(end * elem) as usize];
    let data = if elem == 4 {
        TensorData::F32(
            bytes
                .chunks_exact(4)
                .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect(),
        )
    } else {
        TensorData::I64(
            bytes
                .chunks_exact(8)
                .map(|c| i64::from_le_bytes(c.try_into().expect("8 bytes")))
                .collect(),
        )
    };
    Ok(AnyTensor {
        shape: t.size.iter().map(|&d| d as usize).collect(),
        data,
    })
}
