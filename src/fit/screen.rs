//! The screen of the `fast` and `thorough` searches: where in the unit cube of the search space
//! the first points go, and which of them the polishes start from.
//!
//! A search that starts from iid random points can leave a whole basin unvisited: on chrome's
//! Beckmann fit the 24 points of seed 0 all missed the narrow peak's basin (σ ≈ 0.011) and the
//! fit settled on the σ bound. Stratified points cover every part of each parameter's range:
//! a jittered grid in two dimensions (GGX, Beckmann: ni × log σ), a Latin hypercube in three
//! (STD, Löw), both deterministic per seed. The polishes then start from the best point of each
//! distinct region, not from the best few points, which mostly lie in one basin.
//!
//! Owns: the screen's points and the choice of starts. Must not touch: the objective, the
//! polishes (`fast.rs`, `nm.rs`).

use super::rng::{Purpose, StreamKey};

/// `n` or slightly more stratified points in the unit cube of dimension `d`, jittered by the
/// streams of `key`: a grid of ⌈n / rows⌉ × rows cells for d = 2 with rows = ⌈√(2n)⌉ along the
/// second axis (log σ, whose basins lie further apart than ni's), one point per cell; a Latin
/// hypercube of `n` points otherwise (each axis cut into `n` strata, one point in each).
pub(super) fn stratified(key: &StreamKey, d: usize, n: usize) -> Vec<Vec<f64>> {
    let n = n.max(1);
    let mut jitter = key.stream(0, Purpose::Starts, 0);
    if d == 2 {
        let rows = ((2 * n) as f64).sqrt().ceil() as usize;
        let cols = n.div_ceil(rows);
        let mut out = Vec::with_capacity(rows * cols);
        for r in 0..rows {
            for c in 0..cols {
                let u = (c as f64 + jitter.uniform()) / cols as f64;
                let v = (r as f64 + jitter.uniform()) / rows as f64;
                out.push(vec![u, v]);
            }
        }
        return out;
    }
    let mut axes: Vec<Vec<usize>> = Vec::with_capacity(d);
    for axis in 0..d {
        // Fisher–Yates on the strata of this axis, from a stream of its own
        let mut s = key.stream(0, Purpose::Starts, 1 + axis as u64);
        let mut perm: Vec<usize> = (0..n).collect();
        for i in (1..n).rev() {
            perm.swap(i, s.below(i + 1));
        }
        axes.push(perm);
    }
    (0..n)
        .map(|i| {
            (0..d)
                .map(|axis| (axes[axis][i] as f64 + jitter.uniform()) / n as f64)
                .collect()
        })
        .collect()
}

/// Up to `k` indices into `points`, best value first, each at a max-norm distance of at least
/// `dist` from every index taken before it: the best point of each distinct region. Points
/// whose value is not finite are never taken.
pub(super) fn distinct_best(points: &[Vec<f64>], vals: &[f64], k: usize, dist: f64) -> Vec<usize> {
    let mut order: Vec<usize> = (0..points.len()).filter(|&i| vals[i].is_finite()).collect();
    order.sort_by(|&a, &b| vals[a].total_cmp(&vals[b]).then(a.cmp(&b)));
    let mut taken: Vec<usize> = Vec::with_capacity(k);
    for i in order {
        if taken.len() >= k {
            break;
        }
        let far = taken.iter().all(|&t| {
            points[i]
                .iter()
                .zip(&points[t])
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max)
                >= dist
        });
        if far {
            taken.push(i);
        }
    }
    taken
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key(seed: u64) -> StreamKey {
        StreamKey {
            seed,
            model: 3,
            channel: 0,
        }
    }

    #[test]
    fn the_grid_has_one_point_in_every_cell() {
        let pts = stratified(&key(0), 2, 24);
        // rows = ⌈√48⌉ = 7, cols = ⌈24 / 7⌉ = 4
        assert_eq!(pts.len(), 28);
        let mut cells: Vec<(usize, usize)> = pts
            .iter()
            .map(|p| ((p[0] * 4.0) as usize, (p[1] * 7.0) as usize))
            .collect();
        cells.sort();
        cells.dedup();
        assert_eq!(cells.len(), 28, "every cell once");
        assert!(pts.iter().flatten().all(|x| (0.0..1.0).contains(x)));
    }

    #[test]
    fn the_hypercube_has_one_point_in_every_stratum_of_every_axis() {
        for seed in [0, 1, 77] {
            let pts = stratified(&key(seed), 3, 24);
            assert_eq!(pts.len(), 24);
            for axis in 0..3 {
                let mut strata: Vec<usize> =
                    pts.iter().map(|p| (p[axis] * 24.0) as usize).collect();
                strata.sort();
                assert_eq!(strata, (0..24).collect::<Vec<_>>(), "axis {axis}");
            }
        }
        assert_ne!(stratified(&key(0), 3, 24), stratified(&key(1), 3, 24));
        assert_eq!(stratified(&key(5), 3, 24), stratified(&key(5), 3, 24));
    }

    #[test]
    fn distinct_best_skips_the_neighbours_of_a_better_point() {
        let pts = vec![
            vec![0.10, 0.10],
            vec![0.12, 0.11], // next to 0, slightly worse
            vec![0.80, 0.90], // another region
            vec![0.50, 0.50],
            vec![0.90, 0.10],
        ];
        let vals = [1.0, 1.1, 2.0, f64::NAN, 3.0];
        assert_eq!(distinct_best(&pts, &vals, 2, 0.2), [0, 2]);
        assert_eq!(distinct_best(&pts, &vals, 5, 0.2), [0, 2, 4]);
        assert_eq!(distinct_best(&pts, &vals, 5, 0.0), [0, 1, 2, 4]);
    }
}
