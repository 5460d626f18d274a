//! LSTD-Q (eqs. 22-23) and online LSPI with epsilon-greedy exploration
//! (Algorithm 2), independent of the robots: states arrive as feature
//! vectors `psi` (one block of `phi`), actions as indices.
//!
//! The statistics are kept as `B = Gamma - gamma Lambda` and `z`: eq. (23)
//! multiplied by `k + 1` is `B theta = z`, and each transition adds the
//! rank-one term `phi (phi - gamma phi')^T` to `B`. With the
//! [`Solver::ShermanMorrison`] solver, `B^-1` is kept up to date by the
//! Sherman-Morrison formula, so a transition costs `O(m n_rbf)` for the two
//! sparse products and `O(m^2)` for the rank-one update, and a policy
//! improvement costs one `O(m^2)` product `theta = B^-1 z`;
//! [`Solver::Dense`] solves `B theta = z` by LU at each improvement
//! (`O(m^3)`), the literal reading of Algorithm 2, line 11.

use faer::Mat;
use faer::linalg::solvers::{DenseSolveCore, Solve};

/// How `B theta = z` is solved at a policy improvement.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Solver {
    /// `B^-1` updated per transition (Sherman-Morrison); `theta = B^-1 z`.
    ShermanMorrison,
    /// LU with partial pivoting of `B` at every improvement.
    Dense,
}

impl Solver {
    /// The name used in files (`solver = "..."`).
    pub fn name(self) -> &'static str {
        match self {
            Solver::ShermanMorrison => "sherman-morrison",
            Solver::Dense => "dense",
        }
    }
}

/// Below this `|1 + v^T B^-1 u|` a Sherman-Morrison update is numerically
/// unsafe; `B^-1` is recomputed from `B` instead.
const MIN_PIVOT: f64 = 1e-9;

/// The LSTD-Q statistics (eq. 22) for `n_actions` blocks of `n_basis`
/// features, `m = n_basis n_actions`, started at `Gamma_0 = beta_Gamma I`,
/// `Lambda_0 = 0` (Algorithm 2, line 2) and `z_0 = beta_Gamma theta_0`
/// (`theta_0 = 0` in the paper), so that with no data the solution is
/// `theta_0`.
#[derive(Debug, Clone)]
pub struct Lstdq {
    n_basis: usize,
    n_actions: usize,
    gamma: f64,
    /// `B = Gamma - gamma Lambda`, row-major `m x m`.
    b: Vec<f64>,
    /// `B^-1`, row-major, when the solver keeps it.
    inverse: Option<Vec<f64>>,
    z: Vec<f64>,
    samples: u64,
    /// Scratch: `B^-1 u` and `v^T B^-1`.
    bu: Vec<f64>,
    vb: Vec<f64>,
}

impl Lstdq {
    /// Empty statistics (Algorithm 2, line 2); `theta0` (length `m`) is the
    /// solution before any sample, zero when `None`.
    pub fn new(
        n_basis: usize,
        n_actions: usize,
        gamma: f64,
        beta: f64,
        solver: Solver,
        theta0: Option<&[f64]>,
    ) -> Self {
        let m = n_basis * n_actions;
        let mut b = vec![0.0; m * m];
        for i in 0..m {
            b[i * m + i] = beta;
        }
        let inverse = (solver == Solver::ShermanMorrison).then(|| {
            let mut p = vec![0.0; m * m];
            for i in 0..m {
                p[i * m + i] = 1.0 / beta;
            }
            p
        });
        let z = theta0.map_or_else(|| vec![0.0; m], |t| t.iter().map(|x| beta * x).collect());
        assert_eq!(z.len(), m, "theta0 length");
        Self { n_basis, n_actions, gamma, b, inverse, z, samples: 0, bu: vec![0.0; m], vb: vec![0.0; m] }
    }

    /// Statistics continued from `state` (see [`LearnerState`]), solved by
    /// `solver`: `B^-1` is taken from the state when it has one, or computed
    /// from `B` (by LU, once) when the solver needs it and the state lacks it.
    pub fn from_state(state: &LearnerState, gamma: f64, solver: Solver) -> Self {
        let m = state.n_basis * state.n_actions;
        let mut l = Self {
            n_basis: state.n_basis,
            n_actions: state.n_actions,
            gamma,
            b: state.b.clone(),
            inverse: None,
            z: state.z.clone(),
            samples: state.samples,
            bu: vec![0.0; m],
            vb: vec![0.0; m],
        };
        if solver == Solver::ShermanMorrison {
            l.inverse = Some(state.inverse.clone().unwrap_or_else(|| l.dense_inverse()));
        }
        l
    }

    /// Exponential forgetting: `B <- lambda B`, `z <- lambda z` (and `B^-1 <-
    /// B^-1 / lambda`), so that a sample `n` transitions old weighs
    /// `lambda^n`. `lambda = 1` changes nothing and costs nothing.
    pub fn forget(&mut self, lambda: f64) {
        if lambda == 1.0 {
            return;
        }
        self.b.iter_mut().chain(self.z.iter_mut()).for_each(|x| *x *= lambda);
        if let Some(p) = &mut self.inverse {
            let inv = 1.0 / lambda;
            p.iter_mut().for_each(|x| *x *= inv);
        }
    }

    /// `m`, the length of `phi` and `theta`.
    pub fn len(&self) -> usize {
        self.n_basis * self.n_actions
    }

    /// Always false (`m >= 1`).
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Samples processed so far.
    pub fn samples(&self) -> u64 {
        self.samples
    }

    /// Eq. (22) for one sample `(x, u_a) -> reward, (x', u_next)`, given
    /// `psi = psi(x)` and `psi_next = psi(x')`:
    /// `Gamma += phi phi^T`, `Lambda += phi phi'^T`, `z += phi reward`.
    pub fn add(&mut self, psi: &[f64], action: usize, reward: f64, psi_next: &[f64], next_action: usize) {
        let (n, m) = (self.n_basis, self.len());
        assert!(psi.len() == n && psi_next.len() == n && action < self.n_actions && next_action < self.n_actions);
        let (a0, a1) = (action * n, next_action * n);
        // B += u v^T with u = phi (block a), v = phi - gamma phi' (blocks a, a').
        for (i, &pi) in psi.iter().enumerate() {
            let row = &mut self.b[(a0 + i) * m..(a0 + i + 1) * m];
            for (r, &pj) in row[a0..a0 + n].iter_mut().zip(psi) {
                *r += pi * pj;
            }
            let g = self.gamma * pi;
            for (r, &pj) in row[a1..a1 + n].iter_mut().zip(psi_next) {
                *r -= g * pj;
            }
            self.z[a0 + i] += pi * reward;
        }
        self.samples += 1;
        if self.inverse.is_some() && !self.sherman_morrison(psi, a0, psi_next, a1) {
            self.inverse = Some(self.dense_inverse());
        }
    }

    /// Updates `P = B^-1` for `B += u v^T`:
    /// `P -= (P u)(v^T P) / (1 + v^T P u)`. Returns false, leaving `P`
    /// unchanged, when the pivot is too small to divide by.
    fn sherman_morrison(&mut self, psi: &[f64], a0: usize, psi_next: &[f64], a1: usize) -> bool {
        let (n, m) = (self.n_basis, self.len());
        let p = self.inverse.as_mut().expect("called with an inverse");
        // P u: u is psi in block a, so each entry is a short dot product.
        for (i, out) in self.bu.iter_mut().enumerate() {
            *out = p[i * m + a0..i * m + a0 + n].iter().zip(psi).map(|(x, y)| x * y).sum();
        }
        // v^T P = sum_j psi_j P[a0 + j, :] - gamma sum_j psi'_j P[a1 + j, :].
        self.vb.fill(0.0);
        for (blocks, weights, sign) in [(a0, psi, 1.0), (a1, psi_next, -self.gamma)] {
            for (j, &w) in weights.iter().enumerate() {
                let s = sign * w;
                for (o, x) in self.vb.iter_mut().zip(&p[(blocks + j) * m..(blocks + j + 1) * m]) {
                    *o += s * x;
                }
            }
        }
        // 1 + v^T P u.
        let vpu: f64 = psi.iter().zip(&self.bu[a0..a0 + n]).map(|(x, y)| x * y).sum::<f64>()
            - self.gamma * psi_next.iter().zip(&self.bu[a1..a1 + n]).map(|(x, y)| x * y).sum::<f64>();
        let pivot = 1.0 + vpu;
        let safe = pivot.abs() > MIN_PIVOT * (1.0 + vpu.abs());
        if !safe {
            return false;
        }
        for (row, &bu) in p.chunks_exact_mut(m).zip(&self.bu) {
            let s = bu / pivot;
            for (x, v) in row.iter_mut().zip(&self.vb) {
                *x -= s * v;
            }
        }
        true
    }

    fn b_matrix(&self) -> Mat<f64> {
        let m = self.len();
        Mat::from_fn(m, m, |i, j| self.b[i * m + j])
    }

    fn dense_inverse(&self) -> Vec<f64> {
        let inv = self.b_matrix().partial_piv_lu().inverse();
        let m = self.len();
        let mut out = vec![0.0; m * m];
        for i in 0..m {
            for j in 0..m {
                out[i * m + j] = inv[(i, j)];
            }
        }
        out
    }

    /// Eq. (23): `theta` with `(Gamma - gamma Lambda) theta = z`, by the
    /// configured solver.
    pub fn solve(&self) -> Vec<f64> {
        match &self.inverse {
            Some(p) => {
                let m = self.len();
                p.chunks_exact(m).map(|row| row.iter().zip(&self.z).map(|(x, y)| x * y).sum()).collect()
            }
            None => self.solve_dense(),
        }
    }

    /// Eq. (23) by LU with partial pivoting, whatever the solver: the
    /// reference the incremental solver is tested against.
    pub fn solve_dense(&self) -> Vec<f64> {
        let m = self.len();
        let rhs = Mat::from_fn(m, 1, |i, _| self.z[i]);
        let x = self.b_matrix().partial_piv_lu().solve(&rhs);
        (0..m).map(|i| x[(i, 0)]).collect()
    }
}

/// Everything online LSPI has learned, to continue it exactly where it
/// stopped: the LSTD-Q statistics `B = Gamma - gamma Lambda` and `z` (eq.
/// 22), `B^-1` when the Sherman-Morrison solver keeps it, and the counters
/// (samples, transitions, which also index the exploration schedule, policy
/// improvements, and episodes, which seed a resumed training's draws). With the policy's `theta`, a learner resumed from
/// it ([`OnlineLspi::resume`]) continues bit for bit as if never stopped.
#[derive(Debug, Clone, PartialEq)]
pub struct LearnerState {
    /// RBFs per action block.
    pub n_basis: usize,
    /// Actions (blocks).
    pub n_actions: usize,
    /// `B`, row-major `m x m`.
    pub b: Vec<f64>,
    /// `B^-1`, row-major `m x m`, when kept.
    pub inverse: Option<Vec<f64>>,
    /// `z`, length `m`.
    pub z: Vec<f64>,
    /// Samples added to the statistics.
    pub samples: u64,
    /// Transitions learned from.
    pub transitions: u64,
    /// Policy improvements made.
    pub improvements: u64,
    /// Episodes (runs) learned in.
    pub episodes: u64,
}

impl LearnerState {
    /// `m = n_basis n_actions`.
    pub fn len(&self) -> usize {
        self.n_basis * self.n_actions
    }

    /// Always false (`m >= 1`).
    pub fn is_empty(&self) -> bool {
        false
    }
}

/// The exploration schedule `eps_k = max(min, start decay^k)`, `k` the
/// learner's transition count (Algorithm 2, input).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Epsilon {
    /// `eps_0`, in [0, 1].
    pub start: f64,
    /// The floor, in [0, start].
    pub min: f64,
    /// Factor per transition, in (0, 1].
    pub decay: f64,
}

impl Epsilon {
    /// The default schedule: `eps_k = max(0.05, 0.5 0.9999^k)`.
    pub const DEFAULT: Epsilon = Epsilon { start: 0.5, min: 0.05, decay: 0.9999 };

    /// `eps_k`.
    pub fn at(&self, k: u64) -> f64 {
        // powf of an integer-valued exponent: exact enough, and deterministic.
        (self.start * self.decay.powf(k as f64)).max(self.min)
    }
}

/// The parameters of Algorithm 2.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LspiConfig {
    /// Discount factor `gamma` in [0, 1).
    pub gamma: f64,
    /// `K_theta`: transitions between policy improvements, >= 1.
    pub k_theta: u64,
    /// `beta_Gamma > 0` of `Gamma_0 = beta_Gamma I`.
    pub beta_gamma: f64,
    /// The exploration schedule.
    pub epsilon: Epsilon,
    /// How eq. (23) is solved.
    pub solver: Solver,
    /// `lambda` in (0, 1]: each transition first scales the statistics by
    /// `lambda` ([`Lstdq::forget`]), so old samples fade with a memory of
    /// about `1 / (1 - lambda)` transitions; 1 (default) keeps every sample.
    pub forgetting: f64,
}

impl LspiConfig {
    /// Default `K_theta`.
    pub const K_THETA: u64 = 10;
    /// Default `beta_Gamma`.
    pub const BETA_GAMMA: f64 = 1e-3;

    /// The defaults for discount `gamma`: `K_theta = 10`, `beta_Gamma =
    /// 1e-3`, [`Epsilon::DEFAULT`], Sherman-Morrison, no forgetting.
    pub fn defaults(gamma: f64) -> Self {
        LspiConfig {
            gamma,
            k_theta: Self::K_THETA,
            beta_gamma: Self::BETA_GAMMA,
            epsilon: Epsilon::DEFAULT,
            solver: Solver::ShermanMorrison,
            forgetting: 1.0,
        }
    }
}

/// Online LSPI (Algorithm 2): the greedy policy `h_l` of the current
/// `theta_l`, and the LSTD-Q statistics it improves from.
#[derive(Debug, Clone)]
pub struct OnlineLspi {
    config: LspiConfig,
    lstdq: Lstdq,
    theta: Vec<f64>,
    /// Action indices in tie-breaking order: among equal Q-values the
    /// earliest in this list wins.
    preference: Vec<usize>,
    transitions: u64,
    improvements: u64,
    episodes: u64,
}

impl OnlineLspi {
    /// A learner whose first policy `h_0` is greedy in `theta0` (zero when
    /// `None`; then every action ties and `preference[0]` is taken).
    pub fn new(
        n_basis: usize,
        n_actions: usize,
        config: LspiConfig,
        theta0: Option<Vec<f64>>,
        preference: Vec<usize>,
    ) -> Self {
        let m = n_basis * n_actions;
        let lstdq = Lstdq::new(n_basis, n_actions, config.gamma, config.beta_gamma, config.solver, theta0.as_deref());
        let mut sorted = preference.clone();
        sorted.sort_unstable();
        assert!(sorted.iter().copied().eq(0..n_actions), "preference must list every action once");
        Self {
            config,
            lstdq,
            theta: theta0.unwrap_or_else(|| vec![0.0; m]),
            preference,
            transitions: 0,
            improvements: 0,
            episodes: 0,
        }
    }

    /// A learner continuing from `state` (saved by [`Self::state`]) with
    /// the policy `theta` it had then: the same least-squares problem, the
    /// same counters, so the same future as the learner that was saved.
    /// `config` may differ from the saved learner's (e.g. forgetting or
    /// exploration for a new scenario); with the same config the
    /// continuation is bit for bit.
    pub fn resume(
        config: LspiConfig,
        theta: Vec<f64>,
        state: &LearnerState,
        preference: Vec<usize>,
    ) -> Result<Self, String> {
        let m = state.len();
        if theta.len() != m || state.z.len() != m || state.b.len() != m * m {
            return Err(format!("statistics of {m} features do not fit a theta of {}", theta.len()));
        }
        if state.inverse.as_ref().is_some_and(|p| p.len() != m * m) {
            return Err(format!("an inverse of {} values, expected {}", m * m, m * m));
        }
        let mut sorted = preference.clone();
        sorted.sort_unstable();
        if !sorted.iter().copied().eq(0..state.n_actions) {
            return Err("preference must list every action once".into());
        }
        Ok(Self {
            lstdq: Lstdq::from_state(state, config.gamma, config.solver),
            config,
            theta,
            preference,
            transitions: state.transitions,
            improvements: state.improvements,
            episodes: state.episodes,
        })
    }

    /// What this learner has learned (a copy), to save and resume.
    pub fn state(&self) -> LearnerState {
        let l = &self.lstdq;
        LearnerState {
            n_basis: l.n_basis,
            n_actions: l.n_actions,
            b: l.b.clone(),
            inverse: l.inverse.clone(),
            z: l.z.clone(),
            samples: l.samples,
            transitions: self.transitions,
            improvements: self.improvements,
            episodes: self.episodes,
        }
    }

    /// Episodes started so far.
    pub fn episodes(&self) -> u64 {
        self.episodes
    }

    /// Counts the start of an episode (the pilot calls this when a run
    /// begins).
    pub fn begin_episode(&mut self) {
        self.episodes += 1;
    }

    /// The parameters.
    pub fn config(&self) -> &LspiConfig {
        &self.config
    }

    /// `theta_l` of the current policy.
    pub fn theta(&self) -> &[f64] {
        &self.theta
    }

    /// The LSTD-Q statistics.
    pub fn statistics(&self) -> &Lstdq {
        &self.lstdq
    }

    /// Transitions learned from so far.
    pub fn transitions(&self) -> u64 {
        self.transitions
    }

    /// Policy improvements made so far (`l`).
    pub fn improvements(&self) -> u64 {
        self.improvements
    }

    /// `eps_k` for the next decision.
    pub fn epsilon(&self) -> f64 {
        self.config.epsilon.at(self.transitions)
    }

    /// Eq. (21): `Q(x, u_a) = phi(x, u_a)^T theta = psi(x)^T theta_a`.
    pub fn q_value(&self, psi: &[f64], action: usize) -> f64 {
        q_value(&self.theta, psi, action)
    }

    /// Algorithm 2, line 12: `h_l(x) = argmax_a Q(x, u_a)`.
    pub fn greedy(&self, psi: &[f64]) -> usize {
        greedy(&self.theta, psi, &self.preference)
    }

    /// Algorithm 2, lines 7-14, for the transition `(x_k, u_k) -> Upsilon,
    /// x_{k+1}`: adds the sample with `phi' = phi(x_{k+1}, h_l(x_{k+1}))`,
    /// and every `K_theta` transitions solves eq. (23) and improves the
    /// policy. Returns whether it improved. A solve that is not finite (a
    /// singular `B`) keeps the previous policy.
    pub fn learn(&mut self, psi: &[f64], action: usize, reward: f64, psi_next: &[f64]) -> bool {
        let next_action = self.greedy(psi_next);
        self.learn_towards(psi, action, reward, psi_next, next_action)
    }

    /// [`Self::learn`] with `phi' = phi(x_{k+1}, u_next)` for a given
    /// `next_action`: the action the policy being evaluated takes at
    /// `x_{k+1}` (a shielded router's, when a shield may override the greedy
    /// action). First applies the forgetting factor, if any.
    pub fn learn_towards(
        &mut self,
        psi: &[f64],
        action: usize,
        reward: f64,
        psi_next: &[f64],
        next_action: usize,
    ) -> bool {
        self.lstdq.forget(self.config.forgetting);
        self.lstdq.add(psi, action, reward, psi_next, next_action);
        self.transitions += 1;
        if !self.transitions.is_multiple_of(self.config.k_theta) {
            return false;
        }
        let theta = self.lstdq.solve();
        if theta.iter().all(|t| t.is_finite()) {
            self.theta = theta;
            self.improvements += 1;
        }
        true
    }
}

/// `psi^T theta_a`: the Q-value of action `a` (eq. 21).
pub fn q_value(theta: &[f64], psi: &[f64], action: usize) -> f64 {
    let n = psi.len();
    theta[action * n..(action + 1) * n].iter().zip(psi).map(|(t, p)| t * p).sum()
}

/// The greedy action in `theta` (eq. 20), ties to the earliest in
/// `preference`.
pub fn greedy(theta: &[f64], psi: &[f64], preference: &[usize]) -> usize {
    let mut best = preference[0];
    let mut best_q = q_value(theta, psi, best);
    for &a in &preference[1..] {
        let q = q_value(theta, psi, a);
        if q > best_q {
            best = a;
            best_q = q;
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small deterministic pseudo-random stream for test data.
    fn lcg(seed: &mut u64) -> f64 {
        *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (*seed >> 11) as f64 / (1u64 << 53) as f64
    }

    fn random_psi(n: usize, seed: &mut u64) -> Vec<f64> {
        let raw: Vec<f64> = (0..n).map(|_| lcg(seed) + 1e-3).collect();
        let s: f64 = raw.iter().sum();
        raw.into_iter().map(|x| x / s).collect()
    }

    #[test]
    fn sherman_morrison_matches_the_dense_solve() {
        let (n, actions) = (6, 3);
        let mut seed = 7;
        let mut sm = Lstdq::new(n, actions, 0.9, 1e-3, Solver::ShermanMorrison, None);
        let mut dense = Lstdq::new(n, actions, 0.9, 1e-3, Solver::Dense, None);
        for k in 0..500 {
            let (psi, next) = (random_psi(n, &mut seed), random_psi(n, &mut seed));
            let (a, a2) = ((lcg(&mut seed) * 3.0) as usize, (lcg(&mut seed) * 3.0) as usize);
            let r = lcg(&mut seed) * 10.0 - 2.0;
            sm.add(&psi, a, r, &next, a2);
            dense.add(&psi, a, r, &next, a2);
            if k % 50 == 49 {
                let (x, y) = (sm.solve(), dense.solve());
                let norm = y.iter().map(|v| v * v).sum::<f64>().sqrt();
                let diff = x.iter().zip(&y).map(|(a, b)| (a - b) * (a - b)).sum::<f64>().sqrt();
                assert!(diff <= 1e-8 * norm, "after {} samples: |d| = {diff}, |theta| = {norm}", k + 1);
            }
        }
    }

    #[test]
    fn no_data_gives_the_prior() {
        let theta0 = vec![1.0, -2.0, 0.5, 4.0];
        let l = Lstdq::new(2, 2, 0.95, 0.01, Solver::ShermanMorrison, Some(&theta0));
        for (a, b) in l.solve().iter().zip(&theta0) {
            assert!((a - b).abs() < 1e-15);
        }
        assert_eq!(Lstdq::new(2, 2, 0.95, 0.01, Solver::Dense, None).solve(), vec![0.0; 4]);
    }

    #[test]
    fn one_sample_by_hand() {
        // One feature, one action: B = beta + 1 - gamma, z = reward.
        let mut l = Lstdq::new(1, 1, 0.5, 0.25, Solver::ShermanMorrison, None);
        l.add(&[1.0], 0, 3.0, &[1.0], 0);
        assert!((l.solve()[0] - 3.0 / 0.75).abs() < 1e-15);
        assert!((l.solve_dense()[0] - 3.0 / 0.75).abs() < 1e-15);
    }

    #[test]
    fn greedy_breaks_ties_by_preference() {
        let theta = vec![1.0, 2.0, 2.0];
        assert_eq!(greedy(&theta, &[1.0], &[0, 1, 2]), 1);
        assert_eq!(greedy(&theta, &[1.0], &[2, 1, 0]), 2);
        assert_eq!(greedy(&[0.0; 3], &[1.0], &[1, 0, 2]), 1);
    }

    #[test]
    fn epsilon_schedule() {
        let e = Epsilon { start: 1.0, min: 0.1, decay: 0.5 };
        assert_eq!(e.at(0), 1.0);
        assert_eq!(e.at(1), 0.5);
        assert_eq!(e.at(3), 0.125);
        assert_eq!(e.at(4), 0.1);
    }
}
