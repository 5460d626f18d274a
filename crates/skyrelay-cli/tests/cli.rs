//! The real `skyrelay` binary, run in a temporary directory.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn scenarios() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios")
}

fn skyrelay(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_skyrelay")).args(args).current_dir(dir).output().expect("the binary runs")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// Writes the paper scenario, shortened to `duration` seconds, into `dir`.
fn short_paper(dir: &Path, duration: f64) -> PathBuf {
    let paper = std::fs::read_to_string(scenarios().join("paper.toml")).unwrap();
    let path = dir.join("short.toml");
    std::fs::write(&path, paper.replace("duration = 60.0", &format!("duration = {duration}"))).unwrap();
    path
}

#[test]
fn run_writes_the_run_directory_under_runs_by_default() {
    let tmp = tempfile::tempdir().unwrap();
    let scenario = short_paper(tmp.path(), 2.0);
    let out = skyrelay(tmp.path(), &["run", scenario.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let stdout = text(&out.stdout);
    assert!(stdout.contains("mission:") && stdout.contains("connected"), "{stdout}");
    let dir = tmp.path().join("runs/paper");
    let csv = std::fs::read_to_string(dir.join("trajectory.csv")).unwrap();
    let mut lines = csv.lines();
    let header = lines.next().unwrap();
    assert!(header.starts_with("t,s1_x,s1_y,s1_theta,s1_v,s1_a,s1_omega,s1_eta_t,s1_eta_c,s1_eta_o,s1_covered,s2_x"));
    assert!(header.ends_with("r_ux,r_uy,r_uz,connected,reward,target"));
    assert_eq!(lines.count(), 201);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["steps"], 200);
    assert_eq!(summary["mission_complete"], false);
    for key in
        ["connected_fraction", "coverage_fraction", "longest_outage", "router_effort", "wall_time", "target_times"]
    {
        assert!(summary.get(key).is_some(), "summary lacks {key}");
    }
    // Every event line is JSON with t and kind.
    for line in std::fs::read_to_string(dir.join("events.jsonl")).unwrap().lines() {
        let e: serde_json::Value = serde_json::from_str(line).unwrap();
        assert!(e["t"].is_number() && e["kind"].is_string());
    }
    // No partial file is left behind.
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .filter(|n| n.to_string_lossy().starts_with('.'))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

#[test]
fn refuses_to_overwrite_without_force() {
    let tmp = tempfile::tempdir().unwrap();
    let scenario = short_paper(tmp.path(), 0.5);
    let s = scenario.to_str().unwrap();
    assert_eq!(skyrelay(tmp.path(), &["run", s, "--out", "out", "--quiet"]).status.code(), Some(0));
    let first = std::fs::read(tmp.path().join("out/trajectory.csv")).unwrap();
    // A second run into the same directory is refused, and nothing changes.
    let out = skyrelay(tmp.path(), &["run", s, "--out", "out", "--duration", "0.2"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("--force"), "{}", text(&out.stderr));
    assert_eq!(std::fs::read(tmp.path().join("out/trajectory.csv")).unwrap(), first);
    // With --force it is replaced; a user's other file is left alone.
    std::fs::write(tmp.path().join("out/notes.txt"), "mine").unwrap();
    let out = skyrelay(tmp.path(), &["run", s, "--out", "out", "--duration", "0.2", "--force", "--quiet"]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert!(out.stdout.is_empty(), "--quiet prints nothing");
    let csv = std::fs::read_to_string(tmp.path().join("out/trajectory.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 21);
    assert_eq!(std::fs::read_to_string(tmp.path().join("out/notes.txt")).unwrap(), "mine");
    // The earlier trajectory, moved aside to be removed, is gone.
    let mut names: Vec<_> = std::fs::read_dir(tmp.path().join("out"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["events.jsonl", "notes.txt", "scene.json", "summary.json", "trajectory.csv"]);
    // A scenario name that is not a plain directory name needs --out.
    let odd = tmp.path().join("odd.toml");
    std::fs::write(&odd, std::fs::read_to_string(&scenario).unwrap().replace("name = \"paper\"", "name = \"../up\""))
        .unwrap();
    let out = skyrelay(tmp.path(), &["run", odd.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("--out"), "{}", text(&out.stderr));
    // A file where the directory should be.
    std::fs::write(tmp.path().join("file"), "x").unwrap();
    assert_eq!(skyrelay(tmp.path(), &["run", s, "--out", "file"]).status.code(), Some(2));
}

#[test]
fn integrator_and_duration_overrides() {
    let tmp = tempfile::tempdir().unwrap();
    let scenario = short_paper(tmp.path(), 1.0);
    let s = scenario.to_str().unwrap();
    for method in ["exact", "rk4", "dopri5"] {
        let out = skyrelay(tmp.path(), &["run", s, "--out", method, "--integrator", method, "--duration", "0.3"]);
        assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(tmp.path().join(method).join("summary.json")).unwrap())
                .unwrap();
        assert_eq!(summary["integrator"], method);
        assert_eq!(summary["steps"], 30);
    }
    let out = skyrelay(tmp.path(), &["run", s, "--duration", "-1"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("duration"));
    let out = skyrelay(tmp.path(), &["run", s, "--integrator", "euler"]);
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn check_describes_a_valid_file() {
    let tmp = tempfile::tempdir().unwrap();
    let out = skyrelay(tmp.path(), &["check", scenarios().join("large-team.toml").to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(0));
    let stdout = text(&out.stdout);
    for needle in
        ["valid scenario \"large-team\"", "sensors:    7", "obstacles:  5", "polygon", "circle", "targets:    3"]
    {
        assert!(stdout.contains(needle), "`{needle}` missing from:\n{stdout}");
    }
}

/// Each kind of bad input: exit code 2 and one `FILE:LINE:COL:` message,
/// never a panic.
#[test]
fn bad_input_exits_2_with_file_line_column() {
    let tmp = tempfile::tempdir().unwrap();
    let paper = std::fs::read_to_string(scenarios().join("paper.toml")).unwrap();
    let cases: &[(&str, &str, &str, &str)] = &[
        ("syntax", "dt = 0.01 ", "dt = = 0.01 ", ""),
        ("unknown", "walls = true", "walls = true\nshiny = true", "unknown field `shiny`"),
        ("type", "k0 = 0.75", "k0 = [0.75]", "expected a number"),
        ("nonfinite", "k1 = 0.75", "k1 = nan", "non-finite"),
        ("dcol", "d_col = 0.2", "d_col = 0.6", "coverage_radius / 2"),
        ("beta", "beta = [0.295, 0.125, 0.105]", "beta = [0.1, 0.125, 0.105]", "strictly decreasing"),
        ("in-obstacle", "pose = [-1.55, 1.25,", "pose = [-0.5, 0.6,", "obstacle 1"),
        ("dt", "dt = 0.01 ", "dt = 0 ", "dt (s) must be > 0"),
        (
            "polygon",
            "shape = \"box\"\ncenter = [-0.5, 0.6]\nsize = [0.5, 0.3]",
            "shape = \"polygon\"\nvertices = [[0, 0], [1, 1], [1, 0], [0, 1]]",
            "polygon",
        ),
    ];
    for (name, old, new, expected) in cases {
        let path = tmp.path().join(format!("{name}.toml"));
        assert!(paper.contains(old), "{name}");
        std::fs::write(&path, paper.replacen(old, new, 1)).unwrap();
        let line = paper.find(old).map(|at| paper[..at].matches('\n').count() + 1).unwrap();
        for cmd in ["check", "run"] {
            let out = skyrelay(tmp.path(), &[cmd, path.to_str().unwrap()]);
            let stderr = text(&out.stderr);
            assert_eq!(out.status.code(), Some(2), "{name} ({cmd}): {stderr}");
            assert!(!stderr.contains("panicked"), "{stderr}");
            let first = stderr.lines().next().unwrap();
            let prefix = format!("{}:", path.display());
            assert!(first.starts_with(&prefix), "{name}: {first}");
            let mut parts = first[prefix.len()..].splitn(3, ':');
            let got_line: usize = parts.next().unwrap().parse().unwrap();
            let _col: usize = parts.next().unwrap().parse().unwrap();
            assert!(got_line >= line && got_line <= line + 1, "{name}: line {got_line}, expected {line}: {first}");
            assert!(first.contains(expected), "{name}: {first}");
        }
    }
    // A missing file and a usage error are bad input too.
    assert_eq!(skyrelay(tmp.path(), &["check", "nope.toml"]).status.code(), Some(2));
    assert_eq!(skyrelay(tmp.path(), &["run"]).status.code(), Some(2));
    assert_eq!(skyrelay(tmp.path(), &["frobnicate"]).status.code(), Some(2));
}

#[test]
fn help_explains_the_commands() {
    let tmp = tempfile::tempdir().unwrap();
    let out = skyrelay(tmp.path(), &["--help"]);
    assert_eq!(out.status.code(), Some(0));
    let help = text(&out.stdout);
    assert!(help.contains("run") && help.contains("check") && help.contains("Exit codes"));
    let out = skyrelay(tmp.path(), &["run", "--help"]);
    let help = text(&out.stdout);
    for flag in ["--out", "--integrator", "--duration", "--force", "--quiet"] {
        assert!(help.contains(flag), "run --help lacks {flag}");
    }
}

#[test]
fn a_binary_file_is_bad_input_with_its_position() {
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("binary.toml");
    std::fs::write(&path, b"[scenario]\nname = \"a\xff\"\n").unwrap();
    let out = skyrelay(tmp.path(), &["check", path.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = text(&out.stderr);
    assert!(stderr.starts_with(&format!("{}:2:10: ", path.display())), "{stderr}");
    assert!(stderr.contains("UTF-8"), "{stderr}");
}

/// Valid but absurd magnitudes overflow double precision: the run stops with
/// a message and exit code 1, and writes no trajectory with infinities.
#[test]
fn overflow_stops_the_run_without_writing_infinities() {
    let tmp = tempfile::tempdir().unwrap();
    let paper = std::fs::read_to_string(scenarios().join("paper.toml")).unwrap();
    let path = tmp.path().join("fast.toml");
    std::fs::write(&path, paper.replacen("speed = 0.0", "speed = 1e308", 1)).unwrap();
    let out = skyrelay(tmp.path(), &["run", path.to_str().unwrap(), "--out", "fast"]);
    assert_eq!(out.status.code(), Some(1));
    let stderr = text(&out.stderr);
    assert!(stderr.contains("double precision") && stderr.contains("t = "), "{stderr}");
    let dir = tmp.path().join("fast");
    assert!(!dir.join("summary.json").exists() && !dir.join("trajectory.csv").exists());
    // Only the marker is left, saying why.
    assert_eq!(names(&dir), ["INCOMPLETE"]);
    let marker = std::fs::read_to_string(dir.join("INCOMPLETE")).unwrap();
    assert!(marker.contains("double precision"), "{marker}");
}

/// The file names in `dir`, sorted.
fn names(dir: &Path) -> Vec<String> {
    let mut n: Vec<String> =
        std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    n.sort();
    n
}

/// A forced rerun that fails leaves the earlier complete run exactly as it
/// was: its files are replaced only once the new run has finished.
#[test]
fn a_failed_forced_rerun_keeps_the_earlier_results() {
    let tmp = tempfile::tempdir().unwrap();
    let good = short_paper(tmp.path(), 2.0);
    assert_eq!(skyrelay(tmp.path(), &["run", good.to_str().unwrap(), "--out", "r", "-q"]).status.code(), Some(0));
    let before: Vec<Vec<u8>> = ["trajectory.csv", "events.jsonl", "scene.json", "summary.json"]
        .map(|f| std::fs::read(tmp.path().join("r").join(f)).unwrap())
        .to_vec();
    let text_good = std::fs::read_to_string(&good).unwrap();
    let bad = tmp.path().join("fast.toml");
    std::fs::write(&bad, text_good.replacen("speed = 0.0", "speed = 1e308", 1)).unwrap();
    let out = skyrelay(tmp.path(), &["run", bad.to_str().unwrap(), "--out", "r", "--force"]);
    assert_eq!(out.status.code(), Some(1));
    assert_eq!(names(&tmp.path().join("r")), ["events.jsonl", "scene.json", "summary.json", "trajectory.csv"]);
    let after: Vec<Vec<u8>> = ["trajectory.csv", "events.jsonl", "scene.json", "summary.json"]
        .map(|f| std::fs::read(tmp.path().join("r").join(f)).unwrap())
        .to_vec();
    assert!(before == after, "the earlier run changed");
}

/// `--record-every K` keeps rows 0, K, 2K, ... and the last; the summary
/// still counts every step.
#[test]
fn record_every_thins_the_trajectory_only() {
    let tmp = tempfile::tempdir().unwrap();
    let scenario = short_paper(tmp.path(), 10.0);
    let out = skyrelay(tmp.path(), &["run", scenario.to_str().unwrap(), "--out", "r", "--record-every", "300", "-q"]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let csv = std::fs::read_to_string(tmp.path().join("r/trajectory.csv")).unwrap();
    let times: Vec<&str> = csv.lines().skip(1).map(|l| l.split(',').next().unwrap()).collect();
    assert_eq!(times, ["0.0", "3.0", "6.0", "9.0", "10.0"]);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(tmp.path().join("r/summary.json")).unwrap()).unwrap();
    assert_eq!(summary["steps"], 1000);
    let out = skyrelay(tmp.path(), &["run", scenario.to_str().unwrap(), "--out", "s", "--record-every", "0"]);
    assert_eq!(out.status.code(), Some(2));
    // A trajectory that would be too large is refused up front, with advice.
    let out = skyrelay(tmp.path(), &["run", scenario.to_str().unwrap(), "--out", "s", "--duration", "1e6"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("--record-every 97"), "{}", text(&out.stderr));
    assert!(!tmp.path().join("s").exists());
}

/// SIGINT stops a run at the next step: exit code 130, no partial files,
/// and the directory marked INCOMPLETE with the time it stopped.
#[test]
fn an_interrupted_run_is_marked_incomplete() {
    let tmp = tempfile::tempdir().unwrap();
    let scenario = short_paper(tmp.path(), 2.0);
    let child = Command::new(env!("CARGO_BIN_EXE_skyrelay"))
        .args(["run", scenario.to_str().unwrap(), "--out", "r", "--duration", "1e6", "--record-every", "100000"])
        .current_dir(tmp.path())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until the run has started writing.
    let marker = tmp.path().join("r/INCOMPLETE");
    for _ in 0..200 {
        if marker.exists() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    std::thread::sleep(std::time::Duration::from_millis(200));
    let kill = Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    assert!(kill.success());
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(130), "{}", text(&out.stderr));
    assert!(text(&out.stderr).contains("INCOMPLETE"), "{}", text(&out.stderr));
    assert_eq!(names(&tmp.path().join("r")), ["INCOMPLETE"]);
    assert!(std::fs::read_to_string(&marker).unwrap().contains("interrupted at t = "));
}

/// A full disk, simulated by a file-size limit (`ulimit -f`, with SIGXFSZ
/// ignored so that writes fail with EFBIG): a clear message, exit code 1,
/// no partial or complete-looking file.
#[test]
fn a_full_disk_fails_cleanly() {
    let tmp = tempfile::tempdir().unwrap();
    let scenario = short_paper(tmp.path(), 60.0);
    let script = format!(
        "trap '' XFSZ; ulimit -f 256; exec '{}' run '{}' --out r",
        env!("CARGO_BIN_EXE_skyrelay"),
        scenario.display()
    );
    let out = Command::new("sh").args(["-c", &script]).current_dir(tmp.path()).output().unwrap();
    assert_eq!(out.status.code(), Some(1), "{}", text(&out.stderr));
    let stderr = text(&out.stderr);
    assert!(stderr.contains("File too large") || stderr.contains("No space"), "{stderr}");
    assert_eq!(names(&tmp.path().join("r")), ["INCOMPLETE"]);
}

/// An output directory that cannot be created, and a scenario path that is
/// a directory: messages naming them and non-zero exit codes.
#[test]
fn unwritable_output_and_unreadable_scenario() {
    let tmp = tempfile::tempdir().unwrap();
    let scenario = short_paper(tmp.path(), 1.0);
    let out = skyrelay(tmp.path(), &["run", scenario.to_str().unwrap(), "--out", "/proc/skyrelay-cannot-write-here"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out.stderr).contains("/proc/skyrelay-cannot-write-here"), "{}", text(&out.stderr));
    std::fs::write(tmp.path().join("file"), "x").unwrap();
    let out = skyrelay(tmp.path(), &["run", scenario.to_str().unwrap(), "--out", "file"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("not a directory"), "{}", text(&out.stderr));
    let out = skyrelay(tmp.path(), &["run", tmp.path().to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("cannot read the scenario file"), "{}", text(&out.stderr));
}

/// `generate`, then `train` with a small feature grid, then `compare`.
#[test]
fn generate_train_compare() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let out = skyrelay(dir, &["generate", "--count", "3", "--seed", "4", "--out", "gen", "--sensors", "1..3"]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir.join("gen")).unwrap().map(|e| e.unwrap().path()).collect();
    files.sort();
    assert_eq!(files.len(), 3);
    for f in &files {
        let out = skyrelay(dir, &["check", f.to_str().unwrap()]);
        assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    }
    // Never into a non-empty directory without --force.
    let again = skyrelay(dir, &["generate", "--count", "1", "--out", "gen"]);
    assert_eq!(again.status.code(), Some(2));

    // 4 RBFs x 9 actions keeps the debug build fast.
    std::fs::write(dir.join("small.toml"), "[lspi]\ncentres = [[0.0, 1.0], [0.0, 1.0], [0.0], [0.0]]\n").unwrap();
    let train = ["train", "gen", "--episodes", "2", "--seed", "3", "--config", "small.toml", "--out", "p.json", "-q"];
    let out = skyrelay(dir, &train);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let policy: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("p.json")).unwrap()).unwrap();
    assert_eq!(policy["theta"].as_array().unwrap().len(), 36);
    assert_eq!(policy["training"]["transitions"], 2 * 600);
    // The policy names its learning curve's checksum: the two belong together.
    let curve_bytes = std::fs::read(dir.join("p.curve.csv")).unwrap();
    assert_eq!(policy["training"]["curve"], skyrelay::lspi::policy::checksum_of(&curve_bytes).as_str());
    // Bad output paths and zero episodes are refused before any training.
    std::fs::create_dir(dir.join("pdir")).unwrap();
    for (args, expected) in [
        (vec!["train", "gen", "--episodes", "2", "--out", "pdir", "--force"], "not a regular file"),
        (vec!["train", "gen", "--episodes", "0", "--out", "q.json"], "--episodes 0"),
        (vec!["train", "gen", "--episodes", "2", "--out", "nowhere/q.json"], "no such directory"),
    ] {
        let out = skyrelay(dir, &args);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {}", text(&out.stderr));
        assert!(text(&out.stderr).contains(expected), "{}", text(&out.stderr));
    }
    assert!(!names(dir).iter().any(|n| n.contains(".partial")), "{:?}", names(dir));
    let curve = std::fs::read_to_string(dir.join("p.curve.csv")).unwrap();
    assert_eq!(curve.lines().count(), 3);
    assert!(curve.starts_with("episode,scenario,reward_mean,connected_fraction"));
    assert_eq!(skyrelay(dir, &train).status.code(), Some(2), "refuses to overwrite the policy");
    // The statistics beside the policy, named in it; the figure beside the curve.
    assert!(dir.join("p.stats").is_file());
    assert_eq!(policy["statistics"]["file"], "p.stats");
    assert!(std::fs::read(dir.join("p.learning-curve.png")).unwrap().starts_with(b"\x89PNG"));

    // Continuing a policy: its episodes go on counting, the summary compares
    // with the potential router.
    let out = skyrelay(dir, &["train", "gen", "--episodes", "2", "--policy", "p.json", "--out", "p2.json"]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let stdout = text(&out.stdout);
    assert!(stdout.contains("episodes 3-4 (learning)") && stdout.contains("final policy flown"), "{stdout}");
    assert!(stdout.contains("potential"), "{stdout}");
    let p2: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("p2.json")).unwrap()).unwrap();
    assert_eq!(p2["training"]["episodes"], 4);
    assert_eq!(p2["training"]["transitions"], 4 * 600);

    // Flying missions with one learner: the policy after each, the curve.
    let fly = ["fly", "gen", "--policy", "p.json", "--learn", "--missions", "4", "--out", "f.json", "-q", "--force"];
    let out = skyrelay(dir, &fly);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert!(dir.join("f.stats").is_file());
    let missions = std::fs::read_to_string(dir.join("f.curve.csv")).unwrap();
    assert_eq!(missions.lines().count(), 5, "{missions}");
    assert!(missions.lines().next().unwrap().ends_with(",shielded"));
    let f: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("f.json")).unwrap()).unwrap();
    assert_eq!(f["training"]["episodes"], 6, "2 of training and 4 missions");
    let out = skyrelay(dir, &["fly", "gen", "--policy", "f.json", "--curve", "frozen.csv"]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert!(text(&out.stdout).contains("flew 3 missions"), "{}", text(&out.stdout));
    for (args, expected) in [
        (vec!["fly", "gen", "--policy", "none", "--curve", "x.csv"], "untrained"),
        (vec!["fly", "gen", "--learn", "--curve", "x.csv"], "--learn needs --out"),
        (vec!["fly", "gen", "--learn", "--out", "g.json", "--forgetting", "0"], "--forgetting 0"),
        (vec!["fly", "gen", "--policy", "tests-missing.json", "--curve", "x.csv"], "tests-missing.json"),
    ] {
        let out = skyrelay(dir, &args);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {}", text(&out.stderr));
        assert!(text(&out.stderr).contains(expected), "{args:?}: {}", text(&out.stderr));
    }

    let compare = [
        "compare",
        "gen",
        "--router",
        "potential",
        "--router",
        "centroid",
        "--router",
        "mec",
        "--router",
        "lspi:p.json",
        "--router",
        "lspi-online:p.json",
        "--router",
        "lspi-online-bare",
        "--jobs",
        "2",
        "--out",
        "cmp",
    ];
    let out = skyrelay(dir, &compare);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert!(text(&out.stdout).contains("lspi:p.json") && text(&out.stdout).contains("centroid"));
    let csv = std::fs::read_to_string(dir.join("cmp/compare.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    assert!(header.starts_with(
        "router,scenarios,connected_fraction_mean,connected_fraction_min,longest_outage_max,reward_mean,router_effort_mean,scenarios_with_outage"
    ));
    assert!(header.contains(",coverage_bound_mean,gap_to_bound_mean,"), "{header}");
    assert_eq!(csv.lines().count(), 7);
    assert_eq!(std::fs::read_to_string(dir.join("cmp/runs.csv")).unwrap().lines().count(), 19);
    assert!(std::fs::read_to_string(dir.join("cmp/compare.md")).unwrap().contains("| potential | 3 |"));
    // Statistics: each mean inside its interval; differences against the first router.
    let names: Vec<&str> = header.split(',').collect();
    let unique: std::collections::BTreeSet<&str> = names.iter().copied().collect();
    assert_eq!(unique.len(), names.len(), "a column name twice in {header}");
    let at = |row: &[&str], name: &str| row[names.iter().position(|n| *n == name).unwrap()].to_string();
    for line in csv.lines().skip(1) {
        let row: Vec<&str> = line.split(',').collect();
        let (lo, mean, hi): (f64, f64, f64) = (
            at(&row, "connected_fraction_ci_low").parse().unwrap(),
            at(&row, "connected_fraction_mean").parse().unwrap(),
            at(&row, "connected_fraction_ci_high").parse().unwrap(),
        );
        assert!(lo <= mean && mean <= hi, "{line}");
        assert_eq!(at(&row, "connected_fraction_diff").is_empty(), row[0] == "potential", "{line}");
    }
    assert!(dir.join("cmp/compare.png").is_file() && dir.join("cmp/paired.csv").is_file());
    let stdout = text(&out.stdout);
    assert!(stdout.contains("wins_reward") && stdout.contains("connected_fraction_diff"), "{stdout}");

    // A scenario that fails (here: it overflows double precision) is
    // reported and left out for every router; the others are compared.
    let first = std::fs::read_to_string(&files[0]).unwrap();
    assert!(first.contains("\nspeed = 0.0\n"), "generated sensors start at rest");
    std::fs::write(dir.join("gen/zz-overflow.toml"), first.replacen("\nspeed = 0.0\n", "\nspeed = 1e308\n", 1))
        .unwrap();
    let out = skyrelay(dir, &["compare", "gen", "--router", "potential", "--router", "lspi:p.json", "--out", "cmp2"]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert!(
        text(&out.stderr).contains("zz-overflow.toml") && text(&out.stderr).contains("left out"),
        "{}",
        text(&out.stderr)
    );
    let csv = std::fs::read_to_string(dir.join("cmp2/compare.csv")).unwrap();
    let row: Vec<&str> = csv.lines().nth(1).unwrap().split(',').collect();
    assert!(row[0] == "potential" && row[1] == "3" && row[13] == "1", "{csv}");
    let runs = std::fs::read_to_string(dir.join("cmp2/runs.csv")).unwrap();
    // The potential router's run overflows; the scenario is out for both.
    assert!(runs.lines().any(|l| l.starts_with("potential,gen/zz-overflow.toml,,") && l.contains("double precision")));
    assert_eq!(runs.lines().count(), 9, "{runs}");

    // A corrupt policy is refused before anything runs.
    let text_policy = std::fs::read_to_string(dir.join("p.json")).unwrap();
    std::fs::write(dir.join("bad.json"), &text_policy[..text_policy.len() / 2]).unwrap();
    let out = skyrelay(dir, &["compare", "gen", "--router", "lspi:bad.json"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("not valid JSON"), "{}", text(&out.stderr));
}

#[test]
fn run_flies_the_shipped_lspi_policy() {
    let tmp = tempfile::tempdir().unwrap();
    let scenario = short_paper(tmp.path(), 3.0);
    let lspi =
        std::fs::read_to_string(&scenario).unwrap().replace("controller = \"potential\"", "controller = \"lspi\"");
    std::fs::write(&scenario, lspi).unwrap();
    let out = skyrelay(tmp.path(), &["run", scenario.to_str().unwrap(), "--out", "r"]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let check = skyrelay(tmp.path(), &["check", scenario.to_str().unwrap()]);
    assert!(
        text(&check.stdout).contains("LSPI controller (the shipped policy, frozen, shield margin 0.1"),
        "{}",
        text(&check.stdout)
    );
}

/// Paths that are not regular files, as a scenario or as a policy: refused
/// at once (never read from, so a FIFO or /dev/zero cannot block the run
/// or fill memory).
#[test]
fn special_files_are_refused_without_reading() {
    let tmp = tempfile::tempdir().unwrap();
    let out = skyrelay(tmp.path(), &["check", "/dev/zero"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("not a regular file"), "{}", text(&out.stderr));
    let fifo = tmp.path().join("fifo");
    assert!(Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    let out = skyrelay(tmp.path(), &["check", fifo.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let scenario = short_paper(tmp.path(), 1.0);
    let text_s = std::fs::read_to_string(&scenario).unwrap().replace(
        "controller = \"potential\"",
        &format!("controller = \"lspi\"\nlspi = {{ policy = \"{}\" }}", fifo.display()),
    );
    std::fs::write(&scenario, text_s).unwrap();
    let out = skyrelay(tmp.path(), &["check", scenario.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("cannot use the policy"), "{}", text(&out.stderr));
}

/// `run --plot`, `plot` and `view` write their files into the run
/// directory, refuse to replace them without --force, and a forced rerun
/// removes the figures of the run it replaced.
#[test]
fn plot_and_view_write_figures_and_the_replay() {
    let tmp = tempfile::tempdir().unwrap();
    let scenario = short_paper(tmp.path(), 6.0);
    let out = skyrelay(tmp.path(), &["run", scenario.to_str().unwrap(), "--out", "r", "--plot"]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert!(text(&out.stdout).contains("top.png, view3d.png, reward.png, distances.png"), "{}", text(&out.stdout));
    let dir = tmp.path().join("r");
    for f in ["top.png", "view3d.png", "reward.png", "distances.png"] {
        assert!(std::fs::read(dir.join(f)).unwrap().starts_with(b"\x89PNG\r\n\x1a\n"), "{f}");
    }
    let before = std::fs::read(dir.join("top.png")).unwrap();
    let again = skyrelay(tmp.path(), &["plot", "r", "--at", "1,2,3"]);
    assert_eq!(again.status.code(), Some(2));
    assert!(
        text(&again.stderr).contains("already exist") && text(&again.stderr).contains("--force"),
        "{}",
        text(&again.stderr)
    );
    assert_eq!(std::fs::read(dir.join("top.png")).unwrap(), before, "refused means untouched");
    let forced = skyrelay(tmp.path(), &["plot", "r", "--at", "1,2,3", "--force", "--format", "svg"]);
    assert_eq!(forced.status.code(), Some(0), "{}", text(&forced.stderr));
    assert!(std::fs::read_to_string(dir.join("top.svg")).unwrap().contains("<svg"));
    let outside = skyrelay(tmp.path(), &["plot", "r", "--at", "7", "--force"]);
    assert_eq!(outside.status.code(), Some(2));
    assert!(text(&outside.stderr).contains("outside the run"), "{}", text(&outside.stderr));

    let view = skyrelay(tmp.path(), &["view", "r"]);
    assert_eq!(view.status.code(), Some(0), "{}", text(&view.stderr));
    let html = std::fs::read_to_string(dir.join("replay.html")).unwrap();
    assert!(html.starts_with("<!doctype html>") && html.contains("id=\"run-data\""));
    assert_eq!(skyrelay(tmp.path(), &["view", "r"]).status.code(), Some(2), "no silent overwrite");
    let elsewhere = skyrelay(tmp.path(), &["view", "r", "--out", "elsewhere.html", "-q"]);
    assert_eq!(elsewhere.status.code(), Some(0));
    assert!(text(&elsewhere.stdout).is_empty());
    assert!(tmp.path().join("elsewhere.html").is_file());

    // A forced rerun: the earlier run's figures go with its data.
    let rerun = skyrelay(tmp.path(), &["run", scenario.to_str().unwrap(), "--out", "r", "--force"]);
    assert_eq!(rerun.status.code(), Some(0), "{}", text(&rerun.stderr));
    assert!(text(&rerun.stdout).contains("removed"), "{}", text(&rerun.stdout));
    assert_eq!(names(&dir), ["events.jsonl", "scene.json", "summary.json", "trajectory.csv"]);
}

/// `plot RUN_A RUN_B --out DIR`: the runs of one scenario on one figure
/// set; without --out, with several instants, or with runs of another
/// scene it is bad input.
#[test]
fn plot_overlays_several_runs_into_one_directory() {
    let tmp = tempfile::tempdir().unwrap();
    let scenario = short_paper(tmp.path(), 4.0);
    let s = scenario.to_str().unwrap();
    for (router, dir) in [("potential", "a"), ("mec", "b")] {
        let out = skyrelay(tmp.path(), &["run", s, "--router", router, "--out", dir, "-q"]);
        assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    }
    let out = skyrelay(tmp.path(), &["plot", "a", "b", "--out", "figs/ab"]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert!(text(&out.stdout).contains("figs/ab/{top.png, reward.png, distances.png}"), "{}", text(&out.stdout));
    assert_eq!(names(&tmp.path().join("figs/ab")), ["distances.png", "reward.png", "top.png"]);
    let again = skyrelay(tmp.path(), &["plot", "a", "b", "--out", "figs/ab"]);
    assert_eq!(again.status.code(), Some(2), "no silent overwrite");
    let column =
        skyrelay(tmp.path(), &["plot", "a", "b", "--out", "figs/col", "--layout", "column", "--format", "svg"]);
    assert_eq!(column.status.code(), Some(0), "{}", text(&column.stderr));
    assert_eq!(names(&tmp.path().join("figs/col")), ["distances.svg", "reward.svg", "top.svg"]);
    let one = skyrelay(tmp.path(), &["plot", "a", "--out", "figs/a", "--at", "2"]);
    assert_eq!(one.status.code(), Some(0), "{}", text(&one.stderr));
    assert_eq!(names(&tmp.path().join("figs/a")).len(), 4);
    assert!(!tmp.path().join("a/top.png").exists(), "--out keeps the run directory as it was");

    let expect_bad = |args: &[&str], needle: &str| {
        let out = skyrelay(tmp.path(), args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        assert!(text(&out.stderr).contains(needle), "{args:?}: {}", text(&out.stderr));
    };
    expect_bad(&["plot", "a", "b"], "pass --out DIR");
    expect_bad(&["plot", "a", "b", "--out", "x", "--at", "1,2"], "one instant");
    expect_bad(&["plot", "a", "b", "--out", "x", "--at", "9"], "outside the run");
    let single = scenarios().join("single-sensor.toml");
    let out =
        skyrelay(tmp.path(), &["run", single.to_str().unwrap(), "--out", "c", "-q", "--set", "scenario.duration=2"]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    expect_bad(&["plot", "a", "c", "--out", "x"], "not a run of the same scene");
}

/// `animate`: a GIF by default, never over an existing file without
/// --force; an MP4 through ffmpeg, with a clear message where there is none.
#[test]
fn animate_writes_a_gif_and_an_mp4_only_through_ffmpeg() {
    let tmp = tempfile::tempdir().unwrap();
    let scenario = short_paper(tmp.path(), 2.0);
    let out = skyrelay(tmp.path(), &["run", scenario.to_str().unwrap(), "--out", "r", "-q"]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let out = skyrelay(tmp.path(), &["animate", "r", "--fps", "2"]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert!(text(&out.stdout).contains("5 frames"), "{}", text(&out.stdout));
    let gif = std::fs::read(tmp.path().join("r/animation.gif")).unwrap();
    assert!(gif.starts_with(b"GIF89a"));
    let again = skyrelay(tmp.path(), &["animate", "r", "--fps", "2"]);
    assert_eq!(again.status.code(), Some(2), "no silent overwrite");
    assert!(text(&again.stderr).contains("--force"), "{}", text(&again.stderr));
    for (args, needle) in [
        (&["animate", "r", "--out", "a.avi"][..], "expected a .gif or .mp4"),
        (&["animate", "r", "--fps", "0", "--out", "z.gif"][..], "--fps 0"),
        (&["animate", "r", "--fps", "60", "--out", "z.gif"][..], "at most 50"),
        (&["animate", "missing"][..], "not a run directory"),
    ] {
        let out = skyrelay(tmp.path(), args);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {}", text(&out.stderr));
        assert!(text(&out.stderr).contains(needle), "{args:?}: {}", text(&out.stderr));
    }
    // No ffmpeg on the PATH: a runtime failure that says what to do, and
    // no file left behind.
    let empty = tmp.path().join("empty-path");
    std::fs::create_dir(&empty).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_skyrelay"))
        .args(["animate", "r", "--fps", "2", "--out", "v.mp4"])
        .current_dir(tmp.path())
        .env("PATH", &empty)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1), "{}", text(&out.stderr));
    assert!(text(&out.stderr).contains("ffmpeg is not installed"), "{}", text(&out.stderr));
    assert!(!tmp.path().join("v.mp4").exists());
    assert!(names(tmp.path()).iter().all(|n| !n.contains("mp4")), "{:?}", names(tmp.path()));
    // With ffmpeg (CI installs it): an MP4 file.
    if Command::new("ffmpeg").arg("-version").output().is_ok_and(|o| o.status.success()) {
        let out = skyrelay(tmp.path(), &["animate", "r", "--fps", "2", "--out", "v.mp4"]);
        assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
        let mp4 = std::fs::read(tmp.path().join("v.mp4")).unwrap();
        assert_eq!(&mp4[4..8], b"ftyp", "an MP4 container");
    }
}

/// Output into a closed pipe (`skyrelay ... | head`) ends the printing
/// quietly: no panic, and the command still finishes its work.
#[test]
fn a_closed_pipe_ends_the_output_quietly() {
    let tmp = tempfile::tempdir().unwrap();
    let scenario = short_paper(tmp.path(), 1.0);
    for args in [vec!["check", scenario.to_str().unwrap()], vec!["run", scenario.to_str().unwrap(), "--out", "r"]] {
        let (reader, writer) = std::io::pipe().unwrap();
        drop(reader);
        let out = Command::new(env!("CARGO_BIN_EXE_skyrelay"))
            .args(&args)
            .current_dir(tmp.path())
            .stdout(writer)
            .stderr(std::process::Stdio::piped())
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(0), "{args:?}: {}", text(&out.stderr));
        assert!(!text(&out.stderr).contains("panicked"), "{args:?}: {}", text(&out.stderr));
    }
    assert!(tmp.path().join("r/summary.json").is_file(), "the run finished and wrote its files");
}

/// Plotting a missing, incomplete or damaged run directory is bad input:
/// exit 2 and a message naming the file (and line and column).
#[test]
fn plotting_a_broken_run_directory_is_bad_input() {
    let tmp = tempfile::tempdir().unwrap();
    let scenario = short_paper(tmp.path(), 1.0);
    assert_eq!(skyrelay(tmp.path(), &["run", scenario.to_str().unwrap(), "--out", "r", "-q"]).status.code(), Some(0));
    let dir = tmp.path().join("r");
    let expect_bad = |args: &[&str], needle: &str| {
        let out = skyrelay(tmp.path(), args);
        let stderr = text(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(needle), "{args:?}: expected {needle:?} in {stderr}");
        assert!(!stderr.contains("panicked") && !stderr.contains("backtrace"), "{stderr}");
    };
    expect_bad(&["plot", "missing"], "missing: not a run directory");
    expect_bad(&["view", "missing"], "missing: not a run directory");
    expect_bad(&["plot", "short.toml"], "not a run directory");

    let csv = std::fs::read_to_string(dir.join("trajectory.csv")).unwrap();
    let mut lines: Vec<String> = csv.lines().map(str::to_string).collect();
    lines[2] = lines[2].replacen(',', ",x", 1);
    std::fs::write(dir.join("trajectory.csv"), lines.join("\n")).unwrap();
    expect_bad(&["plot", "r"], "trajectory.csv:3:");
    expect_bad(&["view", "r"], "trajectory.csv:3:");
    std::fs::write(dir.join("trajectory.csv"), &csv[..csv.len() / 2]).unwrap();
    expect_bad(&["plot", "r"], "trajectory.csv:");
    std::fs::write(dir.join("trajectory.csv"), &csv).unwrap();

    std::fs::write(dir.join("summary.json"), "not json").unwrap();
    expect_bad(&["plot", "r"], "summary.json:1:");
    std::fs::remove_file(dir.join("scene.json")).unwrap();
    expect_bad(&["plot", "r"], "scene.json");
    std::fs::write(dir.join("INCOMPLETE"), "This run directory is incomplete: the run stopped: interrupted\n").unwrap();
    expect_bad(&["plot", "r"], "the run is incomplete");
    assert!(!dir.join("top.png").exists(), "nothing is drawn from a broken directory");
}

/// Waits until `path` exists (at most 5 s).
fn wait_for(path: &Path) {
    for _ in 0..500 {
        if path.exists() {
            return;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    panic!("{} never appeared", path.display());
}

/// Found by the robustness audit: a second run into a directory another run
/// is writing shared its temporary files and left a directory that looked
/// complete around a corrupt trajectory. Now the second run is refused
/// (exit 2) and the first finishes undisturbed.
#[test]
fn a_second_run_into_a_busy_directory_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let scenario = short_paper(tmp.path(), 2.0);
    let first = Command::new(env!("CARGO_BIN_EXE_skyrelay"))
        .args(["run", scenario.to_str().unwrap(), "--out", "c", "--duration", "4000", "--record-every", "100", "-q"])
        .current_dir(tmp.path())
        .spawn()
        .unwrap();
    wait_for(&tmp.path().join("c/INCOMPLETE"));
    let single = scenarios().join("single-sensor.toml");
    let second = skyrelay(tmp.path(), &["run", single.to_str().unwrap(), "--out", "c", "--force", "-q"]);
    assert_eq!(second.status.code(), Some(2), "{}", text(&second.stderr));
    assert!(
        text(&second.stderr).contains("another skyrelay run is writing this directory"),
        "{}",
        text(&second.stderr)
    );
    let out = first.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(0));
    assert_eq!(names(&tmp.path().join("c")), ["events.jsonl", "scene.json", "summary.json", "trajectory.csv"]);
    let summary = std::fs::read_to_string(tmp.path().join("c/summary.json")).unwrap();
    assert!(summary.contains("\"steps\": 400000"), "the first run's own summary");
    let rows = std::fs::read_to_string(tmp.path().join("c/trajectory.csv")).unwrap().lines().count();
    assert_eq!(rows, 1 + 4001, "header and every 100th row of 400,000 steps");
}

/// Found by the robustness audit: temporary files followed symlinks
/// planted at their names, overwriting files outside the run directory,
/// and `view --out` replaced a FIFO by a regular file.
#[cfg(unix)]
#[test]
fn planted_symlinks_and_special_files_are_never_written_through() {
    use std::os::unix::fs::symlink;
    let tmp = tempfile::tempdir().unwrap();
    let scenario = short_paper(tmp.path(), 2.0);
    let victim = tmp.path().join("victim.txt");
    std::fs::write(&victim, "keep me").unwrap();
    assert_eq!(skyrelay(tmp.path(), &["run", scenario.to_str().unwrap(), "--out", "v", "-q"]).status.code(), Some(0));
    // Links at every name the earlier builds used for temporary files.
    for name in [".summary.json.partial", ".trajectory.csv.partial", ".top.partial.png", ".replay.html.partial"] {
        symlink(&victim, tmp.path().join("v").join(name)).unwrap();
    }
    let rerun = skyrelay(tmp.path(), &["run", scenario.to_str().unwrap(), "--out", "v", "--force", "--plot", "-q"]);
    assert_eq!(rerun.status.code(), Some(0), "{}", text(&rerun.stderr));
    let view = skyrelay(tmp.path(), &["view", "v", "--force", "-q"]);
    assert_eq!(view.status.code(), Some(0), "{}", text(&view.stderr));
    assert_eq!(std::fs::read_to_string(&victim).unwrap(), "keep me");
    for f in ["summary.json", "trajectory.csv", "top.png", "replay.html"] {
        assert!(std::fs::symlink_metadata(tmp.path().join("v").join(f)).unwrap().is_file(), "{f}");
    }
    // An output path that is a FIFO is refused, and stays a FIFO.
    let fifo = tmp.path().join("pipe");
    assert!(Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    let out = skyrelay(tmp.path(), &["view", "v", "--out", "pipe", "--force", "-q"]);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
    assert!(text(&out.stderr).contains("not a regular file"), "{}", text(&out.stderr));
    assert!(std::os::unix::fs::FileTypeExt::is_fifo(&std::fs::symlink_metadata(&fifo).unwrap().file_type()));
}

/// Found by the robustness audit: `generate` with huge counts aborted or
/// panicked, and `compare --jobs 10000` ran 500 times slower than needed.
#[test]
fn huge_counts_and_thread_requests_are_bounded() {
    let tmp = tempfile::tempdir().unwrap();
    for sensors in ["1000000000000", "18446744073709551615", "1..4294967297"] {
        let out = skyrelay(tmp.path(), &["generate", "--count", "1", "--out", "g", "--sensors", sensors]);
        assert_eq!(out.status.code(), Some(2), "--sensors {sensors}: {}", text(&out.stderr));
        assert!(text(&out.stderr).contains("more than 1000"), "{}", text(&out.stderr));
    }
    let out = skyrelay(tmp.path(), &["generate", "--count", "100000000", "--out", "g", "--force"]);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
    let paper = scenarios().join("paper.toml");
    let out = skyrelay(tmp.path(), &["compare", paper.to_str().unwrap(), "--router", "potential", "--jobs", "10000"]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert!(text(&out.stderr).contains("--jobs 10000 capped at 1 ("), "{}", text(&out.stderr));
}

/// Ctrl-C during a forced rerun over a complete run keeps the earlier run,
/// and says so (it said "marked INCOMPLETE", though nothing was).
#[test]
fn an_interrupted_forced_rerun_says_the_earlier_run_is_kept() {
    let tmp = tempfile::tempdir().unwrap();
    let scenario = short_paper(tmp.path(), 1.0);
    assert_eq!(skyrelay(tmp.path(), &["run", scenario.to_str().unwrap(), "--out", "r", "-q"]).status.code(), Some(0));
    let before = std::fs::read(tmp.path().join("r/summary.json")).unwrap();
    let child = Command::new(env!("CARGO_BIN_EXE_skyrelay"))
        .args([
            "run",
            scenario.to_str().unwrap(),
            "--out",
            "r",
            "--force",
            "--duration",
            "1e6",
            "--record-every",
            "100000",
        ])
        .current_dir(tmp.path())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    wait_for(&tmp.path().join("r/INCOMPLETE"));
    std::thread::sleep(std::time::Duration::from_millis(200));
    assert!(Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap().success());
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(130), "{}", text(&out.stderr));
    assert!(text(&out.stderr).contains("the earlier run is kept as it was"), "{}", text(&out.stderr));
    assert!(!tmp.path().join("r/INCOMPLETE").exists());
    assert_eq!(std::fs::read(tmp.path().join("r/summary.json")).unwrap(), before);
}

/// A dangling `--out` symlink is bad input (exit 2), not a runtime failure.
#[cfg(unix)]
#[test]
fn a_dangling_out_symlink_is_bad_input() {
    let tmp = tempfile::tempdir().unwrap();
    let scenario = short_paper(tmp.path(), 1.0);
    std::os::unix::fs::symlink(tmp.path().join("nowhere"), tmp.path().join("link")).unwrap();
    let out = skyrelay(tmp.path(), &["run", scenario.to_str().unwrap(), "--out", "link"]);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
    assert!(text(&out.stderr).contains("exists and is not a directory"), "{}", text(&out.stderr));
    assert!(!tmp.path().join("nowhere").exists());
}

#[test]
fn set_overrides_values_and_run_router_names_its_directory() {
    let tmp = tempfile::tempdir().unwrap();
    let scenario = short_paper(tmp.path(), 2.0);
    let s = scenario.to_str().unwrap();
    let sets =
        ["--set", "router.coverage_radius=1.2", "--set", "integrator.method=rk4", "--set", "scenario.duration=1"];
    let out = skyrelay(tmp.path(), &[&["run", s, "--router", "mec", "-q"][..], &sets].concat());
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    // Another router into its own default directory, beside the file's.
    let out = skyrelay(tmp.path(), &["run", s, "--router", "centroid", "-q"]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let out = skyrelay(tmp.path(), &["run", s]);
    assert!(text(&out.stdout).contains("router:      potential, coverage radius 1 m, seed 1"), "{}", text(&out.stdout));
    let summary = |dir: &str| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(tmp.path().join("runs").join(dir).join("summary.json")).unwrap())
            .unwrap()
    };
    let mec = summary("paper-mec");
    assert_eq!(mec["steps"], 100);
    assert_eq!(mec["integrator"], "rk4");
    let p = &mec["provenance"];
    assert_eq!(
        (p["router"].as_str(), p["coverage_radius"].as_f64(), p["seed"].as_u64()),
        (Some("mec"), Some(1.2), Some(1))
    );
    assert_eq!(summary("paper-centroid")["provenance"]["router"], "centroid");
    assert_eq!(summary("paper")["provenance"]["router"], "potential");
    assert_ne!(summary("paper")["provenance"]["scenario_hash"], mec["provenance"]["scenario_hash"]);
    let lspi = skyrelay(tmp.path(), &["run", s, "--router", "lspi", "--out", "lspi", "-q"]);
    assert_eq!(lspi.status.code(), Some(0), "{}", text(&lspi.stderr));
    let l: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(tmp.path().join("lspi/summary.json")).unwrap()).unwrap();
    assert!(l["provenance"]["policy_checksum"].as_str().unwrap().starts_with("fnv1a64:"));

    // A bad override: exit 2 naming it, on every command that reads scenarios.
    for args in [
        &["run", s, "--set", "router.coverage_radius=0"][..],
        &["check", s, "--set", "router.coverage_radius=0"],
        &["compare", s, "--router", "potential", "--set", "router.coverage_radius=0"],
        &["train", s, "--episodes", "1", "--out", "p.json", "--set", "router.coverage_radius=0"],
        &["fly", s, "--set", "router.coverage_radius=0"],
    ] {
        let out = skyrelay(tmp.path(), args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = text(&out.stderr);
        assert!(err.contains("short.toml: --set router.coverage_radius=0: coverage_radius (m) must be > 0"), "{err}");
    }
    let out = skyrelay(tmp.path(), &["check", s, "--set", "nokey"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("expected KEY=VALUE"), "{}", text(&out.stderr));
}

/// A small sweep: 3 generated scenarios + the paper's, 2 routers, 2 radii,
/// 2 seeds, 4 s runs.
fn small_sweep(dir: &Path) -> PathBuf {
    let paper = scenarios().join("paper.toml");
    let text = format!(
        "[sweep]\nname = \"small\"\nscenarios = [{paper:?}]\ngenerate = {{ count = 3, seed = 5, sensors = \"2..4\" }}\n\
         routers = [\"potential\", \"mec\"]\nseeds = [1, 2]\nbootstrap = 500\n\n[set]\nscenario.duration = 4\n\n\
         [grid]\n\"router.coverage_radius\" = [0.9, 1.1]\n"
    );
    let path = dir.join("small.toml");
    std::fs::write(&path, text).unwrap();
    path
}

fn csv_rows(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(str::to_string).collect();
    (header, lines.map(|l| l.split(',').map(str::to_string).collect()).collect())
}

#[test]
fn sweep_writes_cells_and_statistics_that_recompute() {
    let tmp = tempfile::tempdir().unwrap();
    let sweep = small_sweep(tmp.path());
    let out = skyrelay(tmp.path(), &["sweep", sweep.to_str().unwrap(), "--out", "full"]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let dir = tmp.path().join("full");
    for f in ["cells.csv", "summary.csv", "paired.csv", "sweep.png", "sweep.svg", "journal.jsonl"] {
        assert!(dir.join(f).is_file(), "{f}");
    }
    // 2 radii x (1 file + 3 generated) x 2 seeds x 2 routers.
    let (h, cells) = csv_rows(&dir.join("cells.csv"));
    assert_eq!(cells.len(), 2 * 4 * 2 * 2);
    let col = |name: &str| h.iter().position(|c| c == name).unwrap_or_else(|| panic!("{name}"));
    assert!(cells.iter().all(|c| c[col("steps")] == "400" && c[col("error")].is_empty()));
    let (sh, summary) = csv_rows(&dir.join("summary.csv"));
    let scol = |name: &str| sh.iter().position(|c| c == name).unwrap();
    // Every mean and std recomputed from cells.csv.
    for row in &summary {
        let metric = &row[scol("metric")];
        let values: Vec<f64> = cells
            .iter()
            .filter(|c| c[col("router")] == row[0] && c[col("router.coverage_radius")] == row[1])
            .filter_map(|c| c[col(metric)].parse::<f64>().ok())
            .collect();
        assert_eq!(row[scol("n")], values.len().to_string(), "{row:?}");
        if values.is_empty() {
            continue;
        }
        let mean = values.iter().sum::<f64>() / values.len() as f64;
        let got: f64 = row[scol("mean")].parse().unwrap();
        assert!((got - mean).abs() <= 1e-12 * mean.abs().max(1.0), "{row:?} vs {mean}");
        let (lo, hi): (f64, f64) = (row[scol("ci_low")].parse().unwrap(), row[scol("ci_high")].parse().unwrap());
        let (min, max) = values.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(*v), b.max(*v)));
        assert!(min <= lo && lo <= mean + 1e-12 && mean - 1e-12 <= hi && hi <= max, "{row:?}");
        if values.len() > 1 {
            let var = values.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (values.len() - 1) as f64;
            let std: f64 = row[scol("std")].parse().unwrap();
            assert!((std - var.sqrt()).abs() <= 1e-9 * var.sqrt().max(1.0), "{row:?}");
        }
    }
    // Paired: mean differences recomputed.
    let (ph, paired) = csv_rows(&dir.join("paired.csv"));
    let pcol = |name: &str| ph.iter().position(|c| c == name).unwrap();
    let row = paired.iter().find(|r| r[pcol("metric")] == "connected_fraction" && r[2] == "0.9").unwrap();
    let pick = |router: &str| -> Vec<f64> {
        cells
            .iter()
            .filter(|c| c[col("router")] == router && c[col("router.coverage_radius")] == "0.9")
            .map(|c| c[col("connected_fraction")].parse().unwrap())
            .collect()
    };
    let d: Vec<f64> = pick("mec").iter().zip(pick("potential")).map(|(a, b)| a - b).collect();
    let mean = d.iter().sum::<f64>() / d.len() as f64;
    assert!((row[pcol("mean_difference")].parse::<f64>().unwrap() - mean).abs() < 1e-12);
    let wins = d.iter().filter(|x| **x > 0.0).count();
    assert_eq!(row[pcol("wins")], wins.to_string());

    // Killed (a torn last journal line, no tables) and resumed: the same files.
    let journal = std::fs::read_to_string(dir.join("journal.jsonl")).unwrap();
    let killed = tmp.path().join("killed");
    std::fs::create_dir(&killed).unwrap();
    let keep: Vec<&str> = journal.lines().take(9).collect();
    let torn = &journal.lines().nth(9).unwrap()[..40];
    std::fs::write(killed.join("journal.jsonl"), keep.join("\n") + "\n" + torn).unwrap();
    let out = skyrelay(tmp.path(), &["sweep", sweep.to_str().unwrap(), "--out", "killed", "--resume"]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert!(text(&out.stdout).contains("24 run now, 8 from the journal"), "{}", text(&out.stdout));
    // Four shards, merged.
    let mut shards = Vec::new();
    for k in 1..=4 {
        let name = format!("shard{k}");
        let out = skyrelay(
            tmp.path(),
            &["sweep", sweep.to_str().unwrap(), "--out", &name, "--shard", &format!("{k}/4"), "-q"],
        );
        assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
        assert!(!tmp.path().join(&name).join("summary.csv").exists());
        shards.push(name);
    }
    let mut args = vec!["sweep-merge"];
    args.extend(shards.iter().map(String::as_str));
    let out = skyrelay(tmp.path(), &[&args[..], &["--out", "merged"][..]].concat());
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    for f in ["cells.csv", "summary.csv", "paired.csv", "journal.jsonl", "sweep.svg"] {
        let full = std::fs::read(dir.join(f)).unwrap();
        assert!(full == std::fs::read(killed.join(f)).unwrap(), "{f} differs after resuming");
        assert!(full == std::fs::read(tmp.path().join("merged").join(f)).unwrap(), "{f} differs after merging");
    }
    // Three shards of four are not the sweep.
    let out = skyrelay(tmp.path(), &["sweep-merge", "shard1", "shard2", "shard3", "--out", "part"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("8 of 32 cells are in none of the shards"), "{}", text(&out.stderr));
    // Resuming with another sweep's journal is refused; so is a full directory.
    let other = std::fs::read_to_string(&sweep).unwrap().replace("0.9, 1.1", "0.9, 1.2");
    std::fs::write(tmp.path().join("other.toml"), other).unwrap();
    let out = skyrelay(tmp.path(), &["sweep", "other.toml", "--out", "full", "--resume"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("the journal is of another sweep"), "{}", text(&out.stderr));
    let out = skyrelay(tmp.path(), &["sweep", "other.toml", "--out", "full"]);
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn bad_sweep_files_exit_2_with_the_place() {
    let tmp = tempfile::tempdir().unwrap();
    let sweep = small_sweep(tmp.path());
    let good = std::fs::read_to_string(&sweep).unwrap();
    for (old, new, expected) in [
        ("routers = [\"potential\", \"mec\"]", "routers = [\"potential\", \"warp\"]", ":5:"),
        ("[0.9, 1.1]", "[0.9, -1.0]", "router.coverage_radius=-1.0 on"),
        ("[0.9, 1.1]", "0.9", "must be a list of values"),
        ("scenario.duration = 4", "scenario.duraton = 4", "unknown field `duraton`"),
        ("bootstrap = 500", "bootstrap = 0", "bootstrap must be"),
        ("seeds = [1, 2]", "seeds = [-1]", "seed must be an integer"),
        ("name = \"small\"", "name = \"small\"\ncolour = 1", "unknown field `colour`"),
    ] {
        assert!(good.contains(old), "{old}");
        std::fs::write(&sweep, good.replacen(old, new, 1)).unwrap();
        let out = skyrelay(tmp.path(), &["sweep", sweep.to_str().unwrap(), "--out", "x"]);
        assert_eq!(out.status.code(), Some(2), "{new}");
        let err = text(&out.stderr);
        assert!(err.contains("small.toml:") && err.contains(expected), "{new}: {err}");
        assert!(!tmp.path().join("x").exists(), "nothing is written for a bad sweep");
    }
    let out = skyrelay(tmp.path(), &["sweep", sweep.to_str().unwrap(), "--out", "x", "--shard", "5/4"]);
    assert_eq!(out.status.code(), Some(2));
    std::fs::write(&sweep, &good).unwrap();
    let out = skyrelay(tmp.path(), &["sweep", sweep.to_str().unwrap(), "--out", "x", "--set", "scenario.dt=-1"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("--set scenario.dt=-1 on"), "{}", text(&out.stderr));
    assert!(!tmp.path().join("x").exists());
}

#[test]
fn check_warns_about_a_start_the_router_cannot_serve() {
    let tmp = tempfile::tempdir().unwrap();
    let paper = scenarios().join("paper.toml");
    let p = paper.to_str().unwrap();
    let out = skyrelay(tmp.path(), &["check", p]);
    assert!(!text(&out.stdout).contains("warning"), "{}", text(&out.stdout));
    let out = skyrelay(tmp.path(), &["check", p, "--set", "router.position=[1.9, -1.9, 1.0]"]);
    assert_eq!(out.status.code(), Some(0));
    assert!(
        text(&out.stdout).contains("warning:    the router starts covering none of the 3 sensors"),
        "{}",
        text(&out.stdout)
    );
    let out = skyrelay(tmp.path(), &["check", p, "--set", "router.coverage_radius=0.1", "--set", "sensors.d_col=0.04"]);
    assert!(
        text(&out.stdout).contains("no router position covers the whole team"),
        "{}{}",
        text(&out.stdout),
        text(&out.stderr)
    );
}

#[test]
fn a_sweep_file_without_a_sweep_table_and_paths_from_the_working_directory() {
    let tmp = tempfile::tempdir().unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    std::fs::write(
        tmp.path().join("flat.toml"),
        "scenarios = [\"scenarios/paper.toml\"]\nrouters = [\"potential\", \"centroid\"]\n\n[grid]\nscenario.duration = [1, 2]\n",
    )
    .unwrap();
    // Run from the repository root: the scenario path is not beside the file.
    let out = skyrelay(
        &root,
        &["sweep", tmp.path().join("flat.toml").to_str().unwrap(), "--out", tmp.path().join("o").to_str().unwrap()],
    );
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let (_, cells) = csv_rows(&tmp.path().join("o/cells.csv"));
    assert_eq!(cells.len(), 4);
    assert_eq!(cells.iter().map(|c| c[6].as_str()).collect::<Vec<_>>(), ["3", "3", "3", "3"], "sensors column");
}

/// `check` refuses a target no sensor can reach (exit 2, at its table),
/// warns instead when the file allows it, and `generate --layout traps`
/// writes only files that pass.
#[test]
fn check_refuses_an_unreachable_target_and_generated_traps_pass_it() {
    let tmp = tempfile::tempdir().unwrap();
    let paper = std::fs::read_to_string(scenarios().join("paper.toml")).unwrap();
    // A fence across the workspace at x = 0.7..1 leaves the first target out of reach.
    let fence = "[[obstacle]]\nshape = \"box\"\ncenter = [0.85, 0.0]\nsize = [0.3, 4.0]\nheight = 0.5\n\n[[target]]";
    let fenced = paper.replacen("[[target]]", fence, 1).replace("center = [0.7, 1.0]", "center = [0.4, 1.2]");
    let path = tmp.path().join("fenced.toml");
    std::fs::write(&path, &fenced).unwrap();
    let out = skyrelay(tmp.path(), &["check", path.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stdout));
    let stderr = text(&out.stderr);
    // At the target's `[[target]]` header, two lines above its centre.
    let centre = fenced.lines().position(|l| l.contains("center = [1.3, -0.2]")).unwrap() + 1;
    assert!(stderr.contains(&format!("fenced.toml:{}:1: ", centre - 2)), "{stderr}");
    assert!(stderr.contains("target 1 cannot be reached by sensor(s) 1, 2, 3"), "{stderr}");
    let allowed = fenced.replace("stop_when_done = false", "stop_when_done = false\nallow_unreachable = true");
    std::fs::write(&path, allowed).unwrap();
    let out = skyrelay(tmp.path(), &["check", path.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert!(text(&out.stdout).contains("warning:    target 1 cannot be reached"), "{}", text(&out.stdout));

    let out = skyrelay(tmp.path(), &["generate", "--count", "5", "--seed", "3", "--layout", "traps", "--out", "traps"]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    for entry in std::fs::read_dir(tmp.path().join("traps")).unwrap() {
        let path = entry.unwrap().path();
        let out = skyrelay(tmp.path(), &["check", path.to_str().unwrap()]);
        assert_eq!(out.status.code(), Some(0), "{}: {}", path.display(), text(&out.stderr));
        assert!(!text(&out.stdout).contains("warning:    target"), "{}", text(&out.stdout));
    }
}
