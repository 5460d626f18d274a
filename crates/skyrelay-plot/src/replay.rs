//! `replay.html`: one self-contained page that replays a run in 3-D, with
//! an orbit/zoom camera, a timeline slider, play/pause and speed; sensors
//! with heading and field of view, the router with its coverage disk, the
//! links to the base, coverage shown in colour, and the time, target and
//! connected state as text.
//!
//! The page embeds everything it needs: three.js (bundled from the npm
//! registry by `js/build.sh` into `assets/three-bundle.min.js`, committed),
//! the page script (`assets/replay.js`) and the run itself as JSON. Large
//! runs are decimated for display only: at most about [`MAX_VALUES`]
//! numbers are embedded, by keeping every k-th recorded row (and the last);
//! the run directory's files are untouched.

use crate::PlotError;
use skyrelay::rundir::{EventLine, RunData};
use std::fmt::Write as _;
use std::path::Path;

static TEMPLATE: &str = include_str!("../assets/replay.html");
static THREE: &str = include_str!("../assets/three-bundle.min.js");
static APP: &str = include_str!("../assets/replay.js");

/// At most about this many numbers of the trajectory are embedded.
pub const MAX_VALUES: usize = 4_000_000;
/// At least this many frames are kept, however large the team.
const MIN_FRAMES: usize = 500;
/// At most this many events are listed.
const MAX_EVENTS: usize = 100_000;

/// Every how many rows a frame is kept, for `rows` rows of `sensors`
/// sensors.
pub fn frame_stride(rows: usize, sensors: usize) -> usize {
    let per_frame = 4 * sensors + 6;
    let frames = (MAX_VALUES / per_frame).max(MIN_FRAMES);
    rows.div_ceil(frames).max(1)
}

/// The page for `run`.
pub fn html(run: &RunData) -> String {
    let data = data_json(run).replace("</", "<\\/");
    let title = escape_html(&run.scene.scenario);
    let mut out = String::with_capacity(TEMPLATE.len() + THREE.len() + APP.len() + data.len());
    let mut rest = TEMPLATE;
    for (marker, value) in [("@@TITLE@@", title.as_str()), ("@@DATA@@", &data), ("@@THREE@@", THREE), ("@@APP@@", APP)]
    {
        let (before, after) = rest.split_once(marker).expect("the template holds each marker once, in this order");
        out.push_str(before);
        out.push_str(value);
        rest = after;
    }
    out.push_str(rest);
    out
}

/// Writes `html(run)` to `path` atomically (a temporary file beside it,
/// renamed into place).
pub fn write(run: &RunData, path: &Path) -> Result<(), PlotError> {
    skyrelay::fsio::write_atomic(path, html(run).as_bytes()).map_err(|e| PlotError::written(path, e))
}

fn escape_html(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// Appends `[v0,v1,...]` of the rows kept, each value with at most
/// `decimals` decimals (trailing zeros dropped).
fn push_array(out: &mut String, rows: &[usize], decimals: usize, value: impl Fn(usize) -> f64) {
    out.push('[');
    for (n, &k) in rows.iter().enumerate() {
        if n > 0 {
            out.push(',');
        }
        let v = value(k);
        let start = out.len();
        let _ = write!(out, "{v:.decimals$}");
        if out[start..].contains('.') {
            let trimmed = out[start..].trim_end_matches('0').trim_end_matches('.').len();
            out.truncate(start + trimmed);
        }
        if &out[start..] == "-0" {
            out.truncate(start);
            out.push('0');
        }
    }
    out.push(']');
}

/// The run as the page's JSON: the scene, the summary, the footprints as
/// polygons, the kept frames and the events with a sentence each.
fn data_json(run: &RunData) -> String {
    let tr = &run.trajectory;
    let stride = frame_stride(tr.len(), tr.sensors.len());
    let last = tr.len() - 1;
    let rows: Vec<usize> = crate::every_kth_and_last(last, stride).collect();
    let mut out = String::new();
    out.push_str("{\"scene\":");
    out.push_str(&serde_json::to_string(&run.scene).expect("a scene serialises"));
    out.push_str(",\"summary\":");
    out.push_str(&serde_json::to_string(&run.summary).expect("a summary serialises"));
    // Footprints as polygons, tessellated here once (circles as 48-gons) so
    // the page draws exactly what the figures draw.
    let outlines = |prisms: &[skyrelay::scene::ScenePrism]| -> Vec<Vec<[f64; 2]>> {
        prisms.iter().map(|p| p.footprint.outline(48).into_iter().map(<[f64; 2]>::from).collect()).collect()
    };
    let outlines =
        serde_json::json!({ "obstacles": outlines(&run.scene.obstacles), "targets": outlines(&run.scene.targets) });
    out.push_str(",\"outlines\":");
    out.push_str(&outlines.to_string());
    let _ = write!(out, ",\"decimation\":{{\"rows\":{},\"every\":{stride}}}", tr.len());
    out.push_str(",\"frames\":{\"t\":");
    push_array(&mut out, &rows, 6, |k| tr.t[k]);
    out.push_str(",\"sensors\":[");
    for (i, s) in tr.sensors.iter().enumerate() {
        if i > 0 {
            out.push(',');
        }
        out.push_str("{\"x\":");
        push_array(&mut out, &rows, 4, |k| s.x[k]);
        out.push_str(",\"y\":");
        push_array(&mut out, &rows, 4, |k| s.y[k]);
        out.push_str(",\"theta\":");
        push_array(&mut out, &rows, 4, |k| s.theta[k]);
        out.push_str(",\"covered\":");
        push_array(&mut out, &rows, 0, |k| f64::from(u8::from(s.covered[k])));
        out.push('}');
    }
    out.push_str("],\"router\":[");
    for (axis, values) in tr.router.iter().enumerate() {
        if axis > 0 {
            out.push(',');
        }
        push_array(&mut out, &rows, 4, |k| values[k]);
    }
    out.push(']');
    if run.scene.network.is_some() {
        // Every router's track, and each frame's links as node numbers
        // (0 base, 1..K routers, K+1.. sensors), weight and whether line
        // of sight blocks it.
        out.push_str(",\"routers\":[");
        for (r, q) in tr.routers().enumerate() {
            if r > 0 {
                out.push(',');
            }
            out.push('[');
            for (axis, values) in q.iter().enumerate() {
                if axis > 0 {
                    out.push(',');
                }
                push_array(&mut out, &rows, 4, |k| values[k]);
            }
            out.push(']');
        }
        let k_routers = tr.routers().count();
        let node = |n: skyrelay::network::Node| match n {
            skyrelay::network::Node::Base => 0,
            skyrelay::network::Node::Router(r) => 1 + r,
            skyrelay::network::Node::Sensor(i) => 1 + k_routers + i,
        };
        out.push_str("],\"links\":[");
        for (n, &k) in rows.iter().enumerate() {
            if n > 0 {
                out.push(',');
            }
            let (state, blocked) = run.links_at(k).expect("a run with a network");
            let held = state.links.iter().map(|l| (l, 0));
            let all: Vec<String> = held
                .chain(blocked.iter().map(|l| (l, 1)))
                .map(|(l, b)| format!("[{},{},{:.3},{b}]", node(l.a), node(l.b), l.weight))
                .collect();
            let _ = write!(out, "[{}]", all.join(","));
        }
        out.push_str("],\"sensor_connected\":[");
        for (i, s) in tr.sensors.iter().enumerate() {
            if i > 0 {
                out.push(',');
            }
            push_array(&mut out, &rows, 0, |k| f64::from(u8::from(s.connected[k])));
        }
        out.push(']');
    }
    out.push_str(",\"connected\":");
    push_array(&mut out, &rows, 0, |k| f64::from(u8::from(tr.connected[k])));
    out.push_str(",\"reward\":");
    push_array(&mut out, &rows, 4, |k| tr.reward[k]);
    out.push_str(",\"target\":");
    push_array(&mut out, &rows, 0, |k| f64::from(tr.target[k]));
    out.push('}');
    if let Some(log) = &run.guidance {
        // The guide's planned paths and, per frame, each team's carrot
        // (null while its target itself is in view).
        let paths: Vec<serde_json::Value> = log
            .paths
            .iter()
            .map(|p| {
                let points: Vec<[f64; 2]> = p.points.iter().map(|q| [q.x, q.y]).collect();
                serde_json::json!({ "t": p.t, "team": p.team, "points": points })
            })
            .collect();
        let teams = log.teams();
        let carrots: Vec<serde_json::Value> = rows
            .iter()
            .map(|&k| {
                let each = log.at_each(tr.t[k]);
                let at = |g: usize| {
                    each.get(g).and_then(|e| e.0).map_or(serde_json::Value::Null, |c| serde_json::json!([c.x, c.y]))
                };
                serde_json::Value::Array((0..teams).map(at).collect())
            })
            .collect();
        let guidance = serde_json::json!({ "teams": teams, "paths": paths, "carrots": carrots });
        out.push_str(",\"guidance\":");
        out.push_str(&guidance.to_string());
    }
    out.push_str(",\"events\":");
    let events: Vec<serde_json::Value> =
        run.events.iter().take(MAX_EVENTS).map(|e| serde_json::json!({ "t": e.t, "text": describe(e) })).collect();
    out.push_str(&serde_json::to_string(&events).expect("events serialise"));
    out.push('}');
    out
}

/// A sentence for an event of `events.jsonl`.
pub fn describe(e: &EventLine) -> String {
    let field = |name: &str| e.fields.get(name).map(|v| v.to_string().trim_matches('"').to_string());
    let sensor = field("sensor").unwrap_or_default();
    match e.kind.as_str() {
        "target_measured" => format!("sensor {sensor} measured target {}", field("target").unwrap_or_default()),
        "target_advanced" => match field("next").as_deref() {
            Some("0") | None => format!("team done with target {}", field("target").unwrap_or_default()),
            Some(next) => format!("team moves on to target {next}"),
        },
        "mission_complete" => "mission complete".into(),
        "coverage_lost" => format!("sensor {sensor} left the coverage disk"),
        "coverage_regained" => format!("sensor {sensor} is covered again"),
        "link_lost" | "link_regained" => {
            let who = field("router").map(|r| format!("router {r}")).unwrap_or(format!("sensor {sensor}"));
            let what = if e.kind == "link_lost" { "lost its path to the base" } else { "reaches the base again" };
            format!("{who} {what}")
        }
        "group_complete" => format!("group {} done with its targets", field("group").unwrap_or_default()),
        "collision" => {
            let with = field("obstacle")
                .map(|o| format!("obstacle {o}"))
                .or_else(|| field("wall").map(|w| format!("wall {w}")))
                .or_else(|| field("other_sensor").map(|s| format!("sensor {s}")))
                .unwrap_or_else(|| "something".into());
            format!("sensor {sensor} collided with {with}")
        }
        other => other.replace('_', " "),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arrays_are_trimmed_json_numbers() {
        let mut out = String::new();
        push_array(&mut out, &[0, 1, 2, 3], 4, |k| [1.5, -0.00001, 2.0, 0.123456][k]);
        assert_eq!(out, "[1.5,0,2,0.1235]");
        let parsed: Vec<f64> = serde_json::from_str(&out).unwrap();
        assert_eq!(parsed.len(), 4);
    }

    #[test]
    fn stride_keeps_small_runs_whole_and_bounds_large_ones() {
        assert_eq!(frame_stride(6001, 3), 1);
        let (rows, sensors) = (1_000_000, 1000);
        let stride = frame_stride(rows, sensors);
        assert!(rows.div_ceil(stride) * (4 * sensors + 6) <= MAX_VALUES.max(MIN_FRAMES * (4 * sensors + 6)));
        assert!(rows.div_ceil(stride) >= MIN_FRAMES);
    }

    #[test]
    fn the_bundle_cannot_close_its_script_element() {
        assert!(!THREE.contains("</script") && !APP.contains("</script"));
        assert!(TEMPLATE.matches("@@").count() == 8);
    }

    #[test]
    fn events_read_as_sentences() {
        let line = |text: &str| {
            let fields: serde_json::Map<String, serde_json::Value> = serde_json::from_str(text).unwrap();
            EventLine { t: 0.0, kind: fields["kind"].as_str().unwrap().to_string(), fields }
        };
        assert_eq!(
            describe(&line(r#"{"t":1,"kind":"collision","sensor":1,"wall":"y_max"}"#)),
            "sensor 1 collided with wall y_max"
        );
        assert_eq!(
            describe(&line(r#"{"t":1,"kind":"target_advanced","target":1,"next":2}"#)),
            "team moves on to target 2"
        );
        assert_eq!(describe(&line(r#"{"t":1,"kind":"coverage_lost","sensor":2}"#)), "sensor 2 left the coverage disk");
    }
}
