//! # skyrelay
//!
//! Simulation of a heterogeneous robot team that keeps its network connected,
//! after *Maintaining Robust Connectivity in Heterogeneous Robotic Networks*:
//! ground **mobile sensors** (unicycles, eq. 5) drive to a sequence of targets
//! among obstacles under an adaptive potential field (eqs. 7-14 with the gains
//! of Algorithm 1), while an aerial **mobile router** (a double integrator,
//! eq. 6) flies over them so that every sensor stays inside its coverage disk
//! (Definitions 3.1-3.3). `docs/model.md` is the complete model reference:
//! every equation, our reading of the paper, the file format, the outputs;
//! code cites its sections as `docs/model.md §N`.
//!
//! The modules follow the data flow; none imports one that comes after it
//! in this list, except that [`scenario`] assembles the parameter types that
//! live beside the code using them:
//!
//! ```text
//! scenario file --[scenario]--> Scenario --[world]--> World (agents, repellers, targets)
//!   each step [sim]: [mission] targets -> [comms] coverage ([network] with one)
//!                    -> [sensor] controls, [router] controllers -> [reward]
//!                    -> Recorder -> [integrate]
//!   each row  --> [record::Recorder] sinks: CSV, events, [metrics] summary, memory
//! ```
//!
//! - [`fsio`]: reading inputs and atomic writes (a leaf).
//! - [`geometry`]: footprints, distances, closest points ([`geometry::Shape`]).
//! - [`agent`], [`environment`], [`world`]: agent states and ids; the static
//!   world; the world of one run built from a scenario.
//! - [`sensor`]: Algorithm 1 and the sensor law (eqs. 7-14); [`mission`]:
//!   target progress.
//! - [`router`]: the [`router::RouterController`] trait and the built-in
//!   routers (potential, eqs. 24-26; centroid; LSPI in [`lspi`]), chosen by
//!   [`router::registry`].
//! - [`comms`]: the [`comms::CommsModel`] seam, the disk model of Defs.
//!   3.1-3.3 by default.
//! - [`network`]: several routers, groups and a `[comms]` table
//!   (docs/network.md): links (disk, path loss, line of sight), the graph's
//!   components and `lambda2`, which router serves which sensor, the relay
//!   term; [`mission::Missions`] gives each group its mission.
//! - [`reward`]: eqs. (15)-(18).
//! - [`integrate`]: `exact`, `rk4`, `dopri5`.
//! - [`scenario`]: the TOML format, validation, defaults ([`Scenario`]),
//!   and writing a scenario back ([`Scenario::to_toml`]).
//! - [`sim`]: the step pipeline ([`Simulation`], [`sim::SimulationBuilder`]).
//! - [`record`], [`metrics`], [`output`]: what a run writes.
//! - [`scene`], [`rundir`]: the static world written beside the trajectory,
//!   and reading a run directory back (for plots and viewers).
//! - [`lspi`], [`train`]: online LSPI (Algorithm 2) and its training loop;
//!   [`generate`]: random scenarios.
//! - [`study`]: sweeps over scenarios, routers, grid values and seeds, with
//!   bootstrap intervals, a durable journal and shards (`docs/studies.md`);
//!   [`scenario::Override`] changes a value of a scenario by its dotted key.
//! - [`clock`]: the times of the control steps, without decimal noise.
//!
//! Extending it: a router controller, a communication model or a recorder
//! of your own is one type implementing [`router::RouterController`],
//! [`comms::CommsModel`] or [`record::Recorder`], handed to
//! [`Simulation::builder`] or [`Simulation::run`]; `docs/extending.md` has
//! one worked example of each, and `examples/custom_router.rs` writes a
//! run directory for a router of your own.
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
pub mod clock;
pub mod comms;
pub mod enclosing;
pub mod environment;
pub mod fsio;
pub mod generate;
pub mod geometry;
pub mod guidance;
pub mod integrate;
pub mod lspi;
pub mod metrics;
pub mod mission;
pub mod network;
pub mod output;
pub mod record;
pub mod reward;
pub mod router;
pub mod rundir;
pub mod scenario;
pub mod scene;
pub mod sensor;
pub mod sim;
pub mod study;
pub mod swarm;
pub mod train;
pub mod world;

pub use scenario::{Override, Scenario, ScenarioError};

/// The vector types of the public API (`glam`'s `DVec2`, `DVec3`),
/// re-exported so that code implementing the extension traits uses the
/// same version.
pub use glam;

/// The README's Rust examples are compiled as doctests, so they stay true.
#[cfg(doctest)]
#[doc = include_str!("../../../README.md")]
struct ReadmeDoctests;

/// So are those of docs/extending.md.
#[cfg(doctest)]
#[doc = include_str!("../../../docs/extending.md")]
struct ExtendingDoctests;
pub use sim::Simulation;
