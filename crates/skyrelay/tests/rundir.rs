//! Reading a run directory back (`skyrelay::rundir`): what `write_run`
//! wrote comes back exactly, and a damaged directory is refused with the
//! file, line and column of the damage.

mod common;

use skyrelay::Simulation;
use skyrelay::output::write_run;
use skyrelay::rundir::{RunData, RunDirError};
use skyrelay::scene::Scene;
use std::path::Path;

fn paper_run(dir: &Path, seconds: f64) -> (skyrelay::Scenario, skyrelay::metrics::Summary) {
    let mut scenario = common::load("paper.toml");
    scenario.set_duration(seconds).unwrap();
    let summary = write_run(&scenario, dir, false).unwrap();
    (scenario, summary)
}

#[test]
fn a_run_directory_reads_back_what_the_simulation_recorded() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("paper");
    let (scenario, summary) = paper_run(&dir, 30.0);
    let run = RunData::read(&dir).unwrap();
    let memory = Simulation::run_to_memory(&scenario).unwrap();
    assert_eq!(run.scene, Scene::of(&scenario));
    assert_eq!(run.trajectory.len(), memory.rows.len());
    for (k, row) in memory.rows.iter().enumerate() {
        assert_eq!(run.trajectory.t[k], row.t);
        assert_eq!(run.trajectory.reward[k], row.reward);
        assert_eq!(run.trajectory.connected[k], row.connected);
        assert_eq!(run.trajectory.router[2][k], memory.routers_at(k)[0].position.z);
        for (i, s) in memory.sensors_at(k).iter().enumerate() {
            assert_eq!((run.trajectory.sensors[i].x[k], run.trajectory.sensors[i].y[k]), (s.x, s.y));
            assert_eq!(run.trajectory.sensors[i].covered[k], s.covered);
        }
    }
    assert_eq!(run.summary, summary);
    assert_eq!(run.events.len(), memory.events.len());
    assert_eq!(run.events[0].kind, "coverage_lost");
    // Rows by time: at or just before.
    assert_eq!(run.trajectory.row_at(0.0), 0);
    assert_eq!(run.trajectory.row_at(0.015), 1);
    assert_eq!(run.trajectory.row_at(1e9), run.trajectory.len() - 1);
}

/// Replaces line `line` (1-based) of `dir/file` with `text`.
fn damage(dir: &Path, file: &str, line: usize, text: &str) {
    let path = dir.join(file);
    let content = std::fs::read_to_string(&path).unwrap();
    let mut lines: Vec<&str> = content.lines().collect();
    lines[line - 1] = text;
    std::fs::write(&path, lines.join("\n") + "\n").unwrap();
}

fn invalid_at(dir: &Path) -> (String, usize, usize, String) {
    match RunData::read(dir) {
        Err(RunDirError::Invalid { path, line, column, message }) => {
            (path.file_name().unwrap().to_string_lossy().into_owned(), line, column, message)
        }
        other => panic!("expected an Invalid error, got {other:?}"),
    }
}

#[test]
fn damaged_files_are_refused_at_their_line_and_column() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("paper");
    paper_run(&dir, 3.0);
    let pristine: Vec<(String, Vec<u8>)> = ["trajectory.csv", "events.jsonl", "scene.json", "summary.json"]
        .iter()
        .map(|f| (f.to_string(), std::fs::read(dir.join(f)).unwrap()))
        .collect();
    let restore = || {
        for (f, bytes) in &pristine {
            std::fs::write(dir.join(f), bytes).unwrap();
        }
    };
    // A number replaced by text in row 3: column of the field.
    let row = String::from_utf8(pristine[0].1.clone()).unwrap().lines().nth(2).unwrap().to_string();
    let second = row.find(',').unwrap();
    damage(
        &dir,
        "trajectory.csv",
        3,
        &format!("{},oops{}", &row[..second], &row[row[second + 1..].find(',').unwrap() + second + 1..]),
    );
    let (file, line, column, message) = invalid_at(&dir);
    assert_eq!((file.as_str(), line, column), ("trajectory.csv", 3, second + 2), "{message}");
    assert!(message.contains("\"oops\""), "{message}");
    restore();
    // A short row.
    damage(&dir, "trajectory.csv", 4, "0.03,1,2");
    let (_, line, _, message) = invalid_at(&dir);
    assert_eq!(line, 4);
    assert!(message.contains("3 fields, expected 43"), "{message}");
    restore();
    // A header for another team.
    damage(&dir, "trajectory.csv", 1, "t,s1_x");
    let (_, line, column, message) = invalid_at(&dir);
    assert_eq!((line, column), (1, 7), "{message}");
    restore();
    // Time going backwards.
    let rows: Vec<String> = String::from_utf8(pristine[0].1.clone()).unwrap().lines().map(str::to_string).collect();
    damage(&dir, "trajectory.csv", 5, &rows[2]);
    let (_, line, _, message) = invalid_at(&dir);
    assert_eq!(line, 5);
    assert!(message.contains("does not come after"), "{message}");
    restore();
    // A flag that is not 0 or 1.
    damage(&dir, "trajectory.csv", 2, &rows[1].replacen(",1,", ",2,", 1));
    let (_, _, _, message) = invalid_at(&dir);
    assert!(message.contains("flag"), "{message}");
    restore();
    // A broken event line.
    damage(&dir, "events.jsonl", 1, "{\"t\": 2.75, \"kind\": }");
    let (file, line, column, _) = invalid_at(&dir);
    assert_eq!((file.as_str(), line, column), ("events.jsonl", 1, 21));
    restore();
    // A scene of another version, a summary that is not JSON.
    std::fs::write(
        dir.join("scene.json"),
        String::from_utf8(pristine[2].1.clone()).unwrap().replace("\"version\": 1", "\"version\": 7"),
    )
    .unwrap();
    let (file, _, _, message) = invalid_at(&dir);
    assert_eq!(file, "scene.json");
    assert!(message.contains("version 7"), "{message}");
    restore();
    std::fs::write(dir.join("summary.json"), "{\"steps\": 12").unwrap();
    assert_eq!(invalid_at(&dir).0, "summary.json");
    restore();
    assert!(RunData::read(&dir).is_ok());
}

#[test]
fn missing_incomplete_and_empty_directories_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    assert!(matches!(RunData::read(&tmp.path().join("nothing")), Err(RunDirError::NotADirectory { .. })));
    let dir = tmp.path().join("paper");
    paper_run(&dir, 1.0);
    std::fs::remove_file(dir.join("scene.json")).unwrap();
    let e = RunData::read(&dir).unwrap_err();
    assert!(matches!(e, RunDirError::Io { .. }) && e.to_string().contains("scene.json"), "{e}");
    std::fs::write(dir.join("INCOMPLETE"), "This run directory is incomplete: the run stopped: disk full\n").unwrap();
    let e = RunData::read(&dir).unwrap_err();
    assert!(e.to_string().contains("incomplete") && e.to_string().contains("disk full"), "{e}");
    let empty = tmp.path().join("empty");
    paper_run(&empty, 1.0);
    std::fs::write(empty.join("trajectory.csv"), skyrelay::record::TrajectoryLayout::paper(3).header() + "\n").unwrap();
    assert!(RunData::read(&empty).unwrap_err().to_string().contains("no rows"));
}

/// Found by the robustness audit: a trajectory cut to half its rows beside
/// a summary that still said 60 s was drawn as if whole; an `INCOMPLETE`
/// that is a link to /dev/zero was read until memory ran out, and a FIFO
/// one blocked.
#[test]
fn damaged_directories_and_hostile_markers_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("r");
    paper_run(&dir, 2.0);
    let path = dir.join("trajectory.csv");
    let whole = std::fs::read_to_string(&path).unwrap();
    let half: Vec<&str> = whole.lines().take(101).collect();
    std::fs::write(&path, half.join("\n") + "\n").unwrap();
    let e = RunData::read(&dir).expect_err("a cut trajectory is refused").to_string();
    assert!(e.contains("summary.json") && e.contains("cut short"), "{e}");
    std::fs::write(&path, &whole).unwrap();
    RunData::read(&dir).unwrap();
    // A summary of another team.
    let summary = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    let other = summary.replacen("\"coverage_fraction\": [", "\"coverage_fraction\": [0.5, ", 1);
    std::fs::write(dir.join("summary.json"), other).unwrap();
    let e = RunData::read(&dir).expect_err("another team's summary is refused").to_string();
    assert!(e.contains("4 sensors"), "{e}");
    std::fs::write(dir.join("summary.json"), &summary).unwrap();
    // A huge bad field is quoted in part.
    let long = whole.replacen("\n0.01,", &format!("\n{},", "x".repeat(1 << 20)), 1);
    assert_ne!(long, whole);
    std::fs::write(&path, long).unwrap();
    let e = RunData::read(&dir).expect_err("a bad field is refused").to_string();
    assert!(e.len() < 1000 && e.contains("xx\"..."), "{e}");
    std::fs::write(&path, &whole).unwrap();
    #[cfg(unix)]
    {
        let marker = dir.join("INCOMPLETE");
        std::os::unix::fs::symlink("/dev/zero", &marker).unwrap();
        let e = RunData::read(&dir).expect_err("marked incomplete");
        assert!(matches!(e, RunDirError::Incomplete { .. }), "{e}");
        std::fs::remove_file(&marker).unwrap();
        assert!(std::process::Command::new("mkfifo").arg(&marker).status().unwrap().success());
        let e = RunData::read(&dir).expect_err("marked incomplete");
        assert!(e.to_string().contains("cannot be read"), "{e}");
    }
}

/// Figures of an earlier run go only when the new run's files are in
/// place, before the directory stops being marked incomplete; a forced
/// rerun that fails keeps them with the earlier run.
#[test]
fn stale_figures_go_with_the_earlier_run_only() {
    use skyrelay::output::{RunOptions, write_run_with};
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("r");
    let (mut scenario, _) = paper_run(&dir, 1.0);
    std::fs::write(dir.join("top.png"), "earlier figure").unwrap();
    let options =
        RunOptions { overwrite: true, stale: vec!["top.png".into(), "absent.png".into()], ..Default::default() };
    // A rerun that overflows double precision fails: everything is kept.
    let mut failing = scenario.clone();
    failing.sensor_starts[0].speed = 1e308;
    assert!(write_run_with(&failing, &dir, &options).is_err());
    assert_eq!(std::fs::read_to_string(dir.join("top.png")).unwrap(), "earlier figure");
    assert!(!dir.join("INCOMPLETE").exists());
    scenario.set_duration(2.0).unwrap();
    let summary = write_run_with(&scenario, &dir, &options).unwrap();
    assert!(!dir.join("top.png").exists() && !dir.join("INCOMPLETE").exists());
    assert_eq!(RunData::read(&dir).unwrap().summary, summary);
}
