//! Byte-exact checkpoints: the whole [`DemState`] (particles, neighbour list with tangential
//! histories, wall histories, last forces, counters) serialised with bincode, so that a run restarted
//! from a checkpoint continues bit-identically to an uninterrupted one.

use crate::world::{DemParams, DemState};
use serde::{Deserialize, Serialize};

const MAGIC: &str = "jamflow-dem-checkpoint-v3";

#[derive(Serialize, Deserialize)]
struct Checkpoint {
    magic: String,
    params: DemParams,
    state: DemState,
}

#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    #[error("not a jamflow DEM checkpoint (or written by an incompatible version)")]
    BadMagic,
    #[error("checkpoint could not be decoded: {0}")]
    Decode(String),
    #[error("checkpoint was written with different DEM parameters than the case now gives ({0})")]
    ParamsMismatch(String),
}

/// Encode parameters and state.
pub fn encode(params: &DemParams, state: &DemState) -> Vec<u8> {
    let c = Checkpoint {
        magic: MAGIC.to_string(),
        params: params.clone(),
        state: state.clone(),
    };
    bincode::serialize(&c).expect("checkpoint serialisation cannot fail")
}

/// Decode a checkpoint; when `expect` is given, the stored parameters must equal it.
pub fn decode(
    bytes: &[u8],
    expect: Option<&DemParams>,
) -> Result<(DemParams, DemState), CheckpointError> {
    let c: Checkpoint = bincode::deserialize(bytes).map_err(|e| {
        if bytes.len() < 8 {
            CheckpointError::BadMagic
        } else {
            CheckpointError::Decode(e.to_string())
        }
    })?;
    if c.magic != MAGIC {
        return Err(CheckpointError::BadMagic);
    }
    if let Some(p) = expect {
        if p != &c.params {
            let what = if p.dt != c.params.dt {
                format!("dt {} vs {}", c.params.dt, p.dt)
            } else if p.bx != c.params.bx {
                "domain".to_string()
            } else if p.walls != c.params.walls {
                "walls".to_string()
            } else {
                "skin, gravity or limits".to_string()
            };
            return Err(CheckpointError::ParamsMismatch(what));
        }
    }
    Ok((c.params, c.state))
}

/// Bitwise digest of a state's particle data (positions, velocities, angular velocities, forces,
/// torques, histories), for determinism checks.
pub fn state_digest(state: &DemState) -> u64 {
    // FNV-1a over the IEEE bits, in index order
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |x: f64| {
        for b in x.to_bits().to_le_bytes() {
            h ^= b as u64;
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    };
    let p = &state.p;
    for i in 0..p.len() {
        for a in 0..3 {
            eat(p.x[i][a]);
            eat(p.v[i][a]);
            eat(p.omega[i][a]);
            eat(p.f[i][a]);
            eat(p.torque[i][a]);
        }
        eat(p.id[i] as f64);
    }
    for s in &state.nl.shear {
        for a in 0..3 {
            eat(s[a]);
        }
    }
    for s in &state.wall_shear {
        for a in 0..3 {
            eat(s[a]);
        }
    }
    h
}
