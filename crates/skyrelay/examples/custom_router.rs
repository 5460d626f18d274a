//! A router controller defined outside the library, with its public API
//! only, flying the paper scenario and writing a complete run directory.
//!
//! ```text
//! cargo run --release -p skyrelay --example custom_router -- runs/box-centre
//! cargo run --release -p skyrelay-cli -- plot runs/box-centre   # figures say "box-centre router"
//! cargo run --release -p skyrelay-cli -- view runs/box-centre
//! ```
//!
//! The router flies to the centre of the team's bounding box (the midpoint
//! of the extreme x and y of the sensors), a PD law with its acceleration
//! limited to `max_accel`; unlike the centroid, the box centre is not
//! pulled towards where most sensors bunch.

use skyrelay::glam::{DVec2, DVec3};
use skyrelay::output::{RunOptions, write_simulation};
use skyrelay::router::{RouterContext, RouterController};
use skyrelay::{Scenario, Simulation};
use std::path::{Path, PathBuf};

/// PD towards the centre of the sensors' bounding box.
#[derive(Debug)]
struct BoxCentreRouter {
    /// Acceleration per metre of offset (1/s^2).
    kp: f64,
    /// Acceleration per m/s of velocity (1/s).
    kd: f64,
    /// Largest acceleration (m/s^2).
    max_accel: f64,
}

impl RouterController for BoxCentreRouter {
    fn name(&self) -> &str {
        "box-centre"
    }

    fn control(&mut self, cx: &RouterContext<'_>) -> DVec3 {
        let (lo, hi) = cx
            .sensors
            .iter()
            .fold((DVec2::INFINITY, DVec2::NEG_INFINITY), |(lo, hi), s| (lo.min(s.position), hi.max(s.position)));
        let centre = (lo + hi) / 2.0;
        let router = cx.router();
        let u = (centre - router.position.truncate()) * self.kp - router.velocity.truncate() * self.kd;
        // Keep the altitude: u_z = 0.
        u.clamp_length_max(self.max_accel).extend(0.0)
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out: PathBuf = std::env::args_os().nth(1).map_or_else(|| "runs/box-centre".into(), PathBuf::from);
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/paper.toml");
    let scenario = Scenario::load(&path)?;
    let router = BoxCentreRouter { kp: 1.0, kd: 1.8, max_accel: 1.0 };
    let sim = Simulation::builder(&scenario).router(Box::new(router)).build();
    let summary = write_simulation(sim, &out, &RunOptions { overwrite: true, ..RunOptions::default() })?;
    println!(
        "{}: connected {:.1} % of the time, longest outage {:.2} s, mission complete: {}",
        out.display(),
        100.0 * summary.connected_fraction,
        summary.longest_outage,
        summary.mission_complete
    );
    Ok(())
}
