//! The one place that maps a scenario's `controller = "..."` to a router
//! controller: [`RouterSpec`] is what the scenario file asks for, with the
//! controller's parameters, and [`RouterSpec::build`] makes it.
//!
//! Adding a built-in router flown with a table of gains: its file under
//! `router/` (the controller, its gains with their [`Gain`] keys), and its
//! registration: a variant here with its arms below, and its table's field
//! in [`crate::scenario::file::RouterTable`]. Reading, checking and writing
//! the table, `skyrelay check` and `compare --router NAME` then follow from
//! the registry.

use super::centroid::{CentroidGains, CentroidRouter};
use super::lambda2::{Lambda2Gains, Lambda2Router};
use super::mec::{MecGains, MecRouter};
use super::potential::{PotentialGains, PotentialRouter};
use super::{Gain, RouterController};
use crate::lspi::pilot::{LspiPilot, LspiSettings, PolicySource};
use crate::lspi::policy::Policy;
use std::path::PathBuf;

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
    /// A PD law to the sensors' minimum enclosing circle ([`super::mec`]).
    Mec(MecGains),
    /// Ascent of the network's smoothed algebraic connectivity
    /// ([`super::lambda2`]).
    Lambda2(Lambda2Gains),
}

impl RouterSpec {
    /// The names `controller` accepts, in the order of the variants.
    pub const NAMES: [&'static str; 5] = ["potential", "centroid", "lspi", "mec", "lambda2"];

    /// The controller's name, as in the scenario file.
    pub fn name(&self) -> &'static str {
        match self {
            RouterSpec::Potential(_) => "potential",
            RouterSpec::Centroid(_) => "centroid",
            RouterSpec::Lspi(_) => "lspi",
            RouterSpec::Mec(_) => "mec",
            RouterSpec::Lambda2(_) => "lambda2",
        }
    }

    /// The keys of the gain table of the router named `name`, with their
    /// defaults; `None` for LSPI (its table is its own, docs/lspi.md) and
    /// unknown names.
    pub fn gain_keys(name: &str) -> Option<&'static [Gain]> {
        match name {
            "potential" => Some(&PotentialGains::KEYS),
            "centroid" => Some(&CentroidGains::KEYS),
            "mec" => Some(&MecGains::KEYS),
            "lambda2" => Some(&Lambda2Gains::KEYS),
            _ => None,
        }
    }

    /// The router `name` flown with `values`, in the order of
    /// [`Self::gain_keys`]; `None` for other names or a wrong count.
    pub fn with_gains(name: &str, values: &[f64]) -> Option<RouterSpec> {
        match name {
            "potential" => Some(RouterSpec::Potential(PotentialGains::from_values(values.try_into().ok()?))),
            "centroid" => Some(RouterSpec::Centroid(CentroidGains::from_values(values.try_into().ok()?))),
            "mec" => Some(RouterSpec::Mec(MecGains::from_values(values.try_into().ok()?))),
            "lambda2" => Some(RouterSpec::Lambda2(Lambda2Gains::from_values(values.try_into().ok()?))),
            _ => None,
        }
    }

    /// The router `name` with its default gains.
    pub fn with_default_gains(name: &str) -> Option<RouterSpec> {
        let values: Vec<f64> = Self::gain_keys(name)?.iter().map(|g| g.default).collect();
        Self::with_gains(name, &values)
    }

    /// This router's gains with their keys, in the order of
    /// [`Self::gain_keys`]; `None` for LSPI.
    pub fn gains(&self) -> Option<Vec<(&'static str, f64)>> {
        let values = match self {
            RouterSpec::Potential(g) => g.values().to_vec(),
            RouterSpec::Centroid(g) => g.values().to_vec(),
            RouterSpec::Mec(g) => g.values().to_vec(),
            RouterSpec::Lambda2(g) => g.values().to_vec(),
            RouterSpec::Lspi(_) => return None,
        };
        let keys = Self::gain_keys(self.name()).expect("a router with gains has their keys");
        Some(keys.iter().map(|g| g.key).zip(values).collect())
    }

    /// A router named as `skyrelay compare --router` and Python's
    /// `skyrelay.run(router=...)` name them: a router flown with gains by
    /// its name (`potential`, `centroid`, `mec`: its default gains), or
    /// `lspi[:POLICY]` (frozen, with the shield; the shipped policy when no
    /// file is named), `lspi-bare[:POLICY]` (frozen, no shield),
    /// `lspi-online[:POLICY]` (learning during the run with the shield,
    /// from scratch when no file is named, from the policy's saved
    /// statistics otherwise) or `lspi-online-bare[:POLICY]` (the same
    /// without the shield: the paper's bare Algorithm 2). The error says
    /// what was expected, or why the policy cannot be used.
    pub fn from_name(text: &str) -> Result<RouterSpec, String> {
        let (name, file) = match text.split_once(':') {
            Some((n, f)) => (n, Some(PathBuf::from(f))),
            None => (text, None),
        };
        if file.is_none()
            && let Some(spec) = Self::with_default_gains(name)
        {
            return Ok(spec);
        }
        let (learn, shield) = match name {
            "lspi" => (false, true),
            "lspi-bare" => (false, false),
            "lspi-online" => (true, true),
            "lspi-online-bare" => (true, false),
            _ => {
                let gains: Vec<&str> = Self::NAMES.into_iter().filter(|n| Self::gain_keys(n).is_some()).collect();
                return Err(format!(
                    "unknown router `{text}`, expected {}, lspi[:POLICY], lspi-bare[:POLICY], lspi-online[:POLICY] or lspi-online-bare[:POLICY]",
                    gains.join(", ")
                ));
            }
        };
        let mut settings = match (&file, learn) {
            (None, false) => LspiSettings::from_policy(Policy::builtin(), PolicySource::Builtin, false),
            (None, true) => Ok(LspiSettings::untrained()),
            (Some(f), _) => {
                let policy = Policy::load(f).map_err(|e| e.to_string())?;
                LspiSettings::from_policy(&policy, PolicySource::File(f.clone()), learn)
            }
        }
        .map_err(|e| format!("{text}: {e}"))?;
        if !shield {
            settings.shield = None;
        }
        Ok(RouterSpec::Lspi(Box::new(settings)))
    }

    /// This router for a scenario whose own controller is `own`: a router
    /// flown with gains takes `own`'s gains when `own` is the same router
    /// (its defaults otherwise); an LSPI router stays as chosen.
    pub fn with_gains_of(&self, own: &RouterSpec) -> RouterSpec {
        if self.gains().is_some() && own.name() == self.name() { own.clone() } else { self.clone() }
    }

    /// The controller, at the start of a run; an LSPI router explores with
    /// a generator seeded by `seed`.
    pub fn build(&self, seed: u64) -> Box<dyn RouterController> {
        match self {
            RouterSpec::Potential(gains) => Box::new(PotentialRouter { gains: *gains }),
            RouterSpec::Centroid(gains) => Box::new(CentroidRouter { gains: *gains }),
            RouterSpec::Lspi(settings) => Box::new(LspiPilot::new(settings, seed)),
            RouterSpec::Mec(gains) => Box::new(MecRouter::new(*gains)),
            RouterSpec::Lambda2(gains) => Box::new(Lambda2Router::new(*gains)),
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
            RouterSpec::Mec(MecGains::DEFAULT),
            RouterSpec::Lambda2(Lambda2Gains::DEFAULT),
        ];
        for (spec, name) in specs.iter().zip(RouterSpec::NAMES) {
            assert_eq!(spec.name(), name);
            assert_eq!(spec.build(1).name(), name);
            // The gains round-trip through their table.
            if let Some(gains) = spec.gains() {
                let keys: Vec<&str> = RouterSpec::gain_keys(name).unwrap().iter().map(|g| g.key).collect();
                assert_eq!(gains.iter().map(|(k, _)| *k).collect::<Vec<_>>(), keys);
                let values: Vec<f64> = gains.iter().map(|(_, v)| *v).collect();
                assert_eq!(RouterSpec::with_gains(name, &values).as_ref(), Some(spec));
                assert_eq!(RouterSpec::with_default_gains(name).as_ref(), Some(spec), "the defaults");
            }
        }
        assert!(RouterSpec::gain_keys("lspi").is_none() && RouterSpec::with_gains("potential", &[1.0]).is_none());
    }

    #[test]
    fn routers_by_name() {
        assert_eq!(RouterSpec::from_name("mec"), Ok(RouterSpec::Mec(MecGains::DEFAULT)));
        let bare = RouterSpec::from_name("lspi-online-bare").unwrap();
        assert!(matches!(&bare, RouterSpec::Lspi(l) if l.learn && l.shield.is_none()));
        assert!(
            matches!(RouterSpec::from_name("lspi").unwrap(), RouterSpec::Lspi(l) if !l.learn && l.shield.is_some())
        );
        let err = RouterSpec::from_name("warp").unwrap_err();
        assert!(
            err.contains("unknown router `warp`, expected potential, centroid, mec, lambda2, lspi[:POLICY]"),
            "{err}"
        );
        assert!(RouterSpec::from_name("potential:x.json").is_err(), "gain routers take no policy");
        // A scenario's own gains win for the same router only.
        let own = RouterSpec::Potential(PotentialGains { eta: 2.0, ..PotentialGains::PAPER });
        let potential = RouterSpec::from_name("potential").unwrap();
        assert_eq!(potential.with_gains_of(&own), own);
        assert_eq!(
            RouterSpec::from_name("centroid").unwrap().with_gains_of(&own),
            RouterSpec::Centroid(CentroidGains::DEFAULT)
        );
        assert_eq!(bare.with_gains_of(&own), bare);
    }
}
