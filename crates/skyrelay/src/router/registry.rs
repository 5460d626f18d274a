//! The one place that maps a scenario's `controller = "..."` to a router
//! controller: [`RouterSpec`] is what the scenario file asks for, with the
//! controller's parameters, and [`RouterSpec::build`] makes it.
//!
//! Adding a built-in router: its file under `router/`, a variant here (with
//! its name and its `build` arm), and its parameter table in the scenario
//! reader.

use super::RouterController;
use super::centroid::{CentroidGains, CentroidRouter};
use super::potential::{PotentialGains, PotentialRouter};
use crate::lspi::pilot::{LspiPilot, LspiSettings};

/// Which controller flies a router, with its parameters.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum RouterSpec {
    /// The potential router the paper simulated, eqs. (24)-(26).
    Potential(PotentialGains),
    /// A PD law to the sensors' centroid ([`super::centroid`]).
    Centroid(CentroidGains),
    /// Online LSPI (Algorithm 2), trained or learning.
    Lspi(Box<LspiSettings>),
}

impl RouterSpec {
    /// The names `controller` accepts, in the order of the variants.
    pub const NAMES: [&'static str; 3] = ["potential", "centroid", "lspi"];

    /// The controller's name, as in the scenario file.
    pub fn name(&self) -> &'static str {
        match self {
            RouterSpec::Potential(_) => "potential",
            RouterSpec::Centroid(_) => "centroid",
            RouterSpec::Lspi(_) => "lspi",
        }
    }

    /// The controller, at the start of a run; an LSPI router explores with
    /// a generator seeded by `seed`.
    pub fn build(&self, seed: u64) -> Box<dyn RouterController> {
        match self {
            RouterSpec::Potential(gains) => Box::new(PotentialRouter { gains: *gains }),
            RouterSpec::Centroid(gains) => Box::new(CentroidRouter { gains: *gains }),
            RouterSpec::Lspi(settings) => Box::new(LspiPilot::new(settings, seed)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_spec_builds_the_controller_it_names() {
        let specs = [
            RouterSpec::Potential(PotentialGains::PAPER),
            RouterSpec::Centroid(CentroidGains::DEFAULT),
            RouterSpec::Lspi(Box::new(LspiSettings::untrained())),
        ];
        for (spec, name) in specs.iter().zip(RouterSpec::NAMES) {
            assert_eq!(spec.name(), name);
            assert_eq!(spec.build(1).name(), name);
        }
    }
}
