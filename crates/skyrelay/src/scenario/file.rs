//! The scenario file as written (docs/model.md §7): plain structs that mirror
//! the TOML layout, every value kept with its byte span so that validation
//! can point at the offending line and column. Nothing here is checked beyond
//! TOML syntax, types and unknown keys; validation turns it into a
//! [`super::Scenario`].

use crate::integrate::Method;
use crate::lspi::VelocityFrame;
use crate::lspi::learner::Solver;
use crate::sensor::AdvanceRule;
use serde::Deserialize;
use std::collections::BTreeMap;
use toml::Spanned;

/// A value with its location in the file.
pub type S<T> = Spanned<T>;

/// The whole file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    pub scenario: S<ScenarioTable>,
    pub workspace: S<WorkspaceTable>,
    pub base_station: S<BaseStationTable>,
    #[serde(default)]
    pub obstacle: Vec<S<ShapeTable>>,
    #[serde(default)]
    pub target: Vec<S<ShapeTable>>,
    pub sensors: S<SensorsTable>,
    #[serde(default)]
    pub sensor: Vec<S<SensorTable>>,
    /// `[router]` (one) or `[[router]]` (1 to 16).
    pub router: S<RouterTables>,
    pub comms: Option<S<CommsTable>>,
    pub reward: Option<S<RewardTable>>,
    pub integrator: Option<S<IntegratorTable>>,
}

/// `[router]` or `[[router]]`: one table or an array of them.
#[derive(Debug)]
pub enum RouterTables {
    /// `[router]`.
    One(Box<RouterTable>),
    /// `[[router]]`.
    Many(Vec<S<RouterTable>>),
}

impl<'de> Deserialize<'de> for RouterTables {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = RouterTables;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("a [router] table or [[router]] tables")
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(self, map: A) -> Result<RouterTables, A::Error> {
                let table = RouterTable::deserialize(serde::de::value::MapAccessDeserializer::new(map))?;
                Ok(RouterTables::One(Box::new(table)))
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(self, seq: A) -> Result<RouterTables, A::Error> {
                Vec::deserialize(serde::de::value::SeqAccessDeserializer::new(seq)).map(RouterTables::Many)
            }
        }
        d.deserialize_any(V)
    }
}

/// `[comms]`: links and the network graph (docs/network.md).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CommsTable {
    pub model: Option<S<CommsModelName>>,
    pub line_of_sight: Option<S<bool>>,
    pub sensor_height: Option<S<f64>>,
    pub router_range: Option<S<f64>>,
    pub base_link: Option<S<BaseLinkName>>,
    pub base_range: Option<S<f64>>,
    pub path_loss: Option<S<PathLossTable>>,
}

/// `[comms] model`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CommsModelName {
    Disk,
    PathLoss,
}

/// `[comms] base_link`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BaseLinkName {
    Always,
    Range,
}

/// `[comms.path_loss]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PathLossTable {
    pub tx_power_dbm: Option<S<f64>>,
    pub ref_loss_db: Option<S<f64>>,
    pub exponent: Option<S<f64>>,
    pub obstacle_loss_db: Option<S<f64>>,
    pub sensitivity_dbm: Option<S<f64>>,
    pub fade_margin_db: Option<S<f64>>,
}

/// `[scenario]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioTable {
    pub name: Option<S<String>>,
    pub duration: S<f64>,
    pub dt: S<f64>,
    pub seed: Option<S<Seed>>,
    pub stop_when_done: Option<bool>,
    pub allow_unreachable: Option<bool>,
}

/// `seed`: any TOML integer, wider than the range allowed, so that one just
/// outside it (`0xffffffffffffffff`) gets the range in its message rather
/// than a type error.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Seed(pub i128);

impl<'de> Deserialize<'de> for Seed {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl serde::de::Visitor<'_> for V {
            type Value = Seed;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("an integer in [0, 2^63 - 1]")
            }
            fn visit_i64<E>(self, v: i64) -> Result<Seed, E> {
                Ok(Seed(i128::from(v)))
            }
            fn visit_u64<E>(self, v: u64) -> Result<Seed, E> {
                Ok(Seed(i128::from(v)))
            }
        }
        d.deserialize_i64(V)
    }
}

/// `[workspace]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WorkspaceTable {
    pub min: S<[f64; 3]>,
    pub max: S<[f64; 3]>,
    pub walls: Option<bool>,
}

/// `[base_station]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BaseStationTable {
    pub position: S<[f64; 3]>,
}

/// The footprint kinds of `[[obstacle]]` and `[[target]]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ShapeKind {
    Box,
    Circle,
    Polygon,
}

/// `[[obstacle]]` or `[[target]]`: every key of every shape is optional here;
/// validation checks that the shape has exactly the keys it needs.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShapeTable {
    pub shape: S<ShapeKind>,
    pub center: Option<S<[f64; 2]>>,
    pub size: Option<S<[f64; 2]>>,
    pub yaw: Option<S<f64>>,
    pub radius: Option<S<f64>>,
    pub vertices: Option<S<Vec<[f64; 2]>>>,
    pub height: Option<S<f64>>,
    /// Targets only: the reference points `o1`, `o2`.
    pub points: Option<S<[[f64; 2]; 2]>>,
    /// Targets only: the sensor group that pursues it.
    pub group: Option<S<String>>,
}

/// `[sensors]`: parameters shared by every mobile sensor.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorsTable {
    pub d_sens: S<f64>,
    pub d_col: S<f64>,
    pub d_obj: S<f64>,
    pub beta: S<[f64; 3]>,
    pub k0: S<f64>,
    pub k1: S<f64>,
    pub body_radius: S<f64>,
    pub fov: Option<S<FovTable>>,
    pub advance: Option<S<AdvanceRule>>,
    pub v_max: Option<S<f64>>,
    pub a_max: Option<S<f64>>,
    pub omega_max: Option<S<f64>>,
    pub cohesion_radius: Option<S<f64>>,
    pub guidance: Option<S<crate::sensor::GuidanceMode>>,
    pub roadmap: Option<S<RoadmapTable>>,
}

/// `roadmap = { ... }` or `[sensors.roadmap]`: the guide's parameters
/// (docs/guidance.md).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RoadmapTable {
    pub margin: Option<S<f64>>,
    pub resolution: Option<S<f64>>,
    pub update_period: Option<S<f64>>,
    pub lookahead: Option<S<f64>>,
    pub stall_time: Option<S<f64>>,
    pub stall_progress: Option<S<f64>>,
}

/// `fov = { range, half_angle }`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FovTable {
    pub range: Option<S<f64>>,
    pub half_angle: Option<S<f64>>,
}

/// `[[sensor]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorTable {
    pub pose: S<[f64; 3]>,
    pub speed: Option<S<f64>>,
    pub group: Option<S<String>>,
}

/// A built-in router's table of gains, `{ key = value, ... }`; its keys
/// are checked against [`crate::router::registry::RouterSpec::gain_keys`].
pub type GainTable = BTreeMap<String, S<f64>>;

/// `[router]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RouterTable {
    pub position: S<[f64; 3]>,
    pub velocity: Option<S<[f64; 3]>>,
    pub coverage_radius: S<f64>,
    /// One of [`crate::router::registry::RouterSpec::NAMES`].
    pub controller: Option<S<String>>,
    pub potential: Option<S<GainTable>>,
    pub centroid: Option<S<GainTable>>,
    pub mec: Option<S<GainTable>>,
    pub lambda2: Option<S<GainTable>>,
    pub lspi: Option<S<LspiTable>>,
    /// The sensor group it serves.
    pub group: Option<S<String>>,
}

impl RouterTable {
    /// The gain table of the built-in router `name`, if the file has one.
    pub fn gain_table(&self, name: &str) -> Option<&S<GainTable>> {
        match name {
            "potential" => self.potential.as_ref(),
            "centroid" => self.centroid.as_ref(),
            "mec" => self.mec.as_ref(),
            "lambda2" => self.lambda2.as_ref(),
            _ => None,
        }
    }
}

/// `lspi = { ... }` or `[router.lspi]`: the learning router (docs/lspi.md).
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LspiTable {
    pub policy: Option<S<String>>,
    pub learn: Option<S<bool>>,
    pub decision_period: Option<S<f64>>,
    pub accel: Option<S<f64>>,
    pub levels: Option<S<i64>>,
    pub velocity: Option<S<VelocityFrame>>,
    pub mirror: Option<S<bool>>,
    pub reference: Option<S<crate::lspi::Reference>>,
    pub centres: Option<S<Vec<Vec<f64>>>>,
    pub widths: Option<S<Vec<f64>>>,
    pub gamma: Option<S<f64>>,
    pub k_theta: Option<S<i64>>,
    pub beta_gamma: Option<S<f64>>,
    pub epsilon: Option<S<EpsilonTable>>,
    pub solver: Option<S<Solver>>,
    pub forgetting: Option<S<f64>>,
    pub shield: Option<S<bool>>,
    pub shield_margin: Option<S<f64>>,
}

/// `epsilon = { start, min, decay }`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EpsilonTable {
    pub start: Option<S<f64>>,
    pub min: Option<S<f64>>,
    pub decay: Option<S<f64>>,
}

/// A learner configuration file for `skyrelay train --config`: one `[lspi]`
/// table with the keys of `[router.lspi]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LspiConfigFile {
    pub lspi: S<LspiTable>,
}

/// `[reward]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RewardTable {
    pub zeta: Option<S<f64>>,
    pub tau: Option<S<f64>>,
    pub weights: Option<S<[f64; 3]>>,
}

/// `[integrator]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IntegratorTable {
    pub method: Option<S<Method>>,
    pub rtol: Option<S<f64>>,
    pub atol: Option<S<f64>>,
}
