//! Reading a 60 s paper run directory back, drawing its four figures (PNG
//! and SVG), and writing its replay page.
//!
//! Run: `cargo bench -p skyrelay-plot --bench figures`.

use criterion::{Criterion, criterion_group, criterion_main};
use skyrelay::Scenario;
use skyrelay::output::write_run;
use skyrelay::rundir::RunData;
use skyrelay_plot::{Format, default_instants, plot_run};
use std::hint::black_box;
use std::path::Path;

fn figures(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/paper.toml");
    let scenario = Scenario::load(&path).expect("the shipped paper scenario is valid");
    let tmp = tempfile::tempdir().expect("a temporary directory");
    let dir = tmp.path().join("paper");
    write_run(&scenario, &dir, false).expect("the run is written");
    let run = RunData::read(&dir).expect("the run reads back");
    let at = default_instants(&run);

    c.bench_function("paper_read_run_directory", |b| b.iter(|| RunData::read(black_box(&dir)).expect("reads")));
    let mut group = c.benchmark_group("paper_four_figures");
    group.sample_size(10);
    group.bench_function("png", |b| b.iter(|| plot_run(black_box(&run), &at, Format::Png).expect("drawn")));
    group.bench_function("svg", |b| b.iter(|| plot_run(black_box(&run), &at, Format::Svg).expect("drawn")));
    group.finish();
    let page = dir.join("replay.html");
    c.bench_function("paper_replay_html", |b| {
        b.iter(|| skyrelay_plot::replay::write(black_box(&run), &page).expect("written"))
    });
}

criterion_group!(benches, figures);
criterion_main!(benches);
