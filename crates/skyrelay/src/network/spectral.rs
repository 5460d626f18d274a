//! The algebraic connectivity `lambda2` of a weighted graph: the second
//! smallest eigenvalue of its Laplacian `L = D - W` (Fiedler 1973), 0
//! exactly when the graph is disconnected (docs/network.md, "lambda2").
//!
//! The network's graph has a special shape: sensors link only to routers
//! and the base (the *hubs*), never to each other. Sensors with the same
//! links and weights (twins, common under the unweighted disk model) are
//! merged before the eigenvalues are taken: `m` twins of degree `d`
//! contribute the eigenvalue `d` with multiplicity `m - 1` (vectors that sum
//! to zero over the twins), and one merged node, linked with weights scaled
//! by `sqrt(m)`, carries the rest of the spectrum. A team of 300 sensors
//! under four disks is then a matrix of tens of rows, not 305.

use faer::{Mat, Side};

/// One weighted undirected edge `(a, b, w)` between node indices, `w > 0`.
pub type Edge = (usize, usize, f64);

/// The dense Laplacian of `n` nodes and `edges`.
pub fn laplacian(n: usize, edges: &[Edge]) -> Mat<f64> {
    let mut l = Mat::<f64>::zeros(n, n);
    for &(a, b, w) in edges {
        l[(a, b)] -= w;
        l[(b, a)] -= w;
        l[(a, a)] += w;
        l[(b, b)] += w;
    }
    l
}

/// The eigenvalues of a symmetric matrix, in increasing order.
fn eigenvalues(m: &Mat<f64>) -> Vec<f64> {
    if m.nrows() == 0 {
        return Vec::new();
    }
    // faer's symmetric solver converges for every finite symmetric matrix.
    m.self_adjoint_eigenvalues(Side::Lower).expect("eigenvalues of a finite symmetric matrix")
}

/// `lambda2` of a graph of `n` nodes, by a dense eigensolver: 0 for fewer
/// than two nodes. The reference the structured version is tested against.
pub fn lambda2_dense(n: usize, edges: &[Edge]) -> f64 {
    let values = eigenvalues(&laplacian(n, edges));
    values.get(1).copied().unwrap_or(0.0).max(0.0)
}

/// The smallest nonzero-index eigenvalue and its unit eigenvector (the
/// Fiedler vector) of a graph of `n >= 2` nodes; `None` for fewer.
pub fn fiedler(n: usize, edges: &[Edge]) -> Option<(f64, Vec<f64>)> {
    if n < 2 {
        return None;
    }
    let eig = laplacian(n, edges).self_adjoint_eigen(Side::Lower).expect("eigenvectors of a symmetric matrix");
    let value = eig.S().column_vector()[1];
    let vector = (0..n).map(|i| eig.U()[(i, 1)]).collect();
    Some((value, vector))
}

/// `lambda2` of a graph whose first `hubs` nodes may link to anything and
/// whose other nodes (the leaves, `leaves[j]` the links `(hub, w)` of node
/// `hubs + j`) link only to hubs. `hub_edges` join hubs. Equal to
/// [`lambda2_dense`] of the same graph up to rounding (tested), faster when
/// leaves share their links.
pub fn lambda2_hub_leaf(hubs: usize, hub_edges: &[Edge], leaves: &[Vec<(usize, f64)>]) -> f64 {
    // Twins: leaves with identical link lists (hub order, exact weights).
    let mut order: Vec<usize> = (0..leaves.len()).collect();
    let key = |j: &usize| leaves[*j].iter().map(|&(h, w)| (h, w.to_bits())).collect::<Vec<_>>();
    order.sort_by_key(key);
    let mut groups: Vec<(usize, usize)> = Vec::new(); // (representative, count)
    for j in order {
        match groups.last_mut() {
            Some((rep, count)) if leaves[*rep] == leaves[j] => *count += 1,
            _ => groups.push((j, 1)),
        }
    }
    if hubs + leaves.len() < 2 {
        return 0.0;
    }
    let n = hubs + groups.len();
    let mut twin_value = f64::INFINITY;
    let mut l = laplacian(n, hub_edges);
    for (g, &(rep, count)) in groups.iter().enumerate() {
        let node = hubs + g;
        let scale = (count as f64).sqrt();
        let degree: f64 = leaves[rep].iter().map(|(_, w)| w).sum();
        for &(h, w) in &leaves[rep] {
            l[(h, h)] += count as f64 * w;
            l[(h, node)] -= scale * w;
            l[(node, h)] -= scale * w;
        }
        l[(node, node)] += degree;
        if count > 1 {
            twin_value = twin_value.min(degree);
        }
    }
    let values = eigenvalues(&l);
    let merged = values.get(1).copied().unwrap_or(f64::INFINITY);
    merged.min(twin_value).max(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12 * b.abs().max(1.0)
    }

    #[test]
    fn textbook_graphs() {
        // Path of 3: eigenvalues 0, 1, 3.
        assert!(close(lambda2_dense(3, &[(0, 1, 1.0), (1, 2, 1.0)]), 1.0));
        // Path of 4: 2 - 2 cos(pi / 4) = 2 - sqrt 2.
        let p4 = [(0, 1, 1.0), (1, 2, 1.0), (2, 3, 1.0)];
        assert!(close(lambda2_dense(4, &p4), 2.0 - 2f64.sqrt()));
        // Star with 3 leaves: 0, 1, 1, 4.
        assert!(close(lambda2_dense(4, &[(0, 1, 1.0), (0, 2, 1.0), (0, 3, 1.0)]), 1.0));
        // Cycle of 4: 2 - 2 cos(2 pi / 4) = 2. Complete K4: 4.
        assert!(close(lambda2_dense(4, &[(0, 1, 1.0), (1, 2, 1.0), (2, 3, 1.0), (3, 0, 1.0)]), 2.0));
        let k4: Vec<Edge> = (0..4).flat_map(|a| (a + 1..4).map(move |b| (a, b, 1.0))).collect();
        assert!(close(lambda2_dense(4, &k4), 4.0));
        // Two components: 0.
        assert_eq!(lambda2_dense(4, &[(0, 1, 1.0), (2, 3, 1.0)]), 0.0);
        // One weighted edge w: 0, 2 w.
        assert!(close(lambda2_dense(2, &[(0, 1, 0.3)]), 0.6));
        // Weighted path a-b-c with weights 1 and 2: L = [[1,-1,0],[-1,3,-2],[0,-2,2]],
        // characteristic polynomial -x (x^2 - 6x + 6): eigenvalues 0, 3 -+ sqrt 3.
        assert!(close(lambda2_dense(3, &[(0, 1, 1.0), (1, 2, 2.0)]), 3.0 - 3f64.sqrt()));
    }

    #[test]
    fn the_hub_leaf_form_agrees_on_stars_and_chains() {
        // Base (0) - router (1) with 3 sensors: a star of 4 leaves around 1.
        let leaves = vec![vec![(1, 1.0)]; 3];
        assert!(close(lambda2_hub_leaf(2, &[(0, 1, 1.0)], &leaves), 1.0));
        // Base - router 1 - router 2, sensors under router 2 only.
        let chain = [(0, 1, 1.0), (1, 2, 1.0)];
        let dense: Vec<Edge> = chain.iter().copied().chain((3..6).map(|s| (2, s, 1.0))).collect();
        assert!(close(lambda2_hub_leaf(3, &chain, &vec![vec![(2, 1.0)]; 3]), lambda2_dense(6, &dense)));
        // A sensor nobody covers: disconnected.
        assert_eq!(lambda2_hub_leaf(2, &[(0, 1, 1.0)], &[vec![(1, 1.0)], vec![]]), 0.0);
    }

    #[test]
    fn the_hub_leaf_form_agrees_with_the_dense_one_on_random_graphs() {
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(3);
        for case in 0..300 {
            let hubs = rng.random_range(1..6);
            let n_leaves = rng.random_range(0..12);
            let weighted = case % 2 == 0;
            let w =
                |rng: &mut rand_xoshiro::Xoshiro256PlusPlus| if weighted { rng.random_range(0.1..2.0) } else { 1.0 };
            let mut hub_edges = Vec::new();
            for a in 0..hubs {
                for b in a + 1..hubs {
                    if rng.random_bool(0.6) {
                        hub_edges.push((a, b, w(&mut rng)));
                    }
                }
            }
            let mut leaves: Vec<Vec<(usize, f64)>> = Vec::new();
            for _ in 0..n_leaves {
                let mut links = Vec::new();
                for h in 0..hubs {
                    if rng.random_bool(0.5) {
                        links.push((h, w(&mut rng)));
                    }
                }
                leaves.push(links);
            }
            let mut all = hub_edges.clone();
            for (j, links) in leaves.iter().enumerate() {
                all.extend(links.iter().map(|&(h, w)| (h, hubs + j, w)));
            }
            let (fast, dense) = (lambda2_hub_leaf(hubs, &hub_edges, &leaves), lambda2_dense(hubs + n_leaves, &all));
            assert!((fast - dense).abs() < 1e-10, "case {case}: {fast} vs {dense}");
        }
    }

    #[test]
    fn the_fiedler_vector_is_an_eigenvector() {
        let edges = [(0, 1, 1.0), (1, 2, 2.0), (2, 3, 0.5), (0, 3, 0.2)];
        let (value, v) = fiedler(4, &edges).unwrap();
        let l = laplacian(4, &edges);
        for i in 0..4 {
            let lv: f64 = (0..4).map(|j| l[(i, j)] * v[j]).sum();
            assert!((lv - value * v[i]).abs() < 1e-12);
        }
        assert!(close(value, lambda2_dense(4, &edges)));
    }
}
