//! docs/sbt-math.md §4: closed forms = log-domain Lemma 9.2 = edge-reward form, on random trees of up
//! to 20 leaves; the routed Flat; μ_T; degenerate cases.

use person_search_sbt::{
    Averaging, Composition, Flat, Law, LeafLaw, MonteCarloOptions, NodeKind, TimeGrid, Tree, Tuple,
    closed_form, compose, edge_reward, flat_tuple, lemma_9_2, monte_carlo, mu_t,
};

use crate::util::{
    RandomTree, a1, a2, assert_close, assert_rel, cond, exp, random_tree, seq2, subtree,
};

fn same_tuple(a: &Tuple, b: &Tuple, what: &str) {
    assert_close(a.p_success(), b.p_success(), 1e-12, &format!("{what} p_s"));
    assert_close(a.p_failure(), b.p_failure(), 1e-12, &format!("{what} p_f"));
    for (x, y, n) in [(a.mtts(), b.mtts(), "MTTS"), (a.mttf(), b.mttf(), "MTTF")] {
        match (x, y) {
            (Some(x), Some(y)) => assert_rel(x, y, 1e-9, &format!("{what} {n}")),
            (None, None) => {}
            // A probability within rounding of 0 may leave a mean defined on one side only.
            _ => assert!(
                a.p_success().min(b.p_success()) < 1e-12
                    || a.p_failure().min(b.p_failure()) < 1e-12,
                "{what} {n}: {x:?} vs {y:?}"
            ),
        }
    }
}

#[test]
fn closed_forms_equal_lemma_9_2_and_edge_reward_on_random_trees() {
    let mut leaves_seen = 0;
    for seed in 0..300 {
        let options = RandomTree {
            exponential_only: seed % 2 == 0,
            ..RandomTree::default()
        };
        let tree = random_tree(seed, options);
        leaves_seen = leaves_seen.max(tree.leaf_count());
        let (closed, nodes_c) = compose(&tree, Composition::ClosedForm).unwrap();
        let (lemma, nodes_l) = compose(&tree, Composition::Lemma92).unwrap();
        let edge = flat_tuple(&tree.flatten().unwrap());
        same_tuple(&closed, &lemma, &format!("seed {seed}: closed vs lemma"));
        same_tuple(
            &closed,
            &edge,
            &format!("seed {seed}: closed vs edge reward"),
        );
        assert_eq!(nodes_c.len(), tree.control_count());
        for (c, l) in nodes_c.iter().zip(&nodes_l) {
            assert_eq!(c.path, l.path);
            same_tuple(
                &c.tuple,
                &l.tuple,
                &format!("seed {seed} node {}", c.path_string),
            );
            // Every node's recursion result equals the edge-reward form of its own subtree.
            let sub = subtree(&tree, &c.path);
            let e = flat_tuple(&sub.flatten().unwrap());
            same_tuple(
                &c.tuple,
                &e,
                &format!("seed {seed} node {} edge", c.path_string),
            );
        }
    }
    assert_eq!(leaves_seen, 20, "the random trees reach 20 leaves");
}

#[test]
fn lemma_9_2_equals_closed_form_per_node_with_conditions_and_extremes() {
    // N up to 20 children, some with p = 0 or 1 and some conditions.
    let children: Vec<Tuple> = (0..20)
        .map(|k| match k % 5 {
            0 => cond(0.3).tuple(),
            1 => exp(1.0, 0.2, 0.7).tuple(),
            2 => exp(0.0, 0.2, 0.7).tuple(),
            _ => exp(0.1 + 0.04 * f64::from(k), 0.05 + 0.01 * f64::from(k), 0.3).tuple(),
        })
        .collect();
    for n in 1..=children.len() {
        for kind in [NodeKind::Sequence, NodeKind::Fallback] {
            let c = closed_form(kind, &children[..n]);
            let l = lemma_9_2(kind, &children[..n]).tuple;
            same_tuple(&c, &l, &format!("{kind:?} of {n}"));
        }
    }
}

#[test]
fn routed_fallback_with_returns_edge_reward() {
    // Sequence(Fallback(c1..c4), Return) with the return's law depending on the child.
    let cs = [
        exp(0.3, 0.05, 0.1),
        cond(0.2),
        exp(0.5, 0.02, 0.08),
        exp(0.7, 0.1, 0.3),
    ];
    let rs = [
        exp(0.95, 0.1, 0.5),
        cond(1.0),
        exp(0.9, 0.05, 0.4),
        exp(0.8, 0.02, 0.2),
    ];
    let flat =
        Flat::fallback_with_returns(cs.iter().cloned().zip(rs.iter().cloned()).collect()).unwrap();
    let got = flat_tuple(&flat);
    // Independent enumeration: child k is reached after k failures.
    let (mut reach, mut elapsed) = (1.0, 0.0);
    let (mut p_s, mut e_s, mut p_f, mut e_f) = (0.0, 0.0, 0.0, 0.0);
    for (c, r) in cs.iter().zip(&rs) {
        let (ct, rt) = (c.tuple(), r.tuple());
        let ps = reach * ct.p_success();
        if ps > 0.0 {
            let t_found = elapsed + ct.mtts().unwrap();
            p_s += ps * rt.p_success();
            e_s += ps * rt.p_success() * (t_found + rt.mtts().unwrap());
            if rt.p_failure() > 0.0 {
                p_f += ps * rt.p_failure();
                e_f += ps * rt.p_failure() * (t_found + rt.mttf().unwrap());
            }
        }
        let pf = reach * ct.p_failure();
        elapsed += ct.mttf().unwrap();
        reach = pf;
    }
    p_f += reach;
    e_f += reach * elapsed;
    assert_close(got.p_success(), p_s, 1e-14, "p_s");
    assert_close(got.p_failure(), p_f, 1e-14, "p_f");
    assert_close(got.mtts().unwrap(), e_s / p_s, 1e-12, "MTTS");
    assert_close(got.mttf().unwrap(), e_f / p_f, 1e-12, "MTTF");

    // And against sampled executions of the same laws.
    let grid = TimeGrid::new(10.0, 1.0).unwrap();
    let mc = monte_carlo(
        &flat,
        &grid,
        MonteCarloOptions {
            runs: 40_000,
            seed: 11,
        },
    )
    .unwrap();
    assert!((mc.p_success - p_s).abs() <= 3.0 * mc.p_success_se);
    assert!((mc.mtts.unwrap() - e_s / p_s).abs() <= 3.0 * mc.mtts_se.unwrap());
    assert!((mc.mttf.unwrap() - e_f / p_f).abs() <= 3.0 * mc.mttf_se.unwrap());
}

#[test]
fn recursion_equals_flattened_enumeration_on_nested_tree() {
    // Fallback(Sequence(A, B), C): the hand check of docs/sbt-math.md §4.4.
    let tree = Tree::Fallback(vec![
        Tree::Sequence(vec![Tree::Leaf(a1()), Tree::Leaf(a2())]),
        Tree::Leaf(exp(0.7, 0.03, 0.25)),
    ]);
    let (root, nodes) = compose(&tree, Composition::ClosedForm).unwrap();
    assert_eq!(nodes.len(), 2);
    assert_eq!(nodes[1].path_string, "children[0]");
    // Success paths: A,B succeed (0.48, 30 s); A fails, C succeeds (0.2·0.7, 2 + 1/0.03);
    // A succeeds, B fails, C succeeds (0.32·0.7, 10 + 5 + 1/0.03).
    let p = [0.48, 0.2 * 0.7, 0.32 * 0.7];
    let t = [30.0, 2.0 + 1.0 / 0.03, 15.0 + 1.0 / 0.03];
    let ps: f64 = p.iter().sum();
    let mtts = p.iter().zip(&t).map(|(p, t)| p * t).sum::<f64>() / ps;
    assert_close(root.p_success(), ps, 1e-14, "p_s");
    assert_close(root.mtts().unwrap(), mtts, 1e-12, "MTTS");
    // Failures: A fails, C fails (0.2·0.3, 2 + 4); A succeeds, B fails, C fails (0.32·0.3, 15 + 4).
    let pf = [0.2 * 0.3, 0.32 * 0.3];
    let tf = [6.0, 19.0];
    let mttf = pf.iter().zip(&tf).map(|(p, t)| p * t).sum::<f64>() / pf.iter().sum::<f64>();
    assert_close(root.mttf().unwrap(), mttf, 1e-12, "MTTF");
}

#[test]
fn degenerate_cases() {
    // All-condition node: instantaneous, propagated as a condition.
    let tree = Tree::Sequence(vec![Tree::Leaf(cond(0.5)), Tree::Leaf(cond(0.4))]);
    let (t, _) = compose(&tree, Composition::Lemma92).unwrap();
    assert_close(t.p_success(), 0.2, 1e-15, "p_s");
    assert_eq!(t.mtts(), Some(0.0));
    assert_eq!(t.mttf(), Some(0.0));
    assert!(t.is_instantaneous());
    assert_eq!(t.mu(), Some(f64::INFINITY));
    // A child that never succeeds: the Sequence's MTTS is undefined, later children unreachable.
    let never = exp(0.0, 0.1, 0.5);
    let tree = Tree::Sequence(vec![Tree::Leaf(a1()), Tree::Leaf(never), Tree::Leaf(a2())]);
    for m in [Composition::ClosedForm, Composition::Lemma92] {
        let (t, _) = compose(&tree, m).unwrap();
        assert_eq!(t.p_success(), 0.0);
        assert_eq!(t.mtts(), None);
        assert_eq!(t.mu(), None);
        // Failure: A1 fails (0.2, 2 s) or A1 succeeds and the second fails (0.8, 12 s).
        assert_close(t.mttf().unwrap(), 0.2 * 2.0 + 0.8 * 12.0, 1e-12, "MTTF");
    }
    // A Fallback whose first child always succeeds.
    let always = exp(1.0, 0.25, 0.5);
    let tree = Tree::Fallback(vec![Tree::Leaf(always), Tree::Leaf(a2())]);
    let (t, _) = compose(&tree, Composition::Lemma92).unwrap();
    assert_eq!(t.p_success(), 1.0);
    assert_eq!(t.mttf(), None);
    assert_close(t.mtts().unwrap(), 4.0, 1e-12, "MTTS");
}

#[test]
fn mu_t_constant_and_time_varying() {
    let flat = seq2().flatten().unwrap();
    let grid = TimeGrid::new(200.0, 1.0).unwrap();
    let m = mu_t(
        &flat,
        &grid,
        |_, _, l: &Law| l.tuple(),
        Averaging::InverseOfMean,
    )
    .unwrap();
    assert_close(m, 1.0 / 30.0, 1e-15, "μ_T = 1/MTTS");
    let m = mu_t(
        &flat,
        &grid,
        |_, _, l: &Law| l.tuple(),
        Averaging::MeanOfInverse,
    )
    .unwrap();
    assert_close(m, 1.0 / 30.0, 1e-15, "μ_T = 1/MTTS (mean of inverse)");

    // Fallback(Condition(p(t)), A1): MTTS(κ) = (1 − p)·10 / (p + (1 − p)·0.8); p(t) = t/K
    // reaches 1 at the end, where MTTS = 0.
    let tree = Tree::Fallback(vec![Tree::Leaf(cond(0.0)), Tree::Leaf(a1())]);
    let flat = tree.flatten().unwrap();
    let grid = TimeGrid::new(4.0, 1.0).unwrap();
    let tuple_at = |t: f64, h: usize, l: &Law| {
        if h == 0 {
            Tuple::condition(t / 4.0).unwrap()
        } else {
            l.tuple()
        }
    };
    let mtts: Vec<f64> = (0..=4)
        .map(|k| {
            let p = f64::from(k) / 4.0;
            (1.0 - p) * 0.8 * 10.0 / (p + (1.0 - p) * 0.8)
        })
        .collect();
    let inv_mean = 1.0 / (mtts.iter().sum::<f64>() / 5.0);
    let got = mu_t(&flat, &grid, tuple_at, Averaging::InverseOfMean).unwrap();
    assert_close(got, inv_mean, 1e-14, "inverse of mean");
    let mean_inv = mtts.iter().map(|m| 1.0 / m).sum::<f64>() / 5.0;
    let got = mu_t(&flat, &grid, tuple_at, Averaging::MeanOfInverse).unwrap();
    assert!(
        got.is_infinite() && mean_inv.is_infinite(),
        "instantaneous at κ = K"
    );

    // κ where the tree cannot succeed are skipped; none at all gives None.
    let tree = Tree::Sequence(vec![Tree::Leaf(cond(0.0)), Tree::Leaf(a1())]);
    let flat = tree.flatten().unwrap();
    let grid = TimeGrid::new(3.0, 1.0).unwrap();
    let at = |t: f64, h: usize, l: &Law| {
        if h == 0 {
            Tuple::condition(if t >= 2.0 { 1.0 } else { 0.0 }).unwrap()
        } else {
            l.tuple()
        }
    };
    assert_close(
        mu_t(&flat, &grid, at, Averaging::InverseOfMean).unwrap(),
        0.1,
        1e-15,
        "only κ = 2, 3 count",
    );
    let never = |_: f64, h: usize, l: &Law| {
        if h == 0 {
            Tuple::condition(0.0).unwrap()
        } else {
            l.tuple()
        }
    };
    assert_eq!(mu_t(&flat, &grid, never, Averaging::InverseOfMean), None);
}

#[test]
fn edge_reward_rejects_wrong_tuple_count() {
    let flat = seq2().flatten().unwrap();
    let e = edge_reward(&flat, &[a1().tuple()]).unwrap_err();
    assert_eq!(
        e.to_string(),
        "invalid flattened tree: 1 tuples for 2 leaves"
    );
}
