//! Pools the calibration of several `trials` runs (used by `scripts/replay-calibration.sh`).
//!
//! ```sh
//! cargo run --release --example pool_calibration -- --out POOLED.json [NAME=]DIR ...
//! ```
//!
//! Each `DIR` holds the `runs.csv` of one `trials` call (its columns are documented in
//! `person-search-io`'s `trials_file`); `NAME` (default: the folder's name) labels its dataset.
//! A run's forecast is its exact p_s,T(t_max) (`exact_p_s`, the `schedule` engine; the method's
//! own engine's `predicted_p_s` is shown beside it) and its outcome is "found and back by
//! t_max": `success` = 1 and `t_r` ≤ t_max, where t_max is the last checkpoint of the
//! `exact_p_s_<t>` columns (all files must agree).
//!
//! Printed (markdown) and written to `POOLED.json` (`"schema": "person-search/pooled-calibration/1"`):
//!
//! - per dataset and strategy, and per strategy over all datasets and help locations: runs, mean
//!   exact and own p_s,T(t_max), the realised share with its 95 % Wilson interval, the gap
//!   exact − realised, and the mean |gap| over the (dataset, place) cells; the criterion is
//!   |pooled gap| ≤ 0.07 for every strategy;
//! - the reliability diagram over all runs: 10 equal bins of the exact forecast, each with its
//!   runs, mean forecast, realised share and 95 % Wilson interval; a bin with at least 20 runs is
//!   covered when its mean forecast (the diagonal) lies in the interval; the criterion is at least
//!   80 % of those bins covered;
//!   each bin also shows realised − forecast with a cluster-robust 95 % interval (runs at one
//!   (dataset, help location) counted as correlated: CR1 sandwich, Student t with clusters − 1
//!   degrees of freedom) and whether it holds 0: a diagnostic, not the criterion;
//! - the Brier scores (exact and own) over all runs.
//!
//! When a folder holds `places_found.csv` (`place,observed`, from the `replay_places` example),
//! the per-strategy table and the reliability coverage are repeated over the runs at places whose
//! cell the found-person layer observed for waiting (`observed_only` in the JSON): a place in an
//! unobserved cell tests the planner's fallback there, not the estimator.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use person_search_core::stats::{
    Z_95, brier_score, clustered_mean, reliability_bin_index, wilson_interval,
};
use person_search_sim::execution::calibration::reliability_bins;
use serde::Serialize;

/// The pooled |gap| criterion per strategy.
const MAX_GAP: f64 = 0.07;
/// Bins of the reliability diagram.
const BINS: usize = 10;
/// Runs a bin needs to be judged.
const MIN_BIN_RUNS: usize = 20;
/// Share of judged bins that must be covered.
const MIN_COVERED: f64 = 0.8;
/// The strategies in table order.
const ORDER: [&str; 7] = ["psbt", "psbt-exact", "gm", "gc", "rnd", "w", "nw"];

struct Run {
    dataset: usize,
    place: String,
    strategy: String,
    exact: f64,
    own: f64,
    back: bool,
    observed: bool,
}

fn field<'a>(row: &'a [&'a str], head: &[&str], name: &str, file: &Path) -> Result<&'a str> {
    let k = head
        .iter()
        .position(|h| *h == name)
        .with_context(|| format!("{}: no column `{name}`", file.display()))?;
    Ok(row[k])
}

/// Reads `places_found.csv` beside `runs.csv`, when there is one: the places in unobserved cells.
fn read_unobserved(dir: &Path) -> Result<Option<Vec<String>>> {
    let file = dir.join("places_found.csv");
    if !file.is_file() {
        return Ok(None);
    }
    let text = std::fs::read_to_string(&file)
        .with_context(|| format!("{}: cannot read", file.display()))?;
    let mut out = Vec::new();
    for (k, line) in text.lines().enumerate().skip(1) {
        match line.split_once(',') {
            Some((place, "0")) => out.push(place.to_string()),
            Some((_, "1")) => {}
            _ => bail!("{}: line {}: expected `place,0|1`", file.display(), k + 1),
        }
    }
    Ok(Some(out))
}

/// Reads one `runs.csv`: its runs and t_max.
fn read_runs(file: &Path, dataset: usize) -> Result<(Vec<Run>, f64)> {
    let text = std::fs::read_to_string(file)
        .with_context(|| format!("{}: cannot read", file.display()))?;
    let mut lines = text.lines();
    let head: Vec<&str> = lines
        .next()
        .with_context(|| format!("{}: empty file", file.display()))?
        .split(',')
        .collect();
    let t_max = head
        .iter()
        .filter_map(|h| h.strip_prefix("exact_p_s_"))
        .map(str::parse::<f64>)
        .collect::<Result<Vec<_>, _>>()
        .with_context(|| format!("{}: a bad exact_p_s_<t> column", file.display()))?
        .into_iter()
        .fold(f64::NAN, f64::max);
    if !t_max.is_finite() {
        bail!("{}: no exact_p_s_<t> columns", file.display());
    }
    // `tree` may hold commas: take the columns before it from the left, the rest from the right.
    let tree = head.iter().position(|h| *h == "tree");
    let mut runs = Vec::new();
    for (k, line) in lines.enumerate() {
        if line.is_empty() {
            continue;
        }
        let raw: Vec<&str> = line.split(',').collect();
        let row: Vec<&str> = match tree {
            Some(t) if raw.len() > head.len() => {
                let right = head.len() - t - 1;
                let mut r = raw[..t].to_vec();
                r.push("");
                r.extend_from_slice(&raw[raw.len() - right..]);
                r
            }
            _ => raw,
        };
        if row.len() != head.len() {
            bail!(
                "{}: line {}: {} fields, expected {}",
                file.display(),
                k + 2,
                row.len(),
                head.len()
            );
        }
        let num = |name: &str| -> Result<f64> {
            let v = field(&row, &head, name, file)?;
            v.parse::<f64>()
                .with_context(|| format!("{}: line {}: {name} {v:?}", file.display(), k + 2))
        };
        let success = field(&row, &head, "success", file)? == "1";
        let back = success && num("t_r")? <= t_max + 1e-9;
        runs.push(Run {
            dataset,
            place: field(&row, &head, "place", file)?.to_string(),
            strategy: field(&row, &head, "strategy", file)?.to_string(),
            exact: num("exact_p_s")?,
            own: num("predicted_p_s")?,
            back,
            observed: true,
        });
    }
    if runs.is_empty() {
        bail!("{}: no runs", file.display());
    }
    Ok((runs, t_max))
}

#[derive(Serialize)]
struct Row {
    dataset: String,
    strategy: String,
    runs: usize,
    mean_exact: f64,
    mean_own: f64,
    realised: f64,
    ci95: [f64; 2],
    gap: f64,
    cells: usize,
    mean_abs_cell_gap: f64,
    pass: Option<bool>,
}

fn row(dataset: &str, strategy: &str, runs: &[&Run], pass: bool) -> Row {
    let n = runs.len();
    let back = runs.iter().filter(|r| r.back).count();
    let mean = |f: &dyn Fn(&Run) -> f64| runs.iter().map(|r| f(r)).sum::<f64>() / n as f64;
    let mean_exact = mean(&|r| r.exact);
    let realised = back as f64 / n as f64;
    let ci = wilson_interval(back, n, Z_95).expect("runs");
    let mut cells: BTreeMap<(usize, &str), Vec<&Run>> = BTreeMap::new();
    for r in runs {
        cells.entry((r.dataset, &r.place)).or_default().push(r);
    }
    let cell_gaps: Vec<f64> = cells
        .values()
        .map(|c| {
            let m = c.iter().map(|r| r.exact).sum::<f64>() / c.len() as f64;
            let s = c.iter().filter(|r| r.back).count() as f64 / c.len() as f64;
            (m - s).abs()
        })
        .collect();
    let gap = mean_exact - realised;
    Row {
        dataset: dataset.to_string(),
        strategy: strategy.to_string(),
        runs: n,
        mean_exact,
        mean_own: mean(&|r| r.own),
        realised,
        ci95: [ci.lo, ci.hi],
        gap,
        cells: cell_gaps.len(),
        mean_abs_cell_gap: cell_gaps.iter().sum::<f64>() / cell_gaps.len() as f64,
        pass: pass.then_some(gap.abs() <= MAX_GAP),
    }
}

#[derive(Serialize)]
struct Bin {
    lo: f64,
    hi: f64,
    runs: usize,
    mean_forecast: f64,
    realised: f64,
    ci95: [f64; 2],
    judged: bool,
    covered: Option<bool>,
    /// Realised share − mean forecast, with a 95 % interval that counts the runs of one
    /// (dataset, help location) as correlated (`None` with fewer than two such clusters).
    cluster_robust: Option<ClusterRobust>,
}

#[derive(Serialize)]
struct ClusterRobust {
    clusters: usize,
    gap: f64,
    ci95: [f64; 2],
    /// Whether 0 (the diagonal) lies in the interval, for judged bins.
    covered: Option<bool>,
}

#[derive(Serialize)]
struct Subset {
    description: &'static str,
    places_left_out: Vec<String>,
    runs: usize,
    strategies: Vec<Row>,
    gap_criterion_met: bool,
    reliability: Vec<Bin>,
    judged_bins: usize,
    covered_bins: usize,
    /// Judged bins whose cluster-robust interval holds 0 (a diagnostic, not the criterion).
    covered_bins_cluster_robust: usize,
    reliability_criterion_met: Option<bool>,
}

#[derive(Serialize)]
struct Pooled {
    schema: &'static str,
    t_max: f64,
    datasets: Vec<String>,
    runs: usize,
    max_gap: f64,
    strategies: Vec<Row>,
    per_dataset: Vec<Row>,
    gap_criterion_met: bool,
    reliability: Vec<Bin>,
    judged_bins: usize,
    covered_bins: usize,
    /// Judged bins whose cluster-robust interval holds 0 (a diagnostic, not the criterion).
    covered_bins_cluster_robust: usize,
    reliability_criterion_met: Option<bool>,
    brier_exact: Option<f64>,
    brier_own: Option<f64>,
    observed_only: Option<Subset>,
}

/// The pooled rows per strategy.
fn pooled_rows(runs: &[&Run], strategies: &[String]) -> Vec<Row> {
    strategies
        .iter()
        .filter_map(|s| {
            let of: Vec<&Run> = runs.iter().copied().filter(|r| &r.strategy == s).collect();
            (!of.is_empty()).then(|| row("all", s, &of, true))
        })
        .collect()
}

/// The reliability bins of `runs` and the numbers of judged and covered bins, and the
/// number of judged bins covered by their cluster-robust interval.
fn reliability(runs: &[&Run]) -> (Vec<Bin>, usize, usize, usize) {
    let exact: Vec<f64> = runs.iter().map(|r| r.exact).collect();
    let outcome: Vec<bool> = runs.iter().map(|r| r.back).collect();
    // Cluster ids: one per (dataset, help location).
    let mut ids: BTreeMap<(usize, &str), usize> = BTreeMap::new();
    let cluster: Vec<usize> = runs
        .iter()
        .map(|r| {
            let next = ids.len();
            *ids.entry((r.dataset, r.place.as_str())).or_insert(next)
        })
        .collect();
    let bins: Vec<Bin> = reliability_bins(&exact, &outcome, BINS)
        .into_iter()
        .map(|b| {
            let judged = b.runs >= MIN_BIN_RUNS;
            let (gaps, of): (Vec<f64>, Vec<usize>) = runs
                .iter()
                .zip(&cluster)
                .filter(|(r, _)| {
                    !r.exact.is_nan() && reliability_bin_index(r.exact, BINS) == b.index
                })
                .map(|(r, &c)| (f64::from(u8::from(r.back)) - r.exact.clamp(0.0, 1.0), c))
                .unzip();
            let cluster_robust = clustered_mean(&gaps, &of).map(|m| ClusterRobust {
                clusters: m.clusters,
                gap: m.mean,
                ci95: [m.ci95.lo, m.ci95.hi],
                covered: judged.then_some(m.ci95.contains(0.0)),
            });
            Bin {
                lo: b.lo,
                hi: b.hi,
                runs: b.runs,
                mean_forecast: b.mean_forecast,
                realised: b.share,
                ci95: [b.ci95.lo, b.ci95.hi],
                judged,
                covered: judged
                    .then_some(b.ci95.lo <= b.mean_forecast && b.mean_forecast <= b.ci95.hi),
                cluster_robust,
            }
        })
        .collect();
    let judged = bins.iter().filter(|b| b.judged).count();
    let covered = bins.iter().filter(|b| b.covered == Some(true)).count();
    let robust = bins
        .iter()
        .filter(|b| b.cluster_robust.as_ref().and_then(|c| c.covered) == Some(true))
        .count();
    (bins, judged, covered, robust)
}

fn criterion(judged: usize, covered: usize) -> Option<bool> {
    (judged > 0).then_some(covered as f64 >= MIN_COVERED * judged as f64)
}

fn reliability_md(md: &mut String, bins: &[Bin], judged: usize, covered: usize, robust: usize) {
    let _ = writeln!(
        md,
        "| bin | runs | mean forecast | realised [95 % CI] | diagonal in CI | clusters | realised − forecast [cluster-robust 95 % CI] | 0 in it |\n|---|---|---|---|---|---|---|---|"
    );
    let yes_no = |c: Option<bool>| match c {
        Some(true) => "yes",
        Some(false) => "**no**",
        None => "(too few runs)",
    };
    for b in bins {
        let robust = b.cluster_robust.as_ref().map_or_else(
            || "–".to_string(),
            |c| format!("{:+.3} [{:+.3}, {:+.3}]", c.gap, c.ci95[0], c.ci95[1]),
        );
        let _ = writeln!(
            md,
            "| {:.1}–{:.1} | {} | {:.3} | {:.3} [{:.3}, {:.3}] | {} | {} | {} | {} |",
            b.lo,
            b.hi,
            b.runs,
            b.mean_forecast,
            b.realised,
            b.ci95[0],
            b.ci95[1],
            yes_no(b.covered),
            b.cluster_robust.as_ref().map_or(1, |c| c.clusters),
            robust,
            match &b.cluster_robust {
                Some(c) => yes_no(c.covered),
                None if b.judged => "(one cluster)",
                None => "(too few runs)",
            }
        );
    }
    let _ = writeln!(
        md,
        "\nCovered bins: {covered} of {judged} judged ({}); criterion >= {:.0} %: **{}**",
        if judged > 0 {
            format!("{:.0} %", 100.0 * covered as f64 / judged as f64)
        } else {
            "–".into()
        },
        100.0 * MIN_COVERED,
        match criterion(judged, covered) {
            Some(true) => "yes",
            Some(false) => "no",
            None => "no bin judged",
        }
    );
    let _ = writeln!(
        md,
        "\nWith intervals that count the runs at one (dataset, help location) as correlated \
         (all strategies and start times there share its people; CR1 sandwich, Student t with \
         clusters − 1 degrees of freedom), {robust} of the {judged} judged bins hold 0. A \
         diagnostic of how much the binomial intervals above overstate the evidence, not the \
         criterion."
    );
}

fn strategies_of(runs: &[Run]) -> Vec<String> {
    let mut s: Vec<String> = runs.iter().map(|r| r.strategy.clone()).collect();
    s.sort_by_key(|x| {
        (
            ORDER.iter().position(|o| o == x).unwrap_or(ORDER.len()),
            x.clone(),
        )
    });
    s.dedup();
    s
}

fn table(rows: &[Row], with_dataset: bool) -> String {
    let mut s = String::new();
    let d = if with_dataset { "dataset | " } else { "" };
    let _ = writeln!(
        s,
        "| {d}strategy | runs | mean exact p_s(t_max) | mean own p_s(t_max) | realised by t_max [95 % CI] | gap | mean abs cell gap |{}",
        if with_dataset { "" } else { " pass |" }
    );
    let _ = writeln!(
        s,
        "|{}---|---|---|---|---|---|---|{}",
        if with_dataset { "---|" } else { "" },
        if with_dataset { "" } else { "---|" }
    );
    for r in rows {
        let d = if with_dataset {
            format!("{} | ", r.dataset)
        } else {
            String::new()
        };
        let pass = match r.pass {
            Some(true) => " yes |",
            Some(false) => " **no** |",
            None => "",
        };
        let _ = writeln!(
            s,
            "| {d}{} | {} | {:.3} | {:.3} | {:.3} [{:.3}, {:.3}] | {:+.3} | {:.3} ({} cells) |{pass}",
            r.strategy,
            r.runs,
            r.mean_exact,
            r.mean_own,
            r.realised,
            r.ci95[0],
            r.ci95[1],
            r.gap,
            r.mean_abs_cell_gap,
            r.cells
        );
    }
    s
}

fn run() -> Result<()> {
    let mut out: Option<PathBuf> = None;
    let mut inputs: Vec<(String, PathBuf)> = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        if a == "--out" {
            out = Some(args.next().context("--out needs a file")?.into());
        } else if a.starts_with("--") {
            bail!("unknown option {a}");
        } else if let Some((name, dir)) = a.split_once('=') {
            inputs.push((name.to_string(), dir.into()));
        } else {
            let dir = PathBuf::from(&a);
            let name = dir
                .file_name()
                .map_or_else(|| a.clone(), |n| n.to_string_lossy().into_owned());
            inputs.push((name, dir));
        }
    }
    let out = out.context("usage: pool_calibration --out POOLED.json [NAME=]DIR ...")?;
    if inputs.is_empty() {
        bail!("no trials folders given");
    }
    let mut runs = Vec::new();
    let mut t_max: Option<f64> = None;
    let mut split = false;
    let mut left_out = Vec::new();
    for (k, (name, dir)) in inputs.iter().enumerate() {
        let file = dir.join("runs.csv");
        let (mut r, t) = read_runs(&file, k)?;
        if let Some(unobserved) = read_unobserved(dir)? {
            split = true;
            for run in &mut r {
                run.observed = !unobserved.contains(&run.place);
            }
            left_out.extend(unobserved.iter().map(|p| format!("{name}/{p}")));
        }
        if let Some(t0) = t_max
            && (t0 - t).abs() > 1e-9
        {
            bail!(
                "{}: t_max {t} s, but {t0} s in the files before",
                file.display()
            );
        }
        t_max = Some(t);
        runs.extend(r);
    }
    let t_max = t_max.expect("inputs");
    let names: Vec<String> = inputs.iter().map(|(n, _)| n.clone()).collect();
    let strategies = strategies_of(&runs);
    let all: Vec<&Run> = runs.iter().collect();

    let pooled = pooled_rows(&all, &strategies);
    let mut per_dataset = Vec::new();
    for (k, name) in names.iter().enumerate() {
        for s in &strategies {
            let of: Vec<&Run> = runs
                .iter()
                .filter(|r| r.dataset == k && &r.strategy == s)
                .collect();
            if !of.is_empty() {
                per_dataset.push(row(name, s, &of, false));
            }
        }
    }
    let (bins, judged, covered, robust) = reliability(&all);
    let exact: Vec<f64> = runs.iter().map(|r| r.exact).collect();
    let own: Vec<f64> = runs.iter().map(|r| r.own).collect();
    let outcome: Vec<bool> = runs.iter().map(|r| r.back).collect();
    let observed_only = split.then(|| {
        let kept: Vec<&Run> = runs.iter().filter(|r| r.observed).collect();
        let rows = pooled_rows(&kept, &strategies);
        let (bins, judged, covered, robust) = reliability(&kept);
        Subset {
            description: "runs at places whose cell the found-person layer observed for waiting",
            places_left_out: left_out.clone(),
            runs: kept.len(),
            gap_criterion_met: !rows.is_empty() && rows.iter().all(|r| r.pass == Some(true)),
            strategies: rows,
            reliability_criterion_met: criterion(judged, covered),
            reliability: bins,
            judged_bins: judged,
            covered_bins: covered,
            covered_bins_cluster_robust: robust,
        }
    });
    let report = Pooled {
        schema: "person-search/pooled-calibration/1",
        t_max,
        datasets: names.clone(),
        runs: runs.len(),
        max_gap: MAX_GAP,
        gap_criterion_met: pooled.iter().all(|r| r.pass == Some(true)),
        strategies: pooled,
        per_dataset,
        reliability_criterion_met: criterion(judged, covered),
        reliability: bins,
        judged_bins: judged,
        covered_bins: covered,
        covered_bins_cluster_robust: robust,
        brier_exact: brier_score(&exact, &outcome),
        brier_own: brier_score(&own, &outcome),
        observed_only,
    };

    let mut md = String::new();
    let _ = writeln!(
        md,
        "## Pooled replay calibration\n\n{} runs over {} datasets ({}); forecast: exact p_s,T({t_max} s); \
         outcome: found and back by {t_max} s.\n",
        report.runs,
        names.len(),
        names.join(", ")
    );
    let _ = writeln!(
        md,
        "### Per strategy, pooled over datasets and help locations (criterion |gap| <= {MAX_GAP})\n"
    );
    md.push_str(&table(&report.strategies, false));
    let _ = writeln!(
        md,
        "\nGap criterion met by every strategy: **{}**\n",
        if report.gap_criterion_met {
            "yes"
        } else {
            "no"
        }
    );
    let _ = writeln!(
        md,
        "### Reliability over all runs ({BINS} bins of the exact forecast; judged with >= {MIN_BIN_RUNS} runs)\n"
    );
    reliability_md(&mut md, &report.reliability, judged, covered, robust);
    let fmt = |v: Option<f64>| v.map_or_else(|| "–".into(), |v| format!("{v:.3}"));
    let _ = writeln!(
        md,
        "\nBrier score over all runs: exact {}, own engine {}\n",
        fmt(report.brier_exact),
        fmt(report.brier_own)
    );
    if let Some(sub) = &report.observed_only {
        let _ = writeln!(
            md,
            "### Only places in cells the found layer observed for waiting ({} runs; left out: {})\n",
            sub.runs,
            if sub.places_left_out.is_empty() {
                "none".to_string()
            } else {
                sub.places_left_out.join(", ")
            }
        );
        md.push_str(&table(&sub.strategies, false));
        let _ = writeln!(
            md,
            "\nGap criterion met by every strategy: **{}**\n",
            if sub.gap_criterion_met { "yes" } else { "no" }
        );
        reliability_md(
            &mut md,
            &sub.reliability,
            sub.judged_bins,
            sub.covered_bins,
            sub.covered_bins_cluster_robust,
        );
        md.push('\n');
    }
    let _ = writeln!(md, "### Per dataset and strategy\n");
    md.push_str(&table(&report.per_dataset, true));
    print!("{md}");

    let json = serde_json::to_string_pretty(&report)? + "\n";
    std::fs::write(&out, json).with_context(|| format!("{}: cannot write", out.display()))?;
    let md_path = out.with_extension("md");
    std::fs::write(&md_path, &md)
        .with_context(|| format!("{}: cannot write", md_path.display()))?;
    Ok(())
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
    }
}
