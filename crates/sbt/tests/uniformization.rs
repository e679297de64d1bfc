//! docs/sbt-math.md §6: uniformization against Padé (nalgebra's `exp`), row sums of G,
//! Poisson weights, triangular structure.

use nalgebra::DMatrix;
use person_search_sbt::expm::{DEFAULT_TOLERANCE, MAX_POISSON_MEAN};
use person_search_sbt::{Chain, Generator, Mode, poisson_weights};

use crate::util::{RandomTree, assert_close, random_tree};

fn pade(g: &Generator, t: f64) -> DMatrix<f64> {
    let n = g.len();
    let d = g.to_dense();
    // Gᵀ t.
    DMatrix::from_fn(n, n, |i, j| d[j][i] * t).exp()
}

fn chains() -> Vec<Chain> {
    let mut out = Vec::new();
    for seed in 0..25 {
        let tree = random_tree(
            1000 + seed,
            RandomTree {
                exponential_only: false,
                ..RandomTree::default()
            },
        );
        let flat = tree.flatten().unwrap();
        for mode in [Mode::Flattened, Mode::SplitPhase] {
            out.push(Chain::build(&flat, mode).unwrap());
        }
    }
    out
}

#[test]
fn uniformization_matches_pade_to_1e_12() {
    let mut substepped = 0;
    for chain in chains() {
        let g = chain.generator();
        for t in [0.1, 1.0, 7.5, 60.0] {
            if g.max_exit_rate() * t > MAX_POISSON_MEAN {
                substepped += 1;
            }
            let e = g.expm(t, DEFAULT_TOLERANCE).unwrap();
            let p = pade(g, t);
            for to in 0..g.len() {
                for from in 0..g.len() {
                    assert_close(
                        e.get(to, from),
                        p[(to, from)],
                        1e-12,
                        &format!("E[{to}][{from}] at t = {t}"),
                    );
                }
            }
            // The vector form agrees with the matrix.
            let v = chain.initial();
            let ev = g.expm_vec(t, v, DEFAULT_TOLERANCE).unwrap();
            let mut ev2 = vec![0.0; v.len()];
            e.apply(v, &mut ev2);
            for (a, b) in ev.iter().zip(&ev2) {
                assert_close(*a, *b, 1e-13, "expm_vec vs expm");
            }
        }
    }
    assert!(substepped > 0, "some cases exercise sub-stepping");
}

#[test]
fn large_poisson_mean_is_substepped() {
    // λ = 2/s over 1500 s: e^{−3000} underflows without sub-steps.
    let mut g = Generator::new(3);
    g.add_rate(0, 1, 1.5).unwrap();
    g.add_rate(0, 2, 0.5).unwrap();
    g.add_rate(1, 2, 0.01).unwrap();
    let e = g.expm(1500.0, DEFAULT_TOLERANCE).unwrap();
    let p = pade(&g, 1500.0);
    for to in 0..3 {
        for from in 0..3 {
            assert_close(e.get(to, from), p[(to, from)], 1e-12, "E");
        }
    }
    let v = g
        .expm_vec(1500.0, &[1.0, 0.0, 0.0], DEFAULT_TOLERANCE)
        .unwrap();
    assert_close(v[1], p[(1, 0)], 1e-12, "vector");
}

#[test]
fn generator_rows_sum_to_zero_and_are_upper_triangular() {
    for chain in chains() {
        let d = chain.generator().to_dense();
        for (i, row) in d.iter().enumerate() {
            let scale = row[i].abs().max(1.0);
            assert!(row.iter().sum::<f64>().abs() <= 1e-15 * scale, "row {i}");
            assert!(row[..i].iter().all(|&x| x == 0.0), "row {i} below diagonal");
            assert!(row.iter().enumerate().all(|(j, &x)| j == i || x >= 0.0));
        }
        // The absorbing rows are zero; the initial distribution sums to 1.
        assert!(d[chain.success_state()].iter().all(|&x| x == 0.0));
        assert!(d[chain.failure_state()].iter().all(|&x| x == 0.0));
        assert_close(chain.initial().iter().sum(), 1.0, 1e-15, "Σπ0");
        // E is lower triangular ([to][from]) and column-stochastic.
        let e = chain.generator().expm(1.0, DEFAULT_TOLERANCE).unwrap();
        for from in 0..e.len() {
            let col: f64 = (0..e.len()).map(|to| e.get(to, from)).sum();
            assert_close(col, 1.0, 1e-14, "column sum");
            for to in 0..from {
                assert_eq!(e.get(to, from), 0.0);
            }
        }
    }
}

#[test]
fn poisson_weights_are_the_poisson_pmf() {
    for x in [0.0, 0.3, 1.0, 5.0, 20.0] {
        let w = poisson_weights(x, 1e-14).unwrap();
        assert_close(w.weights.iter().sum(), 1.0, 1e-15, "normalised");
        assert!(w.truncated <= 1e-14);
        assert!(w.weights.len() as f64 > x);
        // w_n ∝ e^{−x} xⁿ/n! (before renormalisation, which changes them by ≤ 1e-14).
        let mut expected = (-x).exp();
        for (n, &wn) in w.weights.iter().enumerate().take(10) {
            assert_close(wn, expected, 1e-14, &format!("w_{n}({x})"));
            expected *= x / (n + 1) as f64;
        }
    }
    assert!(poisson_weights(-1.0, 1e-14).is_err());
    assert!(poisson_weights(f64::NAN, 1e-14).is_err());
    assert!(poisson_weights(1.0, 0.0).is_err());
    assert!(poisson_weights(800.0, 1e-14).is_err());
}

#[test]
fn generator_rejects_bad_transitions() {
    let mut g = Generator::new(3);
    assert_eq!(
        g.add_rate(1, 1, 1.0).unwrap_err().to_string(),
        "invalid generator: transition 1 -> 1 does not point to a larger state index"
    );
    assert!(g.add_rate(2, 0, 1.0).is_err());
    assert!(g.add_rate(0, 3, 1.0).is_err());
    assert!(g.add_rate(0, 1, -1.0).is_err());
    assert!(g.add_rate(0, 1, f64::INFINITY).is_err());
    assert!(g.expm(-1.0, DEFAULT_TOLERANCE).is_err());
    assert!(g.expm_vec(1.0, &[1.0], DEFAULT_TOLERANCE).is_err());
}

#[test]
fn stiff_and_huge_inputs_are_errors_not_hangs() {
    let mut g = Generator::new(2);
    g.add_rate(0, 1, 1e300).unwrap();
    assert!(g.expm(1e10, DEFAULT_TOLERANCE).is_err(), "Λt overflows");
    assert!(g.expm_vec(1e10, &[1.0, 0.0], DEFAULT_TOLERANCE).is_err());
    // Very stiff but finite: 2^40 sub-steps' worth, done by squaring.
    let mut g = Generator::new(2);
    g.add_rate(0, 1, 1e12).unwrap();
    let v = g.expm_vec(20.0, &[1.0, 0.0], DEFAULT_TOLERANCE).unwrap();
    assert_eq!(v[0], 0.0);
    assert_close(v[1], 1.0, 1e-15, "absorbed");
    assert!(Generator::new(5000).expm(1.0, DEFAULT_TOLERANCE).is_err());
}
