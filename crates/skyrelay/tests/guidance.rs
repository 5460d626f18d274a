//! Roadmap guidance (docs/guidance.md): traps it escapes, the clearance of
//! its paths, and the reachability check.

use glam::DVec2;
use skyrelay::guidance::{GuidanceMode, Guide};
use skyrelay::record::MemoryRecorder;
use skyrelay::scenario::ScenarioError;
use skyrelay::sim::StepStatus;
use skyrelay::{Scenario, Simulation};
use std::path::{Path, PathBuf};

fn shipped(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios").join(name)
}

fn guided(mut s: Scenario) -> Scenario {
    s.sensors.guidance = GuidanceMode::Roadmap;
    s
}

fn complete(s: &Scenario) -> (bool, usize) {
    let (summary, _) = Simulation::new(s).summarize().unwrap();
    (summary.mission_complete, summary.collisions)
}

#[test]
fn a_u_pocket_facing_the_target_stalls_without_guidance_and_completes_with_it() {
    let pocket = Scenario::load(&shipped("trap-pocket.toml")).unwrap();
    assert_eq!(pocket.sensors.guidance, GuidanceMode::None, "the file is the paper's field");
    assert!(!complete(&pocket).0, "the paper's field stalls in the pocket");
    assert_eq!(complete(&guided(pocket)), (true, 0));
}

#[test]
fn every_shipped_trap_completes_with_guidance_only() {
    for name in ["trap-passage.toml", "trap-culdesac.toml"] {
        let s = Scenario::load(&shipped(name)).unwrap();
        assert!(!complete(&s).0, "{name} without guidance");
        assert_eq!(complete(&guided(s)), (true, 0), "{name} with guidance");
    }
}

#[test]
fn guidance_off_is_the_paper_and_guided_runs_are_deterministic() {
    let paper = Scenario::load(&shipped("paper.toml")).unwrap();
    let mut off = paper.clone();
    off.sensors.roadmap.lookahead = 3.0; // parameters of a guide that is off change nothing
    let a = Simulation::run_to_memory(&paper).unwrap();
    let b = Simulation::run_to_memory(&off).unwrap();
    assert_eq!((a.sensors, a.routers), (b.sensors, b.routers));
    let trap = guided(Scenario::load(&shipped("trap-passage.toml")).unwrap());
    let (c, d) = (Simulation::run_to_memory(&trap).unwrap(), Simulation::run_to_memory(&trap).unwrap());
    assert_eq!((c.sensors, c.routers, c.events), (d.sensors, d.routers, d.events));
}

/// The exact distance from `p` to the nearest obstacle (or wall) of `s`.
fn clearance_at(s: &Scenario, p: DVec2) -> f64 {
    let walls = s.workspace.wall_shapes().map(|(_, w)| w.proximity(p).distance);
    let obstacles = s.obstacles.iter().map(|o| o.footprint.proximity(p).distance);
    obstacles.chain(walls).fold(f64::INFINITY, f64::min)
}

#[test]
fn planned_paths_clear_every_inflated_obstacle() {
    for name in ["trap-pocket.toml", "trap-passage.toml", "trap-culdesac.toml"] {
        let s = guided(Scenario::load(&shipped(name)).unwrap());
        let mut sim = Simulation::new(&s);
        let mut rec = MemoryRecorder::with_capacity(16, s.sensor_starts.len());
        while sim.step(&mut rec).unwrap() == StepStatus::Running {}
        let guide: &Guide = sim.guide().unwrap();
        let paths = &guide.log().paths;
        assert!(!paths.is_empty(), "{name}: a path per target at least");
        let needed = s.sensors.guidance_clearance();
        for path in paths {
            for pair in path.points.windows(2) {
                for k in 0..=200 {
                    let q = pair[0].lerp(pair[1], f64::from(k) / 200.0);
                    let c = clearance_at(&s, q);
                    assert!(c >= needed - 1e-12, "{name}: {q} is {c} m from an obstacle, below {needed}");
                }
            }
        }
    }
}

const ENCLOSED: &str = r#"
[[target]]
shape = "circle"
center = [1.5, 1.5]
radius = 0.05
height = 0.3
"#;

/// The paper scenario with a third target inside a closed square of walls.
fn enclosed_paper(extra: &str) -> String {
    let paper = std::fs::read_to_string(shipped("paper.toml")).unwrap();
    let ring =
        [([1.5, 1.95], [0.9, 0.1]), ([1.5, 1.05], [0.9, 0.1]), ([1.05, 1.5], [0.1, 0.9]), ([1.95, 1.5], [0.1, 0.9])];
    let mut walls = String::new();
    for (c, size) in ring {
        walls += &format!(
            "\n[[obstacle]]\nshape = \"box\"\ncenter = [{}, {}]\nsize = [{}, {}]\nheight = 0.5\n",
            c[0], c[1], size[0], size[1]
        );
    }
    // The second obstacle of the paper sits at (0.7, 1.0): move it away.
    let paper = paper.replace("center = [0.7, 1.0]", "center = [0.4, 0.2]");
    let paper = paper.replace("[sensors]", &format!("{walls}{ENCLOSED}\n[sensors]"));
    paper.replace("stop_when_done = false", &format!("stop_when_done = false\n{extra}"))
}

#[test]
fn an_enclosed_target_is_an_error_at_its_table_unless_allowed() {
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("enclosed.toml");
    let text = enclosed_paper("");
    std::fs::write(&path, &text).unwrap();
    // A valid file: only the reachability check refuses it.
    assert!(Scenario::load(&path).is_ok());
    let err = skyrelay::guidance::load_checked(&path, &[]).unwrap_err();
    let line = text.lines().position(|l| l.contains("radius = 0.05")).unwrap();
    match &err {
        ScenarioError::Invalid { line: at, message, .. } => {
            assert!(message.contains("target 3 cannot be reached by sensor(s) 1, 2, 3"), "{message}");
            // The error points into the enclosed target's table.
            assert!((line - 4..=line + 1).contains(at), "line {at}, table near {}", line + 1);
        }
        other => panic!("{other:?}"),
    }
    std::fs::write(&path, enclosed_paper("allow_unreachable = true")).unwrap();
    let (s, reach) = skyrelay::guidance::load_checked(&path, &[]).unwrap();
    assert!(s.allow_unreachable);
    assert_eq!(reach.len(), 1);
    assert_eq!(reach[0].target.0, 2);
    assert_eq!(reach[0].unreachable.len(), 3);
}

#[test]
fn open_targets_are_proven_reachable() {
    for name in ["paper.toml", "trap-pocket.toml", "trap-passage.toml", "trap-culdesac.toml", "single-sensor.toml"] {
        let s = Scenario::load(&shipped(name)).unwrap();
        assert_eq!(skyrelay::guidance::reachability(&s), vec![], "{name}");
    }
}

#[test]
fn a_gap_narrower_than_the_clearance_is_proven_closed_and_a_wider_one_open() {
    let base = std::fs::read_to_string(shipped("trap-passage.toml")).unwrap();
    // The passage between the two wall boxes is 0.8 m (y from 0.8 to 1.6).
    let s = Scenario::from_toml(&base, Path::new("passage.toml")).unwrap();
    assert!(skyrelay::guidance::reachability(&s).is_empty());
    // Widen the walls until the passage is 0.1 m: below twice the 0.11 m clearance.
    let mut closed = s.clone();
    let skyrelay::geometry::Shape::Box(upper) = &closed.obstacles[1].footprint else { panic!() };
    let top = upper.center.y + upper.half.y;
    let lower_top = {
        let skyrelay::geometry::Shape::Box(lower) = &closed.obstacles[0].footprint else { panic!() };
        lower.center.y + lower.half.y
    };
    let bottom = lower_top + 0.1;
    closed.obstacles[1].footprint = skyrelay::geometry::Shape::Box(skyrelay::geometry::OrientedBox::new(
        DVec2::new(upper.center.x, 0.5 * (top + bottom)),
        DVec2::new(2.0 * upper.half.x, top - bottom),
        0.0,
    ));
    // Both targets lie beyond the wall.
    let reach = skyrelay::guidance::reachability(&closed);
    assert_eq!(reach.len(), 2, "{reach:?}");
    assert!(reach.iter().all(|r| r.unreachable.len() == 3 && r.undecided.is_empty()), "proven: {reach:?}");
}

#[test]
fn a_guided_run_directory_records_carrots_and_paths_and_an_unguided_rerun_drops_them() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("run");
    let mut s = guided(Scenario::load(&shipped("trap-pocket.toml")).unwrap());
    s.duration = 20.0;
    skyrelay::output::write_run(&s, &dir, false).unwrap();
    let run = skyrelay::rundir::RunData::read(&dir).unwrap();
    let log = run.guidance.expect("guidance.csv and paths.csv");
    // Every 0.1 s until the mission completes (12.69 s).
    assert_eq!(log.updates.len(), 127);
    assert!(log.updates.windows(2).all(|w| ((w[1].t - w[0].t) - 0.1).abs() < 1e-9));
    assert!(log.updates[0].carrot.is_some() && log.updates.last().unwrap().carrot.is_none());
    assert!(!log.paths.is_empty());
    s.sensors.guidance = GuidanceMode::None;
    skyrelay::output::write_run(&s, &dir, true).unwrap();
    assert!(!dir.join("guidance.csv").exists() && !dir.join("paths.csv").exists());
    assert!(skyrelay::rundir::RunData::read(&dir).unwrap().guidance.is_none());
}

mod properties {
    use glam::{DVec2, DVec3};
    use proptest::prelude::*;
    use skyrelay::environment::{Prism, Workspace};
    use skyrelay::geometry::{OrientedBox, Shape};
    use skyrelay::guidance::ClearanceMap;

    fn obstacle() -> impl Strategy<Value = Prism> {
        let at = (-1.8f64..1.8, -1.8f64..1.8).prop_map(|(x, y)| DVec2::new(x, y));
        prop_oneof![
            (at.clone(), 0.05f64..0.6, 0.05f64..0.6, -1.6f64..1.6)
                .prop_map(|(c, w, h, yaw)| Shape::Box(OrientedBox::new(c, DVec2::new(w, h), yaw))),
            (at, 0.05f64..0.4).prop_map(|(center, radius)| Shape::Circle { center, radius }),
        ]
        .prop_map(|footprint| Prism { footprint, height: 0.5 })
    }

    proptest! {
        /// What the map calls clear is clear: every point of a segment it
        /// passes at clearance `c`, and every point of a surely-free cell,
        /// is at least `c` from every obstacle and wall (exact distances).
        #[test]
        fn the_map_never_calls_a_blocked_segment_clear(
            obstacles in prop::collection::vec(obstacle(), 0..8),
            a in (-2.0f64..2.0, -2.0f64..2.0),
            b in (-2.0f64..2.0, -2.0f64..2.0),
            clearance in 0.01f64..0.3,
            resolution in 0.02f64..0.2,
        ) {
            let w = Workspace { min: DVec3::new(-2.0, -2.0, 0.0), max: DVec3::new(2.0, 2.0, 1.0), walls: true };
            let map = ClearanceMap::build(&w, &obstacles, resolution, clearance);
            let exact = |p: DVec2| {
                let walls = w.wall_shapes().map(|(_, s)| s.proximity(p).distance);
                obstacles.iter().map(|o| o.footprint.proximity(p).distance).chain(walls).fold(f64::INFINITY, f64::min)
            };
            let (a, b) = (DVec2::new(a.0, a.1), DVec2::new(b.0, b.1));
            if map.segment_clear(a, b, clearance) {
                for k in 0..=400 {
                    let q = a.lerp(b, f64::from(k) / 400.0);
                    prop_assert!(exact(q) >= clearance - 1e-12, "{q}: {} < {clearance}", exact(q));
                }
            }
            let step = map.step();
            for c in (0..map.len()).step_by(7).filter(|&c| map.surely_free(c, clearance)) {
                let centre = map.centre(c);
                for corner in [DVec2::new(-0.5, -0.5), DVec2::new(0.5, -0.5), DVec2::new(-0.5, 0.5), DVec2::new(0.5, 0.5)] {
                    let q = centre + corner * step;
                    prop_assert!(exact(q) >= clearance - 1e-12, "cell {c} corner {q}");
                }
            }
        }
    }
}

#[test]
fn guidance_keys_are_written_back_only_when_used_and_read_back_exactly() {
    let paper = Scenario::load(&shipped("paper.toml")).unwrap();
    let text = paper.to_toml();
    assert!(!text.contains("guidance") && !text.contains("roadmap") && !text.contains("allow_unreachable"));
    let mut s = guided(paper);
    s.sensors.roadmap.lookahead = 0.7;
    s.sensors.roadmap.margin = 0.0;
    s.allow_unreachable = true;
    let text = s.to_toml();
    assert!(text.contains("guidance = \"roadmap\"") && text.contains("lookahead = 0.7"), "{text}");
    assert_eq!(Scenario::from_toml(&text, Path::new("g.toml")).unwrap(), s);
}

/// `trap-passage.toml` with its passage (y from 0.8 to 1.6 m, through a
/// wall 0.3 m thick) narrowed to `width` (m) about its middle.
fn narrowed_passage(width: f64) -> Scenario {
    let text = std::fs::read_to_string(shipped("trap-passage.toml")).unwrap();
    let (lo, hi) = (1.2 - width / 2.0, 1.2 + width / 2.0);
    let lower = format!("center = [0.0, {}]\nsize = [0.3, {}]", (lo - 2.5) / 2.0, lo + 2.5);
    let upper = format!("center = [0.0, {}]\nsize = [0.3, {}]", (hi + 2.5) / 2.0, 2.5 - hi);
    let text = text
        .replace("center = [0.0, -0.85]\nsize = [0.3, 3.3]", &lower)
        .replace("center = [0.0, 2.05]\nsize = [0.3, 0.9]", &upper);
    assert_ne!(text, std::fs::read_to_string(shipped("trap-passage.toml")).unwrap());
    guided(Scenario::from_toml(&text, Path::new("narrow.toml")).unwrap())
}

#[test]
fn a_passage_narrower_than_twice_d_obj_is_passed_by_pushing_the_held_sensors() {
    // 0.4 m: below 2 d_obj = 0.6 m, so eq. (12)'s barrier at the entrance
    // holds a sensor against the carrot's own pull (beta_1 (d_sens +
    // lookahead) = 0.44, boosted at most 4x); the held sensors' growing pull
    // takes them through.
    let s = narrowed_passage(0.4);
    let mut sim = Simulation::new(&s);
    let mut rec = MemoryRecorder::with_capacity(16, s.sensor_starts.len());
    let (mut most, mut farthest): (f64, f64) = (1.0, 0.0);
    while sim.step(&mut rec).unwrap() == StepStatus::Running {
        let guide = sim.guide().unwrap();
        most = guide.pushes().iter().fold(most, |m, &p| m.max(p));
        for (point, sensor) in guide.points().iter().zip(&sim.world().sensors) {
            farthest = farthest.max(point[0].distance(sensor.position));
        }
    }
    let (summary, _) = Simulation::new(&s).summarize().unwrap();
    assert!(summary.mission_complete, "the team passes the 0.4 m passage");
    assert_eq!(summary.collisions, 0);
    assert!(most > 4.0, "a sensor was held and pushed: at most {most}x");
    // The pushed points stay within 169.36 m (the pull at beta_1 equals
    // eq. (12)'s repulsion at the 0.11 m clearance with beta_3), give or
    // take the step's move since they were placed.
    assert!(farthest > 6.0 && farthest < 169.37 + 0.1, "pushed points up to {farthest} m away");
}

#[test]
fn a_group_needs_to_reach_only_its_own_targets() {
    // two-groups with a wall across the middle: each group's sensors and
    // targets on their own side.
    let text = std::fs::read_to_string(shipped("two-groups.toml")).unwrap();
    let wall = "[[obstacle]]\nshape = \"box\"\ncenter = [0.0, 0.0]\nsize = [0.1, 4.0]\nheight = 0.5\n\n[[target]]";
    let divided = text.replacen("[[target]]", wall, 1);
    let s = Scenario::from_toml(&divided, Path::new("divided.toml")).unwrap();
    assert_eq!(s.obstacles.len(), 3);
    assert_eq!(skyrelay::guidance::reachability(&s), vec![], "each group reaches its own targets");
    // Without the groups every sensor must reach every target: the other
    // side's three sensors cannot.
    let one_team = divided.replace("group = \"east\"\n", "").replace("group = \"west\"\n", "");
    let s = Scenario::from_toml(&one_team, Path::new("one-team.toml")).unwrap();
    let reach = skyrelay::guidance::reachability(&s);
    assert_eq!(reach.len(), 4, "{reach:?}");
    for r in &reach {
        assert_eq!(r.unreachable.len(), 3, "{r:?}");
        assert!(r.blocks_mission(&s));
    }
}

#[test]
fn each_group_is_guided_to_its_own_targets_and_its_guide_is_recorded() {
    let s = guided(Scenario::load(&shipped("two-groups.toml")).unwrap());
    let mut sim = Simulation::new(&s);
    let mut rec = MemoryRecorder::with_capacity(16, s.sensor_starts.len());
    while sim.step(&mut rec).unwrap() == StepStatus::Running {}
    assert!(sim.guide().is_none(), "no single guide with two groups");
    let guides: Vec<&Guide> = sim.guides().collect();
    assert_eq!(guides.len(), 2);
    let teams = s.teams();
    for (g, guide) in guides.iter().enumerate() {
        let log = guide.log();
        // Each guide plans only to its own group's targets.
        assert!(!log.paths.is_empty() && !log.updates.is_empty());
        assert!(log.updates.iter().all(|u| u.team == g && teams.targets[u.target.0] == g), "team {g}");
        assert!(log.paths.iter().all(|p| p.team == g && teams.targets[p.target.0] == g), "team {g}");
        assert_eq!(guide.pushes().len(), 3, "team {g} has three sensors");
    }
    let (summary, _) = Simulation::new(&s).summarize().unwrap();
    assert!(summary.mission_complete);
    assert_eq!(summary.collisions, 0);
    // Deterministic, and the run directory holds both guides' records
    // with a group column, read back exactly.
    let (a, b) = (Simulation::run_to_memory(&s).unwrap(), Simulation::run_to_memory(&s).unwrap());
    assert_eq!((a.sensors, a.routers), (b.sensors, b.routers));
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("run");
    skyrelay::output::write_run(&s, &dir, false).unwrap();
    let text = std::fs::read_to_string(dir.join("guidance.csv")).unwrap();
    assert!(text.starts_with("t,target,carrot_x,carrot_y,replanned,own,group\n"), "{}", &text[..80]);
    let log = skyrelay::rundir::RunData::read(&dir).unwrap().guidance.unwrap();
    let merged = skyrelay::guidance::GuidanceLog::merged(&guides.iter().map(|g| g.log()).collect::<Vec<_>>());
    assert_eq!(log, merged);
    assert_eq!(log.at_each(5.0).len(), 2);
}
