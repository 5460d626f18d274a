//! Run directories written, then damaged, then read back and drawn: any
//! edit or truncation of `trajectory.csv`, `events.jsonl`, `scene.json` or
//! `summary.json` gives either a run that draws (SVG figures and the
//! replay page) or a `RunDirError`; never a panic, a hang or a figure of a
//! run that disagrees with its summary.
#![no_main]

use arbitrary::Arbitrary;
use libfuzzer_sys::fuzz_target;
use skyrelay::output::write_run;
use skyrelay::rundir::RunData;
use skyrelay::Scenario;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

const FILES: [&str; 4] = ["trajectory.csv", "events.jsonl", "scene.json", "summary.json"];

#[derive(Debug, Arbitrary)]
struct Edit {
    /// Which file (modulo 4).
    file: u8,
    /// Where (modulo the file's length).
    at: u32,
    /// What: 0 overwrite a byte, 1 insert it, 2 delete a byte, 3 cut the file here.
    op: u8,
    byte: u8,
}

#[derive(Debug, Arbitrary)]
struct Input {
    edits: Vec<Edit>,
    /// Seconds of the run (0.1 to 2.6).
    seconds: u8,
}

/// The pristine files of short paper runs, by duration.
fn pristine(seconds: u8) -> &'static [Vec<u8>; 4] {
    static RUNS: OnceLock<Vec<[Vec<u8>; 4]>> = OnceLock::new();
    let runs = RUNS.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/paper.toml");
        (0..4)
            .map(|k| {
                let mut s = Scenario::load(&path).unwrap();
                s.set_duration(0.1 + 0.8 * k as f64).unwrap();
                let out = dir.path().join(format!("r{k}"));
                write_run(&s, &out, false).unwrap();
                FILES.map(|f| std::fs::read(out.join(f)).unwrap())
            })
            .collect()
    });
    &runs[usize::from(seconds) % runs.len()]
}

fn damaged(input: &Input, dir: &Path) -> PathBuf {
    let mut files = pristine(input.seconds).clone();
    for e in input.edits.iter().take(16) {
        let f = &mut files[usize::from(e.file) % 4];
        let at = if f.is_empty() { 0 } else { e.at as usize % f.len() };
        match e.op % 4 {
            0 if !f.is_empty() => f[at] = e.byte,
            1 => f.insert(at, e.byte),
            2 if !f.is_empty() => {
                f.remove(at);
            }
            3 => f.truncate(at),
            _ => {}
        }
    }
    let out = dir.join("run");
    std::fs::create_dir(&out).unwrap();
    for (name, bytes) in FILES.iter().zip(&files) {
        std::fs::write(out.join(name), bytes).unwrap();
    }
    out
}

fuzz_target!(|input: Input| {
    let tmp = tempfile::tempdir().unwrap();
    let dir = damaged(&input, tmp.path());
    let Ok(run) = RunData::read(&dir) else {
        return;
    };
    // What reads back agrees with itself: its last row is the summary's end.
    assert_eq!(*run.trajectory.t.last().unwrap(), run.summary.sim_time);
    let at = skyrelay_plot::default_instants(&run);
    skyrelay_plot::plot_run(&run, &at, skyrelay_plot::Format::Svg).expect("a run that reads back draws");
    skyrelay_plot::replay::write(&run, &dir.join("replay.html")).expect("a run that reads back replays");
});
