//! Property tests (proptest): Σπ = 1, curves monotone and in [0, 1], limits p_s and p_f, for
//! every engine on generated trees.

use person_search_sbt::{
    Chain, Condition, Deterministic, Exponential, HybridFailure, HybridSuccess, Law, Mode,
    TimeGrid, Tree, chain_distributions, dtmc, flat_true_tuple, flat_tuple, schedule,
};
use proptest::prelude::*;

fn leaf() -> impl Strategy<Value = Law> {
    let p = prop_oneof![Just(0.0), Just(1.0), 0.0..=1.0_f64];
    let rate = 0.05..2.0_f64;
    (0..6_u8, p, rate.clone(), rate).prop_map(|(kind, p, mu, nu)| match kind {
        0 => Condition::new(p).unwrap().into(),
        1 => Deterministic::new(p, Some(mu), Some(nu)).unwrap().into(),
        2 => HybridFailure::new(mu, nu).unwrap().into(),
        3 => HybridSuccess::new(mu, nu).unwrap().into(),
        _ => Exponential::new(p, Some(mu), Some(nu)).unwrap().into(),
    })
}

fn tree() -> impl Strategy<Value = Tree<Law>> {
    leaf()
        .prop_map(Tree::Leaf)
        .prop_recursive(4, 20, 4, |inner| {
            prop_oneof![
                prop::collection::vec(inner.clone(), 1..=4).prop_map(Tree::Sequence),
                prop::collection::vec(inner, 1..=4).prop_map(Tree::Fallback),
            ]
        })
}

fn check_curve(values: &[f64]) -> Result<(), TestCaseError> {
    prop_assert!(values.iter().all(|v| (0.0..=1.0).contains(v)));
    prop_assert!(values.windows(2).all(|w| w[1] >= w[0]));
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn distributions_sum_to_one(t in tree()) {
        let flat = t.flatten().unwrap();
        let grid = TimeGrid::new(60.0, 2.0).unwrap();
        for mode in [Mode::Flattened, Mode::SplitPhase] {
            let chain = Chain::build(&flat, mode).unwrap();
            for pi in chain_distributions(&chain, &grid).unwrap() {
                prop_assert!((pi.iter().sum::<f64>() - 1.0).abs() <= 1e-12);
                prop_assert!(pi.iter().all(|&p| p >= 0.0));
            }
        }
    }

    #[test]
    fn curves_are_monotone_and_reach_the_limits(t in tree()) {
        let flat = t.flatten().unwrap();
        let tuple = flat_tuple(&flat);
        // Slowest mean duration per leaf ≤ 20 s and ≤ 20 leaves: 8000 s drains the chain.
        let grid = TimeGrid::new(8000.0, 20.0).unwrap();
        for mode in [Mode::Flattened, Mode::SplitPhase] {
            let c = dtmc(&flat, &grid, mode).unwrap();
            check_curve(c.p_success())?;
            check_curve(c.p_failure())?;
            prop_assert!((c.final_success() - tuple.p_success()).abs() <= 1e-9);
            prop_assert!((c.final_failure() - tuple.p_failure()).abs() <= 1e-9);
        }
        let b = schedule(&flat, &grid).unwrap();
        check_curve(b.p_success())?;
        check_curve(b.p_failure())?;
        let truth = flat_true_tuple(&flat);
        prop_assert!((b.final_success() - truth.p_success()).abs() <= 1e-9);
        prop_assert!((b.final_failure() - truth.p_failure()).abs() <= 1e-9);
        for (s, f) in b.p_success().iter().zip(b.p_failure()) {
            prop_assert!(s + f <= 1.0 + 1e-12);
        }
    }

    #[test]
    fn flatten_points_forward_and_keeps_leaf_order(t in tree()) {
        let flat = t.flatten().unwrap();
        prop_assert_eq!(flat.len(), t.leaf_count());
        for (h, l) in flat.leaves().iter().enumerate() {
            for p in [l.on_success, l.on_failure] {
                if let person_search_sbt::Port::Leaf(j) = p {
                    prop_assert!(j > h);
                }
            }
        }
        let leaves: Vec<&Law> = t.leaves();
        for (a, b) in leaves.iter().zip(flat.leaves()) {
            prop_assert_eq!(*a, &b.leaf);
        }
    }
}
