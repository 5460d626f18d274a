//! Policy files: `theta` together with the [`RouterMdp`] that gives it
//! meaning (features, actions, decision period, discount), as versioned
//! JSON with a checksum of everything in it (version 2; version 1 files,
//! whose checksum covers `theta` only, still load).
//!
//! Floats are written by `serde_json` in their shortest round-trip form and
//! read back with correct rounding, so a saved policy loads bit for bit.

use super::features::{Axis, RbfGrid};
use super::{RouterMdp, STATE_DIM, VelocityFrame};
use crate::fsio::{read_input, write_atomic};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The `format` field of every policy file.
pub const FORMAT: &str = "skyrelay-lspi-policy";
/// The file version this build writes; it also reads version 1.
pub const VERSION: u64 = 2;

/// The trained policy shipped with skyrelay (`policies/lspi-router.json`),
/// flown when `controller = "lspi"` names no policy.
const BUILTIN_JSON: &str = include_str!("../../../../policies/lspi-router.json");

/// How a policy was trained, kept for the record (not needed to fly it).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainingInfo {
    /// Episodes run.
    pub episodes: u64,
    /// Distinct scenario files.
    pub scenarios: u64,
    /// Transitions learned from.
    pub transitions: u64,
    /// Policy improvements.
    pub improvements: u64,
    /// Exploration seed.
    pub seed: u64,
    /// `K_theta`.
    pub k_theta: u64,
    /// `beta_Gamma`.
    pub beta_gamma: f64,
    /// `[start, min, decay]` of the epsilon schedule.
    pub epsilon: [f64; 3],
    /// The checksum ([`checksum_of`]) of the learning curve written with
    /// this policy, so that a reader can tell the two belong together.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub curve: Option<String>,
}

/// A greedy policy: `theta` (length `m`) over the features of `mdp`.
#[derive(Debug, Clone, PartialEq)]
pub struct Policy {
    /// Features, actions, timing and discount.
    pub mdp: RouterMdp,
    /// `theta`, block per action (eq. 21).
    pub theta: Vec<f64>,
    /// How it was trained, when known.
    pub training: Option<TrainingInfo>,
}

/// Why a policy file was refused.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PolicyError {
    /// It could not be read or written.
    #[error("{}: {error}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's reason.
        error: std::io::Error,
    },
    /// It is not a valid policy file of this version.
    #[error("{}: {message}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}

/// The file layout.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct PolicyFile {
    format: String,
    version: u64,
    decision_period: f64,
    accel: f64,
    levels: u64,
    velocity: String,
    gamma: f64,
    mirror: bool,
    /// One axis per state dimension: `e_x, e_y, w_x, w_y`.
    features: Vec<Axis>,
    theta: Vec<f64>,
    /// `fnv1a64:` and 16 hex digits: in version 2 over the file's JSON with
    /// this field empty (every field is covered), in version 1 over the
    /// little-endian bits of `theta`.
    checksum: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    training: Option<TrainingInfo>,
}

/// FNV-1a, 64 bits, over `bytes`.
fn fnv1a64(bytes: impl IntoIterator<Item = u8>) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for byte in bytes {
        h ^= u64::from(byte);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("fnv1a64:{h:016x}")
}

/// The checksum policy files use (FNV-1a, 64 bits) of any bytes, e.g. a
/// learning curve's (see [`TrainingInfo::curve`]).
pub fn checksum_of(bytes: &[u8]) -> String {
    fnv1a64(bytes.iter().copied())
}

/// Version 1's checksum: the little-endian bytes of each `theta` value.
fn checksum_v1(theta: &[f64]) -> String {
    fnv1a64(theta.iter().flat_map(|t| t.to_bits().to_le_bytes()))
}

/// Version 2's checksum: the compact JSON of the whole file with an empty
/// `checksum` (floats in their shortest round-trip form, so a file read
/// back gives the same text).
fn checksum_v2(file: &PolicyFile) -> String {
    let blank = PolicyFile { checksum: String::new(), ..file.clone() };
    fnv1a64(serde_json::to_string(&blank).expect("a policy serialises").into_bytes())
}

impl Policy {
    /// The policy shipped with skyrelay.
    pub fn builtin() -> &'static Policy {
        static BUILTIN: OnceLock<Policy> = OnceLock::new();
        BUILTIN.get_or_init(|| {
            Policy::from_json(BUILTIN_JSON, Path::new("policies/lspi-router.json"))
                .expect("the shipped policy is valid (tested)")
        })
    }

    /// Reads and checks a policy file.
    pub fn load(path: &Path) -> Result<Policy, PolicyError> {
        let text =
            read_input(path, MAX_FILE_BYTES).map_err(|error| PolicyError::Io { path: path.to_path_buf(), error })?;
        let text = String::from_utf8(text)
            .map_err(|_| PolicyError::Invalid { path: path.to_path_buf(), message: "not UTF-8 text".into() })?;
        Policy::from_json(&text, path)
    }

    /// Parses and checks policy JSON; `path` names it in errors.
    pub fn from_json(text: &str, path: &Path) -> Result<Policy, PolicyError> {
        let invalid = |message: String| PolicyError::Invalid { path: path.to_path_buf(), message };
        let value: serde_json::Value =
            serde_json::from_str(text).map_err(|e| invalid(format!("not valid JSON: {e}")))?;
        if value.get("format").and_then(|f| f.as_str()) != Some(FORMAT) {
            return Err(invalid(format!("not a skyrelay policy file (expected \"format\": \"{FORMAT}\")")));
        }
        match value.get("version").and_then(|v| v.as_u64()) {
            Some(1 | VERSION) => {}
            Some(v) => {
                return Err(invalid(format!("policy file version {v}, this build reads versions 1 and {VERSION}")));
            }
            None => return Err(invalid("missing or malformed \"version\"".into())),
        }
        let file: PolicyFile = serde_json::from_value(value).map_err(|e| invalid(e.to_string()))?;
        // Integrity first: nothing of an edited or damaged file is used.
        let (sum, over) =
            if file.version == 1 { (checksum_v1(&file.theta), "theta") } else { (checksum_v2(&file), "the file") };
        if file.checksum != sum {
            return Err(invalid(format!(
                "checksum mismatch (file says {}, {over} gives {sum}): the file is corrupt or was edited",
                file.checksum
            )));
        }
        let velocity = match file.velocity.as_str() {
            "relative" => VelocityFrame::Relative,
            "absolute" => VelocityFrame::Absolute,
            other => return Err(invalid(format!("velocity \"{other}\", expected \"relative\" or \"absolute\""))),
        };
        if file.features.len() != STATE_DIM {
            return Err(invalid(format!("{} feature axes, expected {STATE_DIM}", file.features.len())));
        }
        let grid = RbfGrid::new(file.features).map_err(|e| invalid(e.to_string()))?;
        let mdp = RouterMdp {
            decision_period: file.decision_period,
            accel: file.accel,
            levels: usize::try_from(file.levels).unwrap_or(usize::MAX),
            velocity,
            grid,
            gamma: file.gamma,
            mirror: file.mirror,
        };
        check_mdp(&mdp).map_err(|e| invalid(e.to_string()))?;
        if file.theta.len() != mdp.n_features() {
            return Err(invalid(format!(
                "theta has {} values, expected {} ({} RBFs x {} actions)",
                file.theta.len(),
                mdp.n_features(),
                mdp.grid.len(),
                mdp.n_actions()
            )));
        }
        if let Some(i) = file.theta.iter().position(|t| !t.is_finite()) {
            return Err(invalid(format!("theta[{i}] is not finite")));
        }
        Ok(Policy { mdp, theta: file.theta, training: file.training })
    }

    /// The policy as JSON text (ending in a newline).
    pub fn to_json(&self) -> String {
        let file = PolicyFile {
            format: FORMAT.into(),
            version: VERSION,
            decision_period: self.mdp.decision_period,
            accel: self.mdp.accel,
            levels: self.mdp.levels as u64,
            velocity: self.mdp.velocity.name().into(),
            gamma: self.mdp.gamma,
            mirror: self.mdp.mirror,
            features: self.mdp.grid.axes().to_vec(),
            theta: self.theta.clone(),
            checksum: String::new(),
            training: self.training.clone(),
        };
        let file = PolicyFile { checksum: checksum_v2(&file), ..file };
        let mut text = serde_json::to_string_pretty(&file).expect("a policy serialises");
        text.push('\n');
        text
    }

    /// Writes the policy to `path` atomically (a temporary file renamed into
    /// place). Refuses to replace an existing file unless `overwrite`.
    pub fn save(&self, path: &Path, overwrite: bool) -> Result<(), PolicyError> {
        let io = |error| PolicyError::Io { path: path.to_path_buf(), error };
        if !overwrite && path.exists() {
            return Err(PolicyError::Invalid {
                path: path.to_path_buf(),
                message: "exists; pass --force to overwrite it, or choose another path".into(),
            });
        }
        write_atomic(path, self.to_json().as_bytes()).map_err(|e| io(e.error))
    }
}

/// Range checks of a [`RouterMdp`] read from a file (the scenario
/// validator makes the same checks with positions in the file).
pub fn check_mdp(mdp: &RouterMdp) -> Result<(), MdpError> {
    if !(mdp.decision_period.is_finite() && mdp.decision_period > 0.0) {
        return Err(MdpError::DecisionPeriod(mdp.decision_period));
    }
    if !(mdp.accel.is_finite() && mdp.accel > 0.0) {
        return Err(MdpError::Accel(mdp.accel));
    }
    if !(2..=MAX_LEVELS).contains(&mdp.levels) {
        return Err(MdpError::Levels(mdp.levels));
    }
    if !(0.0..1.0).contains(&mdp.gamma) {
        return Err(MdpError::Gamma(mdp.gamma));
    }
    if mdp.n_features() > MAX_FEATURES {
        return Err(MdpError::Features(mdp.n_features()));
    }
    Ok(())
}

/// Why a [`RouterMdp`] is out of range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum MdpError {
    /// Not a positive, finite time (s).
    #[error("decision_period must be > 0 s, got {0}")]
    DecisionPeriod(f64),
    /// Not a positive, finite acceleration (m/s^2).
    #[error("accel must be > 0 m/s^2, got {0}")]
    Accel(f64),
    /// Fewer than 2 or more than [`MAX_LEVELS`] levels.
    #[error("levels must be 2 to {MAX_LEVELS}, got {0}")]
    Levels(usize),
    /// Outside `[0, 1)`.
    #[error("gamma must be in [0, 1), got {0}")]
    Gamma(f64),
    /// More than [`MAX_FEATURES`] features.
    #[error("{0} features, at most {MAX_FEATURES} are supported")]
    Features(usize),
}

/// The largest policy file read (a policy of [`MAX_FEATURES`] is under
/// 200 KB).
pub const MAX_FILE_BYTES: u64 = 16 << 20;

/// Most acceleration levels per axis.
pub const MAX_LEVELS: usize = 9;
/// Most features `m`: a learner holds two `m x m` matrices, 268 MB at
/// this size.
pub const MAX_FEATURES: usize = 4096;

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Policy {
        let mdp = RouterMdp::defaults();
        let theta = (0..mdp.n_features()).map(|i| (i as f64 * 0.7311).sin() * 1e3 / 7.0).collect();
        Policy { mdp, theta, training: None }
    }

    #[test]
    fn round_trips_bit_for_bit() {
        let p = sample();
        let back = Policy::from_json(&p.to_json(), Path::new("x.json")).unwrap();
        assert_eq!(back, p);
        assert!(back.theta.iter().zip(&p.theta).all(|(a, b)| a.to_bits() == b.to_bits()));
    }

    #[test]
    fn refuses_corrupt_and_mismatched_files() {
        let text = sample().to_json();
        let err = |t: &str| Policy::from_json(t, Path::new("p.json")).unwrap_err().to_string();
        assert!(err(&text[..text.len() / 2]).contains("not valid JSON"));
        assert!(err(&text.replace("\"version\": 2", "\"version\": 3")).contains("version 3"));
        // Found by the robustness audit: in version 1 the checksum covered
        // theta only, so edited widths or gamma went unnoticed.
        assert!(err(&text.replace("\"width\": 0.25", "\"width\": 0.5")).contains("checksum mismatch"));
        assert!(err(&text.replace("\"gamma\": 0.99", "\"gamma\": 0.9")).contains("checksum mismatch"));
        assert!(err(&text.replace(FORMAT, "other")).contains("not a skyrelay policy"));
        assert!(err(&text.replace("\"levels\": 3", "\"levels\": 4")).contains("checksum mismatch"));
        // Version 1 files (checksum over theta) still load; their other
        // fields are still checked.
        let p = sample();
        let mut v1: serde_json::Value = serde_json::from_str(&text).unwrap();
        v1["version"] = 1.into();
        v1["checksum"] = checksum_v1(&p.theta).into();
        let v1_text = serde_json::to_string(&v1).unwrap();
        assert_eq!(Policy::from_json(&v1_text, Path::new("v1.json")).unwrap(), p);
        assert!(err(&v1_text.replace("\"levels\":3", "\"levels\":4")).contains("expected 1296"));
        // One digit of theta changed: the checksum catches it.
        let i = text.find("\"theta\": [").unwrap() + 20;
        let digit = text[i..].find(|c: char| c.is_ascii_digit() && c != '0').unwrap() + i;
        let mut bytes = text.clone().into_bytes();
        bytes[digit] = if bytes[digit] == b'9' { b'8' } else { bytes[digit] + 1 };
        assert!(err(std::str::from_utf8(&bytes).unwrap()).contains("checksum mismatch"));
    }

    #[test]
    fn builtin_policy_is_valid() {
        let p = Policy::builtin();
        assert_eq!(p.theta.len(), p.mdp.n_features());
        assert!(p.training.is_some());
    }
}
