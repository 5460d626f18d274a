//! Every kind of invalid scenario gets a `FILE:LINE:COL: message` error that
//! points at the offending line (docs/model.md §7 and §9).

mod common;

use skyrelay::{Scenario, ScenarioError};
use std::path::Path;

/// The paper scenario with the first occurrence of `old` replaced by `new`.
fn mutate(old: &str, new: &str) -> (String, usize) {
    let text = common::paper_text();
    let at = text.find(old).unwrap_or_else(|| panic!("`{old}` is not in paper.toml"));
    let line = text[..at].matches('\n').count() + 1;
    (text.replacen(old, new, 1), line)
}

/// Asserts that `text` is rejected at `line` with a message containing
/// `expected`.
fn rejects(text: &str, line: usize, expected: &str) {
    match Scenario::from_toml(text, Path::new("bad.toml")) {
        Ok(_) => panic!("accepted, expected an error containing `{expected}`"),
        Err(e @ ScenarioError::Invalid { .. }) => {
            let ScenarioError::Invalid { line: got, ref message, .. } = e else { unreachable!() };
            assert!(message.contains(expected), "message `{message}` lacks `{expected}`");
            assert_eq!(got, line, "wrong line for `{message}`");
            assert!(e.to_string().starts_with(&format!("bad.toml:{line}:")), "{e}");
        }
        Err(e) => panic!("unexpected error {e}"),
    }
}

/// Replace `old` by `new`; the error is expected on the line of `new` marked
/// with a `#<` comment, or else on `new`'s first line.
fn case(old: &str, new: &str, expected: &str) {
    let (text, line) = mutate(old, new);
    let marked = text.lines().position(|l| l.ends_with("#<")).map(|i| i + 1);
    rejects(&text, marked.unwrap_or(line), expected);
}

/// A line number of the paper scenario's text.
fn line_of(text: &str, exact_line: &str) -> usize {
    text.lines().position(|l| l == exact_line).unwrap() + 1
}

#[test]
fn malformed_toml() {
    case("dt = 0.01 ", "dt = 0.01 0.02 ", "");
    case("[workspace]", "[workspace", "");
    case("name = \"paper\"", "name = paper", "");
}

#[test]
fn unknown_keys_are_errors() {
    case("walls = true", "colour = 1", "unknown field `colour`");
    case("[reward]", "[rewards]", "unknown field `rewards`");
    case("advance = \"all\"", "advance_rule = \"all\"", "unknown field `advance_rule`");
    case("fov = { range = 0.6", "fov = { rang = 0.6", "unknown field `rang`");
}

#[test]
fn wrong_types_and_enum_values() {
    case("k0 = 0.75", "k0 = \"fast\"", "expected a number");
    case("seed = 1", "seed = 1.5", "expected an integer");
    case("walls = true", "walls = 1", "bool");
    case("center = [-0.5, 0.6]", "center = [-0.5]", "length 1");
    case("shape = \"box\"", "shape = \"triangle\"", "unknown variant `triangle`");
    case("method = \"exact\"", "method = \"euler\"", "unknown variant `euler`");
    case(
        "controller = \"potential\"",
        "controller = \"learned\"",
        "unknown controller `learned`, expected one of `potential`, `centroid`, `lspi`",
    );
}

/// The paper scenario flown by the LSPI router with `lspi` as its table.
fn lspi_case(lspi: &str, expected: &str) {
    case("controller = \"potential\"", &format!("controller = \"lspi\"\nlspi = {{ {lspi} }} #<"), expected);
}

#[test]
fn lspi_tables() {
    lspi_case("accel = 0.7", "does not match the policy's accel = ");
    lspi_case("centres = [[0.0], [0.0], [0.0], [0.0]]", "does not match the policy's centres");
    lspi_case("policy = \"none\"", "untrained router");
    lspi_case("policy = \"no-such-policy.json\"", "cannot use the policy: no-such-policy.json");
    lspi_case("policy = \"none\", learn = true, levels = 1", "levels must be an integer from 2 to 9");
    lspi_case("policy = \"none\", learn = true, decision_period = 0.015", "not a whole number of steps");
    lspi_case("policy = \"none\", learn = true, centres = [[0.0], [0.0]]", "expected 4");
    lspi_case("policy = \"none\", learn = true, widths = [1.0, 1.0, 0.0, 1.0]", "width of state dimension 3");
    lspi_case("policy = \"none\", learn = true, centres = [[1.0, 0.0], [0.0], [0.0], [0.0]]", "strictly increasing");
    lspi_case("policy = \"none\", learn = true, gamma = 1.0", "gamma must be in [0, 1)");
    lspi_case("k_theta = 0", "k_theta must be an integer >= 1");
    lspi_case("epsilon = { start = 0.1, min = 0.2 }", "above start");
    lspi_case("epsilon = { decay = 1.5 }", "epsilon decay must be in [0, 1]");
    lspi_case("solver = \"qr\"", "unknown variant `qr`");
    lspi_case("bogus = 1", "unknown field `bogus`");
    lspi_case("learn = true, forgetting = 0.0", "forgetting must be in (0, 1]");
    lspi_case("forgetting = 1.5", "forgetting must be in (0, 1]");
    lspi_case("shield_margin = 1.0", "shield_margin must be in [0, 1)");
    lspi_case("shield = \"on\"", "invalid type");
    lspi_case("reference = \"mec\"", "does not match the policy's reference");
    lspi_case("policy = \"none\", learn = true, reference = \"median\"", "unknown variant `median`");
}

#[test]
fn lspi_table_defaults_fly_the_shipped_policy() {
    let (text, _) = mutate("controller = \"potential\"", "controller = \"lspi\"");
    let s = Scenario::from_toml(&text, Path::new("paper.toml")).unwrap();
    let skyrelay::router::registry::RouterSpec::Lspi(l) = &s.router().controller else { panic!("not lspi") };
    assert_eq!(l.source, skyrelay::lspi::pilot::PolicySource::Builtin);
    assert!(!l.learn);
    assert_eq!(l.theta.as_deref(), Some(&skyrelay::lspi::policy::Policy::builtin().theta[..]));
}

#[test]
fn missing_required_values() {
    // Reported at the table that lacks them.
    let (text, _) = mutate("d_sens = 0.5\n", "");
    rejects(&text, line_of(&text, "[sensors]"), "missing required key `d_sens`");
    let (text, _) = mutate("duration = 60.0          # s\n", "");
    rejects(&text, 5, "missing required key `duration`");
    let (text, _) = mutate("coverage_radius = 1.0\n", "");
    rejects(&text, line_of(&text, "[router]"), "missing required key `coverage_radius`");
    let (text, _) = mutate("height = 0.5\n", "");
    // Table-level errors point at the table's header.
    rejects(&text, line_of(&text, "[[obstacle]]"), "needs `height`");
}

#[test]
fn non_finite_numbers_anywhere() {
    case("k0 = 0.75", "k0 = inf", "non-finite");
    case("duration = 60.0", "duration = nan", "non-finite");
    case("[router]\n", "[router]\nlspi = { gamma = -inf } #<\n", "non-finite");
}

#[test]
fn sizes_and_shapes() {
    case("size = [0.5, 0.3]", "size = [-0.5, 0.3]", "size must be > 0");
    case("size = [0.5, 0.3]", "size = [0.5, 0.0]", "size must be > 0");
    case("height = 0.5", "height = 0.0", "height (m) must be > 0");
    let b = "shape = \"box\"\ncenter = [-0.5, 0.6]\nsize = [0.5, 0.3]";
    case(b, "shape = \"circle\"\ncenter = [-0.5, 0.6]\nradius = -0.2 #<", "radius (m) must be > 0");
    case(
        b,
        "shape = \"polygon\"\nvertices = [[0.0, 0.0], [1.0, 0.0], [0.5, 0.2], [1.0, 1.0], [0.0, 1.0]] #<",
        "not strictly convex",
    );
    case(
        b,
        "shape = \"polygon\"\nvertices = [[0.0, 1.0], [0.588, -0.809], [-0.951, 0.309], [0.951, 0.309], [-0.588, -0.809]] #<",
        "self-intersecting",
    );
    case(b, "shape = \"polygon\"\nvertices = [[0.0, 0.0], [1.0, 0.0]] #<", "at least 3 vertices");
    case(
        b,
        "shape = \"circle\"\ncenter = [-0.5, 0.6]\nradius = 0.2\nyaw = 0.3 #<",
        "`yaw` is only allowed on shape = \"box\"",
    );
    let (text, line) = mutate(b, "shape = \"circle\"\ncenter = [-0.5, 0.6]");
    rejects(&text, line - 1, "needs `radius`");
    case(b, "shape = \"circle\"\ncenter = [-0.5, 0.6]\nradius = 0.2\nsize = [1.0, 1.0] #<", "`size` does not apply");
    case(
        b,
        "shape = \"polygon\"\ncenter = [-0.5, 0.6] #<\nvertices = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]",
        "`center` does not apply",
    );
}

#[test]
fn sensor_parameters() {
    case("d_col = 0.2", "d_col = 0.5", "below coverage_radius / 2");
    case("d_col = 0.2", "d_col = 0.0", "d_col (m) must be > 0");
    case("beta = [0.295, 0.125, 0.105]", "beta = [0.295, 0.125, 0.125]", "strictly decreasing");
    case("beta = [0.295, 0.125, 0.105]", "beta = [0.295, 0.125, -0.1]", "strictly decreasing");
    case("k1 = 0.75", "k1 = 0.0", "k1 must be > 0");
    case("body_radius = 0.06", "body_radius = -0.06", "body_radius (m) must be > 0");
    case("half_angle = 0.5236", "half_angle = 3.5", "half_angle must be in (0, pi]");
    case("range = 0.6", "range = 0.0", "fov range (m) must be > 0");
    case("advance = \"all\"", "advance = \"all\"\nv_max = 0.0 #<", "v_max (m/s) must be > 0");
    case("advance = \"all\"", "advance = \"all\"\ncohesion_radius = 0.0 #<", "cohesion_radius (m) must be > 0");
    case("advance = \"all\"", "advance = \"all\"\ncohesion_radius = 0.2 #<", "must be above d_col = 0.2 m");
    case("advance = \"all\"", "advance = \"all\"\nguidance = \"maze\" #<", "unknown variant `maze`");
    case("advance = \"all\"", "advance = \"all\"\nroadmap = { margin = -0.1 } #<", "roadmap margin (m) must be >= 0");
    case(
        "advance = \"all\"",
        "advance = \"all\"\nroadmap = { resolution = 0.0 } #<",
        "roadmap resolution (m) must be > 0",
    );
    case("advance = \"all\"", "advance = \"all\"\nroadmap = { speed = 1.0 } #<", "unknown field `speed`");
    // With a cohesion radius, d_col is checked against it, not delta_r / 2.
    let (text, _) = mutate("advance = \"all\"", "advance = \"all\"\ncohesion_radius = 0.5");
    let text = text.replacen("coverage_radius = 1.0", "coverage_radius = 0.3", 1);
    assert!(Scenario::from_toml(&text, Path::new("ok.toml")).is_ok());
}

#[test]
fn sensor_starts() {
    case("pose = [-1.55, 1.25,", "pose = [-2.55, 1.25,", "outside the workspace");
    case("pose = [-1.55, 1.25,", "pose = [-0.5, 0.6,", "from obstacle 1");
    case("pose = [-1.55, 1.25,", "pose = [-0.5, 0.8,", "from obstacle 1"); // 0.05 m < body radius
    case("pose = [-1.55, 1.25,", "pose = [-1.97, 1.25,", "x_min wall");
    case("pose = [-1.25, 1.45,", "pose = [-1.5, 1.3,", "within 2 body radii");
    let (text, _) = mutate("advance = \"all\"\n", "advance = \"all\"\nv_max = 0.1\n");
    let text = text.replacen("speed = 0.0", "speed = 0.2", 1);
    rejects(&text, line_of(&text, "speed = 0.2"), "above v_max");
    // No [[sensor]] at all: reported at [sensors].
    let text: String =
        common::paper_text().replace("[[sensor]]\n", "").replace("pose = [", "# pose = [").replace("speed = 0.0\n", "");
    rejects(&text, line_of(&text, "[sensors]"), "at least one mobile sensor");
}

#[test]
fn targets_and_points() {
    // Overlapping and merely touching obstacle 1 (x in [-0.75, -0.25], y in [0.45, 0.75]).
    // Target errors point at the target's `shape`.
    let t = "[[target]]\nshape = \"box\"\ncenter = [1.3, -0.2]\nsize = [0.2, 0.2]";
    case(t, "[[target]]\nshape = \"box\"\ncenter = [-0.5, 0.4]\nsize = [0.2, 0.2]", "overlaps (or touches) obstacle 1");
    case(
        t,
        "[[target]]\nshape = \"box\"\ncenter = [-0.15, 0.6]\nsize = [0.2, 0.2]",
        "overlaps (or touches) obstacle 1",
    );
    case(t, "[[target]]\nshape = \"box\"\ncenter = [1.95, -0.2]\nsize = [0.2, 0.2]", "outside the workspace");
    case(
        t,
        "[[target]]\nshape = \"box\"\ncenter = [1.3, -0.2]\nsize = [0.2, 0.2]\npoints = [[1.3, -0.2], [1.5, -0.2]] #<",
        "lies outside its target",
    );
    // Points on the boundary are inside.
    let (text, _) = mutate(
        t,
        "[[target]]\nshape = \"box\"\ncenter = [1.3, -0.2]\nsize = [0.2, 0.2]\npoints = [[1.2, -0.2], [1.4, -0.2]]",
    );
    let s = Scenario::from_toml(&text, Path::new("ok.toml")).unwrap();
    assert_eq!(s.targets[0].points[1].x, 1.4);
    case("height = 0.5\n", "height = 0.5\npoints = [[0.0, 0.0], [0.0, 0.0]] #<\n", "only allowed on a [[target]]");
}

#[test]
fn router_and_world() {
    case("position = [-1.35, 1.25, 1.0]", "position = [-1.35, 1.25, 1.6]", "router starts outside the workspace");
    case("velocity = [0.0, 0.0, 0.0]", "velocity = [0.0, 0.0, 0.1]", "vertical speed must be 0");
    case("coverage_radius = 1.0", "coverage_radius = 0.0", "coverage_radius (m) must be > 0");
    case("potential = { eta = 0.425", "potential = { eta = -0.425", "potential eta must be > 0");
    // A gain table is checked whether or not its router flies.
    case("potential = { eta = 0.425", "centroid = { kp = -1.0 }\npotential = { eta = 0.425", "centroid kp must be > 0");
    case("position = [-1.75, 1.75, 0.0]", "position = [-2.75, 1.75, 0.0]", "base station is outside");
    case("max = [2.0, 2.0, 1.5]", "max = [2.0, -2.0, 1.5]", "axis y has min -2 >= max -2");
    case("tau = 0.275", "tau = 0.0", "tau (m) must be > 0");
    case("zeta = 0.5", "zeta = -0.5", "zeta must be > 0");
    case("weights = [0.5, 0.5, 0.5]", "weights = [0.5, -0.5, 0.5]", "weights must be >= 0");
    case("rtol = 1e-6", "rtol = 0.0", "rtol = 0e0 is below 1e-13");
    case("atol = 1e-9", "atol = -1e-9", "atol = -1e-9 is below 1e-15");
    // Tolerances double precision cannot meet made dopri5 run forever.
    case(
        "rtol = 1e-6",
        "rtol = 1e-30",
        "integrator rtol = 1e-30 is below 1e-13, the smallest double precision can meet",
    );
    case("atol = 1e-9", "atol = 5e-324", "integrator atol = 5e-324 is below 1e-15");
}

#[test]
fn time_and_seed() {
    case("dt = 0.01 ", "dt = 0.0 ", "dt (s) must be > 0");
    case("dt = 0.01 ", "dt = -0.01 ", "dt (s) must be > 0");
    case("duration = 60.0", "duration = 0.0", "duration (s) must be > 0");
    case("dt = 0.01 ", "dt = 61.0 ", "longer than duration");
    case("dt = 0.01 ", "dt = 1e-320 ", "more than the 1e8 one run may have");
    case("dt = 0.01 ", "dt = 1e-8 ", "more than the 1e8 one run may have");
    case("seed = 1", "seed = -1", "seed must be an integer in [0, 2^63 - 1]");
    case("seed = 1", "seed = 9223372036854775808", "seed must be an integer in [0, 2^63 - 1], got 9223372036854775808");
    case("seed = 1", "seed = 0xffffffffffffffff", "seed must be an integer in [0, 2^63 - 1], got 18446744073709551615");
    case("name = \"paper\"", "name = \"  \"", "name must not be empty");
}

#[test]
fn defaults_fill_optional_keys() {
    // A minimal file: only required values.
    let text = r#"
[scenario]
duration = 1.0
dt = 0.1

[workspace]
min = [-1.0, -1.0, 0.0]
max = [1.0, 1.0, 1.0]

[base_station]
position = [0.0, 0.0, 0.0]

[sensors]
d_sens = 0.5
d_col = 0.2
d_obj = 0.3
beta = [0.3, 0.2, 0.1]
k0 = 1.0
k1 = 1.0
body_radius = 0.05

[[sensor]]
pose = [0.0, 0.0, 4.0]

[router]
position = [0.0, 0.0, 0.5]
coverage_radius = 1.0
potential = { k3 = 2.0 }
"#;
    let s = Scenario::from_toml(text, Path::new("dir/minimal.toml")).unwrap();
    assert_eq!(s.name, "minimal");
    assert_eq!(s.seed, 1);
    assert!(s.workspace.walls && !s.stop_when_done);
    assert_eq!(s.sensors.fov.range, 0.6);
    assert_eq!(s.sensor_starts[0].speed, 0.0);
    assert!((s.sensor_starts[0].heading - (4.0 - std::f64::consts::TAU)).abs() < 1e-15);
    let skyrelay::router::registry::RouterSpec::Potential(g) = s.router().controller else { panic!("not potential") };
    assert_eq!((g.eta, g.k3, g.k4), (0.425, 2.0, 0.85));
    assert_eq!((s.reward.zeta, s.reward.tau, s.reward.weights), (0.5, 0.275, [0.5; 3]));
    assert_eq!(s.integrator.method, skyrelay::integrate::Method::Exact);
    assert!(s.targets.is_empty() && s.obstacles.is_empty());
}

#[test]
fn every_shipped_scenario_is_valid() {
    let dir = common::scenario_path("");
    let mut n = 0;
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            Scenario::load(&path).unwrap_or_else(|e| panic!("{e}"));
            n += 1;
        }
    }
    assert!(n >= 4, "expected at least four shipped scenarios, found {n}");
}

/// Found by the robustness audit: magnitudes, names and counts that passed
/// validation and then hung plotting, bloated every output file or made
/// validation quadratic. Each is refused at its line (docs/model.md §11).
#[test]
fn limits_of_size_and_magnitude() {
    case(
        "min = [-2.0, -2.0, 0.0]",
        "min = [-1e308, -1e308, 0.0]",
        "workspace min has -1e308 m, expected magnitudes of at most 1e6 m",
    );
    case(
        "max = [2.0, 2.0, 1.5]",
        "max = [2.0, 2.0, 1e-9]",
        "the workspace is 1e-9 m on axis z, expected at least 0.001 m",
    );
    case("center = [-0.5, 0.6]", "center = [-0.5, 6e6]", "the obstacle's center has 6e6 m");
    case(
        "name = \"paper\"",
        &format!("name = \"{}\"", "n".repeat(300)),
        "name is 300 bytes long, expected at most 256",
    );
    case("name = \"paper\"", "name = \"a\\u0000b\"", "name holds a control character");
    let vertices: Vec<String> = (0..1001)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / 1001.0;
            format!("[{}, {}]", 0.1 * a.cos(), 0.1 * a.sin())
        })
        .collect();
    let polygon = format!("shape = \"polygon\"\nvertices = [{}] #<", vertices.join(", "));
    case(
        "shape = \"box\"\ncenter = [-0.5, 0.6]\nsize = [0.5, 0.3]",
        &polygon,
        "a polygon of 1001 vertices, expected at most 1000",
    );
}

/// The bound on sensor-obstacle pairs (docs/model.md §11) admits the scale
/// benchmark's largest case, 16,000 sensors and 8,000 obstacles, and refuses
/// more than 2e8 pairs at the `[sensors]` table, before anything else.
#[test]
fn sensor_obstacle_pairs_are_bounded() {
    let text = common::paper_text();
    let start = text.find("[[sensor]]").unwrap();
    let end = text.find("[router]").unwrap();
    // L sensors all at the origin, and R obstacles with the paper's four.
    let scenario = |l: usize, r: usize| {
        let sensors = "[[sensor]]\npose = [0.0, 0.0, 0.0]\n".repeat(l);
        let obstacles =
            "[[obstacle]]\nshape = \"circle\"\ncenter = [1.0, 1.0]\nradius = 0.1\nheight = 0.5\n".repeat(r - 4);
        format!("{}{sensors}{obstacles}\n{}", &text[..start], &text[end..])
    };
    // 16,000 x 8,000 passes the bound: the next check refuses the starts.
    let e = Scenario::from_toml(&scenario(16_000, 8_000), Path::new("s.toml")).unwrap_err().to_string();
    assert!(e.contains("sensor 2 starts within 2 body radii (0.12 m) of sensor 1"), "{e}");
    let big = scenario(20_001, 10_000);
    let e = Scenario::from_toml(&big, Path::new("big.toml")).unwrap_err().to_string();
    let line = line_of(&big, "[sensors]");
    assert!(
        e.starts_with(&format!("big.toml:{line}:1: "))
            && e.contains(
                "20001 sensors and 10000 obstacles make 200010000 sensor-obstacle pairs, expected at most 2e8"
            ),
        "{e}"
    );
}

/// The check that no two sensors start within two body radii is linear in
/// the team (a grid); it names the same pair a plain scan would: the first
/// offending sensor, and the first earlier one it is too close to.
#[test]
fn crowded_starts_name_the_first_pair() {
    let mut team = String::new();
    for (x, y) in [(1.6, -1.6), (1.7, 1.7), (-1.7, -1.7), (1.75, 1.7), (-1.7, 1.5), (1.7, 1.75)] {
        team.push_str(&format!("[[sensor]]\npose = [{x}, {y}, 0.0]\n"));
    }
    let text = common::paper_text();
    let start = text.find("[[sensor]]").unwrap();
    let end = text.find("[router]").unwrap();
    let crowded = format!("{}{team}\n{}", &text[..start], &text[end..]);
    let e = Scenario::from_toml(&crowded, Path::new("c.toml")).unwrap_err().to_string();
    assert!(e.contains("sensor 4 starts within 2 body radii (0.12 m) of sensor 2"), "{e}");
    // A large, well-spaced team (3,737 sensors 2.5 cm apart, clear of the
    // obstacles) validates.
    let mut big = String::new();
    for i in 0..37 * 101 {
        let (x, y) = (1.0 + (i % 37) as f64 * 0.025, -1.9 + (i / 37) as f64 * 0.025);
        big.push_str(&format!("[[sensor]]\npose = [{x}, {y}, 0.0]\n"));
    }
    let grid = format!("{}{big}\n{}", &text[..start], &text[end..]).replace("body_radius = 0.06", "body_radius = 0.01");
    let s = Scenario::from_toml(&grid, Path::new("g.toml")).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.sensor_starts.len(), 37 * 101);
}

/// Found by the robustness audit: errors pointed at the wrong line.
#[test]
fn errors_point_at_the_culprit() {
    // A duration no control step could cover is the duration's fault.
    case("duration = 60.0", "duration = 1e308", "more than the 1e8 one run may have");
    // An empty list of sensors is reported at its own key.
    let text = common::paper_text();
    let (start, end) = (text.find("[[sensor]]").unwrap(), text.find("[router]").unwrap());
    let empty = format!("sensor = []\n{}\n{}", &text[..start], &text[end..]);
    let line = empty.lines().position(|l| l == "sensor = []").unwrap() + 1;
    rejects(&empty, line, "no [[sensor]] table");
}
