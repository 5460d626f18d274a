//! Policy files and learner-statistics files read from arbitrary bytes:
//! never a panic, and whatever reads back is valid (a policy's theta fits
//! its features; statistics re-encode to the same bytes).

#![no_main]

use libfuzzer_sys::fuzz_target;
use skyrelay::lspi::policy::{MAX_FEATURES, Policy};
use skyrelay::lspi::statistics;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data)
        && let Ok(policy) = Policy::from_json(text, Path::new("fuzz.json"))
    {
        assert_eq!(policy.theta.len(), policy.mdp.n_features());
        let back = Policy::from_json(&policy.to_json(), Path::new("again.json")).expect("a saved policy reads back");
        assert_eq!(back.theta, policy.theta);
    }
    if let Ok(state) = statistics::decode(data, MAX_FEATURES) {
        assert_eq!(statistics::encode(&state), data, "statistics re-encode to the same bytes");
    }
});
