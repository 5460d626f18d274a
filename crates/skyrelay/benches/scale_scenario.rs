//! Large synthetic scenarios for the scale benchmark and example: `l`
//! sensors on a 1 m grid with actuator limits (0.3 m/s, 0.5 m/s^2, 2 rad/s),
//! `r` circular obstacles between them, one target
//! beyond the team, a router that covers everyone, 1 s or more of
//! simulated time.

use skyrelay::Scenario;
use std::fmt::Write;
use std::path::Path;

/// `l` sensors, `r` obstacles, `duration` seconds at `dt = 0.01`.
pub fn scale_scenario(l: usize, r: usize, duration: f64) -> Scenario {
    let side = (l as f64).sqrt().ceil() as usize;
    let half = side as f64 / 2.0 + 3.0;
    let mut t = format!(
        "[scenario]\nname = \"scale-{l}-{r}\"\nduration = {duration}\ndt = 0.01\n\n\
         [workspace]\nmin = [-{half}, -{half}, 0.0]\nmax = [{half}, {half}, 1.5]\n\n\
         [base_station]\nposition = [0.0, 0.0, 0.0]\n\n"
    );
    let at = |i: usize| ((i % side) as f64 - side as f64 / 2.0, (i / side) as f64 - side as f64 / 2.0);
    for k in 0..r {
        // Obstacles sit between grid points, spread over the whole grid.
        let (x, y) = at(k * (side * side) / r.max(1));
        let _ = writeln!(
            t,
            "[[obstacle]]\nshape = \"circle\"\ncenter = [{}, {}]\nradius = 0.15\nheight = 0.5\n",
            x + 0.5,
            y + 0.5
        );
    }
    let _ = writeln!(
        t,
        "[[target]]\nshape = \"box\"\ncenter = [{}, {}]\nsize = [0.4, 0.4]\nheight = 0.3\n",
        half - 1.5,
        half - 1.5
    );
    t.push_str(
        "[sensors]\nd_sens = 0.5\nd_col = 0.2\nd_obj = 0.3\nbeta = [0.295, 0.125, 0.105]\nk0 = 0.75\nk1 = 0.75\nbody_radius = 0.06\n\
         v_max = 0.3\na_max = 0.5\nomega_max = 2.0\n",
    );
    for i in 0..l {
        let (x, y) = at(i);
        let _ = writeln!(t, "\n[[sensor]]\npose = [{x}, {y}, 0.7]");
    }
    // A coverage radius over twice the team's extent: no pair is far enough
    // apart for the connectivity attraction of eq. (10), which with
    // hundreds of sensors would fling the team together.
    t.push_str(&format!("\n[router]\nposition = [0.0, 0.0, 1.0]\ncoverage_radius = {}\n", 3.0 * side as f64));
    Scenario::from_toml(&t, Path::new("scale.toml")).unwrap_or_else(|e| panic!("{e}"))
}
