//! Helpers shared by the integration tests.
#![allow(dead_code)]

use skyrelay::Scenario;
use std::path::{Path, PathBuf};

/// A shipped scenario file.
pub fn scenario_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios").join(name)
}

/// Loads a shipped scenario.
pub fn load(name: &str) -> Scenario {
    Scenario::load(&scenario_path(name)).unwrap_or_else(|e| panic!("{e}"))
}

/// The paper scenario's text.
pub fn paper_text() -> String {
    std::fs::read_to_string(scenario_path("paper.toml")).unwrap()
}
