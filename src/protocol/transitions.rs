//! The babbling stage's output: transitions of the random policy, stored compactly.
//!
//! Observations are multiples of 1/255 (bench's 8-bit camera), so they are stored as `u8`
//! without loss. The file is a safetensors file (tensors `obs`, `next_obs` as u8 [N, L],
//! `action` as u32 [N], `reward` as f32 [N], `terminal` as u8 [N]) compressed with zstd, so a
//! Python user opens it with `zstd -d` and `safetensors.numpy.load_file`.

use safetensors::{Dtype, SafeTensors, tensor::TensorView};
use std::path::Path;

/// Transitions (o_t, a_t, r_t, o_{t+1}, done) with `u8` observations.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TransitionLog {
    /// Values per observation.
    pub obs_len: usize,
    /// Observations before the action, `obs_len` bytes each.
    pub obs: Vec<u8>,
    /// Observations after the action.
    pub next_obs: Vec<u8>,
    /// Actions taken.
    pub actions: Vec<u32>,
    /// Rewards received.
    pub rewards: Vec<f32>,
    /// 1 where `next_obs` is terminal.
    pub terminals: Vec<u8>,
}

/// Quantises an observation in [0, 1] to bytes (exact for multiples of 1/255).
pub fn quantise(obs: &[f32], out: &mut Vec<u8>) {
    out.extend(obs.iter().map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8));
}

/// The inverse of [`quantise`].
pub fn dequantise(bytes: &[u8], out: &mut [f32]) {
    for (o, b) in out.iter_mut().zip(bytes) {
        *o = *b as f32 / 255.0;
    }
}

/// Errors reading or writing a transition file.
#[derive(Debug, thiserror::Error)]
#[error("transitions file {path}: {message}")]
pub struct TransitionFileError {
    path: String,
    message: String,
}

impl TransitionLog {
    /// An empty log for observations of `obs_len` values.
    pub fn new(obs_len: usize) -> Self {
        TransitionLog { obs_len, ..Default::default() }
    }

    /// Number of transitions.
    pub fn len(&self) -> usize {
        self.actions.len()
    }

    /// True when no transition is stored.
    pub fn is_empty(&self) -> bool {
        self.actions.is_empty()
    }

    /// Appends one transition.
    pub fn push(&mut self, obs: &[f32], action: usize, reward: f32, next_obs: &[f32], terminal: bool) {
        quantise(obs, &mut self.obs);
        quantise(next_obs, &mut self.next_obs);
        self.actions.push(action as u32);
        self.rewards.push(reward);
        self.terminals.push(terminal as u8);
    }

    /// Writes the log to `path` (zstd-compressed safetensors).
    pub fn save(&self, path: &Path) -> Result<(), TransitionFileError> {
        let err = |message: String| TransitionFileError { path: path.display().to_string(), message };
        let n = self.len();
        let actions: Vec<u8> = self.actions.iter().flat_map(|a| a.to_le_bytes()).collect();
        let rewards: Vec<u8> = self.rewards.iter().flat_map(|r| r.to_le_bytes()).collect();
        fn view<'a>(dtype: Dtype, shape: Vec<usize>, data: &'a [u8]) -> Result<TensorView<'a>, String> {
            TensorView::new(dtype, shape, data).map_err(|e| e.to_string())
        }
        let tensors = vec![
            ("action", view(Dtype::U32, vec![n], &actions).map_err(err)?),
            ("next_obs", view(Dtype::U8, vec![n, self.obs_len], &self.next_obs).map_err(err)?),
            ("obs", view(Dtype::U8, vec![n, self.obs_len], &self.obs).map_err(err)?),
            ("reward", view(Dtype::F32, vec![n], &rewards).map_err(err)?),
            ("terminal", view(Dtype::U8, vec![n], &self.terminals).map_err(err)?),
        ];
        let bytes = safetensors::serialize(tensors, None).map_err(|e| err(e.to_string()))?;
        let compressed = zstd::encode_all(&bytes[..], 3).map_err(|e| err(e.to_string()))?;
        std::fs::write(path, compressed).map_err(|e| err(e.to_string()))
    }

    /// Reads a log written by [`TransitionLog::save`].
    pub fn load(path: &Path) -> Result<Self, TransitionFileError> {
        let err = |message: String| TransitionFileError { path: path.display().to_string(), message };
        let compressed = std::fs::read(path).map_err(|e| err(e.to_string()))?;
        let bytes = zstd::decode_all(&compressed[..]).map_err(|e| err(e.to_string()))?;
        let st = SafeTensors::deserialize(&bytes).map_err(|e| err(e.to_string()))?;
        let get = |name: &str, dtype: Dtype| {
            let t = st.tensor(name).map_err(|e| err(format!("tensor `{name}`: {e}")))?;
            if t.dtype() != dtype {
                return Err(err(format!("tensor `{name}` is {:?}, expected {dtype:?}", t.dtype())));
            }
            Ok(t)
        };
        let obs = get("obs", Dtype::U8)?;
        let obs_len = obs.shape().get(1).copied().unwrap_or(0);
        let log = TransitionLog {
            obs_len,
            obs: obs.data().to_vec(),
            next_obs: get("next_obs", Dtype::U8)?.data().to_vec(),
            actions: get("action", Dtype::U32)?
                .data()
                .chunks_exact(4)
                .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect(),
            rewards: get("reward", Dtype::F32)?
                .data()
                .chunks_exact(4)
                .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect(),
            terminals: get("terminal", Dtype::U8)?.data().to_vec(),
        };
        let n = log.actions.len();
        if log.obs.len() != n * obs_len
            || log.next_obs.len() != n * obs_len
            || log.rewards.len() != n
            || log.terminals.len() != n
        {
            return Err(err("tensor lengths disagree".into()));
        }
        Ok(log)
    }

    /// All observations as f32 (obs, next_obs), for handing to an agent.
    pub fn dequantised(&self) -> (Vec<f32>, Vec<f32>) {
        let mut obs = vec![0.0; self.obs.len()];
        let mut next = vec![0.0; self.next_obs.len()];
        dequantise(&self.obs, &mut obs);
        dequantise(&self.next_obs, &mut next);
        (obs, next)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn save_load_round_trip_is_exact() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.safetensors.zst");
        let mut log = TransitionLog::new(3);
        log.push(&[0.0, 1.0, 128.0 / 255.0], 2, -1.5, &[1.0 / 255.0, 0.0, 1.0], false);
        log.push(&[1.0, 1.0, 1.0], 0, 10.0, &[0.0, 0.0, 0.0], true);
        log.save(&path).unwrap();
        let back = TransitionLog::load(&path).unwrap();
        assert_eq!(back, log);
        let (obs, _) = back.dequantised();
        assert_eq!(obs[2], 128.0 / 255.0);
    }

    #[test]
    fn truncated_file_is_an_error_naming_it() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("bad.zst");
        std::fs::write(&path, b"not zstd").unwrap();
        let e = TransitionLog::load(&path).unwrap_err().to_string();
        assert!(e.contains("bad.zst"), "{e}");
    }
}
