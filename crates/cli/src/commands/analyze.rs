//! `person-search analyze`: a tree of SBT tuples, or a whole `plan.json`, through one of the
//! analysis engines.
//!
//! The input is either tree JSON (`sequence` / `fallback` nodes with `children`, `action` and
//! `condition` leaves with `p_success`, `mu`, `nu`) or a `plan.json`
//! (`"schema": "person-search/plan/1"`), whose `tree` is analysed. A plan's return leaf carries
//! `routes` (the return that follows each Fallback child's success); they are honoured, so the
//! analysis is of the routed chain the planner analysed and reproduces the plan's `prediction`
//! (`--engine dtmc`) and `exact` (`--engine schedule`).
//!
//! `root`, `engine` and `curve` are what the chosen engine computes for the whole tree (for
//! `dtmc` and `dtmc-exact` the root's tuple is the SBT composition of the leaves' tuples, for
//! `schedule` the leaves' true conditional means, for `montecarlo` the sample estimates).
//! `nodes` are the SBT tuple composition (closed forms) of every control node, the same for
//! every engine; for a routed plan tree the root node's entry is that of the routed chain, not
//! the plain tree's (whose return leaf only carries the success-weighted mean return).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, anyhow, bail};
use clap::{Args, ValueEnum};
use person_search_io::input::{InputKind, read_text_limited};
use person_search_io::plan_file::PLAN_SCHEMA;
use person_search_sbt::json::{parse_tree, tree_from_value};
use person_search_sbt::{
    Analysis, Averaging, Composition, Engine, GridLaw, Law, LeafLaw, MonteCarloOptions, TimeGrid,
    Tuple, analyze, compose, mu_t,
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
    /// A tree JSON file (`sequence`/`fallback` nodes with `children`; `action`/`condition`
    /// leaves with `p_success`, `mu`, `nu`), or a plan.json written by `plan` (its tree is
    /// analysed with the return routed by which child succeeded).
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
    #[arg(long, default_value_t = 100_000, allow_negative_numbers = true)]
    pub runs: usize,
    /// Monte Carlo seed (montecarlo only).
    #[arg(long, default_value_t = 1, allow_negative_numbers = true)]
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
    /// `tree` (tree JSON) or `plan` (a plan.json's tree).
    input: &'static str,
    /// Leaves of the tree as written, returns included (a routed return counts once).
    leaves: usize,
    /// Of [`Report::leaves`], the `condition` leaves.
    conditions: usize,
    /// Whether the return is routed by which Fallback child succeeded (a plan's tree).
    routed: bool,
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
            if a.runs == 0 || a.runs > 100_000_000 {
                bail!(
                    "--runs {}: expected 1 to 100000000 Monte Carlo runs",
                    a.runs
                );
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
    return_laws: Option<&[Pmfs]>,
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
        let Tree::Leaf(mut r) = tree_from_value(&serde_json::Value::Object(leaf))
            .map_err(|e| anyhow!("children[1].routes[{k}]: {e}"))?
        else {
            bail!("children[1].routes[{k}]: expected a leaf");
        };
        if let Some(laws) = return_laws {
            let law = laws.get(k).ok_or_else(|| {
                anyhow!(
                    "true_laws.returns: {} laws for {} routes (expected one per route)",
                    laws.len(),
                    routes.len()
                )
            })?;
            r.law = law
                .upgrade(&r.law)
                .map_err(|e| anyhow!("true_laws.returns[{k}]: {e}"))?;
        }
        pairs.push((c.clone(), r));
    }
    Ok(Some(Flat::fallback_with_returns(pairs)?))
}

/// One action's true law on the time grid, as plan.json's `true_laws` holds it.
#[derive(Debug, Clone)]
struct Pmfs {
    dt: f64,
    success: Vec<f64>,
    failure: Vec<f64>,
}

impl Pmfs {
    /// The leaf law with this true law and the old law's SBT tuple (a condition stays one).
    fn upgrade(&self, old: &Law) -> Result<Law> {
        if matches!(old, Law::Condition(_)) {
            return Ok(old.clone());
        }
        Ok(Law::Grid(
            GridLaw::from_pmfs(self.dt, self.success.clone(), self.failure.clone())?
                .with_tuple(old.tuple()),
        ))
    }
}

/// plan.json's `true_laws`: the Fallback children's and the routed returns' true laws.
#[derive(Debug, Clone)]
struct TrueLaws {
    children: Vec<Pmfs>,
    returns: Vec<Pmfs>,
}

fn pmfs_list(v: &serde_json::Value, key: &str, dt: f64) -> Result<Vec<Pmfs>> {
    let list = v
        .get(key)
        .and_then(serde_json::Value::as_array)
        .ok_or_else(|| anyhow!("true_laws.{key}: expected a list of laws"))?;
    list.iter()
        .enumerate()
        .map(|(k, law)| {
            let pmf = |name: &str| -> Result<Vec<f64>> {
                law.get(name)
                    .and_then(serde_json::Value::as_array)
                    .and_then(|a| a.iter().map(serde_json::Value::as_f64).collect())
                    .ok_or_else(|| {
                        anyhow!("true_laws.{key}[{k}].{name}: expected a list of probabilities")
                    })
            };
            Ok(Pmfs {
                dt,
                success: pmf("success_pmf")?,
                failure: pmf("failure_pmf")?,
            })
        })
        .collect()
}

impl TrueLaws {
    fn from_value(v: &serde_json::Value) -> Result<Self> {
        let dt = v
            .get("dt")
            .and_then(serde_json::Value::as_f64)
            .ok_or_else(|| anyhow!("true_laws.dt: expected the grid step in seconds"))?;
        Ok(Self {
            children: pmfs_list(v, "children", dt)?,
            returns: pmfs_list(v, "returns", dt)?,
        })
    }

    /// Gives the Fallback children of a plan's `Sequence(Fallback(...), return)` their true laws.
    fn apply(&self, tree: &mut Tree<person_search_sbt::JsonLeaf>) -> Result<()> {
        let Tree::Sequence(top) = tree else {
            bail!("true_laws: the tree is not a plan's Sequence(Fallback(...), return)");
        };
        let Some(Tree::Fallback(children)) = top.first_mut() else {
            bail!("true_laws: the tree is not a plan's Sequence(Fallback(...), return)");
        };
        if children.len() != self.children.len() || children.len() != self.returns.len() {
            bail!(
                "true_laws: {} children and {} returns for {} fallback children (expected one each)",
                self.children.len(),
                self.returns.len(),
                children.len()
            );
        }
        for (k, (child, law)) in children.iter_mut().zip(&self.children).enumerate() {
            let Tree::Leaf(leaf) = child else {
                bail!("tree.children[0].children[{k}]: a routed return needs leaf children");
            };
            leaf.law = law
                .upgrade(&leaf.law)
                .map_err(|e| anyhow!("true_laws.children[{k}]: {e}"))?;
        }
        Ok(())
    }
}

/// What the input file holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Input {
    /// Tree JSON.
    Tree,
    /// A plan.json; its `tree` member is the tree.
    Plan,
}

/// Reads tree JSON or a plan.json. Error paths inside a plan's tree start with `tree.`.
fn read_input(text: &str) -> Result<(Input, Tree<person_search_sbt::JsonLeaf>, Option<TrueLaws>)> {
    person_search_io::json::check_unique_keys(text).map_err(|e| anyhow!("{e}"))?;
    let value: serde_json::Value = match serde_json::from_str(text) {
        Ok(v) => v,
        // The tree parser words JSON syntax errors as the rest of the tree errors.
        Err(_) => return Ok((Input::Tree, parse_tree(text)?, None)),
    };
    let schema = value
        .as_object()
        .filter(|o| !o.contains_key("type"))
        .and_then(|o| o.get("schema"));
    let Some(schema) = schema else {
        return Ok((Input::Tree, tree_from_value(&value)?, None));
    };
    if schema.as_str() != Some(PLAN_SCHEMA) {
        bail!(
            "schema {schema} is not a plan (expected tree JSON or a plan.json with \"schema\": \"{PLAN_SCHEMA}\")"
        );
    }
    let tree = value
        .get("tree")
        .ok_or_else(|| anyhow!("tree: missing (a plan.json holds its tree in `tree`)"))?;
    let mut tree = tree_from_value(tree).map_err(|e| anyhow!("{}", in_plan(&e.to_string())))?;
    // Plans written before `true_laws` existed carry only the tuples.
    let laws = match value.get("true_laws") {
        Some(v) => {
            let laws = TrueLaws::from_value(v)?;
            laws.apply(&mut tree)?;
            Some(laws)
        }
        None => None,
    };
    Ok((Input::Plan, tree, laws))
}

/// Prefixes a tree-relative error path (`children[0]...: ...`) with the plan's `tree`.
fn in_plan(message: &str) -> String {
    if message.starts_with("children") {
        format!("tree.{message}")
    } else if message.starts_with("true_laws") {
        message.to_owned()
    } else {
        format!("tree: {message}")
    }
}

/// Runs `person-search analyze`.
pub fn run(a: &AnalyzeArgs) -> Result<()> {
    let (grid, engine) = check_flags(a)?;
    let text = read_text_limited(&a.tree, InputKind::Tree)
        .with_context(|| format!("cannot read {}", a.tree.display()))?;
    let (input, tree, laws) =
        read_input(&text).map_err(|e| anyhow!("{}: {e}", a.tree.display()))?;
    let (_, mut nodes) = compose(&tree, Composition::ClosedForm)?;
    // A plan's tree routes the return by which child succeeded: honour its `routes` so that
    // the analysis reproduces the plan's prediction. The plain composition of such a tree
    // uses the return leaf's own tuple (the success-weighted mean return) for every child, so
    // its root differs from the routed chain's; report the routed chain's root instead.
    let return_laws = laws.as_ref().map(|l| l.returns.as_slice());
    let routed_flat = routed(&tree, return_laws).map_err(|e| {
        let m = e.to_string();
        anyhow!(
            "{}: {}",
            a.tree.display(),
            if input == Input::Plan { in_plan(&m) } else { m }
        )
    })?;
    let is_routed = routed_flat.is_some();
    let flat = match routed_flat {
        Some(flat) => {
            if let Some(root_node) = nodes.first_mut() {
                root_node.tuple = person_search_sbt::flat_tuple(&flat);
            }
            flat
        }
        None => tree.flatten()?,
    };
    let analysis = analyze(&flat, &grid, engine).map_err(|e| {
        let hint = if matches!(engine, Engine::Dtmc | Engine::DtmcExact) {
            " (the dtmc engines build one state per leaf; --engine schedule handles large trees)"
        } else {
            ""
        };
        anyhow!("{}: {e}{hint}", a.tree.display())
    })?;
    let leaves = tree.leaves();
    let conditions = leaves
        .iter()
        .filter(|l| matches!(l.law, Law::Condition(_)))
        .count();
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
        input: match input {
            Input::Tree => "tree",
            Input::Plan => "plan",
        },
        leaves: leaves.len(),
        conditions,
        routed: is_routed,
        t_max: grid.t_max(),
        dt: grid.dt(),
        root: Stats::from(&analysis.tuple),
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
    let what = if r.input == "plan" {
        "the plan's tree; "
    } else {
        ""
    };
    let conditions = match r.conditions {
        0 => String::new(),
        1 => ", 1 of them a condition".to_owned(),
        k => format!(", {k} of them conditions"),
    };
    let routed = if r.routed {
        "; the return routed by which child succeeded"
    } else {
        ""
    };
    crate::outln!(
        "tree:    {} ({what}{} leaves as written, returns included{conditions}; {} control nodes{routed})",
        path.display(),
        r.leaves,
        r.nodes.len()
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
        "root:    p_success(t_max) {:.6}{}  p_failure(t_max) {:.6}{}",
        e.p_success_at_t_max,
        se(r.curve.se_success.as_ref().map(|v| v[k])),
        e.p_failure_at_t_max,
        se(r.curve.se_failure.as_ref().map(|v| v[k]))
    );
    let model = match e.name {
        "dtmc" | "dtmc-exact" => "SBT tuple composition",
        "schedule" => "the leaves' true laws",
        _ => "sample estimates",
    };
    crate::outln!(
        "         p_success {:.6}{}  p_failure {:.6}  MTTS {} s{}  MTTF {} s{}  (no horizon; {}: {model})",
        e.p_success,
        se(e.p_success_se),
        e.p_failure,
        fmt_time(e.mtts),
        se(e.mtts_se),
        fmt_time(e.mttf),
        se(e.mttf_se),
        e.name
    );
    if r.nodes.len() > 1 {
        crate::outln!(
            "control nodes below the root (SBT tuple composition, the same for every engine):"
        );
        crate::outln!(
            "  {:<28} {:<9} {:>10} {:>10} {:>10} {:>10}",
            "path",
            "type",
            "p_success",
            "p_failure",
            "MTTS [s]",
            "MTTF [s]"
        );
        for n in r.nodes.iter().filter(|n| !n.path.is_empty()) {
            crate::outln!(
                "  {:<28} {:<9} {:>10.6} {:>10.6} {:>10} {:>10}",
                n.path,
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
