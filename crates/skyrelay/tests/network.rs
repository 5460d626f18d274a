//! The network's outputs (docs/network.md) recomputed by an implementation
//! of its own: from `trajectory.csv` and `scene.json` only, every link, flag,
//! component count and `lambda2` (by Jacobi's eigenvalue method, not the
//! library's solver), row by row; and what several routers, groups and
//! relays achieve on the shipped scenarios.

// Index loops read as the matrix algebra they implement.
#![allow(clippy::needless_range_loop)]

mod common;

use serde_json::Value;
use skyrelay::Scenario;
use skyrelay::output::write_run;
use std::collections::HashMap;
use std::path::Path;

type V3 = [f64; 3];

fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn norm(a: V3) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

/// Whether the segment a-b meets the open interior of an obstacle of the
/// scene (footprint x (0, height)), by clipping the segment's parameter.
fn blocked(obstacle: &Value, a: V3, b: V3) -> bool {
    let h = obstacle["height"].as_f64().unwrap();
    let f = &obstacle["footprint"];
    let d = sub(b, a);
    let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
    // c0 + t c1 > 0.
    let mut clip = |c0: f64, c1: f64| {
        if c1 == 0.0 {
            if c0 <= 0.0 {
                lo = f64::INFINITY;
            }
        } else if c1 > 0.0 {
            lo = lo.max(-c0 / c1);
        } else {
            hi = hi.min(-c0 / c1);
        }
    };
    clip(a[2], d[2]);
    clip(h - a[2], -d[2]);
    match f["shape"].as_str().unwrap() {
        "box" => {
            let c = [f["center"][0].as_f64().unwrap(), f["center"][1].as_f64().unwrap()];
            let half = [f["size"][0].as_f64().unwrap() / 2.0, f["size"][1].as_f64().unwrap() / 2.0];
            let yaw = f["yaw"].as_f64().unwrap_or(0.0);
            assert_eq!(yaw, 0.0, "the test scenarios have axis-aligned boxes");
            for axis in 0..2 {
                clip(a[axis] - (c[axis] - half[axis]), d[axis]);
                clip((c[axis] + half[axis]) - a[axis], -d[axis]);
            }
        }
        "circle" => {
            let c = [f["center"][0].as_f64().unwrap(), f["center"][1].as_f64().unwrap()];
            let r = f["radius"].as_f64().unwrap();
            let (fx, fy) = (a[0] - c[0], a[1] - c[1]);
            let qa = d[0] * d[0] + d[1] * d[1];
            let qb = 2.0 * (fx * d[0] + fy * d[1]);
            let qc = fx * fx + fy * fy - r * r;
            let disc = qb * qb - 4.0 * qa * qc;
            if qa == 0.0 {
                if qc >= 0.0 {
                    return false;
                }
            } else if disc <= 0.0 {
                return false;
            } else {
                lo = lo.max((-qb - disc.sqrt()) / (2.0 * qa));
                hi = hi.min((-qb + disc.sqrt()) / (2.0 * qa));
            }
        }
        other => panic!("the test scenarios have no {other}"),
    }
    lo < hi && lo < 1.0 && hi > 0.0
}

/// Eigenvalues of a symmetric matrix by cyclic Jacobi rotations.
fn jacobi_eigenvalues(mut a: Vec<Vec<f64>>) -> Vec<f64> {
    let n = a.len();
    for _sweep in 0..100 {
        let off: f64 = (0..n)
            .flat_map(|i| (0..n).filter(move |&j| j != i).map(move |j| (i, j)))
            .map(|(i, j)| a[i][j] * a[i][j])
            .sum();
        if off < 1e-30 {
            break;
        }
        for p in 0..n {
            for q in p + 1..n {
                if a[p][q].abs() < 1e-300 {
                    continue;
                }
                let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..n {
                    let (akp, akq) = (a[k][p], a[k][q]);
                    a[k][p] = c * akp - s * akq;
                    a[k][q] = s * akp + c * akq;
                }
                for k in 0..n {
                    let (apk, aqk) = (a[p][k], a[q][k]);
                    a[p][k] = c * apk - s * aqk;
                    a[q][k] = s * apk + c * aqk;
                }
            }
        }
    }
    let mut values: Vec<f64> = (0..n).map(|i| a[i][i]).collect();
    values.sort_by(f64::total_cmp);
    values
}

/// Reads a run back and checks every row's network columns against a
/// recomputation from positions and the scene.
fn recompute_and_compare(dir: &Path) -> usize {
    let scene: Value = serde_json::from_str(&std::fs::read_to_string(dir.join("scene.json")).unwrap()).unwrap();
    let net = &scene["network"];
    let text = std::fs::read_to_string(dir.join("trajectory.csv")).unwrap();
    let mut lines = text.lines();
    let header: HashMap<&str, usize> = lines.next().unwrap().split(',').enumerate().map(|(i, c)| (c, i)).collect();
    let l = scene["sensors"].as_u64().unwrap() as usize;
    let routers = net["routers"].as_array().unwrap();
    let k = routers.len();
    let radii: Vec<f64> = routers.iter().map(|r| r["coverage_radius"].as_f64().unwrap()).collect();
    let base: V3 = [0, 1, 2].map(|i| scene["base_station"][i].as_f64().unwrap());
    let sensor_height = net["sensor_height"].as_f64().unwrap();
    let los = net["line_of_sight"].as_bool().unwrap();
    let router_range = net["router_range"].as_f64().unwrap_or(f64::INFINITY);
    let base_range = net["base_range"].as_f64();
    let obstacles = scene["obstacles"].as_array().unwrap();
    let pl = &net["path_loss"];
    let path_loss = !pl.is_null();
    let get = |name: &str| pl[name].as_f64().unwrap();
    // The link between two points: None if it does not hold, else its weight.
    let link = |a: V3, b: V3, within: bool| -> Option<f64> {
        if !within {
            return None;
        }
        let crossed = obstacles.iter().filter(|o| blocked(o, a, b)).count();
        if los && crossed > 0 {
            return None;
        }
        if !path_loss {
            return Some(1.0);
        }
        let d = norm(sub(a, b));
        let p = get("tx_power_dbm")
            - get("ref_loss_db")
            - 10.0 * get("exponent") * d.log10()
            - get("obstacle_loss_db") * crossed as f64;
        (p >= get("sensitivity_dbm"))
            .then(|| (10f64.powf((p - get("sensitivity_dbm") - get("fade_margin_db")) / 10.0)).min(1.0))
    };
    let mut rows = 0;
    for line in lines {
        rows += 1;
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        let col = |name: String| v[header[name.as_str()]];
        let q: Vec<V3> =
            (1..=k).map(|r| [col(format!("r{r}_x")), col(format!("r{r}_y")), col(format!("r{r}_z"))]).collect();
        let s: Vec<V3> = (1..=l).map(|i| [col(format!("s{i}_x")), col(format!("s{i}_y")), sensor_height]).collect();
        // Nodes: base 0, routers 1..=k, sensors after.
        let n = 1 + k + l;
        let mut w = vec![vec![0.0; n]; n];
        let mut add = |a: usize, b: usize, x: f64| {
            w[a][b] = x;
            w[b][a] = x;
        };
        for r in 0..k {
            let to_base = match base_range {
                None => Some(1.0),
                Some(range) => link(q[r], base, norm(sub(q[r], base)) < range),
            };
            if let Some(x) = to_base {
                add(0, 1 + r, x);
            }
            for o in r + 1..k {
                if let Some(x) = link(q[r], q[o], norm(sub(q[r], q[o])) < router_range) {
                    add(1 + r, 1 + o, x);
                }
            }
            for i in 0..l {
                let xy = (q[r][0] - s[i][0]).hypot(q[r][1] - s[i][1]);
                if let Some(x) = link(s[i], q[r], path_loss || xy < radii[r]) {
                    add(1 + r, 1 + k + i, x);
                }
            }
        }
        // Components by search from each node.
        let mut comp = vec![usize::MAX; n];
        let mut components = 0;
        for start in 0..n {
            if comp[start] != usize::MAX {
                continue;
            }
            let mut stack = vec![start];
            comp[start] = components;
            while let Some(a) = stack.pop() {
                for b in 0..n {
                    if w[a][b] > 0.0 && comp[b] == usize::MAX {
                        comp[b] = components;
                        stack.push(b);
                    }
                }
            }
            components += 1;
        }
        for i in 0..l {
            let covered = (0..k).any(|r| w[1 + r][1 + k + i] > 0.0);
            let connected = comp[1 + k + i] == comp[0];
            assert_eq!(col(format!("s{}_covered", i + 1)) == 1.0, covered, "row {rows} sensor {}", i + 1);
            assert_eq!(col(format!("s{}_connected", i + 1)) == 1.0, connected, "row {rows} sensor {}", i + 1);
        }
        let all = (0..l).all(|i| comp[1 + k + i] == comp[0]);
        assert_eq!(col("connected".into()) == 1.0, all, "row {rows}");
        assert_eq!(col("components".into()) as usize, components, "row {rows}");
        let laplacian: Vec<Vec<f64>> =
            (0..n).map(|a| (0..n).map(|b| if a == b { w[a].iter().sum() } else { -w[a][b] }).collect()).collect();
        let lambda2 = if components > 1 { 0.0 } else { jacobi_eigenvalues(laplacian)[1] };
        let recorded = col("lambda2".into());
        assert!((recorded - lambda2).abs() <= 1e-9, "row {rows}: lambda2 {recorded} recorded, {lambda2} recomputed");
    }
    rows
}

fn run(scenario: &Scenario, name: &str) -> (tempfile::TempDir, std::path::PathBuf, skyrelay::metrics::Summary) {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join(name);
    let summary = write_run(scenario, &dir, false).unwrap();
    (tmp, dir, summary)
}

fn load_for(name: &str, seconds: f64, edit: impl Fn(String) -> String) -> Scenario {
    let path = common::scenario_path(name);
    let text = edit(std::fs::read_to_string(&path).unwrap());
    let mut s = Scenario::from_toml(&text, &path).unwrap_or_else(|e| panic!("{e}"));
    s.set_duration(seconds).unwrap();
    s
}

#[test]
fn recorded_links_flags_and_lambda2_match_an_independent_recomputation() {
    let cases = [
        ("relay-chain.toml", load_for("relay-chain.toml", 15.0, |t| t)),
        ("two-groups.toml", load_for("two-groups.toml", 15.0, |t| t)),
        ("occluded.toml", load_for("occluded.toml", 15.0, |t| t)),
        // Path loss over the occluded walls: weighted links, obstacles attenuate.
        (
            "occluded path loss",
            load_for("occluded.toml", 15.0, |t| {
                t.replace(
                    "model = \"disk\"\nline_of_sight = true",
                    "model = \"path_loss\"\nline_of_sight = false\npath_loss = { tx_power_dbm = -20.0, exponent = 3.0, obstacle_loss_db = 12.0 }",
                )
            }),
        ),
    ];
    for (name, scenario) in cases {
        let (_tmp, dir, _) = run(&scenario, "run");
        let rows = recompute_and_compare(&dir);
        assert_eq!(rows, scenario.steps() + 1, "{name}");
    }
}

#[test]
fn one_router_without_a_comms_table_is_the_papers_run_byte_for_byte() {
    let paper = common::load("paper.toml");
    // The same router as a one-element [[router]] array: still the paper's model.
    let text = common::paper_text().replace("[router]", "[[router]]");
    let array = Scenario::from_toml(&text, Path::new("paper.toml")).unwrap();
    assert!(!array.is_network());
    let mut a = paper.clone();
    a.set_duration(5.0).unwrap();
    let mut b = array.clone();
    b.set_duration(5.0).unwrap();
    let (_ta, da, _) = run(&a, "a");
    let (_tb, db, _) = run(&b, "b");
    for file in ["trajectory.csv", "events.jsonl", "scene.json"] {
        assert_eq!(std::fs::read(da.join(file)).unwrap(), std::fs::read(db.join(file)).unwrap(), "{file}");
    }
    // And a [comms] table, even of defaults, switches the network's columns on.
    let with_comms = Scenario::from_toml(&(common::paper_text() + "\n[comms]\n"), Path::new("paper.toml")).unwrap();
    assert!(with_comms.is_network());
    assert!(with_comms.trajectory_layout().header().contains("s1_connected"));
}

#[test]
fn two_routers_chain_to_the_base_where_one_cannot() {
    let two = load_for("relay-chain.toml", 60.0, |t| t);
    // Router 2 dropped: one router alone.
    let one = load_for("relay-chain.toml", 60.0, |t| {
        let first = t.find("[[router]]").unwrap();
        let second = t[first + 1..].find("[[router]]").unwrap() + first + 1;
        let comms = t.find("[comms]").unwrap();
        format!("{}{}", &t[..second], &t[comms..])
    });
    assert_eq!(one.routers.len(), 1);
    let s2 = skyrelay::Simulation::new(&two).summarize().unwrap().0;
    let s1 = skyrelay::Simulation::new(&one).summarize().unwrap().0;
    assert!(s2.connected_fraction >= 0.95, "two routers: {}", s2.connected_fraction);
    assert!(s1.connected_fraction < 0.2, "one router: {}", s1.connected_fraction);
    assert!(s2.mission_complete);
}

#[test]
fn two_groups_complete_their_own_missions_connected() {
    let s = load_for("two-groups.toml", 60.0, |t| t);
    let summary = skyrelay::Simulation::new(&s).summarize().unwrap().0;
    let network = summary.network.as_ref().unwrap();
    assert!(summary.mission_complete);
    assert_eq!(network.groups.iter().map(|g| g.name.as_str()).collect::<Vec<_>>(), ["east", "west"]);
    for g in &network.groups {
        assert!(g.mission_complete && g.connected_fraction >= 0.95, "{g:?}");
    }
    // Each group measured its own targets: east 1 and 3, west 2 and 4.
    let times = &summary.target_times;
    assert!(times.iter().all(Option::is_some), "{times:?}");
    assert_eq!(network.router_efforts.len(), 2);
    assert!((network.router_efforts.iter().sum::<f64>() - summary.router_effort).abs() < 1e-9 * summary.router_effort);
}

#[test]
fn network_keys_are_checked_with_their_place_in_the_file() {
    let relay = std::fs::read_to_string(common::scenario_path("relay-chain.toml")).unwrap();
    let groups = std::fs::read_to_string(common::scenario_path("two-groups.toml")).unwrap();
    let cases = [
        (
            groups.replace("group = \"west\"\n\n[reward]", "group = \"north\"\n\n[reward]"),
            "serves group `north`, which no [[sensor]] belongs to",
        ),
        (relay.replace("base_range = 2.5\n", ""), "base_link = \"range\" needs base_range"),
        (
            relay.replace("base_link = \"range\"", "base_link = \"always\""),
            "base_range is only read with base_link = \"range\"",
        ),
        (
            relay.replace("model = \"disk\"", "model = \"disk\"\npath_loss = { exponent = 2.0 }"),
            "only read with model = \"path_loss\"",
        ),
        (relay.replace("router_range = 2.5", "router_range = -1.0"), "router_range (m) must be > 0, got -1"),
        (
            relay.replace(
                "[comms]",
                &("[[router]]\nposition = [-3.5, 0.3, 1.0]\ncoverage_radius = 1.0\n\n".repeat(15) + "[comms]"),
            ),
            "17 [[router]] tables, expected 1 to 16",
        ),
        (relay.replace("model = \"disk\"", "model = \"disk\"\nsensor_height = -0.5"), "sensor_height (m) must be >= 0"),
    ];
    for (text, expected) in cases {
        let err = Scenario::from_toml(&text, Path::new("bad.toml")).unwrap_err().to_string();
        assert!(err.contains(expected), "{err}");
        // file:line:column: message
        let mut parts = err.splitn(4, ':');
        assert_eq!(parts.next(), Some("bad.toml"), "{err}");
        assert!(
            parts.next().unwrap().parse::<usize>().is_ok() && parts.next().unwrap().parse::<usize>().is_ok(),
            "{err}"
        );
    }
}
