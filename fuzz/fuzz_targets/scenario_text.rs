//! Any bytes as a scenario file: either a valid scenario, which written
//! back with `to_toml` reads back to itself, or an error with a line and
//! column inside the text; never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use skyrelay::{Scenario, ScenarioError};
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match Scenario::from_toml(text, Path::new("fuzz.toml")) {
        Ok(s) => {
            assert!(s.dt > 0.0 && s.duration >= s.dt && !s.sensor_starts.is_empty());
            // A valid scenario written back reads back to itself.
            let again = s.to_toml();
            let back = Scenario::from_toml(&again, Path::new("fuzz.toml")).unwrap_or_else(|e| panic!("{e}\n{again}"));
            assert_eq!(back, s);
        }
        Err(ScenarioError::Invalid { line, column, message, .. }) => {
            let lines = text.split('\n').count().max(1);
            assert!(line >= 1 && line <= lines, "line {line} of {lines}: {message}");
            assert!(column >= 1, "column {column}: {message}");
            assert!(!message.is_empty());
        }
        Err(e) => panic!("only a located error is expected here: {e}"),
    }
});
