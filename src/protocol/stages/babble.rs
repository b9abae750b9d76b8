//! The `babble` stage of the paper's runner; keyed by this file and the shared stage code.

use super::files::bench_of;
use crate::learn::replay::StoreNames;
use crate::protocol::{BabbleParams, ProtocolError, run};
use crate::rng::StageRng;
use std::path::Path;

/// The code of `babble` stages alone, beside the shared stage code: a new stage kind, in a file
/// of its own, re-keys no stage of the others.
pub const COMPONENT: crate::fingerprint::Component =
    crate::fingerprint::Component { name: "protocol/babble", sources: &[file!()], crates: &[] };

pub(crate) fn babble(p: &BabbleParams, out_dir: &Path, rng: &mut StageRng) -> Result<(), ProtocolError> {
    let cfg = bench_of(&p.place)?;
    let mut env = cfg.env()?;
    env.set_task(0)?;
    let log = run::babble(env.as_mut(), p.steps, p.truncation, rng)?;
    log.save(&out_dir.join("transitions.safetensors.zst"), StoreNames::BABBLE)?;
    Ok(())
}
