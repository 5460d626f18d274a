//! Policy files: `theta` together with the [`RouterMdp`] that gives it
//! meaning (features, actions, decision period, discount), as versioned
//! JSON with a checksum of everything in it (version 3; versions 1 and 2
//! still load). A version 3 file may name a learner-statistics file beside
//! it ([`super::statistics`]) with that file's checksum: what a learner
//! needs to continue learning from the policy without forgetting.
//!
//! Floats are written by `serde_json` in their shortest round-trip form and
//! read back with correct rounding, so a saved policy loads bit for bit.

use super::features::{Axis, RbfGrid};
use super::learner::LearnerState;
use super::{Reference, RouterMdp, STATE_DIM, VelocityFrame, statistics};
use crate::fsio::{read_input, write_atomic};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The `format` field of every policy file.
pub const FORMAT: &str = "skyrelay-lspi-policy";
/// The file version this build writes; it also reads versions 1 and 2.
pub const VERSION: u64 = 3;

/// The trained policy shipped with skyrelay (`policies/lspi-router.json`),
/// flown when `controller = "lspi"` names no policy.
const BUILTIN_JSON: &str = include_str!("../../../../policies/lspi-router.json");
/// Its learner statistics (`policies/lspi-router.stats`).
const BUILTIN_STATS: &[u8] = include_bytes!("../../../../policies/lspi-router.stats");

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
    /// The shield's margin when the policy learned with the shield (then
    /// its Q-function is that of the shielded policy, and it is flown
    /// shielded by default); absent when it learned without.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shield_margin: Option<f64>,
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
    /// Where its learner statistics are, when it has them (read by
    /// [`Policy::learner_state`] only when learning on).
    pub statistics: Option<StatisticsLink>,
}

/// A policy's learner-statistics file, as its policy file names it.
#[derive(Debug, Clone, PartialEq)]
pub struct StatisticsLink {
    /// Its [`checksum_of`] (of the whole file).
    pub checksum: String,
    /// Its size in bytes.
    pub bytes: u64,
    /// Samples in the statistics (for the record).
    pub samples: u64,
    /// Where to read it.
    pub location: StatisticsLocation,
}

/// Where a [`StatisticsLink`] points.
#[derive(Debug, Clone, PartialEq)]
pub enum StatisticsLocation {
    /// Inside the binary (the shipped policy's).
    Builtin,
    /// A file: the name in the policy file, beside the policy file.
    File(PathBuf),
}

/// `statistics` in a policy file.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct StatisticsField {
    /// A file name, in the policy file's directory.
    file: String,
    bytes: u64,
    samples: u64,
    checksum: String,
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
    /// Learning on was asked from a policy without learner statistics.
    #[error(
        "the policy has no learner statistics (written by skyrelay before policy version 3, or saved without them): \
         learning on from it would restart its least-squares problem and forget what it learned; fly it frozen \
         (learn = false), or train a policy with this version"
    )]
    NoStatistics,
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
    /// The team's reference point; absent means the centroid (files
    /// before it, and centroid policies, which stay as they were).
    #[serde(default, skip_serializing_if = "is_centroid")]
    reference: Reference,
    /// One axis per state dimension: `e_x, e_y, w_x, w_y`.
    features: Vec<Axis>,
    theta: Vec<f64>,
    /// `fnv1a64:` and 16 hex digits: in version 2 over the file's JSON with
    /// this field empty (every field is covered), in version 1 over the
    /// little-endian bits of `theta`.
    checksum: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    training: Option<TrainingInfo>,
    /// Version 3: the learner-statistics file beside it, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    statistics: Option<StatisticsField>,
}

fn is_centroid(r: &Reference) -> bool {
    *r == Reference::Centroid
}

/// The learner-statistics file of the policy file `path`: beside it, with
/// the extension `.stats` (`lspi-router.json` -> `lspi-router.stats`).
pub fn statistics_path(path: &Path) -> PathBuf {
    path.with_extension("stats")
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

/// The checksum of a policy's weights (FNV-1a of the little-endian bytes
/// of each `theta` value; version 1's file checksum): what a run's
/// provenance records of the policy it flew, whatever file held it.
pub fn theta_checksum(theta: &[f64]) -> String {
    fnv1a64(theta.iter().flat_map(|t| t.to_bits().to_le_bytes()))
}

fn checksum_v1(theta: &[f64]) -> String {
    theta_checksum(theta)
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
            let mut p = Policy::from_json(BUILTIN_JSON, Path::new("policies/lspi-router.json"))
                .expect("the shipped policy is valid (tested)");
            if let Some(link) = &mut p.statistics {
                link.location = StatisticsLocation::Builtin;
            }
            p
        })
    }

    /// The learner statistics this policy was saved with: what learning on
    /// from it continues. Refused when it has none (a policy of an older
    /// version, or saved without them), when the file is missing, or when
    /// it is not the file the policy names (checksum) or does not fit the
    /// policy's features.
    pub fn learner_state(&self) -> Result<LearnerState, PolicyError> {
        let Some(link) = &self.statistics else {
            return Err(PolicyError::NoStatistics);
        };
        let (bytes, path) = match &link.location {
            StatisticsLocation::Builtin => (BUILTIN_STATS.to_vec(), PathBuf::from("policies/lspi-router.stats")),
            StatisticsLocation::File(path) => (
                read_input(path, MAX_STATISTICS_BYTES)
                    .map_err(|error| PolicyError::Io { path: path.clone(), error })?,
                path.clone(),
            ),
        };
        let invalid = |message: String| PolicyError::Invalid { path: path.clone(), message };
        let sum = checksum_of(&bytes);
        if sum != link.checksum || bytes.len() as u64 != link.bytes {
            return Err(invalid(format!(
                "not the statistics its policy names ({} bytes, checksum {sum}; the policy says {} bytes, {}): \
                 written by another training, or damaged",
                bytes.len(),
                link.bytes,
                link.checksum
            )));
        }
        let state = statistics::decode(&bytes, MAX_FEATURES).map_err(invalid)?;
        if state.n_basis != self.mdp.grid.len() || state.n_actions != self.mdp.n_actions() {
            return Err(invalid(format!(
                "statistics of {} RBFs x {} actions, the policy has {} x {}",
                state.n_basis,
                state.n_actions,
                self.mdp.grid.len(),
                self.mdp.n_actions()
            )));
        }
        Ok(state)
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
            Some(1..=VERSION) => {}
            Some(v) => {
                return Err(invalid(format!("policy file version {v}, this build reads versions 1 to {VERSION}")));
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
            reference: file.reference,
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
        let statistics = match file.statistics {
            None => None,
            Some(_) if file.version < 3 => {
                return Err(invalid(format!("\"statistics\" in a version {} file, expected version 3", file.version)));
            }
            Some(s) => {
                // A plain file name: the statistics live beside the policy.
                let mut parts = Path::new(&s.file).components();
                if !matches!((parts.next(), parts.next()), (Some(std::path::Component::Normal(_)), None)) {
                    return Err(invalid(format!(
                        "statistics file {:?}: expected a file name beside the policy, without directories",
                        s.file
                    )));
                }
                let location = StatisticsLocation::File(path.parent().unwrap_or(Path::new("")).join(&s.file));
                Some(StatisticsLink { checksum: s.checksum, bytes: s.bytes, samples: s.samples, location })
            }
        };
        Ok(Policy { mdp, theta: file.theta, training: file.training, statistics })
    }

    /// The policy as JSON text (ending in a newline), naming its
    /// statistics as the file `stats_file` beside it when it has a link.
    fn json_with(&self, stats_file: Option<&str>) -> String {
        let file = PolicyFile {
            format: FORMAT.into(),
            version: VERSION,
            decision_period: self.mdp.decision_period,
            accel: self.mdp.accel,
            levels: self.mdp.levels as u64,
            velocity: self.mdp.velocity.name().into(),
            gamma: self.mdp.gamma,
            mirror: self.mdp.mirror,
            reference: self.mdp.reference,
            features: self.mdp.grid.axes().to_vec(),
            theta: self.theta.clone(),
            checksum: String::new(),
            training: self.training.clone(),
            statistics: self.statistics.as_ref().zip(stats_file).map(|(s, file)| StatisticsField {
                file: file.to_string(),
                bytes: s.bytes,
                samples: s.samples,
                checksum: s.checksum.clone(),
            }),
        };
        let file = PolicyFile { checksum: checksum_v2(&file), ..file };
        let mut text = serde_json::to_string_pretty(&file).expect("a policy serialises");
        text.push('\n');
        text
    }

    /// The policy as JSON text (ending in a newline), without statistics.
    pub fn to_json(&self) -> String {
        self.json_with(None)
    }

    /// Writes the policy to `path` atomically (a temporary file renamed into
    /// place) and, with `state`, its learner statistics first to
    /// [`statistics_path`]`(path)`, named in the policy with their checksum:
    /// a crash between the two leaves a policy that refuses the statistics
    /// beside it, never a policy with statistics of another training.
    /// Refuses to replace an existing file unless `overwrite`. Afterwards
    /// `self` links to the statistics written (or to none).
    pub fn save(&mut self, path: &Path, overwrite: bool, state: Option<&LearnerState>) -> Result<(), PolicyError> {
        let stats_path = statistics_path(path);
        let targets: &[&Path] = if state.is_some() { &[path, &stats_path] } else { &[path] };
        for p in targets {
            if !overwrite && p.exists() {
                return Err(PolicyError::Invalid {
                    path: p.to_path_buf(),
                    message: "exists; pass --force to overwrite it, or choose another path".into(),
                });
            }
        }
        self.statistics = None;
        if let Some(state) = state {
            let bytes = statistics::encode(state);
            write_atomic(&stats_path, &bytes)
                .map_err(|e| PolicyError::Io { path: stats_path.clone(), error: e.error })?;
            self.statistics = Some(StatisticsLink {
                checksum: checksum_of(&bytes),
                bytes: bytes.len() as u64,
                samples: state.samples,
                location: StatisticsLocation::File(stats_path.clone()),
            });
        }
        let name = stats_path.file_name().map(|n| n.to_string_lossy().into_owned());
        let text = self.json_with(name.as_deref());
        write_atomic(path, text.as_bytes()).map_err(|e| PolicyError::Io { path: path.to_path_buf(), error: e.error })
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
/// The largest learner-statistics file read: two `m x m` matrices of
/// [`MAX_FEATURES`] (268 MB) and a little more.
pub const MAX_STATISTICS_BYTES: u64 = 2 * 8 * (MAX_FEATURES as u64).pow(2) + (1 << 20);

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
        Policy { mdp, theta, training: None, statistics: None }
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
        assert!(err(&text.replace("\"version\": 3", "\"version\": 4")).contains("version 4"));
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
    fn the_reference_point_round_trips_and_centroid_files_do_not_name_it() {
        let p = sample();
        assert!(!p.to_json().contains("reference"), "centroid policies keep their old text and checksum");
        let mec = Policy { mdp: RouterMdp { reference: Reference::Mec, ..p.mdp.clone() }, ..p };
        let text = mec.to_json();
        assert!(text.contains("\"reference\": \"mec\""));
        assert_eq!(Policy::from_json(&text, Path::new("m.json")).unwrap(), mec);
    }

    #[test]
    fn builtin_policy_is_valid() {
        let p = Policy::builtin();
        assert_eq!(p.theta.len(), p.mdp.n_features());
        assert!(p.training.is_some());
        // Its statistics are embedded, and continue its training.
        let link = p.statistics.as_ref().expect("the shipped policy has statistics");
        assert_eq!(link.location, StatisticsLocation::Builtin);
        let state = p.learner_state().unwrap();
        assert_eq!((state.samples, state.transitions), (link.samples, p.training.as_ref().unwrap().transitions));
    }
}
