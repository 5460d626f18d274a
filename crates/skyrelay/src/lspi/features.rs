//! Basis functions of the learned Q-function (Sec. 4.2, eq. 21): normalised
//! Gaussian radial basis functions on a grid of centres, one block per
//! discrete action.
//!
//! An RBF grid over a `D`-dimensional state has one centre per combination of
//! per-dimension centres `c_{d,j}` and a diagonal width `sigma_d` per
//! dimension:
//!
//! ```text
//! g_j(x)   = prod_d exp(-(x_d - c_{d,j_d})^2 / (2 sigma_d^2))
//! psi_j(x) = g_j(x) / sum_k g_k(x)
//! ```
//!
//! Because both the Gaussian and the grid factor over dimensions, so does the
//! normalisation: `psi_j(x) = prod_d w_{d,j_d}(x_d)` with the 1-D weights
//! `w_{d,i} = e_{d,i} / sum_i' e_{d,i'}`. We evaluate it that way, shifting
//! each exponent by its maximum, so a state far outside the grid gets the
//! features of its nearest centres instead of `0 / 0`.
//!
//! The full feature vector of a state-action pair, `phi(x, u_a)`, is `psi(x)`
//! in block `a` and zero elsewhere (`m = n_rbf x |A|`); the learner works on
//! `psi` and the action index directly and never forms `phi`.

use serde::{Deserialize, Serialize};

/// Most centres per state dimension.
pub const MAX_CENTRES_PER_AXIS: usize = 64;

/// The smallest RBF width: narrower ones make every exponent overflow, so
/// that each feature is NaN and the router never moves (found by the
/// robustness audit with widths of 1e-200).
pub const MIN_WIDTH: f64 = 1e-6;

/// The largest magnitude of an RBF centre or width (the state is in m and
/// m/s).
pub const MAX_MAGNITUDE: f64 = 1e6;

/// The centres and width of the RBF grid along one state dimension.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Axis {
    /// Centres `c_{d,j}`, strictly increasing (units of the dimension).
    pub centres: Vec<f64>,
    /// `sigma_d` (units of the dimension), > 0.
    pub width: f64,
}

/// A grid of normalised Gaussian RBFs (see the module documentation).
/// Why axes do not make an RBF grid.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum GridError {
    /// No axis at all.
    #[error("an RBF grid needs at least one state dimension")]
    NoAxes,
    /// An axis with no centres, or too many.
    #[error("state dimension {dimension} has {centres} centres, expected 1 to {MAX_CENTRES_PER_AXIS}")]
    Centres {
        /// 1-based state dimension.
        dimension: usize,
        /// Its number of centres.
        centres: usize,
    },
    /// Centres not finite and strictly increasing.
    #[error("the centres of state dimension {dimension} must be finite and strictly increasing")]
    Unordered {
        /// 1-based state dimension.
        dimension: usize,
    },
    /// A centre beyond [`MAX_MAGNITUDE`].
    #[error("a centre of state dimension {dimension} is {centre:e}, expected at most {MAX_MAGNITUDE:e} in magnitude")]
    Centre {
        /// 1-based state dimension.
        dimension: usize,
        /// The centre given.
        centre: f64,
    },
    /// A width outside `[MIN_WIDTH, MAX_MAGNITUDE]`.
    #[error("the width of state dimension {dimension} must be in [{MIN_WIDTH:e}, {MAX_MAGNITUDE:e}], got {width:e}")]
    Width {
        /// 1-based state dimension.
        dimension: usize,
        /// The width given.
        width: f64,
    },
}

#[derive(Debug, Clone, PartialEq)]
pub struct RbfGrid {
    axes: Vec<Axis>,
    len: usize,
}

impl RbfGrid {
    /// A grid over `axes.len()` dimensions, checked: at least one axis;
    /// each with 1 to [`MAX_CENTRES_PER_AXIS`] finite, strictly increasing
    /// centres and a finite positive width.
    pub fn new(axes: Vec<Axis>) -> Result<Self, GridError> {
        if axes.is_empty() {
            return Err(GridError::NoAxes);
        }
        let mut len = 1usize;
        for (d, axis) in axes.iter().enumerate() {
            let (dimension, centres) = (d + 1, axis.centres.len());
            if centres == 0 || centres > MAX_CENTRES_PER_AXIS {
                return Err(GridError::Centres { dimension, centres });
            }
            if axis.centres.iter().any(|c| !c.is_finite()) || axis.centres.windows(2).any(|w| w[0] >= w[1]) {
                return Err(GridError::Unordered { dimension });
            }
            if let Some(&centre) = axis.centres.iter().find(|c| c.abs() > MAX_MAGNITUDE) {
                return Err(GridError::Centre { dimension, centre });
            }
            if !(MIN_WIDTH..=MAX_MAGNITUDE).contains(&axis.width) {
                return Err(GridError::Width { dimension, width: axis.width });
            }
            len *= centres;
        }
        Ok(Self { axes, len })
    }

    /// The axes, in state order.
    pub fn axes(&self) -> &[Axis] {
        &self.axes
    }

    /// `n_rbf`: the number of basis functions per action.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Always false: a grid has at least one centre.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Writes `psi(x)` into `out` (length [`Self::len`]); the last state
    /// dimension varies fastest. The values are positive and sum to 1 up to
    /// round-off.
    pub fn evaluate(&self, x: &[f64], out: &mut [f64]) {
        assert_eq!(x.len(), self.axes.len(), "state dimension");
        assert_eq!(out.len(), self.len, "feature length");
        out[0] = 1.0;
        let mut filled = 1;
        let mut weights = [0.0; MAX_CENTRES_PER_AXIS];
        for (axis, &xd) in self.axes.iter().zip(x) {
            let n = axis.centres.len();
            let w = &mut weights[..n];
            axis_weights(axis, xd, w);
            // Expand in place from the back: entry (j, i) = out[j] * w[i].
            for j in (0..filled).rev() {
                let base = out[j];
                for (i, wi) in w.iter().enumerate().rev() {
                    out[j * n + i] = base * wi;
                }
            }
            filled *= n;
        }
    }
}

/// The normalised 1-D weights `w_{d,i}` of `x_d` along `axis`.
fn axis_weights(axis: &Axis, x: f64, out: &mut [f64]) {
    let scale = 0.5 / (axis.width * axis.width);
    let mut min_exponent = f64::INFINITY;
    for (o, c) in out.iter_mut().zip(&axis.centres) {
        let e = (x - c) * (x - c) * scale;
        *o = e;
        min_exponent = min_exponent.min(e);
    }
    let mut sum = 0.0;
    for o in out.iter_mut() {
        *o = (min_exponent - *o).exp();
        sum += *o;
    }
    for o in out.iter_mut() {
        *o /= sum;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid() -> RbfGrid {
        RbfGrid::new(vec![
            Axis { centres: vec![-1.0, 0.0, 1.0], width: 0.5 },
            Axis { centres: vec![-0.5, 0.5], width: 0.25 },
        ])
        .unwrap()
    }

    #[test]
    fn matches_the_direct_normalised_gaussian() {
        let g = grid();
        let x = [0.3, -0.2];
        let mut psi = vec![0.0; g.len()];
        g.evaluate(&x, &mut psi);
        // Direct formula: g_j = exp(-sum_d (x_d - c_d)^2 / (2 sigma_d^2)), j = (i0, i1) row-major.
        let mut direct = Vec::new();
        for c0 in [-1.0, 0.0, 1.0] {
            for c1 in [-0.5, 0.5] {
                let e: f64 = (0.3f64 - c0).powi(2) / (2.0 * 0.25) + (-0.2f64 - c1).powi(2) / (2.0 * 0.0625);
                direct.push((-e).exp());
            }
        }
        let total: f64 = direct.iter().sum();
        for (a, b) in psi.iter().zip(&direct) {
            assert!((a - b / total).abs() < 1e-15, "{a} vs {}", b / total);
        }
        assert!((psi.iter().sum::<f64>() - 1.0).abs() < 1e-15);
    }

    #[test]
    fn far_states_take_the_nearest_centre() {
        let g = grid();
        let mut psi = vec![0.0; g.len()];
        g.evaluate(&[1e6, -1e6], &mut psi);
        // Nearest centres: x0 = 1 (index 2), x1 = -0.5 (index 0) -> j = 2 * 2 + 0.
        assert_eq!(psi[4], 1.0);
        assert_eq!(psi.iter().sum::<f64>(), 1.0);
    }

    #[test]
    fn rejects_bad_axes() {
        assert!(RbfGrid::new(vec![]).is_err());
        assert!(RbfGrid::new(vec![Axis { centres: vec![0.0, 0.0], width: 1.0 }]).is_err());
        assert!(RbfGrid::new(vec![Axis { centres: vec![0.0], width: 0.0 }]).is_err());
        assert!(RbfGrid::new(vec![Axis { centres: vec![0.0], width: 1e-200 }]).is_err());
        assert!(RbfGrid::new(vec![Axis { centres: vec![1e200], width: 1.0 }]).is_err());
        // At the limits every feature is finite, and they sum to 1.
        let g = RbfGrid::new(vec![Axis { centres: vec![-1e6, 0.0, 1e6], width: MIN_WIDTH }]).unwrap();
        let mut out = [0.0; 3];
        for x in [-1e6, 0.3, 5e5, 1e6] {
            g.evaluate(&[x], &mut out);
            assert!(out.iter().all(|v| v.is_finite()) && (out.iter().sum::<f64>() - 1.0).abs() < 1e-12, "{x}: {out:?}");
        }
        assert!(RbfGrid::new(vec![Axis { centres: vec![], width: 1.0 }]).is_err());
    }
}
