//! The found-person layer: learning recovers known stayers and passers, the occurrence layer is
//! untouched by it, and the actions built on it respect the confirmation time.

use person_search_core::actions::{ActionParams, WaitAction};
use person_search_core::grid::{GridGeometry, Occupancy, OccupancyGrid, Point};
use person_search_core::model::found::{FoundCounts, FoundLayer, WaitFound};
use person_search_core::model::{
    FoundParams, FoundStats, LearnParams, ModelParams, PeopleModel, REVISIT_LAGS, TrackPoint,
    free_cells, learn_found_static, learn_static,
};
use person_search_core::sight::{Sight, Sightlines};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A 30 m × 12 m hall, all free inside an outer wall.
fn hall() -> OccupancyGrid {
    let g = GridGeometry::new(300, 120, 0.1, [0.0; 3]).unwrap();
    OccupancyGrid::from_fn(g, |c| {
        if c.x < 0.2 || c.x > 29.8 || c.y < 0.2 || c.y > 11.8 {
            Occupancy::Occupied
        } else {
            Occupancy::Free
        }
    })
}

/// The known world: stayers arrive at (5.5, 6.5) as a Poisson process of `STAY_RATE` and stay
/// `STAY` seconds at a point within 0.5 m of it; walkers cross the hall along y = 6.5 at
/// 2 m/s (a 4 m disc in 2 s: never findable at τ = 3 s), from x = 12 to x = 28, at
/// `WALK_RATE`. Tracks at 5 Hz, over `SPAN` seconds.
const STAY_RATE: f64 = 1.0 / 120.0;
const STAY: f64 = 40.0;
const WALK_RATE: f64 = 1.0 / 15.0;
const SPAN: f64 = 18_000.0;

/// One stayer arriving at `t`: `STAY` seconds at 5 Hz at a point within 0.5 m of (5.5, 6.5)
/// (two draws of `rng`).
fn push_stay(out: &mut Vec<TrackPoint>, rng: &mut ChaCha8Rng, track: u64, t: f64) {
    push_stay_for(out, rng, track, t, STAY);
}

/// [`push_stay`] for `stay` seconds.
fn push_stay_for(out: &mut Vec<TrackPoint>, rng: &mut ChaCha8Rng, track: u64, t: f64, stay: f64) {
    let (dx, dy) = (rng.random::<f64>() - 0.5, rng.random::<f64>() - 0.5);
    let mut s = (t * 5.0).ceil() / 5.0;
    while s <= t + stay {
        out.push(TrackPoint {
            t: s,
            track,
            x: 5.5 + dx,
            y: 6.5 + dy,
        });
        s += 0.2;
    }
}

fn tracks(seed: u64) -> Vec<TrackPoint> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = Vec::new();
    let mut id = 0;
    let exp = |rng: &mut ChaCha8Rng, rate: f64| -(1.0 - rng.random::<f64>()).ln() / rate;
    let mut t = exp(&mut rng, STAY_RATE);
    while t < SPAN - STAY {
        id += 1;
        push_stay(&mut out, &mut rng, id, t);
        t += exp(&mut rng, STAY_RATE);
    }
    let mut t = exp(&mut rng, WALK_RATE);
    while t < SPAN - 10.0 {
        id += 1;
        let mut s = (t * 5.0).ceil() / 5.0;
        while s <= t + 8.0 {
            out.push(TrackPoint {
                t: s,
                track: id,
                x: 12.0 + 2.0 * (s - t),
                y: 6.5,
            });
            s += 0.2;
        }
        t += exp(&mut rng, WALK_RATE);
    }
    out.sort_by(|a, b| a.t.total_cmp(&b.t).then(a.track.cmp(&b.track)));
    out
}

fn learned() -> (PeopleModel, PeopleModel) {
    learn_from(&tracks(7))
}

fn learn_from(tr: &[TrackPoint]) -> (PeopleModel, PeopleModel) {
    learn_over(tr, SPAN)
}

/// [`learn_from`] over a log of `span` seconds.
fn learn_over(tr: &[TrackPoint], span: f64) -> (PeopleModel, PeopleModel) {
    let found = FoundParams {
        join_gap: 0.0,
        ..FoundParams::default()
    };
    let (plain, with, _) = learn_with(tr, span, &found);
    (plain, with)
}

/// The hall's models learned from `tr` over `span` seconds, one bin: without and with the
/// found layer (learned with `found`), and what learning the layer counted.
fn learn_with(
    tr: &[TrackPoint],
    span: f64,
    found: &FoundParams,
) -> (PeopleModel, PeopleModel, FoundStats) {
    let grid = hall();
    let params = ModelParams {
        bin_length: 86_400.0,
        ..ModelParams::default()
    };
    let mut plain = PeopleModel::over_map(&grid, &params).unwrap();
    let free = free_cells(&grid, plain.geometry());
    let learn = LearnParams::default();
    learn_static(&mut plain, &free, tr, Some((0.0, span)), &learn).unwrap();
    let mut with = plain.clone();
    let sight = Sightlines::new(&grid, Sight::Walls);
    let stats = learn_found_static(
        &mut with,
        &sight,
        &free,
        tr,
        Some((0.0, span)),
        &learn,
        found,
    )
    .unwrap();
    (plain, with, stats)
}

#[test]
fn learning_recovers_known_stayers_and_passers_and_leaves_the_occurrence_layer_alone() {
    let (plain, with) = learned();
    // The occurrence layer is the same, bit for bit.
    assert_eq!(plain.alpha_values().len(), with.alpha_values().len());
    for (a, b) in plain
        .alpha_values()
        .iter()
        .zip(with.alpha_values().iter())
        .chain(plain.beta_values().iter().zip(with.beta_values().iter()))
    {
        assert_eq!(a.to_bits(), b.to_bits());
    }
    let layer = with.found().expect("learned");
    let g = *with.geometry();
    let tau = layer.params().confirm_time;
    // The stayers' cell: arrivals while nobody is there come at STAY_RATE (Poisson arrivals
    // are independent of who is there), within 3σ of the count.
    let stay = g.index_of(Point::new(5.5, 6.5)).unwrap();
    let c = layer.at(stay, 0);
    let off = c.wait_exposure - c.wait_present;
    let expected = STAY_RATE * off;
    assert!(
        (c.wait_n - expected).abs() <= 3.0 * expected.sqrt(),
        "arrivals {} vs {expected:.1} expected in {off:.0} s",
        c.wait_n
    );
    // Someone findable is there (stayed at least τ so far) with probability
    // 1 − exp(−λ (D − τ)) (M/G/∞); the watch is one long sample, so allow 3σ of the number of
    // stays.
    let p0 = c.wait_present / c.wait_exposure;
    let want = 1.0 - (-STAY_RATE * (STAY - tau)).exp();
    let stays = STAY_RATE * SPAN;
    let sd = (want * (1.0 - want) / (stays / 2.0)).sqrt();
    assert!(
        (p0 - want).abs() <= 3.0 * sd,
        "p0 {p0:.3} vs {want:.3} ± {sd:.3}"
    );
    // The walkers' line: many people pass, nobody is ever findable by a waiting robot.
    for x in [16.5, 20.5, 24.5] {
        let k = g.index_of(Point::new(x, 6.5)).unwrap();
        let w = layer.at(k, 0);
        assert_eq!(w.wait_n, 0.0, "walkers at x = {x} are never findable");
        assert_eq!(w.wait_present, 0.0);
        assert!(w.wait_exposure > 0.9 * SPAN);
        // … and the occurrence layer counts them as busy.
        assert!(plain.rate(k, 0) > 0.01, "{}", plain.rate(k, 0));
    }
    // A robot driving through the stayers' cell finds them; one driving along the walkers
    // (same direction, 0.5 m/s against 2 m/s) does not.
    let f = with.found_field(0).unwrap();
    let east = f.search_at(Point::new(5.5, 6.5), 0.0).unwrap();
    assert!(east.rate() > 0.05, "{}", east.rate());
    let walk = f.search_at(Point::new(20.5, 6.5), 0.0).unwrap();
    assert!(walk.rate() < 0.005, "{}", walk.rate());
    // Waiting: the planner's score ranks the stayers' cell first.
    let best = (0..g.len())
        .max_by(|&a, &b| f.scores().rate(a).total_cmp(&f.scores().rate(b)))
        .unwrap();
    assert!(g.index_centre(best).distance(Point::new(5.5, 6.5)) <= 2.0);
}

#[test]
fn a_stretch_searched_in_vain_stays_empty_where_people_stay_and_not_where_they_pass() {
    // People at (5.5, 6.5) arrive as a Poisson process and stay 40 s, or (the same share of
    // time) arrive ten times as often and stay 4 s. A search pass that found nobody there says
    // the place is empty for a while in the first world and nothing in the second: the learner's
    // revisit ratios (P(second pass finds | first found nobody) / P(a pass finds)) show it.
    // Brief visitors who come in bursts (ten minutes at three times the rate, twenty with
    // nobody) pass by, but their quiet spells make passes dependent too.
    let world = |stay: f64, rate: f64, bursty: bool| {
        let found = FoundParams {
            join_gap: 0.0,
            flicker: 0.0,
            ..FoundParams::default()
        };
        learn_with(&visitors(5, bursty, stay, rate), SPAN, &found)
            .2
            .revisit
    };
    let stay = world(STAY, STAY_RATE, false);
    let pass = world(STAY / 10.0, 10.0 * STAY_RATE, false);
    let bursts = world(STAY / 10.0, 10.0 * STAY_RATE, true);
    let tau = FoundParams::default().confirm_time;
    for (i, &lag) in REVISIT_LAGS.iter().enumerate() {
        let (s, p) = (stay.same_heading[i], pass.same_heading[i]);
        assert!(
            s.second_found > 1000.0 && p.second_found > 1000.0,
            "{s:?} {p:?}"
        );
        let (s, p) = (s.ratio.unwrap(), p.ratio.unwrap());
        if lag < STAY - tau {
            // Stayers: after an empty pass only those who came since can be found, 1 − e^{−λ·lag}
            // against the 1 − e^{−λ(STAY − τ)} of a pass at any time (M/G/∞).
            let want = (1.0 - (-STAY_RATE * lag).exp()) / (1.0 - (-STAY_RATE * (STAY - tau)).exp());
            assert!(
                (s - want).abs() <= 0.06,
                "stayers, lag {lag} s: {s:.3} vs {want:.3}"
            );
            let o = stay.other_heading[i].ratio.unwrap();
            assert!(
                o > s && o < 0.9,
                "stayers, another heading, lag {lag} s: {o:.3}"
            );
        } else {
            // A lag longer than every stay: a fresh chance again.
            assert!((0.95..=1.05).contains(&s), "stayers, lag {lag} s: {s:.3}");
        }
        // Brief visitors in bursts: a pass that found nobody was most likely made in a quiet
        // spell, and so is the next one: the ratio says "searching again soon finds less",
        // whether people stay or come in bursts (about 0.8 here at every lag; the demo's
        // 0.09 is far below what bursts alone give).
        let b = bursts.same_heading[i].ratio.unwrap();
        assert!((0.7..=0.9).contains(&b), "bursts, lag {lag} s: {b:.3}");
        // Brief visitors: at lags beyond their 4 s every pass is a fresh chance.
        assert!(
            (0.95..=1.05).contains(&p),
            "brief visitors, lag {lag} s: {p:.3}"
        );
    }
}

#[test]
fn people_who_come_together_are_one_chance_not_several() {
    // Every person of the first two hours comes as a group of three walking as one: a waiting
    // robot sees the place turn busy once, a searching robot stops at the first of them, so
    // the found layer's counts are those of people coming alone (counting each member would
    // triple the search finds and promise three independent chances).
    let alone: Vec<TrackPoint> = tracks(7).into_iter().filter(|p| p.t < 7200.0).collect();
    let mut groups = alone.clone();
    for k in 1..3u64 {
        groups.extend(alone.iter().map(|p| TrackPoint {
            track: p.track + k * 1_000_000,
            ..*p
        }));
    }
    groups.sort_by(|a, b| a.t.total_cmp(&b.t).then(a.track.cmp(&b.track)));
    let (_, a) = learn_from(&alone);
    let (_, b) = learn_from(&groups);
    let (la, lb) = (a.found().unwrap(), b.found().unwrap());
    let mut finds = 0.0;
    for c in 0..a.geometry().len() {
        let (x, y) = (la.at(c, 0), lb.at(c, 0));
        assert_eq!(x.wait_n, y.wait_n, "cell {c}");
        assert_eq!(x.wait_present, y.wait_present, "cell {c}");
        assert_eq!(x.search_n, y.search_n, "cell {c}");
        finds += x.search_n.iter().sum::<f64>();
    }
    assert!(finds > 100.0, "{finds}");
}

/// Stayers only, as in [`tracks`], arriving as a Poisson process of `STAY_RATE` on average:
/// evenly, or (`bursty`) at three times that rate in the first ten minutes of every half hour
/// and never in the other twenty.
fn stayers(seed: u64, bursty: bool) -> Vec<TrackPoint> {
    visitors(seed, bursty, STAY, STAY_RATE)
}

/// [`stayers`] who stay `stay` seconds and arrive at `rate` on average.
fn visitors(seed: u64, bursty: bool, stay: f64, rate: f64) -> Vec<TrackPoint> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = Vec::new();
    let rate = if bursty { 3.0 * rate } else { rate };
    let exp = |rng: &mut ChaCha8Rng| -(1.0 - rng.random::<f64>()).ln() / rate;
    let mut t = exp(&mut rng);
    let mut id = 0;
    while t < SPAN - stay {
        if !bursty || t % 1800.0 < 600.0 {
            id += 1;
            push_stay_for(&mut out, &mut rng, id, t, stay);
        }
        t += exp(&mut rng);
    }
    out.sort_by(|a, b| a.t.total_cmp(&b.t).then(a.track.cmp(&b.track)));
    out
}

#[test]
fn a_place_that_is_busy_in_bursts_is_predicted_to_be_found_later() {
    // The same mean rate, once even and once in bursts with twenty-minute quiet spells: the
    // spread between five-minute pieces of the watch shows the bursts as the time factor, and
    // from a random moment the bursty place keeps a robot waiting much longer (two thirds of
    // the moments lie in a quiet spell), and so must the prediction.
    let cell = |m: &PeopleModel| m.geometry().index_of(Point::new(5.5, 6.5)).unwrap();
    let (_, even) = learn_from(&stayers(11, false));
    let (_, bursty) = learn_from(&stayers(11, true));
    let we = even.found().unwrap().wait(cell(&even), 0);
    let wb = bursty.found().unwrap().wait(cell(&bursty), 0);
    assert!(we.dispersion < 0.2, "even: d = {}", we.dispersion);
    assert!(wb.dispersion > 1.0, "bursty: d = {}", wb.dispersion);
    // Both rates are about STAY_RATE (fewer arrivals find the bursty place empty), but waiting
    // 200 s there finds someone far less often. The truth, from every whole second of the
    // same tracks as the start of a wait: 0.847 even, 0.397 bursty (a third of the moments
    // lie in a burst; of the rest, only those within 200 s of the next burst find someone).
    // The layer says 0.816 and 0.399 (without the step to the rate after an empty arrival,
    // `WaitFound::rate_after_empty`, 0.824 and 0.465: docs/found-model.md, "Assumptions").
    let p = |w: &WaitFound| 1.0 - w.survival(200.0, 3.0);
    let (te, tb) = (
        found_share(&stayers(11, false), 200.0, 3.0),
        found_share(&stayers(11, true), 200.0, 3.0),
    );
    assert!(
        (0.8..0.9).contains(&te) && (0.35..0.45).contains(&tb),
        "{te} {tb}"
    );
    assert!((p(&we) - te).abs() < 0.04, "even: {} vs {te}", p(&we));
    assert!((p(&wb) - tb).abs() < 0.05, "bursty: {} vs {tb}", p(&wb));
}

/// The share of the whole seconds u of the log (away from its ends) at which a robot starting
/// to wait at (5.5, 6.5) finds one of `tracks` (stayers within r = 2 m of it throughout their
/// track) within `by` seconds: someone there for τ between u + τ and u + `by`.
fn found_share(tracks: &[TrackPoint], by: f64, tau: f64) -> f64 {
    let mut spans = std::collections::BTreeMap::<u64, (f64, f64)>::new();
    for p in tracks {
        assert!(Point::new(p.x, p.y).distance(Point::new(5.5, 6.5)) <= 2.0);
        let e = spans.entry(p.track).or_insert((p.t, p.t));
        e.0 = e.0.min(p.t);
        e.1 = e.1.max(p.t);
    }
    let on: Vec<(f64, f64)> = spans.values().map(|&(a, b)| (a + tau, b)).collect();
    let (lo, hi) = (600.0, SPAN - 600.0);
    let starts: Vec<f64> = (lo as u64..hi as u64).map(|u| u as f64).collect();
    let found = starts
        .iter()
        .filter(|&&u| on.iter().any(|&(a, b)| a.max(u + tau) <= b.min(u + by)))
        .count();
    found as f64 / starts.len() as f64
}

#[test]
fn found_learning_is_deterministic() {
    let (_, a) = learned();
    let (_, b) = learned();
    assert_eq!(a, b);
}

#[test]
fn no_wait_timeout_is_below_the_confirmation_time() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let g = GridGeometry::new(1, 1, 1.0, [0.0; 3]).unwrap();
    for case in 0..400 {
        // A horizon shorter than τ too, and cells seen too briefly to be observed (which wait
        // t_max, but never less than τ + wait_margin).
        let p = ActionParams {
            t_max: if case % 5 == 4 { 2.0 } else { 200.0 },
            ..ActionParams::default()
        };
        let fp = FoundParams {
            confirm_time: 0.5 + 5.0 * rng.random::<f64>(),
            ..FoundParams::default()
        };
        let exposure = if case % 7 == 6 {
            59.0 * rng.random::<f64>()
        } else {
            60.0 + 1e4 * rng.random::<f64>()
        };
        let counts = FoundCounts {
            wait_n: (rng.random::<f64>() * 2000.0).floor(),
            wait_present: exposure * rng.random::<f64>().powi(3),
            wait_exposure: exposure,
            ..FoundCounts::default()
        };
        let disp = if case % 2 == 0 {
            0.0
        } else {
            3.0 * rng.random::<f64>()
        };
        let layer =
            FoundLayer::from_counts(fp, 1, 1, vec![counts], vec![disp], vec![disp]).unwrap();
        let mut m = PeopleModel::new(g, &ModelParams::default()).unwrap();
        let mut m1 = PeopleModel::new(
            g,
            &ModelParams {
                bin_length: 86_400.0,
                ..ModelParams::default()
            },
        )
        .unwrap();
        assert!(m.set_found(layer.clone()).is_err(), "24 bins vs 1");
        m1.set_found(layer).unwrap();
        let field = m1.found_field(0).unwrap();
        let w = WaitAction::found(0, Point::new(0.5, 0.5), &field, &p, 0.0);
        let tau = fp.confirm_time;
        assert!(
            w.timeout >= tau + p.wait_margin - 1e-9,
            "case {case}: T' = {} < τ + margin = {}",
            w.timeout,
            tau + p.wait_margin
        );
        let law = w.law(&p);
        let total: f64 = law.p_success() + law.failure.iter().sum::<f64>();
        assert!((total - 1.0).abs() < 1e-9, "case {case}: mass {total}");
        // Nobody is found before τ (steps ending before it carry no success).
        for (d, &s) in law.success.iter().enumerate() {
            if (d as f64) * p.dt < tau - 1e-9 {
                assert_eq!(s, 0.0, "case {case}: success at step {d} before τ = {tau}");
            }
        }
        // The tuple agrees with the law.
        let t = w.tuple(&p);
        assert!((t.p_success - law.p_success().min(1.0)).abs() < 1e-12);
    }
}

#[test]
fn an_unobserved_place_expects_nobody() {
    let g = GridGeometry::new(2, 1, 1.0, [0.0; 3]).unwrap();
    let mut m = PeopleModel::new(
        g,
        &ModelParams {
            bin_length: 86_400.0,
            ..ModelParams::default()
        },
    )
    .unwrap();
    let mut layer = FoundLayer::new(FoundParams::default(), 2, 1).unwrap();
    layer.at_mut(1, 0).wait_exposure = 30.0; // below the 60 s threshold
    layer.at_mut(1, 0).wait_n = 5.0;
    m.set_found(layer).unwrap();
    let f = m.found_field(0).unwrap();
    assert!(f.wait_at(Point::new(1.5, 0.5)).is_none());
    let p = ActionParams::default();
    let w = WaitAction::found(0, Point::new(1.5, 0.5), &f, &p, 0.0);
    assert_eq!((w.mu_w, w.timeout), (0.0, p.t_max));
    assert_eq!(w.tuple(&p).p_success, 0.0);
}

/// Poisson draw of mean `m` (inversion; `m` is small here).
fn poisson(rng: &mut ChaCha8Rng, m: f64) -> f64 {
    let (mut k, mut p, mut cum) = (0.0, (-m).exp(), (-m).exp());
    let u = rng.random::<f64>();
    while u > cum && k < 1000.0 {
        k += 1.0;
        p *= m / k;
        cum += p;
    }
    k
}

#[test]
fn local_prior_shapes_are_cross_fitted_because_neighbours_count_the_same_people() {
    // A 30 m × 30 m grid of 1 m cells; people appear at every cell's centre at a rate of its
    // own (exponential, mean 1/500 s), and each one is counted by every cell whose disc (r = 2
    // m) holds that centre, as the virtual observers count a person seen from neighbouring
    // cells. Each half of the log watches every cell for 400 s. The truth: a cell's rate λ_c
    // lies around its neighbours' mean μ_c with 1/a = Σ(λ_c − μ_c)² / Σ μ_c².
    let g = GridGeometry::new(30, 30, 1.0, [0.0; 3]).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    let source: Vec<f64> = (0..g.len())
        .map(|_| -(1.0 - rng.random::<f64>()).ln() / 500.0)
        .collect();
    let r = FoundParams::default().detection_radius;
    let disc = |c: usize| -> Vec<usize> {
        let p = g.index_centre(c);
        (0..g.len())
            .filter(|&j| g.index_centre(j).distance_sq(p) <= r * r + 1e-9)
            .collect()
    };
    let discs: Vec<Vec<usize>> = (0..g.len()).map(disc).collect();
    let truth: Vec<f64> = discs
        .iter()
        .map(|d| d.iter().map(|&j| source[j]).sum())
        .collect();
    let (mut num, mut den) = (0.0, 0.0);
    for (c, d) in discs.iter().enumerate() {
        let others: Vec<f64> = d.iter().filter(|&&j| j != c).map(|&j| truth[j]).collect();
        let mu = others.iter().sum::<f64>() / others.len() as f64;
        num += (truth[c] - mu).powi(2);
        den += mu * mu;
    }
    let a_true = den / num;
    let params = FoundParams::default();
    let exposure = 400.0;
    let half = |rng: &mut ChaCha8Rng| {
        let events: Vec<f64> = source.iter().map(|&s| poisson(rng, s * exposure)).collect();
        let counts: Vec<FoundCounts> = discs
            .iter()
            .map(|d| FoundCounts {
                wait_n: d.iter().map(|&j| events[j]).sum(),
                wait_exposure: exposure,
                ..FoundCounts::default()
            })
            .collect();
        counts
    };
    let layer_of = |counts: Vec<FoundCounts>| {
        let mut l =
            FoundLayer::from_counts(params, g.len(), 1, counts, vec![0.0], vec![0.0]).unwrap();
        l.localize(&g);
        l
    };
    let (a, b) = (half(&mut rng), half(&mut rng));
    let whole: Vec<FoundCounts> = a
        .iter()
        .zip(&b)
        .map(|(x, y)| FoundCounts {
            wait_n: x.wait_n + y.wait_n,
            wait_exposure: x.wait_exposure + y.wait_exposure,
            ..FoundCounts::default()
        })
        .collect();
    let mut layer = layer_of(whole);
    // Fitted to the same counts: clamped at the top (the neighbourhood taken as certain).
    let self_fit = layer.wait(0, 0).alpha - layer.at(0, 0).wait_n;
    layer.cross_fit_local_shapes(&[layer_of(a), layer_of(b)]);
    let cross = layer.learned_local_shapes().unwrap()[0].0;
    assert!(
        self_fit > 100.0,
        "self-fitted shape {self_fit} (truth {a_true})"
    );
    assert!(
        cross > a_true / 2.0 && cross < a_true * 2.0,
        "cross-fitted shape {cross}, truth {a_true}"
    );
}

/// The search hazard does not depend on the model's cell size: one sitter at a time, 200 s at
/// a random place of the hall, and the learned eastward hazard summed over the plane,
/// Σ_c λ_c·cell², against its continuous value (the share of time someone sits there, 0.8,
/// times v̄ times the width of the band in which a passing robot sees a sitter for τ,
/// 2·√(r² − (v̄τ/2)²)). With a closed counting window a find on the sample at the boundary of
/// two cells' passes counted for both whenever that boundary fell on the 0.2 s sample grid
/// (0.5 m cells: 6/5 of the truth).
#[test]
fn the_search_hazard_does_not_depend_on_the_cell_size() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut tr = Vec::new();
    let sitters = 60u64;
    for v in 0..sitters {
        let t0 = 50.0 + 250.0 * v as f64;
        let (x, y) = (
            10.0 + 10.0 * rng.random::<f64>(),
            4.0 + 4.0 * rng.random::<f64>(),
        );
        let mut s = (t0 * 5.0f64).ceil() / 5.0;
        while s <= t0 + 200.0 {
            tr.push(TrackPoint {
                t: s,
                track: v + 1,
                x,
                y,
            });
            s += 0.2;
        }
    }
    tr.sort_by(|a, b| a.t.total_cmp(&b.t).then(a.track.cmp(&b.track)));
    let span = 50.0 + 250.0 * sitters as f64;
    let truth = 0.8 * 0.5 * 2.0 * (4.0f64 - 0.75f64 * 0.75).sqrt();
    let grid = hall();
    let sight = Sightlines::new(&grid, Sight::Walls);
    for cell in [1.0, 0.7, 0.5] {
        let params = ModelParams {
            bin_length: 86_400.0,
            cell_size: cell,
            ..ModelParams::default()
        };
        let mut m = PeopleModel::over_map(&grid, &params).unwrap();
        let free = free_cells(&grid, m.geometry());
        let f = FoundParams {
            join_gap: 0.0,
            ..FoundParams::default()
        };
        learn_found_static(
            &mut m,
            &sight,
            &free,
            &tr,
            Some((0.0, span)),
            &LearnParams::default(),
            &f,
        )
        .unwrap();
        let layer = m.found().unwrap();
        let integral: f64 = (0..m.geometry().len())
            .map(|k| {
                let x = layer.at(k, 0);
                if x.search_exposure[0] > 0.0 {
                    x.search_n[0] / x.search_exposure[0] * cell * cell
                } else {
                    0.0
                }
            })
            .sum();
        let ratio = integral / truth;
        assert!(
            (0.93..=1.05).contains(&ratio),
            "cell {cell} m: Σλ·cell² = {integral:.3} against {truth:.3} (ratio {ratio:.3})"
        );
    }
}

#[test]
fn nobody_is_found_in_the_first_search_before_the_confirmation_time() {
    // A run starts with no one in view, so a tree's first search cannot confirm anyone before
    // τ; the same search later in a tree (after other leaves) keeps its hazards from the start.
    use person_search_core::planner::{HelpContext, PlannerParams, Step, Strategy};
    use person_search_core::planning::PlanningSpace;
    let (_, with) = learned();
    let f = with.found_field(0).unwrap();
    let tau = f.confirm_time();
    let grid = hall();
    let space = PlanningSpace::new(&grid, 0.3).unwrap();
    let params = PlannerParams::default();
    // From beside the stayers' place, so a search finds people from its first steps.
    let ctx = HelpContext::with_found(&space, &f, Point::new(7.0, 6.5), &params).unwrap();
    let plan = ctx.plan(Strategy::Nw, 1).unwrap();
    let Step::Search { from, to } = plan.tree.steps[0] else {
        panic!("never-wait starts with a search: {:?}", plan.tree.steps);
    };
    let dt = params.actions.dt;
    let quiet = (tau / dt).round() as usize;
    let first = &plan.child_specs()[0];
    let warm = plan.actions.child_spec(Step::Search { from, to });
    let early =
        |law: &person_search_core::actions::StepLaw| law.success[..=quiet].iter().sum::<f64>();
    assert_eq!(early(&first.law), 0.0, "first search, steps up to τ");
    assert!(
        early(&warm.law) > 1e-3,
        "the same search later in a tree: {}",
        early(&warm.law)
    );
    // After τ the hazards are the same: the first search's later masses are the warm ones
    // scaled by the probability of reaching them (nobody found earlier).
    let reach_warm: f64 = 1.0 - early(&warm.law) - warm.law.failure[..=quiet].iter().sum::<f64>();
    let reach_first: f64 = 1.0 - first.law.failure[..=quiet].iter().sum::<f64>();
    for d in quiet + 1..warm.law.success.len() {
        let (a, b) = (
            first.law.success[d] / reach_first,
            warm.law.success[d] / reach_warm,
        );
        assert!((a - b).abs() <= 1e-12 * (1.0 + b), "step {d}: {a} vs {b}");
    }
    // The prediction: nobody back with a helper before τ.
    let (_, exact) = plan.predictions().unwrap();
    let ps = exact.curves.p_success();
    assert!(
        ps[..=quiet].iter().all(|&p| p == 0.0),
        "{:?}",
        &ps[..=quiet]
    );
}
