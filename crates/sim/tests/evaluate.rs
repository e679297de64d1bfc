//! Model-based evaluation: invariants on every pose, summaries, determinism across threads.

use person_search_core::planner::{HelpContext, PlanRates, PlannerParams, Step, Strategy};
use person_search_core::planning::PlanningSpace;
use person_search_sim::evaluate::{EvalParams, evaluate, summarize};

use crate::office::{office, rates};

fn setup() -> (PlanningSpace, person_search_core::model::RateField) {
    (PlanningSpace::new(&office(0.1), 0.3).unwrap(), rates(21))
}

#[test]
fn psbt_dominates_wait_where_the_theory_says() {
    let (space, field) = setup();
    let params = PlannerParams::default();
    let eval = EvalParams {
        starts: 40,
        seed: 5,
        ..EvalParams::default()
    };
    let results = evaluate(
        &space,
        &PlanRates::Occurrence(field.clone()),
        &params,
        &eval,
        &|_| {},
    )
    .unwrap();
    assert_eq!(results.len(), 40);
    let k = |s: Strategy| eval.strategies.iter().position(|&x| x == s).unwrap();
    let (ps, w, pe) = (k(Strategy::Psbt), k(Strategy::W), k(Strategy::PsbtExact));
    for r in &results {
        let a = &r.strategies[ps];
        let b = &r.strategies[w];
        // W is a candidate: PSBT's predicted p_s,T(t_max) is never below W's.
        assert!(
            a.p_success_t_max >= b.p_success_t_max - 1e-12,
            "pose {}",
            r.index
        );
        // psbt-exact maximises the exact value over the same candidates.
        assert!(
            r.strategies[pe].exact_p_success_t_max >= a.exact_p_success_t_max - 1e-12,
            "pose {}",
            r.index
        );
        // Probabilities are probabilities, curves are monotone in the report times.
        for sr in &r.strategies {
            for v in sr.p_success.iter().chain(&sr.exact_p_success) {
                assert!((0.0..=1.0).contains(v));
            }
            assert!(sr.p_success.windows(2).all(|x| x[1] >= x[0] - 1e-12));
        }
    }
    // A tree that starts by waiting at P0 dominates W at every time (its first leaf is W's
    // only leaf, and later leaves only add success): check on the poses where PSBT does so.
    let params_ref = &params;
    let mut starts_with_wait = 0;
    for r in &results {
        let ctx = HelpContext::new(&space, &field, r.point, params_ref).unwrap();
        let plan = ctx
            .plan(
                Strategy::Psbt,
                person_search_sim::evaluate::pose_seed(5, r.index),
            )
            .unwrap();
        assert_eq!(plan.tree.steps.len(), r.strategies[ps].steps);
        if plan.tree.steps.first() == Some(&Step::Wait { place: 0 }) {
            starts_with_wait += 1;
            for (x, y) in r.strategies[ps]
                .p_success
                .iter()
                .zip(&r.strategies[w].p_success)
            {
                assert!(x >= &(y - 1e-12), "pose {}: {x} < {y}", r.index);
            }
        }
    }
    assert!(
        starts_with_wait > 0,
        "no PSBT tree started with W_0: the check did nothing"
    );
    // The summary agrees with the rows.
    let summary = summarize(&results, &eval);
    let med = summary.strategies[ps].p_success[6].median;
    let mut v: Vec<f64> = results
        .iter()
        .map(|r| r.strategies[ps].p_success[6])
        .collect();
    v.sort_by(f64::total_cmp);
    assert!((med - f64::midpoint(v[19], v[20])).abs() < 1e-12);
    let c = summary.psbt_vs_best_other.last().unwrap();
    assert_eq!(c.t, 140.0);
    assert_ne!(c.best_other, Strategy::Psbt);
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    let (space, field) = setup();
    let params = PlannerParams::default();
    let eval = EvalParams {
        starts: 16,
        seed: 2,
        strategies: vec![Strategy::Psbt, Strategy::Rnd, Strategy::W],
        ..EvalParams::default()
    };
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let mut r = pool
            .install(|| {
                evaluate(
                    &space,
                    &PlanRates::Occurrence(field.clone()),
                    &params,
                    &eval,
                    &|_| {},
                )
            })
            .unwrap();
        for p in &mut r {
            for s in &mut p.strategies {
                s.plan_ms = 0.0;
            }
        }
        r
    };
    assert_eq!(run(1), run(3));
}

#[test]
fn bad_parameters_are_refused() {
    let (space, field) = setup();
    let params = PlannerParams::default();
    let bad = [
        EvalParams {
            starts: 0,
            ..EvalParams::default()
        },
        EvalParams {
            times: vec![300.0],
            ..EvalParams::default()
        },
        EvalParams {
            strategies: vec![],
            ..EvalParams::default()
        },
    ];
    for e in bad {
        let err = evaluate(
            &space,
            &PlanRates::Occurrence(field.clone()),
            &params,
            &e,
            &|_| {},
        )
        .unwrap_err();
        assert!(
            err.to_string().contains("invalid evaluation parameter"),
            "{err}"
        );
    }
}
