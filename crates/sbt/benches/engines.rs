//! Benchmarks of the engines on a PSBT-shaped tree: Sequence(Fallback of 13 leaves, Return) in
//! the routed form (leaves c1, R1, …, c13, R13), t_max = 200 s, Δt = 1 s.
//!
//! The 13 children are the paper's n = 6 places, all searched to and waited at, after a wait at
//! the help location: W_0, S_{0→1}, W_1, …, S_{5→6}, W_6. Waits are hybrid-failure laws,
//! searches grid laws (success hazard along the path, navigation failures, end of path),
//! returns hybrid-success laws (the return after W_0 is instantaneous).
//!
//! Every benchmark checks its result against an independent computation made once before
//! timing (Padé for the chains, a naive O(L·K²) convolution for the schedule, the schedule on
//! a fine grid for Monte Carlo), so a fast wrong answer fails.
//!
//! Run with `cargo bench -p person-search-sbt`.

use divan::Bencher;
use nalgebra::{DMatrix, DVector};
use person_search_sbt::{
    Chain, Condition, Exponential, Flat, GridLaw, HybridFailure, HybridSuccess, Law, LeafLaw, Mode,
    MonteCarloOptions, Port, TimeGrid, dtmc, monte_carlo, schedule,
};

fn main() {
    divan::main();
}

const T_MAX: f64 = 200.0;
const DT: f64 = 1.0;

/// A search along a path of `seconds`, success hazard varying along it, navigation failures at
/// 0.5/100 per second, failure at the end of the path.
fn search(k: usize, seconds: f64, dt: f64) -> Law {
    let steps = (seconds / dt).round() as usize;
    let mut s = vec![0.0; steps + 1];
    let mut f = vec![0.0; steps + 1];
    let mut alive = 1.0;
    for d in 1..=steps {
        let tau = (d - 1) as f64 * dt;
        let h = 0.004 + 0.003 * ((tau as usize / 5 + k) % 5) as f64;
        let ps = alive * (1.0 - (-h * dt).exp());
        let pf = (alive - ps) * (1.0 - (-0.005 * dt).exp());
        s[d] = ps;
        f[d] = pf;
        alive -= ps + pf;
    }
    f[steps] += alive;
    GridLaw::from_pmfs(dt, s, f).unwrap().into()
}

fn wait(mu: f64) -> Law {
    let t_prime = -(0.1_f64).ln() / mu;
    HybridFailure::new(mu, 1.0 / t_prime).unwrap().into()
}

fn ret(length_m: f64) -> Law {
    HybridSuccess::new(0.5 / length_m, 0.5 / 100.0)
        .unwrap()
        .into()
}

/// The PSBT-shaped routed chain with the planner's laws on grid `dt`.
fn psbt(dt: f64) -> Flat<Law> {
    // Waits with μ_w = 0.06..0.12/s time out after T′ = 19..38 s; searches take 13..28 s; most
    // of the 13 children start within t_max.
    let mut pairs = vec![(wait(0.08), Condition::new(1.0).unwrap().into())];
    for i in 1..=6 {
        let fi = i as f64;
        pairs.push((search(i, 10.0 + 3.0 * fi, dt), ret(8.0 + 3.0 * fi)));
        pairs.push((wait(0.13 - 0.01 * fi), ret(10.0 + 4.0 * fi)));
    }
    assert_eq!(pairs.len(), 13);
    Flat::fallback_with_returns(pairs).unwrap()
}

/// The same shape with exponential leaves of the same SBT tuples.
fn psbt_exponential() -> Flat<Law> {
    psbt(DT).map(|_, l| {
        let t = l.tuple();
        if t.is_instantaneous() {
            l.clone()
        } else {
            Exponential::new(t.p_success(), t.mu(), t.nu())
                .unwrap()
                .into()
        }
    })
}

/// p_s,T(t_max) and p_f,T(t_max) of a chain by nalgebra's Padé exponential.
fn pade_final(flat: &Flat<Law>, mode: Mode) -> (f64, f64) {
    let chain = Chain::build(flat, mode).unwrap();
    let g = chain.generator().to_dense();
    let n = g.len();
    let qt = DMatrix::from_fn(n, n, |i, j| g[j][i] * T_MAX).exp();
    let pi = qt * DVector::from_column_slice(chain.initial());
    (pi[chain.success_state()], pi[chain.failure_state()])
}

/// The schedule engine written out naively: dense kernels, O(L·K²).
fn naive_schedule_final(flat: &Flat<Law>) -> (f64, f64) {
    let k1 = (T_MAX / DT) as usize + 1;
    let n = flat.len();
    let mut a = vec![vec![0.0; k1]; n + 2];
    let slot = |p: Port| match p {
        Port::Leaf(j) => j,
        Port::Success => n,
        Port::Failure => n + 1,
    };
    a[slot(flat.entry())][0] = 1.0;
    for (h, l) in flat.leaves().iter().enumerate() {
        let kern = l.leaf.kernel(DT, k1 - 1).unwrap();
        let s = kern.success().to_dense(k1);
        let f = kern.failure().to_dense(k1);
        let (ts, tf) = (slot(l.on_success), slot(l.on_failure));
        for j in 0..k1 {
            let x = a[h][j];
            if x == 0.0 {
                continue;
            }
            for d in 0..k1 - j {
                a[ts][j + d] += x * s[d];
                a[tf][j + d] += x * f[d];
            }
        }
    }
    (a[n].iter().sum(), a[n + 1].iter().sum())
}

#[divan::bench]
fn dtmc_mode_f(bencher: Bencher) {
    let flat = psbt(DT);
    let grid = TimeGrid::new(T_MAX, DT).unwrap();
    let (rs, rf) = pade_final(&flat, Mode::Flattened);
    bencher.bench_local(|| {
        let c = dtmc(&flat, &grid, Mode::Flattened).unwrap();
        assert!((c.final_success() - rs).abs() < 1e-12 && (c.final_failure() - rf).abs() < 1e-12);
        c
    });
}

#[divan::bench]
fn dtmc_exact_mode_x(bencher: Bencher) {
    let flat = psbt(DT);
    let grid = TimeGrid::new(T_MAX, DT).unwrap();
    let (rs, rf) = pade_final(&flat, Mode::SplitPhase);
    bencher.bench_local(|| {
        let c = dtmc(&flat, &grid, Mode::SplitPhase).unwrap();
        assert!((c.final_success() - rs).abs() < 1e-12 && (c.final_failure() - rf).abs() < 1e-12);
        c
    });
}

#[divan::bench]
fn schedule_planner_laws(bencher: Bencher) {
    let flat = psbt(DT);
    let grid = TimeGrid::new(T_MAX, DT).unwrap();
    let (rs, rf) = naive_schedule_final(&flat);
    bencher.bench_local(|| {
        let c = schedule(&flat, &grid).unwrap();
        assert!((c.final_success() - rs).abs() < 1e-12 && (c.final_failure() - rf).abs() < 1e-12);
        c
    });
}

#[divan::bench]
fn schedule_exponential_laws(bencher: Bencher) {
    let flat = psbt_exponential();
    let grid = TimeGrid::new(T_MAX, DT).unwrap();
    let (rs, rf) = naive_schedule_final(&flat);
    bencher.bench_local(|| {
        let c = schedule(&flat, &grid).unwrap();
        assert!((c.final_success() - rs).abs() < 1e-12 && (c.final_failure() - rf).abs() < 1e-12);
        c
    });
}

#[divan::bench(sample_count = 20, sample_size = 1)]
fn montecarlo_10k_runs(bencher: Bencher) {
    let grid = TimeGrid::new(T_MAX, DT).unwrap();
    let flat = psbt(DT);
    // The reference: the schedule of the same laws on a 0.05 s grid (the 1 s grid laws are
    // exact there; the snapping of the continuous waits and returns is far below the noise).
    let exact = schedule(&flat, &TimeGrid::new(T_MAX, 0.05).unwrap())
        .unwrap()
        .final_success();
    let options = MonteCarloOptions {
        runs: 10_000,
        seed: 1,
    };
    bencher.bench_local(|| {
        let mc = monte_carlo(&flat, &grid, options).unwrap();
        let k = grid.steps();
        let (p, se) = (mc.curves.p_success()[k], mc.se_success[k]);
        assert!((p - exact).abs() <= 3.0 * se, "{p} ± {se} vs {exact}");
        mc
    });
}
