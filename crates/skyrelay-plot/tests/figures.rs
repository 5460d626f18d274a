//! The figures and the replay page of real runs: valid PNG / SVG files of
//! the stated size, not blank, different for different runs; a replay page
//! that holds the run and needs no network.

use skyrelay::Scenario;
use skyrelay::output::write_run;
use skyrelay::rundir::RunData;
use skyrelay_plot::{Format, Layout, PLOTS, plot_run};
use std::path::Path;

fn run(name: &str, seconds: f64, dir: &Path) -> RunData {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios").join(name);
    let mut scenario = Scenario::load(&path).unwrap();
    scenario.set_duration(seconds).unwrap();
    write_run(&scenario, dir, false).unwrap();
    RunData::read(dir).unwrap()
}

struct Image {
    width: u32,
    height: u32,
    rgb: Vec<u8>,
}

fn decode(path: &Path) -> Image {
    let decoder = png::Decoder::new(std::fs::File::open(path).unwrap());
    let mut reader = decoder.read_info().unwrap_or_else(|e| panic!("{}: not a PNG: {e}", path.display()));
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!(info.color_type, png::ColorType::Rgb, "{}", path.display());
    buf.truncate(info.buffer_size());
    Image { width: info.width, height: info.height, rgb: buf }
}

/// Distinct colours (quantised to 5 bits a channel) and the fraction of
/// pixels that are not white.
fn content(image: &Image) -> (usize, f64) {
    let mut colours = std::collections::HashSet::new();
    let mut inked = 0;
    for p in image.rgb.chunks(3) {
        colours.insert((p[0] >> 3, p[1] >> 3, p[2] >> 3));
        if p.iter().any(|&c| c < 240) {
            inked += 1;
        }
    }
    (colours.len(), inked as f64 / (image.rgb.len() / 3) as f64)
}

fn pixel_difference(a: &Image, b: &Image) -> f64 {
    if (a.width, a.height) != (b.width, b.height) {
        return 1.0;
    }
    let changed = a.rgb.chunks(3).zip(b.rgb.chunks(3)).filter(|(p, q)| p != q).count();
    changed as f64 / (a.rgb.len() / 3) as f64
}

#[test]
fn png_figures_have_their_size_content_and_differ_between_runs() {
    let tmp = tempfile::tempdir().unwrap();
    let paper = run("paper.toml", 30.0, &tmp.path().join("paper"));
    let large = run("large-team.toml", 20.0, &tmp.path().join("large"));
    let written = plot_run(&paper, &[10.0, 25.0], Format::Png).unwrap();
    assert_eq!(written.len(), 4);
    plot_run(&large, &[10.0, 20.0], Format::Png).unwrap();
    let expected = |run: &RunData, name: &str| match name {
        "top" => skyrelay_plot::top::size(run, 2),
        "view3d" => skyrelay_plot::view3d::size(2),
        _ => skyrelay_plot::series::SIZE,
    };
    for name in PLOTS {
        let file = format!("{name}.png");
        let a = decode(&paper.dir.join(&file));
        let b = decode(&large.dir.join(&file));
        assert_eq!((a.width, a.height), expected(&paper, name), "{file}");
        assert_eq!((b.width, b.height), expected(&large, name), "{file}");
        assert!(a.width >= 1000 && a.height >= 600, "{file}: {}x{}", a.width, a.height);
        let (colours, inked) = content(&a);
        assert!(colours >= 20 && inked > 0.03, "{file}: {colours} colours, {inked:.3} inked");
        let diff = pixel_difference(&a, &b);
        assert!(diff > 0.01, "{file}: the paper and large-team figures differ in only {diff:.4} of pixels");
    }
    // No temporary file is left beside them.
    let leftovers: Vec<_> = std::fs::read_dir(&paper.dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

/// A run of a shipped scenario with overrides (`KEY=VALUE`).
fn run_with(name: &str, seconds: f64, set: &[&str], dir: &Path) -> RunData {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios").join(name);
    let overrides: Vec<skyrelay::Override> = set.iter().map(|s| s.parse().unwrap()).collect();
    let mut scenario = Scenario::load(&path).unwrap().with_overrides(&overrides).unwrap();
    scenario.set_duration(seconds).unwrap();
    write_run(&scenario, dir, false).unwrap();
    RunData::read(dir).unwrap()
}

#[test]
fn overlays_draw_several_runs_of_one_scene_on_one_figure_set() {
    let tmp = tempfile::tempdir().unwrap();
    let potential = run("paper.toml", 20.0, &tmp.path().join("potential"));
    let mec = run_with("paper.toml", 20.0, &["router.controller=mec"], &tmp.path().join("mec"));
    let runs = [potential, mec];
    assert_eq!(skyrelay_plot::run_labels(&runs), ["potential", "mec"]);
    let out = tmp.path().join("overlay");
    std::fs::create_dir(&out).unwrap();
    let written = skyrelay_plot::plot_runs(&runs, &out, 20.0, Format::Png, Layout::Page).unwrap();
    assert_eq!(written.len(), skyrelay_plot::OVERLAYS.len());
    let top = decode(&out.join("top.png"));
    assert_eq!((top.width, top.height), skyrelay_plot::top::size(&runs[0], 2));
    for name in ["reward", "distances"] {
        let overlay = decode(&out.join(format!("{name}.png")));
        assert_eq!((overlay.width, overlay.height), skyrelay_plot::series::SIZE);
        // Each run's series in its colour: black for the first, orange for
        // the second.
        let has = |c: [u8; 3]| overlay.rgb.chunks(3).filter(|p| *p == c).count();
        assert!(has([20, 20, 20]) > 500 && has([230, 120, 0]) > 500, "{name}: both runs' lines");
        plot_run(&runs[0], &[20.0], Format::Png).unwrap();
        let single = decode(&runs[0].dir.join(format!("{name}.png")));
        assert!(pixel_difference(&overlay, &single) > 0.01, "{name}");
    }
    // Byte-identical when drawn again; SVG too.
    let again = tmp.path().join("again");
    std::fs::create_dir(&again).unwrap();
    skyrelay_plot::plot_runs(&runs, &again, 20.0, Format::Png, Layout::Page).unwrap();
    for name in skyrelay_plot::OVERLAYS {
        let file = format!("{name}.png");
        assert_eq!(std::fs::read(out.join(&file)).unwrap(), std::fs::read(again.join(&file)).unwrap(), "{file}");
    }
    skyrelay_plot::plot_runs(&runs, &out, 20.0, Format::Svg, Layout::Page).unwrap();
    let svg = std::fs::read_to_string(out.join("reward.svg")).unwrap();
    assert!(svg.contains("potential: mean") && svg.contains("mec: mean"), "the legend names each run's router");

    // Runs of another scene, or an instant outside a run, are refused.
    let other = run("single-sensor.toml", 5.0, &tmp.path().join("single"));
    let mixed = [runs[0].clone(), other];
    let e = skyrelay_plot::plot_runs(&mixed, &out, 5.0, Format::Png, Layout::Page).unwrap_err().to_string();
    assert!(e.contains("not a run of the same scene"), "{e}");
    let e = skyrelay_plot::plot_runs(&runs, &out, 25.0, Format::Png, Layout::Page).unwrap_err().to_string();
    assert!(e.contains("outside the run"), "{e}");
}

#[test]
fn the_animation_is_a_gif_whose_frames_follow_the_run() {
    use skyrelay_plot::animate;
    let tmp = tempfile::tempdir().unwrap();
    let paper = run("paper.toml", 3.0, &tmp.path().join("paper"));
    let times = animate::frame_times(&paper, 2.5, 1.25).unwrap();
    assert_eq!(times.len(), 7, "0, 0.5, ..., 3 s: {times:?}");
    assert_eq!((times[0], *times.last().unwrap()), (0.0, 3.0));
    let path = tmp.path().join("a.gif");
    let stats = animate::write_gif(&paper, &path, 2.5, 1.25).unwrap();
    assert_eq!(stats.frames, 7);
    assert_eq!(stats.size, animate::frame_size(&paper));
    let bytes = std::fs::read(&path).unwrap();
    assert!(bytes.starts_with(b"GIF89a"));
    assert_eq!(stats.bytes, bytes.len() as u64);

    // Decoded with the crate's own decoder, composed frame over frame: the
    // first and last pictures differ, each frame waits 1/2.5 s (the last
    // holds 2 s more), and the composed last frame is the top view at 3 s
    // up to the palette.
    let mut options = gif::DecodeOptions::new();
    options.set_color_output(gif::ColorOutput::RGBA);
    let mut decoder = options.read_info(std::fs::File::open(&path).unwrap()).unwrap();
    let (w, h) = (decoder.width() as usize, decoder.height() as usize);
    let mut canvas = vec![0u8; w * h * 4];
    let mut pictures = Vec::new();
    let mut delays = Vec::new();
    while let Some(frame) = decoder.read_next_frame().unwrap() {
        delays.push(frame.delay);
        for y in 0..frame.height as usize {
            for x in 0..frame.width as usize {
                let src = &frame.buffer[4 * (y * frame.width as usize + x)..][..4];
                if src[3] != 0 {
                    let at = 4 * ((y + frame.top as usize) * w + x + frame.left as usize);
                    canvas[at..at + 4].copy_from_slice(src);
                }
            }
        }
        pictures.push(canvas.clone());
    }
    assert_eq!(pictures.len(), 7);
    assert!(delays[..6].iter().all(|&d| d == 40) && delays[6] == 240, "{delays:?}");
    let changed = |a: &[u8], b: &[u8]| a.chunks(4).zip(b.chunks(4)).filter(|(p, q)| p != q).count();
    assert!(changed(&pictures[0], &pictures[6]) > 1000, "the run moves");
    assert!(pictures.windows(2).all(|p| changed(&p[0], &p[1]) > 0), "every frame shows a new instant");
    plot_run(&paper, &[3.0], Format::Png).unwrap();
    let still = decode(&paper.dir.join("top.png"));
    assert_eq!((still.width as usize, still.height as usize), (w, h));
    let off = still
        .rgb
        .chunks(3)
        .zip(pictures[6].chunks(4))
        .filter(|(p, q)| (0..3).any(|c| (i32::from(p[c]) - i32::from(q[c])).abs() > 24))
        .count();
    assert!((off as f64) < 0.002 * (w * h) as f64, "{off} pixels off the still figure");

    // Byte-identical when written again, on one thread as on several.
    let again = tmp.path().join("b.gif");
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    one.install(|| animate::write_gif(&paper, &again, 2.5, 1.25)).unwrap();
    assert_eq!(std::fs::read(&again).unwrap(), bytes);
    // Bad timing is refused.
    for (fps, speed, needle) in
        [(0.0, 1.0, "--fps"), (10.0, -1.0, "--speed"), (60.0, 1.0, "at most 50"), (50.0, 0.00001, "frames")]
    {
        let e = animate::write_gif(&paper, &again, fps, speed).unwrap_err().to_string();
        assert!(e.contains(needle), "{fps} {speed}: {e}");
    }
}

#[test]
fn the_column_layout_prints_its_text_at_six_points_a_column_wide() {
    let tmp = tempfile::tempdir().unwrap();
    let paper = run("paper.toml", 20.0, &tmp.path().join("paper"));
    let out = tmp.path().join("column");
    std::fs::create_dir(&out).unwrap();
    let written = skyrelay_plot::plot_run_to(&paper, &[10.0, 20.0], Format::Png, &out, Layout::Column).unwrap();
    // DejaVu Sans: a size-s text has an em of s / 1.164 px.
    let tick_em = 19.0 / 1.1640625;
    let column_pt = 85.0 / 25.4 * 72.0;
    plot_run(&paper, &[10.0, 20.0], Format::Png).unwrap();
    for path in &written {
        let image = decode(path);
        let page = decode(&paper.dir.join(path.file_name().unwrap()));
        let pt = tick_em / f64::from(image.width) * column_pt;
        assert!(pt >= 6.0, "{}: {} px wide, ticks at {pt:.1} pt a column wide", path.display(), image.width);
        assert!(image.width < page.width, "{}: narrower than the page layout", path.display());
        let (colours, inked) = content(&image);
        assert!(colours >= 20 && inked > 0.03, "{}: {colours} colours, {inked:.3} inked", path.display());
    }
}

#[test]
fn figures_are_byte_identical_when_drawn_again() {
    let tmp = tempfile::tempdir().unwrap();
    let paper = run("paper.toml", 10.0, &tmp.path().join("paper"));
    for format in [Format::Png, Format::Svg] {
        let first: Vec<Vec<u8>> =
            plot_run(&paper, &[5.0, 10.0], format).unwrap().iter().map(|p| std::fs::read(p).unwrap()).collect();
        let again: Vec<Vec<u8>> =
            plot_run(&paper, &[5.0, 10.0], format).unwrap().iter().map(|p| std::fs::read(p).unwrap()).collect();
        assert!(first == again, "{format:?}");
    }
}

#[test]
fn the_instants_change_the_views() {
    let tmp = tempfile::tempdir().unwrap();
    let paper = run("paper.toml", 30.0, &tmp.path().join("paper"));
    plot_run(&paper, &[5.0], Format::Png).unwrap();
    let early = decode(&paper.dir.join("top.png"));
    plot_run(&paper, &[28.0], Format::Png).unwrap();
    let late = decode(&paper.dir.join("top.png"));
    assert!(pixel_difference(&early, &late) > 0.01);
    assert!(plot_run(&paper, &[31.0], Format::Png).unwrap_err().to_string().contains("outside the run"));
    assert!(plot_run(&paper, &[], Format::Png).unwrap_err().to_string().contains("0 instants"));
    assert!(plot_run(&paper, &[1.0; 7], Format::Png).unwrap_err().to_string().contains("7 instants"));
}

/// The `width` and `height` attributes of an SVG's root element.
fn svg_size(text: &str) -> (u32, u32) {
    let root = &text[text.find("<svg").expect("an <svg> element")..];
    let root = &root[..root.find('>').unwrap()];
    let attr = |name: &str| -> u32 {
        let start = root.find(&format!("{name}=\"")).unwrap() + name.len() + 2;
        root[start..start + root[start..].find('"').unwrap()].parse().unwrap()
    };
    (attr("width"), attr("height"))
}

#[test]
fn svg_figures_have_their_size_text_and_shapes() {
    let tmp = tempfile::tempdir().unwrap();
    let paper = run("paper.toml", 30.0, &tmp.path().join("paper"));
    let single = run("single-sensor.toml", 30.0, &tmp.path().join("single"));
    plot_run(&paper, &[12.0], Format::Svg).unwrap();
    plot_run(&single, &[12.0], Format::Svg).unwrap();
    for name in PLOTS {
        let file = format!("{name}.svg");
        let a = std::fs::read_to_string(paper.dir.join(&file)).unwrap();
        let b = std::fs::read_to_string(single.dir.join(&file)).unwrap();
        let expected = match name {
            "top" => skyrelay_plot::top::size(&paper, 1),
            "view3d" => skyrelay_plot::view3d::size(1),
            _ => skyrelay_plot::series::SIZE,
        };
        assert_eq!(svg_size(&a), expected, "{file}");
        assert!(a.trim_end().ends_with("</svg>"), "{file}");
        assert!(a.matches("<text").count() >= 10, "{file}: titles, labels and legend");
        let shapes = a.matches("<polygon").count() + a.matches("<polyline").count() + a.matches("<path").count();
        assert!(shapes >= 5, "{file}: {shapes} shapes");
        assert_ne!(a, b, "{file}");
    }
    let top = std::fs::read_to_string(paper.dir.join("top.svg")).unwrap();
    assert!(top.contains("x (m)") && top.contains("Legend"));
}

#[test]
fn the_replay_page_is_self_contained_and_holds_the_run() {
    let tmp = tempfile::tempdir().unwrap();
    let paper = run("paper.toml", 30.0, &tmp.path().join("paper"));
    let path = paper.dir.join("replay.html");
    skyrelay_plot::replay::write(&paper, &path).unwrap();
    let html = std::fs::read_to_string(&path).unwrap();
    // Nothing is fetched: no external script, style, image or font.
    for pattern in ["src=\"http", "href=\"http", "src='http", "@import", "url(http", "<link", "type=\"module\""] {
        assert!(!html.contains(pattern), "the page holds {pattern:?}");
    }
    assert!(html.contains("var SKY3="), "three.js is inlined");
    let start = html.find("<script id=\"run-data\" type=\"application/json\">").unwrap();
    let body = &html[start..];
    let data = &body[body.find('>').unwrap() + 1..body.find("</script>").unwrap()];
    let value: serde_json::Value = serde_json::from_str(data).unwrap();
    assert_eq!(value["frames"]["t"].as_array().unwrap().len(), paper.trajectory.len());
    assert_eq!(value["frames"]["sensors"].as_array().unwrap().len(), 3);
    assert_eq!(value["scene"]["coverage_radius"], 1.0);
    assert_eq!(value["outlines"]["obstacles"].as_array().unwrap().len(), 4);
    assert_eq!(value["outlines"]["targets"][0].as_array().unwrap().len(), 4, "a box is four corners");
    assert_eq!(value["events"][0]["text"], "sensor 2 left the coverage disk");
}
