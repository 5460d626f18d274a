//! The learner-statistics file: a [`LearnerState`] in a compact binary
//! layout beside its policy (docs/lspi.md, "Policy files"), so that
//! learning on from a policy continues its least-squares problem.
//!
//! Layout, all integers and floats little-endian, floats as their IEEE-754
//! bits (so a state reads back bit for bit):
//!
//! | offset | size | field |
//! |---|---|---|
//! | 0 | 8 | magic `SKYRLSTQ` |
//! | 8 | 4 | version (1) |
//! | 12 | 4 | flags: bit 0 set when `B^-1` follows `B` |
//! | 16 | 8 | `n_basis` |
//! | 24 | 8 | `n_actions` |
//! | 32 | 8 | samples |
//! | 40 | 8 | transitions |
//! | 48 | 8 | improvements |
//! | 56 | 8 | episodes |
//! | 64 | 8 m | `z` |
//! | 64 + 8 m | 8 m^2 | `B`, row-major |
//! | 64 + 8 m + 8 m^2 | 8 m^2 | `B^-1`, row-major, when flagged |
//!
//! with `m = n_basis n_actions`. The policy file names this file and holds
//! its checksum, so a statistics file of another training is refused.

use super::learner::LearnerState;

/// The first eight bytes of every statistics file.
pub const MAGIC: &[u8; 8] = b"SKYRLSTQ";
/// The layout version this build writes and reads.
pub const VERSION: u32 = 1;
const HEADER: usize = 64;

/// The file's bytes for `state`.
pub fn encode(state: &LearnerState) -> Vec<u8> {
    let m = state.len();
    let inverse = state.inverse.as_deref();
    let mut out = Vec::with_capacity(HEADER + 8 * (m + m * m * if inverse.is_some() { 2 } else { 1 }));
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&VERSION.to_le_bytes());
    out.extend_from_slice(&u32::from(inverse.is_some()).to_le_bytes());
    let counts = [state.n_basis as u64, state.n_actions as u64, state.samples, state.transitions, state.improvements];
    for n in counts.into_iter().chain([state.episodes]) {
        out.extend_from_slice(&n.to_le_bytes());
    }
    for block in [Some(&state.z[..]), Some(&state.b[..]), inverse].into_iter().flatten() {
        for x in block {
            out.extend_from_slice(&x.to_le_bytes());
        }
    }
    out
}

/// Reads a state back, checking the layout: magic, version, sizes that
/// fit (at most `max_features` features), the exact length, finite values.
pub fn decode(bytes: &[u8], max_features: usize) -> Result<LearnerState, String> {
    if bytes.len() < HEADER || &bytes[..8] != MAGIC {
        return Err("not a skyrelay learner-statistics file".into());
    }
    let u32_at = |i: usize| u32::from_le_bytes(bytes[i..i + 4].try_into().expect("4 bytes"));
    let u64_at = |i: usize| u64::from_le_bytes(bytes[i..i + 8].try_into().expect("8 bytes"));
    let version = u32_at(8);
    if version != VERSION {
        return Err(format!("statistics layout version {version}, this build reads version {VERSION}"));
    }
    let flags = u32_at(12);
    if flags > 1 {
        return Err(format!("unknown flags {flags:#x}"));
    }
    let (n_basis, n_actions) = (u64_at(16), u64_at(24));
    let m = n_basis.checked_mul(n_actions).filter(|&m| (1..=max_features as u64).contains(&m));
    let Some(m) = m.map(|m| m as usize) else {
        return Err(format!("{n_basis} x {n_actions} features, expected 1 to {max_features}"));
    };
    let matrices = if flags == 1 { 2 } else { 1 };
    let expected = HEADER + 8 * (m + matrices * m * m);
    if bytes.len() != expected {
        return Err(format!("{} bytes, expected {expected} for {m} features (truncated or padded)", bytes.len()));
    }
    let floats = |from: usize, count: usize| -> Result<Vec<f64>, String> {
        let out: Vec<f64> = bytes[from..from + 8 * count]
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
            .collect();
        match out.iter().position(|x| !x.is_finite()) {
            Some(i) => Err(format!("value {i} at byte {} is not finite", from + 8 * i)),
            None => Ok(out),
        }
    };
    let z = floats(HEADER, m)?;
    let b = floats(HEADER + 8 * m, m * m)?;
    let inverse = if flags == 1 { Some(floats(HEADER + 8 * (m + m * m), m * m)?) } else { None };
    Ok(LearnerState {
        n_basis: n_basis as usize,
        n_actions: n_actions as usize,
        b,
        inverse,
        z,
        samples: u64_at(32),
        transitions: u64_at(40),
        improvements: u64_at(48),
        episodes: u64_at(56),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(inverse: bool) -> LearnerState {
        let m = 6;
        let value = |i: usize| (i as f64 * 0.731).sin() / 3.0;
        LearnerState {
            n_basis: 3,
            n_actions: 2,
            b: (0..m * m).map(value).collect(),
            inverse: inverse.then(|| (0..m * m).map(|i| value(i + 7)).collect()),
            z: (0..m).map(|i| value(i + 99)).collect(),
            samples: 12,
            transitions: 11,
            improvements: 1,
            episodes: 2,
        }
    }

    #[test]
    fn round_trips_bit_for_bit() {
        for inverse in [true, false] {
            let s = sample(inverse);
            let bytes = encode(&s);
            assert_eq!(bytes.len(), HEADER + 8 * (6 + 36 * (1 + usize::from(inverse))));
            assert_eq!(decode(&bytes, 4096).unwrap(), s);
        }
    }

    #[test]
    fn refuses_damage() {
        let bytes = encode(&sample(true));
        assert!(decode(&bytes[..bytes.len() - 1], 4096).unwrap_err().contains("truncated"));
        assert!(decode(b"PK\x03\x04 not this", 4096).unwrap_err().contains("not a skyrelay"));
        let mut v = bytes.clone();
        v[8] = 9;
        assert!(decode(&v, 4096).unwrap_err().contains("version 9"));
        let mut v = bytes.clone();
        v[16..24].copy_from_slice(&u64::MAX.to_le_bytes());
        assert!(decode(&v, 4096).unwrap_err().contains("features"));
        let mut v = bytes;
        v[HEADER..HEADER + 8].copy_from_slice(&f64::NAN.to_le_bytes());
        assert!(decode(&v, 4096).unwrap_err().contains("not finite"));
    }
}
