//! The `init` stage of the paper's runner; keyed by this file and the shared stage code.

use super::files::{bench_of, input, method_config, save_agent};
use crate::learn::{self, replay::{Store, StoreNames}};
use crate::protocol::{InitParams, ProtocolError, StageInput, StageKind};
use crate::rng::StageRng;
use std::path::Path;

/// The code of `init` stages alone, beside the shared stage code: a new stage kind, in a file
/// of its own, re-keys no stage of the others.
pub const COMPONENT: crate::fingerprint::Component =
    crate::fingerprint::Component { name: "protocol/init", sources: &[file!()], crates: &[] };

pub(crate) fn init(p: &InitParams, inputs: &[StageInput], out_dir: &Path, rng: &mut StageRng) -> Result<(), ProtocolError> {
    let cfg = bench_of(&p.place)?;
    let env = cfg.env()?;
    let method = method_config(&p.method)?;
    let mut agent = learn::make_agent(&method, env.obs_shape().len(), env.n_actions(), rng)?;
    if method.babble_steps().is_some() {
        let path = input(inputs, StageKind::Babble, "init")?.join("transitions.safetensors.zst");
        agent.babble(&Store::load(&path, StoreNames::BABBLE)?, rng)?;
    }
    save_agent(agent.as_ref(), env.obs_shape(), out_dir, false)
}
