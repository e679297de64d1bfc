//! docs/sbt-math.md §3–§5: the worked examples SEQ2 = Sequence(A1, A2) and FB2 =
//! Fallback(A1, A2), number by number.

use person_search_sbt::{
    Chain, Composition, LeafLaw, Mode, NodeChain, NodeKind, StateRole, TimeGrid, Tree,
    chain_distributions, closed_form, compose, dtmc, edge_reward, expm::DEFAULT_TOLERANCE,
    flat_tuple, lemma_9_2,
};

use crate::util::{a1, a2, assert_close, exp, fb2, seq2};

/// The reference table of docs/sbt-math.md §5.2: t, SEQ F (s, f), SEQ X (s, f), FB F (s, f), FB X (s, f).
const TABLE: [[f64; 9]; 4] = [
    [
        5.0, 0.037423, 0.114663, 0.023486, 0.233125, 0.368211, 0.006237, 0.332030, 0.035327,
    ],
    [
        10.0, 0.111485, 0.213508, 0.074313, 0.326517, 0.584610, 0.018581, 0.544916, 0.062315,
    ],
    [
        30.0, 0.359460, 0.434017, 0.289693, 0.488929, 0.867373, 0.059910, 0.850420, 0.079670,
    ],
    [
        100.0, 0.479056, 0.519370, 0.473553, 0.519971, 0.919759, 0.079843, 0.919065, 0.080000,
    ],
];

#[test]
fn sojourn_times_and_exit_rates() {
    let t1 = a1().tuple();
    let t2 = a2().tuple();
    assert_close(t1.sojourn(), 8.4, 1e-12, "SJ1");
    assert_close(t2.sojourn(), 14.0, 1e-12, "SJ2");
    assert_close(t1.exit_rate().unwrap(), 0.11904762, 1e-8, "λ1");
    assert_close(t2.exit_rate().unwrap(), 0.07142857, 1e-8, "λ2");
    assert_close(t1.mtts().unwrap(), 10.0, 1e-12, "t_s1");
    assert_close(t1.mttf().unwrap(), 2.0, 1e-12, "t_f1");
}

#[test]
fn node_chain_generators_match_the_printed_matrices() {
    let tuples = [a1().tuple(), a2().tuple()];
    let seq = NodeChain::new(NodeKind::Sequence, &tuples).unwrap();
    let g = seq.generator.to_dense();
    let expected_seq = [
        [-0.11904762, 0.09523810, 0.02380952, 0.0, 0.0],
        [0.0, -0.07142857, 0.0, 0.02857143, 0.04285714],
        [0.0; 5],
        [0.0; 5],
        [0.0; 5],
    ];
    for (i, row) in expected_seq.iter().enumerate() {
        for (j, &e) in row.iter().enumerate() {
            assert_close(g[i][j], e, 1e-8, &format!("SEQ G[{i}][{j}]"));
        }
        assert!(g[i].iter().sum::<f64>().abs() < 1e-15, "SEQ row {i} sum");
    }
    assert_eq!(seq.success_states, vec![4]);
    assert_eq!(seq.failure_states, vec![2, 3]);

    let fb = NodeChain::new(NodeKind::Fallback, &tuples).unwrap();
    let g = fb.generator.to_dense();
    let expected_fb = [
        [-0.11904762, 0.02380952, 0.0, 0.09523810, 0.0],
        [0.0, -0.07142857, 0.02857143, 0.0, 0.04285714],
    ];
    for (i, row) in expected_fb.iter().enumerate() {
        for (j, &e) in row.iter().enumerate() {
            assert_close(g[i][j], e, 1e-8, &format!("FB G[{i}][{j}]"));
        }
    }
    assert_eq!(fb.success_states, vec![3, 4]);
    assert_eq!(fb.failure_states, vec![2]);
}

#[test]
fn node_chain_distributions_at_5_s() {
    let tuples = [a1().tuple(), a2().tuple()];
    for (kind, expected) in [
        (
            NodeKind::Sequence,
            [0.551431, 0.296483, 0.089714, 0.024949, 0.037423],
        ),
        (
            NodeKind::Fallback,
            [0.551431, 0.074121, 0.006237, 0.358855, 0.009356],
        ),
    ] {
        let c = NodeChain::new(kind, &tuples).unwrap();
        let pi = c
            .generator
            .expm_vec(5.0, &c.initial(), DEFAULT_TOLERANCE)
            .unwrap();
        for (i, (&p, &e)) in pi.iter().zip(&expected).enumerate() {
            assert_close(p, e, 1e-6, &format!("{kind:?} π_{i}(5)"));
        }
        assert_close(pi.iter().sum(), 1.0, 1e-14, "Σπ(5)");
    }
}

#[test]
fn node_chain_matches_the_closed_forms_of_section_2_9() {
    // π1(t) = p_s1 λ1 (e^{−λ1 t} − e^{−λ2 t}) / (λ2 − λ1), π4 = p_s1 p_s2 Hyp(t).
    let (l1, l2) = (1.0 / 8.4, 1.0 / 14.0);
    let c = NodeChain::new(NodeKind::Sequence, &[a1().tuple(), a2().tuple()]).unwrap();
    for t in [0.5, 5.0, 37.0, 250.0] {
        let pi = c
            .generator
            .expm_vec(t, &c.initial(), DEFAULT_TOLERANCE)
            .unwrap();
        let hyp = 1.0 - (l2 * (-l1 * t).exp() - l1 * (-l2 * t).exp()) / (l2 - l1);
        assert_close(pi[0], (-l1 * t).exp(), 1e-13, "π0");
        assert_close(
            pi[1],
            0.8 * l1 * ((-l1 * t).exp() - (-l2 * t).exp()) / (l2 - l1),
            1e-13,
            "π1",
        );
        assert_close(pi[2], 0.2 * (1.0 - (-l1 * t).exp()), 1e-13, "π2");
        assert_close(pi[3], 0.8 * 0.4 * hyp, 1e-13, "π3");
        assert_close(pi[4], 0.8 * 0.6 * hyp, 1e-13, "π4");
    }
}

#[test]
fn flattened_chain_generator_and_distribution() {
    // Mode F of SEQ2: states A1, A2, S, F; the two failure markings merge into F.
    let flat = seq2().flatten().unwrap();
    let chain = Chain::build(&flat, Mode::Flattened).unwrap();
    assert_eq!(
        chain.roles(),
        &[
            StateRole::Leaf(0),
            StateRole::Leaf(1),
            StateRole::Success,
            StateRole::Failure
        ]
    );
    let g = chain.generator().to_dense();
    assert_close(g[0][0], -0.11904762, 1e-8, "G[0][0]");
    assert_close(g[0][1], 0.09523810, 1e-8, "G[0][1]");
    assert_close(g[0][3], 0.02380952, 1e-8, "G[0][F]");
    assert_close(g[1][2], 0.04285714, 1e-8, "G[1][S]");
    assert_close(g[1][3], 0.02857143, 1e-8, "G[1][F]");
    let grid = TimeGrid::new(5.0, 1.0).unwrap();
    let pis = chain_distributions(&chain, &grid).unwrap();
    let pi5 = &pis[5];
    let expected = [0.551431, 0.296483, 0.037423, 0.089714 + 0.024949];
    for (i, (&p, &e)) in pi5.iter().zip(&expected).enumerate() {
        assert_close(p, e, 1e-6, &format!("π_{i}(5)"));
    }

    // Mode F of FB2: A1, A2, S, F.
    let flat = fb2().flatten().unwrap();
    let chain = Chain::build(&flat, Mode::Flattened).unwrap();
    let pis = chain_distributions(&chain, &grid).unwrap();
    let expected = [0.551431, 0.074121, 0.358855 + 0.009356, 0.006237];
    for (i, (&p, &e)) in pis[5].iter().zip(&expected).enumerate() {
        assert_close(p, e, 1e-6, &format!("FB π_{i}(5)"));
    }
}

#[test]
fn curve_table_modes_f_and_x() {
    let grid = TimeGrid::new(100.0, 1.0).unwrap();
    let seq = seq2().flatten().unwrap();
    let fb = fb2().flatten().unwrap();
    let curves = [
        dtmc(&seq, &grid, Mode::Flattened).unwrap(),
        dtmc(&seq, &grid, Mode::SplitPhase).unwrap(),
        dtmc(&fb, &grid, Mode::Flattened).unwrap(),
        dtmc(&fb, &grid, Mode::SplitPhase).unwrap(),
    ];
    let names = ["SEQ F", "SEQ X", "FB F", "FB X"];
    for row in TABLE {
        let t = row[0];
        for (c, (curve, name)) in curves.iter().zip(names).enumerate() {
            let (s, f) = curve.at(t).unwrap();
            assert_close(s, row[1 + 2 * c], 1e-6, &format!("{name} p_s({t})"));
            assert_close(f, row[2 + 2 * c], 1e-6, &format!("{name} p_f({t})"));
        }
    }
}

#[test]
fn mode_x_state_count_and_split() {
    let flat = seq2().flatten().unwrap();
    let chain = Chain::build(&flat, Mode::SplitPhase).unwrap();
    assert_eq!(chain.len(), 2 * 2 + 2);
    // Entering A1 splits 0.8 / 0.2 over its phases.
    for (i, (&p, e)) in chain
        .initial()
        .iter()
        .zip([0.8, 0.2, 0.0, 0.0, 0.0, 0.0])
        .enumerate()
    {
        assert_close(p, e, 1e-15, &format!("π0[{i}]"));
    }
    let g = chain.generator().to_dense();
    // A1's S phase leaves at μ1 = 0.1 into A2's phases (0.6 / 0.4), its F phase at ν1 = 0.5.
    assert_close(g[0][2], 0.1 * 0.6, 1e-15, "S1 → S2");
    assert_close(g[0][3], 0.1 * 0.4, 1e-15, "S1 → F2");
    assert_close(g[1][5], 0.5, 1e-15, "F1 → F");
    assert_close(g[2][4], 0.05, 1e-15, "S2 → S");
    assert_close(g[3][5], 0.2, 1e-15, "F2 → F");
}

#[test]
fn tuples_of_seq2_and_fb2() {
    for method in [Composition::ClosedForm, Composition::Lemma92] {
        let (t, nodes) = compose(&seq2(), method).unwrap();
        assert_close(t.p_success(), 0.48, 1e-12, "SEQ p_s");
        assert_close(t.p_failure(), 0.52, 1e-12, "SEQ p_f");
        assert_close(t.mtts().unwrap(), 30.0, 1e-12, "SEQ MTTS");
        assert_close(t.mttf().unwrap(), 10.0, 1e-12, "SEQ MTTF");
        assert_close(t.mu().unwrap(), 1.0 / 30.0, 1e-14, "SEQ μ");
        assert_close(t.nu().unwrap(), 0.1, 1e-14, "SEQ ν");
        assert_eq!(nodes.len(), 1);

        let (t, _) = compose(&fb2(), method).unwrap();
        assert_close(t.p_success(), 0.92, 1e-12, "FB p_s");
        assert_close(t.p_failure(), 0.08, 1e-12, "FB p_f");
        assert_close(t.mtts().unwrap(), 11.5652174, 1e-7, "FB MTTS");
        assert_close(t.mu().unwrap(), 0.0864662, 1e-7, "FB μ");
        assert_close(t.mttf().unwrap(), 7.0, 1e-12, "FB MTTF");
        assert_close(t.nu().unwrap(), 1.0 / 7.0, 1e-14, "FB ν");
    }
    // Edge-reward form on the flattened graphs.
    let t = flat_tuple(&seq2().flatten().unwrap());
    assert_close(t.mtts().unwrap(), 30.0, 1e-12, "SEQ MTTS (edge reward)");
    assert_close(t.mttf().unwrap(), 10.0, 1e-12, "SEQ MTTF (edge reward)");
    let t = flat_tuple(&fb2().flatten().unwrap());
    // docs/sbt-math.md §4.3 check: E[T·1_S] = 0.8·10 + 0.2·2·0.6 + 0.2·0.6·20 = 10.64, and 10.64 / 0.92.
    assert_close(t.mtts().unwrap() * 0.92, 10.64, 1e-12, "E[T·1_S]");
    assert_close(
        t.mtts().unwrap(),
        10.64 / 0.92,
        1e-12,
        "FB MTTS (edge reward)",
    );
}

#[test]
fn lemma_9_2_log_domain_worked_checks() {
    let tuples = [a1().tuple(), a2().tuple()];
    let fb = lemma_9_2(NodeKind::Fallback, &tuples);
    let us = [[0.8, 0.0], [0.12, 0.6]];
    for (i, row) in us.iter().enumerate() {
        for (j, &e) in row.iter().enumerate() {
            assert_close(fb.u_success[i][j], e, 1e-15, &format!("FB U^S[{i}][{j}]"));
        }
    }
    assert_eq!(fb.log_h_success[0][0], Some(10.0));
    assert_eq!(fb.log_h_success[0][1], None);
    assert_close(fb.log_h_success[1][0].unwrap(), 22.0, 1e-12, "ln H^S[1][0]");
    assert_close(fb.log_h_success[1][1].unwrap(), 20.0, 1e-12, "ln H^S[1][1]");
    // MTTS = (0.8·10 + 0.12·22)/0.92.
    assert_close(
        fb.tuple.mtts().unwrap(),
        (0.8 * 10.0 + 0.12 * 22.0) / 0.92,
        1e-12,
        "FB MTTS",
    );

    let seq = lemma_9_2(NodeKind::Sequence, &tuples);
    let uf = [[0.2, 0.0], [0.32, 0.4]];
    for (i, row) in uf.iter().enumerate() {
        for (j, &e) in row.iter().enumerate() {
            assert_close(seq.u_failure[i][j], e, 1e-15, &format!("SEQ U^F[{i}][{j}]"));
        }
    }
    assert_eq!(seq.log_h_failure[0][0], Some(2.0));
    assert_eq!(seq.log_h_failure[0][1], None);
    assert_close(
        seq.log_h_failure[1][0].unwrap(),
        15.0,
        1e-12,
        "ln H^F[1][0]",
    );
    assert_close(seq.log_h_failure[1][1].unwrap(), 5.0, 1e-12, "ln H^F[1][1]");
    assert_close(
        seq.tuple.mttf().unwrap(),
        (0.2 * 2.0 + 0.32 * 15.0) / 0.52,
        1e-12,
        "SEQ MTTF",
    );
    assert_close(seq.u_success[0][0], 0.48, 1e-15, "SEQ U^S");
    assert_close(seq.log_h_success[0][0].unwrap(), 30.0, 1e-12, "SEQ ln H^S");
}

#[test]
fn lemma_9_2_does_not_overflow_on_long_paths() {
    // Paths of 1200 s: e^1200 overflows f64, the log domain does not.
    let slow = exp(0.9, 1.0 / 400.0, 1.0 / 300.0);
    let tuples = [slow.tuple(), slow.tuple(), slow.tuple()];
    let l = lemma_9_2(NodeKind::Sequence, &tuples);
    assert_close(l.tuple.mtts().unwrap(), 1200.0, 1e-9, "MTTS");
    assert_close(
        l.log_h_success[0][0].unwrap(),
        1200.0,
        1e-9,
        "ln h of the success path",
    );
    let cf = closed_form(NodeKind::Sequence, &tuples);
    assert_close(
        l.tuple.mttf().unwrap(),
        cf.mttf().unwrap(),
        1e-9,
        "MTTF vs closed form",
    );
    // The same through the whole-tree recursion and the edge-reward form.
    let tree = Tree::Sequence(vec![Tree::Leaf(slow.clone()); 3]);
    let flat = tree.flatten().unwrap();
    let e = edge_reward(&flat, &tuples).unwrap();
    assert_close(e.mtts().unwrap(), 1200.0, 1e-9, "edge reward MTTS");
}
