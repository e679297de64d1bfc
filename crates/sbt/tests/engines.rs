//! docs/sbt-math.md §5–§8: the engines against each other, against Monte Carlo and against
//! closed forms.

use person_search_sbt::{
    Curves, Engine, Flat, FlatLeaf, GridLaw, HybridFailure, HybridSuccess, Law, LeafLaw, Mode,
    MonteCarlo, MonteCarloOptions, Outcome, Port, TimeGrid, Tree, analyze, dtmc, flat_tuple,
    monte_carlo, sample_run, schedule,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::util::{RandomTree, a1, a2, assert_close, cond, det, exp, fb2, random_tree, seq2};

/// Checks that `exact` lies within 3σ of the Monte Carlo estimate at the given times.
#[track_caller]
fn within_3_sigma(exact: &Curves, mc: &MonteCarlo, times: &[f64], what: &str) {
    let grid = exact.grid();
    for &t in times {
        let k = grid.index_of(t).unwrap();
        for (e, m, se, name) in [
            (
                exact.p_success()[k],
                mc.curves.p_success()[k],
                mc.se_success[k],
                "p_s",
            ),
            (
                exact.p_failure()[k],
                mc.curves.p_failure()[k],
                mc.se_failure[k],
                "p_f",
            ),
        ] {
            // A value of 0 or 1 has σ = 0 in the sample; allow one run's worth there.
            let tol = 3.0 * se + 1.0 / mc.options.runs as f64;
            assert!(
                (e - m).abs() <= tol,
                "{what}: {name}({t}) = {e} vs Monte Carlo {m} ± {se} (|Δ| = {:e})",
                (e - m).abs()
            );
        }
    }
}

#[test]
fn mode_f_equals_mode_x_when_rates_are_equal() {
    let grid = TimeGrid::new(100.0, 0.5).unwrap();
    for seed in 0..40 {
        let tree = random_tree(
            seed,
            RandomTree {
                equal_rates: true,
                ..RandomTree::default()
            },
        );
        let flat = tree.flatten().unwrap();
        let f = dtmc(&flat, &grid, Mode::Flattened).unwrap();
        let x = dtmc(&flat, &grid, Mode::SplitPhase).unwrap();
        for k in 0..=grid.steps() {
            assert_close(f.p_success()[k], x.p_success()[k], 1e-12, "p_s F vs X");
            assert_close(f.p_failure()[k], x.p_failure()[k], 1e-12, "p_f F vs X");
        }
    }
}

#[test]
fn mode_f_differs_from_mode_x_when_rates_differ() {
    // Not a tautology: with μ ≠ ν the two chains give different curves (table of docs/sbt-math.md §5.2).
    let grid = TimeGrid::new(10.0, 1.0).unwrap();
    let flat = seq2().flatten().unwrap();
    let f = dtmc(&flat, &grid, Mode::Flattened).unwrap();
    let x = dtmc(&flat, &grid, Mode::SplitPhase).unwrap();
    assert!((f.at(5.0).unwrap().1 - x.at(5.0).unwrap().1).abs() > 0.1);
}

#[test]
fn mode_x_against_monte_carlo() {
    let grid = TimeGrid::new(100.0, 1.0).unwrap();
    let times = [2.0, 5.0, 10.0, 30.0, 60.0, 100.0];
    let mut trees = vec![seq2(), fb2()];
    trees.extend((0..3).map(|s| {
        random_tree(
            100 + s,
            RandomTree {
                max_leaves: 8,
                ..RandomTree::default()
            },
        )
    }));
    for (i, tree) in trees.iter().enumerate() {
        let flat = tree.flatten().unwrap();
        let x = dtmc(&flat, &grid, Mode::SplitPhase).unwrap();
        let mc = monte_carlo(
            &flat,
            &grid,
            MonteCarloOptions {
                runs: 20_000,
                seed: 7 + i as u64,
            },
        )
        .unwrap();
        within_3_sigma(&x, &mc, &times, &format!("tree {i}"));
        // MTTS and MTTF of the composition against the sample means.
        let t = flat_tuple(&flat);
        if let (Some(m), Some(se)) = (mc.mtts, mc.mtts_se) {
            assert!((t.mtts().unwrap() - m).abs() <= 3.0 * se, "tree {i} MTTS");
        }
        if let (Some(m), Some(se)) = (mc.mttf, mc.mttf_se) {
            assert!((t.mttf().unwrap() - m).abs() <= 3.0 * se, "tree {i} MTTF");
        }
    }
}

#[test]
fn mode_f_is_not_the_leaf_model() {
    // Mode F approximates each leaf's duration by Exp(1/SJ); Monte Carlo of the Def. 9.7 law
    // tells it apart from mode X (SEQ p_f(5): 0.1147 in F, 0.2331 in X).
    let grid = TimeGrid::new(5.0, 1.0).unwrap();
    let flat = seq2().flatten().unwrap();
    let mc = monte_carlo(
        &flat,
        &grid,
        MonteCarloOptions {
            runs: 20_000,
            seed: 3,
        },
    )
    .unwrap();
    let f = dtmc(&flat, &grid, Mode::Flattened).unwrap();
    let k = grid.index_of(5.0).unwrap();
    assert!((f.p_failure()[k] - mc.curves.p_failure()[k]).abs() > 10.0 * mc.se_failure[k]);
}

#[test]
fn schedule_against_mode_x_on_a_fine_grid() {
    // Engine B snaps each start to the grid: the error is at most (leaves on a path − 1) · Δt ·
    // (largest rate), and shrinks linearly with Δt.
    for (tree, leaves, rate) in [(seq2(), 2.0, 0.5), (fb2(), 2.0, 0.5)] {
        let flat = tree.flatten().unwrap();
        let mut errors = Vec::new();
        for dt in [0.1, 0.01] {
            let grid = TimeGrid::new(100.0, dt).unwrap();
            let b = schedule(&flat, &grid).unwrap();
            let x = dtmc(&flat, &grid, Mode::SplitPhase).unwrap();
            let err = (0..=grid.steps())
                .map(|k| {
                    (b.p_success()[k] - x.p_success()[k])
                        .abs()
                        .max((b.p_failure()[k] - x.p_failure()[k]).abs())
                })
                .fold(0.0, f64::max);
            assert!(
                err <= (leaves - 1.0) * dt * rate,
                "dt {dt}: error {err} above the snapping bound"
            );
            errors.push(err);
        }
        assert!(
            errors[1] < errors[0] / 5.0,
            "first-order convergence: {errors:?}"
        );
        assert!(errors[1] < 2e-3, "Δt = 0.01: {errors:?}");
    }
}

#[test]
fn schedule_equals_mode_x_for_a_single_exponential_leaf() {
    // One leaf: no start is snapped, so Engine B is exact at the grid points.
    let flat = Tree::Leaf(a1()).flatten().unwrap();
    let grid = TimeGrid::new(50.0, 1.0).unwrap();
    let b = schedule(&flat, &grid).unwrap();
    let x = dtmc(&flat, &grid, Mode::SplitPhase).unwrap();
    for k in 0..=grid.steps() {
        let t = grid.time(k);
        assert_close(
            b.p_success()[k],
            0.8 * (1.0 - (-0.1 * t).exp()),
            1e-14,
            "p_s",
        );
        assert_close(b.p_success()[k], x.p_success()[k], 1e-13, "B vs X");
        assert_close(
            b.p_failure()[k],
            0.2 * (1.0 - (-0.5 * t).exp()),
            1e-14,
            "p_f",
        );
    }
}

#[test]
fn schedule_against_the_deterministic_closed_form() {
    // Example 9.6 / Fig. 9.14: Fallback(A1, A2) deterministic, τ_s1 = 10, τ_f1 = 2, τ_s2 = 20,
    // τ_f2 = 5. p_s = 0.8 from 10 on, 0.8 + 0.2·0.6 from 22 on; p_f = 0.2·0.4 from 7 on.
    let tree = Tree::Fallback(vec![
        Tree::Leaf(det(0.8, 10.0, 2.0)),
        Tree::Leaf(det(0.6, 20.0, 5.0)),
    ]);
    let flat = tree.flatten().unwrap();
    for dt in [1.0, 0.5, 0.1] {
        let grid = TimeGrid::new(40.0, dt).unwrap();
        let b = schedule(&flat, &grid).unwrap();
        for k in 0..=grid.steps() {
            let t = grid.time(k);
            let s = if t >= 22.0 - 1e-9 {
                0.92
            } else if t >= 10.0 - 1e-9 {
                0.8
            } else {
                0.0
            };
            let f = if t >= 7.0 - 1e-9 { 0.08 } else { 0.0 };
            assert_close(b.p_success()[k], s, 1e-15, &format!("dt {dt}: p_s({t})"));
            assert_close(b.p_failure()[k], f, 1e-15, &format!("dt {dt}: p_f({t})"));
        }
    }
}

/// Every (outcome, time, probability) of a deterministic flat graph, by enumeration.
fn enumerate_deterministic(
    flat: &Flat<Law>,
    port: Port,
    t: f64,
    p: f64,
    out: &mut Vec<(Outcome, f64, f64)>,
) {
    match port {
        Port::Success => out.push((Outcome::Success, t, p)),
        Port::Failure => out.push((Outcome::Failure, t, p)),
        Port::Leaf(h) => {
            let l = &flat.leaves()[h];
            let tu = l.leaf.tuple();
            if tu.p_success() > 0.0 {
                let next = t + tu.mtts().unwrap();
                enumerate_deterministic(flat, l.on_success, next, p * tu.p_success(), out);
            }
            if tu.p_failure() > 0.0 {
                let next = t + tu.mttf().unwrap();
                enumerate_deterministic(flat, l.on_failure, next, p * tu.p_failure(), out);
            }
        }
    }
}

#[test]
fn schedule_against_prop_9_2_on_random_deterministic_trees() {
    use rand::RngExt;
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for seed in 0..60 {
        // Replace each action of a random tree by a deterministic one with durations that are
        // multiples of 0.5 s.
        let shape = random_tree(seed, RandomTree::default());
        let tree = shape.map(&mut |l: &Law| {
            if l.is_condition() {
                l.clone()
            } else {
                let p = l.tuple().p_success();
                let ts = f64::from(rng.random_range(1..40_u32)) * 0.5;
                let tf = f64::from(rng.random_range(1..40_u32)) * 0.5;
                det(p, ts, tf)
            }
        });
        let flat = tree.flatten().unwrap();
        let mut paths = Vec::new();
        enumerate_deterministic(&flat, flat.entry(), 0.0, 1.0, &mut paths);
        let grid = TimeGrid::new(300.0, 0.5).unwrap();
        let b = schedule(&flat, &grid).unwrap();
        for k in 0..=grid.steps() {
            let t = grid.time(k);
            let by = |o: Outcome| {
                paths
                    .iter()
                    .filter(|(oo, tt, _)| *oo == o && *tt <= t + 1e-9)
                    .map(|(_, _, p)| p)
                    .sum::<f64>()
            };
            assert_close(b.p_success()[k], by(Outcome::Success), 1e-12, "p_s");
            assert_close(b.p_failure()[k], by(Outcome::Failure), 1e-12, "p_f");
        }
    }
}

/// A PSBT-shaped routed chain with the planner's kinds of laws: waits (hybrid-failure),
/// searches (grid laws: hazard per step, navigation failure, end of path) and returns
/// (hybrid-success), plus an instantaneous return for a wait at the help location.
pub fn psbt_like(n: usize, dt: f64) -> Flat<Law> {
    let mut pairs = Vec::new();
    for k in 0..n {
        let kf = k as f64;
        let child: Law = if k % 2 == 0 {
            // Wait: μ_w, T′ = −ln(0.1)/μ_w (46 s down to 19 s, so that later children start
            // within t_max).
            let mu = 0.05 + 0.01 * kf;
            let t_prime = -(0.1_f64).ln() / mu;
            HybridFailure::new(mu, 1.0 / t_prime).unwrap().into()
        } else {
            // Search: success hazard varying along the path, navigation hazard 0.005/s, the
            // path ends after 20 + 3k seconds.
            let steps = ((20.0 + 3.0 * kf) / dt).round() as usize;
            let mut s = vec![0.0; steps + 1];
            let mut f = vec![0.0; steps + 1];
            let mut alive = 1.0;
            for d in 1..=steps {
                let tau = (d - 1) as f64 * dt;
                let h = 0.01 + 0.005 * ((tau as usize + k) % 7) as f64;
                let ps = alive * (1.0 - (-h * dt).exp());
                let pf = (alive - ps) * (1.0 - (-0.005 * dt).exp());
                s[d] = ps;
                f[d] = pf;
                alive -= ps + pf;
            }
            f[steps] += alive;
            GridLaw::from_pmfs(dt, s, f).unwrap().into()
        };
        let ret: Law = if k == 0 {
            cond(1.0)
        } else {
            let l = 10.0 + 4.0 * kf;
            HybridSuccess::new(0.5 / l, 0.5 / 100.0).unwrap().into()
        };
        pairs.push((child, ret));
    }
    Flat::fallback_with_returns(pairs).unwrap()
}

#[test]
fn schedule_against_monte_carlo_on_lattice_laws() {
    // Deterministic and grid laws on the analysis grid: Engine B is exact, so it must agree
    // with Monte Carlo within 3σ everywhere we look.
    let flat = Flat::new(
        vec![
            FlatLeaf {
                leaf: det(0.7, 12.0, 3.0),
                on_success: Port::Leaf(2),
                on_failure: Port::Leaf(1),
            },
            FlatLeaf {
                leaf: GridLaw::from_pmfs(1.0, vec![0.0, 0.1, 0.2, 0.1], vec![0.0, 0.0, 0.3, 0.3])
                    .unwrap()
                    .into(),
                on_success: Port::Leaf(2),
                on_failure: Port::Failure,
            },
            FlatLeaf {
                leaf: cond(0.9),
                on_success: Port::Leaf(3),
                on_failure: Port::Failure,
            },
            FlatLeaf {
                leaf: det(0.95, 7.0, 2.0),
                on_success: Port::Success,
                on_failure: Port::Failure,
            },
        ],
        Port::Leaf(0),
    )
    .unwrap();
    let grid = TimeGrid::new(30.0, 1.0).unwrap();
    let b = schedule(&flat, &grid).unwrap();
    let mc = monte_carlo(
        &flat,
        &grid,
        MonteCarloOptions {
            runs: 20_000,
            seed: 21,
        },
    )
    .unwrap();
    let times: Vec<f64> = (0..=30).map(f64::from).collect();
    within_3_sigma(&b, &mc, &times, "lattice laws");
    assert_close(
        b.final_success(),
        0.7 * 0.9 * 0.95 + 0.3 * 0.4 * 0.9 * 0.95,
        1e-15,
        "p_s",
    );
}

#[test]
fn schedule_against_monte_carlo_on_psbt_laws() {
    // The planner's laws with continuous times (waits and returns): on a fine grid the
    // snapping error is far below the Monte Carlo noise.
    let dt = 0.05;
    let flat = psbt_like(7, dt);
    let grid = TimeGrid::new(200.0, dt).unwrap();
    let b = schedule(&flat, &grid).unwrap();
    let mc = monte_carlo(
        &flat,
        &grid,
        MonteCarloOptions {
            runs: 20_000,
            seed: 99,
        },
    )
    .unwrap();
    within_3_sigma(
        &b,
        &mc,
        &[10.0, 25.0, 50.0, 100.0, 150.0, 200.0],
        "psbt laws",
    );
}

#[test]
fn consistent_hybrid_failure_wait_action() {
    // docs/sbt-math.md §2 and §9.1: μ_w = 0.02, p′ = 0.9, T′ = −ln(0.1)/0.02 = 115.129 s.
    let mu = 0.02;
    let t_prime = -(0.1_f64).ln() / mu;
    assert_close(t_prime, 115.129, 1e-3, "T′");
    let w = HybridFailure::new(mu, 1.0 / t_prime).unwrap();
    let tu = w.tuple();
    assert_close(tu.p_success(), 0.9, 1e-14, "p_s");
    assert_close(tu.p_failure(), 0.1, 1e-14, "p_f");
    assert_close(tu.mu().unwrap(), 0.02, 1e-15, "μ (faithful)");
    assert_close(tu.nu().unwrap(), 8.6859e-3, 1e-7, "ν = 1/T′");
    // True conditional mean: E[τ | S] = 1/μ − T′(1 − p′)/p′ ≈ 0.744/μ.
    let true_mtts = w.true_tuple().mtts().unwrap();
    assert_close(true_mtts, 50.0 - t_prime * 0.1 / 0.9, 1e-10, "E[τ|S]");
    assert_close(true_mtts * mu, 0.744, 1e-3, "0.744/μ");

    let flat = Tree::Leaf(Law::from(w)).flatten().unwrap();
    let grid = TimeGrid::new(200.0, 1.0).unwrap();
    let b = schedule(&flat, &grid).unwrap();
    for k in 0..=grid.steps() {
        let t = grid.time(k);
        let (s, f) = (b.p_success()[k], b.p_failure()[k]);
        if t < t_prime {
            assert_close(s, 1.0 - (-mu * t).exp(), 1e-14, "p_s before T′");
            assert_eq!(f, 0.0, "no failure before T′");
        } else {
            // After the deterministic failure: p_s frozen at p′, p_s + p_f = 1.
            assert_close(s, 0.9, 1e-14, "p_s after T′");
            assert_close(s + f, 1.0, 1e-14, "p_s + p_f after T′");
        }
    }
    let mc = monte_carlo(
        &flat,
        &grid,
        MonteCarloOptions {
            runs: 20_000,
            seed: 4,
        },
    )
    .unwrap();
    within_3_sigma(&b, &mc, &[10.0, 50.0, 100.0, 115.0, 116.0, 200.0], "wait");
    assert!((mc.mtts.unwrap() - true_mtts).abs() <= 3.0 * mc.mtts_se.unwrap());
    assert_close(mc.mttf.unwrap(), t_prime, 1e-9, "failures all at T′");
}

#[test]
fn consistent_hybrid_success_return_action() {
    // docs/sbt-math.md §9.3: l = 20 m, v̄ = 0.5 m/s, l_fail = 100 m: tuple (e^{−0.2}, 1 − e^{−0.2}, v̄/l, v̄/l_fail).
    let r = HybridSuccess::new(0.5 / 20.0, 0.5 / 100.0).unwrap();
    let tu = r.tuple();
    assert_close(tu.p_success(), (-0.2_f64).exp(), 1e-15, "p_s");
    assert_close(tu.mtts().unwrap(), 40.0, 1e-12, "τ_s = l/v̄");
    let flat = Tree::Leaf(Law::from(r)).flatten().unwrap();
    let grid = TimeGrid::new(60.0, 1.0).unwrap();
    let b = schedule(&flat, &grid).unwrap();
    for k in 0..=grid.steps() {
        let t = grid.time(k);
        if t < 40.0 {
            assert_eq!(b.p_success()[k], 0.0);
            assert_close(b.p_failure()[k], 1.0 - (-0.005 * t).exp(), 1e-14, "p_f");
        } else {
            assert_close(b.p_success()[k], (-0.2_f64).exp(), 1e-14, "p_s at τ_s");
            assert_close(b.p_success()[k] + b.p_failure()[k], 1.0, 1e-14, "sum");
        }
    }
}

#[test]
fn limits_and_engine_agreement_on_psbt() {
    let flat = psbt_like(13, 1.0);
    let grid = TimeGrid::new(200.0, 1.0).unwrap();
    let t = flat_tuple(&flat);
    for engine in [Engine::Dtmc, Engine::DtmcExact] {
        let long = TimeGrid::new(20_000.0, 10.0).unwrap();
        let a = analyze(&flat, &long, engine).unwrap();
        assert_close(a.curves.final_success(), t.p_success(), 1e-9, "limit p_s");
        assert_close(a.curves.final_failure(), t.p_failure(), 1e-9, "limit p_f");
        assert_eq!(a.tuple, t);
    }
    let b = analyze(&flat, &grid, Engine::Schedule).unwrap();
    let mc = analyze(
        &flat,
        &grid,
        Engine::MonteCarlo(MonteCarloOptions {
            runs: 20_000,
            seed: 5,
        }),
    )
    .unwrap();
    let m = mc.monte_carlo.as_ref().unwrap();
    assert!((b.tuple.p_success() - m.p_success).abs() <= 3.0 * m.p_success_se);
    assert!(
        (b.mean_time_to_success().unwrap() - m.mtts.unwrap()).abs() <= 3.0 * m.mtts_se.unwrap(),
        "true MTTS {} vs sampled {} ± {}",
        b.mean_time_to_success().unwrap(),
        m.mtts.unwrap(),
        m.mtts_se.unwrap()
    );
}

#[test]
fn monte_carlo_is_deterministic_and_run_wise_seeded() {
    let flat = fb2().flatten().unwrap();
    let grid = TimeGrid::new(50.0, 1.0).unwrap();
    let o = MonteCarloOptions {
        runs: 3000,
        seed: 42,
    };
    let a = monte_carlo(&flat, &grid, o).unwrap();
    let b = monte_carlo(&flat, &grid, o).unwrap();
    assert_eq!(a, b);
    // Run i depends only on (seed, i): replaying run 2999 alone gives its sample.
    let base = ChaCha8Rng::seed_from_u64(42);
    let replay = |i: u64| {
        let mut rng = base.clone();
        rng.set_stream(i);
        sample_run(&flat, &mut rng)
    };
    let n_s = (0..3000)
        .filter(|&i| replay(i).0 == Outcome::Success)
        .count();
    assert_eq!(n_s, a.successes);
    let c = monte_carlo(
        &flat,
        &grid,
        MonteCarloOptions {
            runs: 3000,
            seed: 43,
        },
    )
    .unwrap();
    assert_ne!(a.curves, c.curves);
}

#[test]
fn routed_flat_runs_on_every_engine() {
    let flat =
        Flat::fallback_with_returns(vec![(a1(), exp(0.9, 0.2, 0.4)), (a2(), cond(1.0))]).unwrap();
    let long = TimeGrid::new(3000.0, 1.0).unwrap();
    let x = dtmc(&flat, &long, Mode::SplitPhase).unwrap();
    let f = dtmc(&flat, &long, Mode::Flattened).unwrap();
    let b = schedule(&flat, &TimeGrid::new(3000.0, 0.1).unwrap()).unwrap();
    let p_s = 0.8 * 0.9 + 0.2 * 0.6;
    assert_close(x.final_success(), p_s, 1e-9, "X limit");
    assert_close(f.final_success(), p_s, 1e-9, "F limit");
    assert_close(b.final_success(), p_s, 1e-9, "B limit");
    let grid = TimeGrid::new(100.0, 1.0).unwrap();
    let x = dtmc(&flat, &grid, Mode::SplitPhase).unwrap();
    let mc = monte_carlo(
        &flat,
        &grid,
        MonteCarloOptions {
            runs: 20_000,
            seed: 8,
        },
    )
    .unwrap();
    within_3_sigma(&x, &mc, &[5.0, 20.0, 60.0], "routed X");
}

#[test]
fn grid_law_on_a_finer_analysis_grid_and_mismatch() {
    let g = GridLaw::from_pmfs(1.0, vec![0.0, 0.5], vec![0.0, 0.0, 0.5]).unwrap();
    let flat = Tree::Leaf(Law::from(g)).flatten().unwrap();
    // Δt = 0.5 divides the leaf's 1 s grid: masses land at 1 s and 2 s.
    let b = schedule(&flat, &TimeGrid::new(3.0, 0.5).unwrap()).unwrap();
    assert_eq!(b.p_success(), &[0.0, 0.0, 0.5, 0.5, 0.5, 0.5, 0.5]);
    assert_eq!(b.p_failure(), &[0.0, 0.0, 0.0, 0.0, 0.5, 0.5, 0.5]);
    let e = schedule(&flat, &TimeGrid::new(3.0, 0.3).unwrap()).unwrap_err();
    assert!(
        e.to_string()
            .contains("cannot be analysed on a grid of 0.3 s"),
        "{e}"
    );
}
