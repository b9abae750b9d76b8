//! Checkpoint files: named tensors in safetensors (optionally zstd-compressed, for replay
//! buffers) next to a small JSON of hyper-parameters and counters. A Python user opens the
//! tensors with `safetensors.numpy.load_file` (after `zstd -d` for `*.zst`).
//!
//! Every weights file also says how its tensors are laid out: its safetensors metadata holds
//! one entry, [`LAYOUT_KEY`], a JSON object that names each tensor's parts and their shapes
//! (a DQN's flat parameter vector as its layers' W and b with offsets; ARL's layers with K, D
//! and the actions). One entry, because the format writes its metadata map in hash order:
//! two entries could come out in either order, and a checkpoint's bytes must not.

use super::LearnError;
use safetensors::tensor::{Dtype, SafeTensors, TensorView};
use std::path::Path;

/// Name of the JSON file of a checkpoint (it says which kind of agent it is).
pub const META_FILE: &str = "agent.json";

fn err(path: &Path, message: impl std::fmt::Display) -> LearnError {
    LearnError::Checkpoint { path: path.display().to_string(), message: message.to_string() }
}

/// The safetensors metadata key of a file's layout (JSON; see the module's comment).
pub const LAYOUT_KEY: &str = "arlpipe.layout";

/// Tensors collected for one file.
#[derive(Debug, Default)]
pub struct TensorSet {
    entries: Vec<(String, Dtype, Vec<usize>, Vec<u8>)>,
    layout: Option<serde_json::Value>,
}

impl TensorSet {
    /// Sets the layout the file's metadata carries under [`LAYOUT_KEY`].
    pub fn layout(&mut self, layout: serde_json::Value) {
        self.layout = Some(layout);
    }

    /// Adds an f32 tensor of `shape`.
    pub fn f32(&mut self, name: &str, shape: &[usize], data: &[f32]) {
        let bytes = data.iter().flat_map(|v| v.to_le_bytes()).collect();
        self.entries.push((name.into(), Dtype::F32, shape.to_vec(), bytes));
    }

    /// Adds an f64 vector.
    pub fn f64(&mut self, name: &str, data: &[f64]) {
        let bytes = data.iter().flat_map(|v| v.to_le_bytes()).collect();
        self.entries.push((name.into(), Dtype::F64, vec![data.len()], bytes));
    }

    /// Adds a u32 vector.
    pub fn u32(&mut self, name: &str, data: &[u32]) {
        let bytes = data.iter().flat_map(|v| v.to_le_bytes()).collect();
        self.entries.push((name.into(), Dtype::U32, vec![data.len()], bytes));
    }

    /// Adds a u8 tensor of `shape`.
    pub fn u8(&mut self, name: &str, shape: &[usize], data: &[u8]) {
        self.entries.push((name.into(), Dtype::U8, shape.to_vec(), data.to_vec()));
    }

    /// Writes the set to `path`, zstd-compressed when `compress`.
    pub fn write(&self, path: &Path, compress: bool) -> Result<(), LearnError> {
        let views = self
            .entries
            .iter()
            .map(|(n, d, s, b)| Ok((n.clone(), TensorView::new(*d, s.clone(), b).map_err(|e| err(path, e))?)))
            .collect::<Result<Vec<_>, LearnError>>()?;
        let metadata = self.layout.as_ref().map(|l| std::collections::HashMap::from([(LAYOUT_KEY.to_string(), l.to_string())]));
        let bytes = safetensors::serialize(views, metadata).map_err(|e| err(path, e))?;
        let bytes = if compress { zstd::encode_all(&bytes[..], 3).map_err(|e| err(path, e))? } else { bytes };
        std::fs::write(path, bytes).map_err(|e| err(path, e))
    }
}

/// A safetensors file read back into memory.
#[derive(Debug)]
pub struct Loaded {
    path: std::path::PathBuf,
    bytes: Vec<u8>,
}

impl Loaded {
    /// Reads `path` (zstd-decompressing when `compressed`).
    pub fn read(path: &Path, compressed: bool) -> Result<Loaded, LearnError> {
        let raw = std::fs::read(path).map_err(|e| err(path, e))?;
        let bytes = if compressed { zstd::decode_all(&raw[..]).map_err(|e| err(path, e))? } else { raw };
        SafeTensors::deserialize(&bytes).map_err(|e| err(path, e))?;
        Ok(Loaded { path: path.to_path_buf(), bytes })
    }

    fn raw(&self, name: &str, dtype: Dtype) -> Result<Vec<u8>, LearnError> {
        let st = SafeTensors::deserialize(&self.bytes).map_err(|e| err(&self.path, e))?;
        let t = st.tensor(name).map_err(|e| err(&self.path, format!("tensor `{name}`: {e}")))?;
        if t.dtype() != dtype {
            return Err(err(&self.path, format!("tensor `{name}` is {:?}, expected {dtype:?}", t.dtype())));
        }
        Ok(t.data().to_vec())
    }

    /// The layout the file carries under [`LAYOUT_KEY`] (None: a file written without one).
    pub fn layout(&self) -> Result<Option<serde_json::Value>, LearnError> {
        let (_, meta) = SafeTensors::read_metadata(&self.bytes).map_err(|e| err(&self.path, e))?;
        match meta.metadata().as_ref().and_then(|m| m.get(LAYOUT_KEY)) {
            None => Ok(None),
            Some(text) => serde_json::from_str(text).map(Some).map_err(|e| err(&self.path, format!("metadata `{LAYOUT_KEY}`: {e}"))),
        }
    }

    /// An f32 tensor, flattened.
    pub fn f32(&self, name: &str) -> Result<Vec<f32>, LearnError> {
        Ok(self.raw(name, Dtype::F32)?.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect())
    }

    /// An f64 vector.
    pub fn f64(&self, name: &str) -> Result<Vec<f64>, LearnError> {
        Ok(self
            .raw(name, Dtype::F64)?
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes([c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]]))
            .collect())
    }

    /// A u32 vector.
    pub fn u32(&self, name: &str) -> Result<Vec<u32>, LearnError> {
        Ok(self.raw(name, Dtype::U32)?.chunks_exact(4).map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect())
    }

    /// A u8 tensor, flattened.
    pub fn u8(&self, name: &str) -> Result<Vec<u8>, LearnError> {
        self.raw(name, Dtype::U8)
    }

    /// The error of an inconsistent file, naming it.
    pub fn invalid(&self, message: impl std::fmt::Display) -> LearnError {
        err(&self.path, message)
    }
}

/// Writes `meta` as pretty JSON to `dir/agent.json`, creating `dir`.
pub fn write_meta<T: serde::Serialize>(dir: &Path, meta: &T) -> Result<(), LearnError> {
    std::fs::create_dir_all(dir).map_err(|e| err(dir, e))?;
    let path = dir.join(META_FILE);
    let text = serde_json::to_string_pretty(meta).map_err(|e| err(&path, e))?;
    std::fs::write(&path, text).map_err(|e| err(&path, e))
}

/// Reads `dir/agent.json` as `T`.
pub fn read_meta<T: serde::de::DeserializeOwned>(dir: &Path) -> Result<T, LearnError> {
    let path = dir.join(META_FILE);
    let text = std::fs::read_to_string(&path).map_err(|e| err(&path, e))?;
    serde_json::from_str(&text).map_err(|e| err(&path, e))
}

/// Checks that the checkpoint in `dir` is of the stage's method (`same_kind`) and holds its
/// parameters `typed`: `written`, as read and untyped, compared with `typed` both as JSON text
/// read back, so that a number compares by the text it was written as (the f32 0.001, not the
/// f64 it widens to). What a learner's `resume` checks before it restores.
pub fn check_resumed<T: serde::Serialize>(dir: &Path, same_kind: bool, typed: &T, written: &serde_json::Value) -> Result<(), LearnError> {
    let same = serde_json::to_string(typed).ok().and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok()).is_some_and(|t| &t == written);
    if same_kind && same {
        Ok(())
    } else {
        Err(invalid(dir, "the checkpoint holds another method or other parameters than the stage's"))
    }
}

/// A checkpoint error for `path` with `message` (for the agents' consistency checks).
pub fn invalid(path: &Path, message: impl std::fmt::Display) -> LearnError {
    err(path, message)
}
