//! `person-search analyze`: a tree of SBT tuples through one of the analysis engines
//! (SPEC §6, §10).
//!
//! `root` and `nodes` are the SBT composition (Lemma 9.2 / closed forms, SBT-MATH §3) of the
//! leaves' tuples, the same for every engine; `engine` and `curve` are what the chosen engine
//! computes (for `schedule` and `montecarlo` the mean times are those of the leaves' true laws).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, anyhow, bail};
use clap::{Args, ValueEnum};
use person_search_io::input::{InputKind, read_text_limited};
use person_search_sbt::json::{parse_tree, tree_from_value};
use person_search_sbt::{
    Analysis, Averaging, Composition, Engine, LeafLaw, MonteCarloOptions, TimeGrid, Tuple, analyze,
    compose, mu_t,
};
use person_search_sbt::{Flat, Tree};
use serde::Serialize;

use crate::output::json_text;

/// The engines of `analyze`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum EngineArg {
    /// The papers' flattened chain (mode F).
    Dtmc,
    /// The split-phase chain (mode X), exact for exponential leaves.
    #[value(name = "dtmc-exact")]
    DtmcExact,
    /// The exact time-grid engine on the leaves' true laws.
    Schedule,
    /// Sampled executions of the leaves' true laws.
    #[value(name = "montecarlo")]
    Montecarlo,
}

/// `person-search analyze`
#[derive(Debug, Args)]
pub struct AnalyzeArgs {
    /// The tree JSON file (SPEC §10).
    pub tree: PathBuf,
    /// The analysis engine.
    #[arg(long, value_enum, default_value_t = EngineArg::Dtmc)]
    pub engine: EngineArg,
    /// Horizon t_max in seconds (a multiple of --dt).
    #[arg(long, default_value_t = 200.0, allow_negative_numbers = true)]
    pub t_max: f64,
    /// Time step Δt in seconds.
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    pub dt: f64,
    /// Number of Monte Carlo runs (montecarlo only).
    #[arg(long, default_value_t = 100_000)]
    pub runs: usize,
    /// Monte Carlo seed (montecarlo only).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

#[derive(Serialize)]
struct Stats {
    p_success: f64,
    p_failure: f64,
    mtts: Option<f64>,
    mttf: Option<f64>,
    /// `null` when undefined (probability 0) or infinite (an instantaneous node).
    mu: Option<f64>,
    nu: Option<f64>,
}

fn finite(x: Option<f64>) -> Option<f64> {
    x.filter(|v| v.is_finite())
}

impl From<&Tuple> for Stats {
    fn from(t: &Tuple) -> Self {
        Self {
            p_success: t.p_success(),
            p_failure: t.p_failure(),
            mtts: t.mtts(),
            mttf: t.mttf(),
            mu: finite(t.mu()),
            nu: finite(t.nu()),
        }
    }
}

#[derive(Serialize)]
struct Node {
    path: String,
    #[serde(rename = "type")]
    kind: &'static str,
    #[serde(flatten)]
    stats: Stats,
}

#[derive(Serialize)]
struct EngineOut {
    name: &'static str,
    p_success_at_t_max: f64,
    p_failure_at_t_max: f64,
    p_success: f64,
    p_failure: f64,
    mtts: Option<f64>,
    mttf: Option<f64>,
    /// The 2021 μ_T (inverse of the mean MTTS over κ; time-invariant tuples: 1/MTTS).
    mu_t: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    runs: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    seed: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    p_success_se: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    mtts_se: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    mttf_se: Option<f64>,
}

#[derive(Serialize)]
struct CurveOut {
    t: Vec<f64>,
    p_success: Vec<f64>,
    p_failure: Vec<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    se_success: Option<Vec<f64>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    se_failure: Option<Vec<f64>>,
}

#[derive(Serialize)]
struct Report {
    schema: &'static str,
    tree: String,
    leaves: usize,
    t_max: f64,
    dt: f64,
    root: Stats,
    nodes: Vec<Node>,
    engine: EngineOut,
    curve: CurveOut,
}

fn check_flags(a: &AnalyzeArgs) -> Result<(TimeGrid, Engine)> {
    if !(a.dt.is_finite() && a.dt > 0.0) {
        bail!(
            "--dt {} is invalid (expected a positive number of seconds)",
            a.dt
        );
    }
    if !(a.t_max.is_finite() && a.t_max > 0.0) {
        bail!(
            "--t-max {} is invalid (expected a positive number of seconds)",
            a.t_max
        );
    }
    let grid = TimeGrid::new(a.t_max, a.dt).map_err(|e| match e {
        person_search_sbt::SbtError::Grid(m) if m.contains("not a multiple") => {
            anyhow!("--t-max {} is not a multiple of --dt {}", a.t_max, a.dt)
        }
        other => anyhow!("--t-max {} with --dt {}: {other}", a.t_max, a.dt),
    })?;
    let engine = match a.engine {
        EngineArg::Dtmc => Engine::Dtmc,
        EngineArg::DtmcExact => Engine::DtmcExact,
        EngineArg::Schedule => Engine::Schedule,
        EngineArg::Montecarlo => {
            if a.runs == 0 {
                bail!("--runs 0 is invalid (expected at least 1 Monte Carlo run)");
            }
            Engine::MonteCarlo(MonteCarloOptions {
                runs: a.runs,
                seed: a.seed,
            })
        }
    };
    Ok((grid, engine))
}

fn fmt_time(t: Option<f64>) -> String {
    t.map_or_else(|| "-".to_owned(), |t| format!("{t:.3}"))
}

fn engine_out(analysis: &Analysis, mu_t: Option<f64>) -> EngineOut {
    let mc = analysis.monte_carlo.as_ref();
    EngineOut {
        name: analysis.engine.name(),
        p_success_at_t_max: analysis.curves.final_success(),
        p_failure_at_t_max: analysis.curves.final_failure(),
        p_success: analysis.tuple.p_success(),
        p_failure: analysis.tuple.p_failure(),
        mtts: analysis.tuple.mtts(),
        mttf: analysis.tuple.mttf(),
        mu_t: finite(mu_t),
        runs: mc.map(|m| m.options.runs),
        seed: mc.map(|m| m.options.seed),
        p_success_se: mc.map(|m| m.p_success_se),
        mtts_se: mc.and_then(|m| m.mtts_se),
        mttf_se: mc.and_then(|m| m.mttf_se),
    }
}

/// The routed chain of a `Sequence(Fallback(c_1..c_N), R)` whose return leaf `R` carries
/// `routes` (one `{after, distance, p_success, mu, nu}` per child, as `plan.json` writes them),
/// or `None` for any other tree.
fn routed(
    tree: &Tree<person_search_sbt::JsonLeaf>,
) -> Result<Option<Flat<person_search_sbt::JsonLeaf>>> {
    let Tree::Sequence(top) = tree else {
        return Ok(None);
    };
    let [Tree::Fallback(children), Tree::Leaf(ret)] = top.as_slice() else {
        return Ok(None);
    };
    let Some(routes) = ret.extra.get("routes") else {
        return Ok(None);
    };
    let routes = routes
        .as_array()
        .ok_or_else(|| anyhow!("children[1].routes: expected a list of routes"))?;
    if routes.len() != children.len() {
        bail!(
            "children[1].routes: {} routes for {} fallback children (expected one per child)",
            routes.len(),
            children.len()
        );
    }
    let mut pairs = Vec::with_capacity(routes.len());
    for (k, (child, route)) in children.iter().zip(routes).enumerate() {
        let Tree::Leaf(c) = child else {
            bail!("children[0].children[{k}]: a routed return needs leaf children");
        };
        let obj = route
            .as_object()
            .ok_or_else(|| anyhow!("children[1].routes[{k}]: expected an object"))?;
        let instant = obj.get("mu").is_none_or(serde_json::Value::is_null)
            && obj.get("nu").is_none_or(serde_json::Value::is_null);
        let mut leaf = serde_json::Map::new();
        leaf.insert(
            "type".into(),
            (if instant { "condition" } else { "action" }).into(),
        );
        leaf.insert("name".into(), format!("{}#route{k}", ret.name).into());
        for key in ["p_success", "mu", "nu"] {
            if let Some(v) = obj.get(key)
                && !(instant && key != "p_success")
            {
                leaf.insert(key.into(), v.clone());
            }
        }
        let Tree::Leaf(r) = tree_from_value(&serde_json::Value::Object(leaf))
            .map_err(|e| anyhow!("children[1].routes[{k}]: {e}"))?
        else {
            bail!("children[1].routes[{k}]: expected a leaf");
        };
        pairs.push((c.clone(), r));
    }
    Ok(Some(Flat::fallback_with_returns(pairs)?))
}

/// Runs `person-search analyze`.
pub fn run(a: &AnalyzeArgs) -> Result<()> {
    let (grid, engine) = check_flags(a)?;
    let text = read_text_limited(&a.tree, InputKind::Tree)
        .with_context(|| format!("cannot read {}", a.tree.display()))?;
    let tree = parse_tree(&text).map_err(|e| anyhow!("{}: {e}", a.tree.display()))?;
    let (plain_root, nodes) = compose(&tree, Composition::ClosedForm)?;
    // A plan's tree (plan.json) routes the return by which child succeeded (SPEC §4): honour
    // its `routes` so that the analysis reproduces the plan's prediction.
    let (flat, root) = match routed(&tree).map_err(|e| anyhow!("{}: {e}", a.tree.display()))? {
        Some(flat) => {
            let root = person_search_sbt::flat_tuple(&flat);
            (flat, root)
        }
        None => (tree.flatten()?, plain_root),
    };
    let analysis = analyze(&flat, &grid, engine)?;
    let mu_t = match engine {
        Engine::Dtmc | Engine::DtmcExact => mu_t(
            &flat,
            &grid,
            |_, _, l: &person_search_sbt::JsonLeaf| l.tuple(),
            Averaging::InverseOfMean,
        ),
        Engine::Schedule | Engine::MonteCarlo(_) => analysis.tuple.mu(),
    };
    let mc = analysis.monte_carlo.as_ref();
    let report = Report {
        schema: "person-search/analysis/1",
        tree: a.tree.display().to_string(),
        leaves: flat.len(),
        t_max: grid.t_max(),
        dt: grid.dt(),
        root: Stats::from(&root),
        nodes: nodes
            .iter()
            .map(|n| Node {
                path: n.path_string.clone(),
                kind: n.kind.name(),
                stats: Stats::from(&n.tuple),
            })
            .collect(),
        engine: engine_out(&analysis, mu_t),
        curve: CurveOut {
            t: grid.times(),
            p_success: analysis.curves.p_success().to_vec(),
            p_failure: analysis.curves.p_failure().to_vec(),
            se_success: mc.map(|m| m.se_success.clone()),
            se_failure: mc.map(|m| m.se_failure.clone()),
        },
    };
    if a.json {
        crate::out!("{}", json_text(&report)?);
    } else {
        print_text(&report, &a.tree)?;
    }
    Ok(())
}

fn print_text(r: &Report, path: &Path) -> Result<()> {
    crate::outln!(
        "tree:    {} ({} leaves, {} control nodes)",
        path.display(),
        r.leaves,
        r.nodes.len()
    );
    crate::outln!(
        "root:    p_success {:.6}  p_failure {:.6}  MTTS {} s  MTTF {} s  (SBT composition)",
        r.root.p_success,
        r.root.p_failure,
        fmt_time(r.root.mtts),
        fmt_time(r.root.mttf)
    );
    let e = &r.engine;
    let se = |x: Option<f64>| x.map_or_else(String::new, |s| format!(" ± {s:.6}"));
    crate::outln!(
        "engine:  {} on t = 0..{} s, dt {} s{}",
        e.name,
        r.t_max,
        r.dt,
        e.runs.map_or_else(String::new, |n| format!(
            ", {n} runs, seed {}",
            e.seed.unwrap_or(0)
        ))
    );
    let k = r.curve.p_success.len() - 1;
    crate::outln!(
        "         p_success(t_max) {:.6}{}  p_failure(t_max) {:.6}{}",
        e.p_success_at_t_max,
        se(r.curve.se_success.as_ref().map(|v| v[k])),
        e.p_failure_at_t_max,
        se(r.curve.se_failure.as_ref().map(|v| v[k]))
    );
    crate::outln!(
        "         mean time to success {} s{}  mean time to failure {} s{}",
        fmt_time(e.mtts),
        se(e.mtts_se),
        fmt_time(e.mttf),
        se(e.mttf_se)
    );
    if !r.nodes.is_empty() {
        crate::outln!("nodes:");
        crate::outln!(
            "  {:<28} {:<9} {:>10} {:>10} {:>10} {:>10}",
            "path",
            "type",
            "p_success",
            "p_failure",
            "MTTS [s]",
            "MTTF [s]"
        );
        for n in &r.nodes {
            let p = if n.path.is_empty() {
                "(root)"
            } else {
                n.path.as_str()
            };
            crate::outln!(
                "  {:<28} {:<9} {:>10.6} {:>10.6} {:>10} {:>10}",
                p,
                n.kind,
                n.stats.p_success,
                n.stats.p_failure,
                fmt_time(n.stats.mtts),
                fmt_time(n.stats.mttf)
            );
        }
    }
    crate::outln!("curve:");
    crate::outln!("  {:>10} {:>10} {:>10}", "t [s]", "p_success", "p_failure");
    let every = k.div_ceil(10).max(1);
    for i in (0..=k).filter(|i| i % every == 0 || *i == k) {
        crate::outln!(
            "  {:>10} {:>10.6} {:>10.6}",
            r.curve.t[i],
            r.curve.p_success[i],
            r.curve.p_failure[i]
        );
    }
    Ok(())
}
