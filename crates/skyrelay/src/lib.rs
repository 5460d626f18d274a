//! # skyrelay
//!
//! Simulation of a heterogeneous robot team that keeps its network connected,
//! after *Maintaining Robust Connectivity in Heterogeneous Robotic Networks*:
//! ground **mobile sensors** (unicycles, eq. 5) drive to a sequence of targets
//! among obstacles under an adaptive potential field (eqs. 7-14 with the gains
//! of Algorithm 1), while an aerial **mobile router** (a double integrator,
//! eq. 6) flies over them so that every sensor stays inside its coverage disk
//! (Definitions 3.1-3.3). `SPEC.md` fixes every equation; `docs/model.md`
//! explains our reading of the paper.
//!
//! The data flow follows the modules:
//!
//! ```text
//! scenario file --[scenario]--> Scenario --[world]--> agents + repellers
//!   each step [sim]: targets -> [control] sensors, router -> record -> [integrate]
//!   each row  --> [record::Recorder]: CSV, events, [metrics] summary, memory
//! ```
//!
//! - [`scenario`]: the TOML format, validation, defaults ([`Scenario`]).
//! - [`geometry`]: footprints, distances, closest points ([`geometry::Shape`]).
//! - [`world`]: agent states and typed indices.
//! - [`comms`]: coverage and connectivity.
//! - [`control`]: Algorithm 1 and the sensor law, the potential router.
//! - [`reward`]: eqs. (15)-(18).
//! - [`integrate`]: `exact`, `rk4`, `dopri5`.
//! - [`sim`]: the step pipeline ([`Simulation`]).
//! - [`record`], [`metrics`], [`output`]: what a run writes.
//! - [`scene`], [`rundir`]: the static world written beside the trajectory,
//!   and reading a run directory back (for plots and viewers).
//!
//! ## Quick start
//!
//! ```
//! use skyrelay::{Scenario, Simulation};
//! use std::path::Path;
//!
//! let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/paper.toml");
//! let mut scenario = Scenario::load(&path)?;
//! scenario.set_duration(5.0)?;
//! let run = Simulation::run_to_memory(&scenario)?;
//! assert_eq!(run.rows.len(), 501); // N + 1 rows for N = 5 s / 0.01 s
//! let (last, k) = (run.rows.last().unwrap(), run.rows.len() - 1);
//! println!("router at {:?}, connected: {}", run.routers_at(k)[0].position, last.connected);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod agent;
pub mod comms;
pub mod environment;
pub mod fsio;
pub mod generate;
pub mod geometry;
pub mod integrate;
pub mod lspi;
pub mod metrics;
pub mod mission;
pub mod output;
pub mod record;
pub mod reward;
pub mod router;
pub mod rundir;
pub mod scenario;
pub mod scene;
pub mod sensor;
pub mod sim;
pub mod train;
pub mod world;

pub use scenario::{Scenario, ScenarioError};

/// The README's Rust examples are compiled as doctests, so they stay true.
#[cfg(doctest)]
#[doc = include_str!("../../../README.md")]
struct ReadmeDoctests;
pub use sim::Simulation;
