//! `person-search model info|query|render`: inspect a people model file.

use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::{Args, Subcommand};
use person_search_core::grid::Point;
use person_search_core::model::PeopleModel;
use person_search_io::atomic::write_atomic;
use person_search_io::map::load_map;
use person_search_io::model_file::{MODEL_SCHEMA, read_model};
use person_search_report::heatmap::{HeatmapOptions, rate_heatmap};
use serde::Serialize;

use crate::output::json_text;
use crate::shared::world::BinChoice;

/// `person-search model ...`
#[derive(Debug, Subcommand)]
pub enum ModelCommand {
    /// Grid, bins, prior and per-bin summary of a model file.
    Info(ModelInfoArgs),
    /// Rate, variance, α and β of the cell at a point, and the found layer there (a table, or
    /// JSON with --json).
    Query(ModelQueryArgs),
    /// An SVG heat map of one bin's rates over the map.
    Render(ModelRenderArgs),
}

/// `person-search model info`
#[derive(Debug, Args)]
pub struct ModelInfoArgs {
    /// The model file.
    pub model: PathBuf,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// `person-search model query`
#[derive(Debug, Args)]
pub struct ModelQueryArgs {
    /// The model file.
    pub model: PathBuf,
    /// The point `X,Y` in metres (map frame).
    #[arg(long, allow_hyphen_values = true)]
    pub at: String,
    /// The bin (default: every bin, as a list).
    #[command(flatten)]
    pub when: BinChoice,
    /// Print the answer as JSON (schema `person-search/model-query/1`) instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// `person-search model render`
#[derive(Debug, Args)]
pub struct ModelRenderArgs {
    /// The model file.
    pub model: PathBuf,
    /// The map_server YAML file to draw under the rates.
    #[arg(long)]
    pub map: Option<PathBuf>,
    /// The bin (default: the bin with the most observed cells, the earliest on ties).
    #[command(flatten)]
    pub when: BinChoice,
    /// The SVG file to write.
    #[arg(long)]
    pub out: PathBuf,
}

#[derive(Serialize)]
struct BinInfo {
    bin: usize,
    start: String,
    observed_cells: usize,
    observed_cell_seconds: f64,
    max_rate: f64,
    mean_observed_rate: f64,
}

#[derive(Serialize)]
struct Info {
    schema: &'static str,
    model_schema: &'static str,
    file: String,
    source: String,
    width: usize,
    height: usize,
    cell_size: f64,
    origin: [f64; 3],
    bins: usize,
    bin_length: f64,
    period: f64,
    prior_alpha: f64,
    prior_beta: f64,
    max_variance: f64,
    per_bin: Vec<BinInfo>,
}

/// `HH:MM` of a time within the period (or seconds when the period is not a day).
fn clock(model: &PeopleModel, seconds: f64) -> String {
    if model.bins().period() == 86_400.0 {
        let s = seconds.round() as u64;
        format!("{:02}:{:02}", s / 3600, (s % 3600) / 60)
    } else {
        format!("{seconds} s")
    }
}

/// Runs `model info`.
pub fn info(a: &ModelInfoArgs) -> Result<()> {
    let (model, meta) = read_model(&a.model)?;
    let g = model.geometry();
    let b = model.bins();
    let per_bin = (0..b.count())
        .map(|k| {
            let field = model.rate_field(k);
            let observed = model.observed_count(k);
            let sum: f64 = field.rates().iter().sum();
            BinInfo {
                bin: k,
                start: clock(&model, b.bin_start(k)),
                observed_cells: observed,
                observed_cell_seconds: (0..g.len()).map(|c| model.observed_seconds(c, k)).sum(),
                max_rate: field.rates().iter().copied().fold(0.0, f64::max),
                mean_observed_rate: if observed > 0 {
                    sum / observed as f64
                } else {
                    0.0
                },
            }
        })
        .collect();
    let info = Info {
        schema: "person-search/model-info/1",
        model_schema: MODEL_SCHEMA,
        file: a.model.display().to_string(),
        source: meta.source,
        width: g.width(),
        height: g.height(),
        cell_size: g.resolution(),
        origin: g.origin(),
        bins: b.count(),
        bin_length: b.bin_length(),
        period: b.period(),
        prior_alpha: model.params().alpha0,
        prior_beta: model.params().beta0,
        max_variance: model.params().max_variance,
        per_bin,
    };
    if a.json {
        crate::out!("{}", json_text(&info)?);
        return Ok(());
    }
    crate::outln!("model:    {} ({})", info.file, info.model_schema);
    if !info.source.is_empty() {
        crate::outln!("source:   {}", info.source);
    }
    crate::outln!(
        "grid:     {} x {} cells of {} m, origin [{}, {}, {}]",
        info.width,
        info.height,
        info.cell_size,
        info.origin[0],
        info.origin[1],
        info.origin[2]
    );
    crate::outln!(
        "time:     {} bins of {} s in a period of {} s",
        info.bins,
        info.bin_length,
        info.period
    );
    crate::outln!(
        "prior:    Gamma({}, {}); unobserved above variance {:.3e}",
        info.prior_alpha,
        info.prior_beta,
        info.max_variance
    );
    crate::outln!("bin  start     observed cells  observed h  max rate /h  mean rate /h");
    for p in &info.per_bin {
        if p.observed_cell_seconds == 0.0 {
            continue;
        }
        crate::outln!(
            "{:>3}  {:<8}  {:>14}  {:>10.1}  {:>11.3}  {:>12.3}",
            p.bin,
            p.start,
            p.observed_cells,
            p.observed_cell_seconds / 3600.0,
            p.max_rate * 3600.0,
            p.mean_observed_rate * 3600.0
        );
    }
    let empty = info
        .per_bin
        .iter()
        .filter(|p| p.observed_cell_seconds == 0.0)
        .count();
    if empty > 0 {
        crate::outln!("({empty} bins without any observation are not listed)");
    }
    Ok(())
}

#[derive(Serialize)]
struct Query {
    bin: usize,
    bin_start: String,
    rate: f64,
    variance: f64,
    alpha: f64,
    beta: f64,
    observed_seconds: f64,
    observed: bool,
    admissible_rate: f64,
    /// The found-person layer at this cell and bin, when the model has it.
    #[serde(skip_serializing_if = "Option::is_none")]
    found: Option<FoundQuery>,
}

/// `model query`'s found-layer fields (`docs/found-model.md`).
#[derive(Serialize)]
struct FoundQuery {
    /// Seconds the whole detection zone was watched.
    wait_exposure: f64,
    /// Whether that reaches `min_exposure`.
    observed: bool,
    /// Chance that someone findable is there on arrival.
    present: f64,
    /// Posterior of the rate at which someone becomes findable while nobody is: α, β, α/β.
    arrival_alpha: f64,
    arrival_beta: f64,
    arrival_rate: f64,
    /// The spread of the rates over time (squared coefficient of variation).
    time_dispersion: f64,
    /// P(someone found within τ + 60 s of waiting), the posterior predictive; null where the
    /// cell is unobserved (the planner then expects nobody there, whatever the prior says).
    p_found_60s: Option<f64>,
    /// Search hazards per heading 0°, 45°, …, 315° as the planner uses them (posterior means,
    /// per second; a heading not observed takes the cell's nearest observed headings'; null
    /// when no heading of the cell is observed).
    search_rates: Vec<Option<f64>>,
    /// Whether each heading's own passes reach the exposure threshold.
    search_observed: Vec<bool>,
}

#[derive(Serialize)]
struct CellRef {
    index: usize,
    i: usize,
    j: usize,
    centre: [f64; 2],
}

#[derive(Serialize)]
struct QueryOut {
    schema: &'static str,
    x: f64,
    y: f64,
    cell: CellRef,
    #[serde(flatten)]
    one: Option<Query>,
    #[serde(skip_serializing_if = "Option::is_none")]
    bins: Option<Vec<Query>>,
}

fn parse_point(text: &str) -> Result<Point> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if let [x, y] = parts[..]
        && let (Ok(x), Ok(y)) = (x.parse::<f64>(), y.parse::<f64>())
        && x.is_finite()
        && y.is_finite()
    {
        return Ok(Point::new(x, y));
    }
    bail!("--at {text:?} is not a point (expected X,Y in metres, e.g. --at 12.5,3)")
}

/// Runs `model query`.
pub fn query(a: &ModelQueryArgs) -> Result<()> {
    let (model, _) = read_model(&a.model)?;
    let p = parse_point(&a.at)?;
    let g = model.geometry();
    let Some((i, j)) = g.cell_of(p) else {
        let (lo, hi) = g.world_bounds();
        bail!(
            "--at {p} lies outside the model's grid (x {:.2} … {:.2}, y {:.2} … {:.2} m)",
            lo.x,
            hi.x,
            lo.y,
            hi.y
        );
    };
    let cell = g.index(i, j);
    let q = |bin: usize| {
        let post = model.posterior(cell, bin);
        Query {
            bin,
            bin_start: clock(&model, model.bins().bin_start(bin)),
            rate: post.rate,
            variance: post.variance,
            alpha: post.alpha,
            beta: post.beta,
            observed_seconds: post.observed_seconds,
            observed: post.observed,
            admissible_rate: model.admissible_rate(cell, bin),
            found: model.found().map(|layer| {
                let w = layer.wait(cell, bin);
                let tau = layer.params().confirm_time;
                FoundQuery {
                    wait_exposure: w.exposure,
                    observed: w.observed,
                    present: w.present,
                    arrival_alpha: w.alpha,
                    arrival_beta: w.beta,
                    arrival_rate: w.rate(),
                    time_dispersion: w.dispersion,
                    p_found_60s: w.observed.then(|| 1.0 - w.survival(tau + 60.0, tau)),
                    search_rates: (0..8)
                        .map(|d| layer.planned_search(cell, bin, d).map(|s| s.rate()))
                        .collect(),
                    search_observed: (0..8)
                        .map(|d| layer.search(cell, bin, d).observed)
                        .collect(),
                }
            }),
        }
    };
    let c = g.cell_centre(i, j);
    let (one, bins) = match a.when.resolve(&model)? {
        Some(bin) => (Some(q(bin)), None),
        None => (None, Some((0..model.bins().count()).map(q).collect())),
    };
    let out = QueryOut {
        schema: "person-search/model-query/1",
        x: p.x,
        y: p.y,
        cell: CellRef {
            index: cell,
            i,
            j,
            centre: [c.x, c.y],
        },
        one,
        bins,
    };
    if a.json {
        crate::out!("{}", json_text(&out)?);
    } else {
        crate::out!("{}", query_table(&a.model, &out, model.found().is_some()));
    }
    Ok(())
}

/// `model query`'s answer as a table: one row per bin.
fn query_table(file: &std::path::Path, out: &QueryOut, found: bool) -> String {
    use std::fmt::Write as _;
    let c = &out.cell;
    let mut s = format!(
        "{}: the point ({}, {}) lies in cell ({}, {}), centred at ({:.2}, {:.2}) m\n\
         occurrence layer: posterior mean rate (events/s) and its sd, Gamma(α, β), seconds observed\n",
        file.display(),
        out.x,
        out.y,
        c.i,
        c.j,
        c.centre[0],
        c.centre[1]
    );
    if found {
        s.push_str(
            "found layer: seconds the detection zone was watched, whether that is enough (obs), \
             P(someone there on arrival), arrival rate (/s), P(found within τ + 60 s; – where \
             unobserved: the planner expects nobody there)\n",
        );
    }
    let _ = write!(
        s,
        "\n{:>4} {:>5} {:>11} {:>10} {:>7} {:>9} {:>9} {:>4}",
        "bin", "start", "rate", "sd", "α", "β (s)", "seen (s)", "obs"
    );
    if found {
        let _ = write!(
            s,
            " {:>10} {:>4} {:>7} {:>10} {:>8}",
            "watched", "obs", "present", "arrival", "p(60 s)"
        );
    }
    s.push('\n');
    for q in out.one.iter().chain(out.bins.iter().flatten()) {
        let _ = write!(
            s,
            "{:>4} {:>5} {:>11.4e} {:>10.3e} {:>7.2} {:>9.0} {:>9.0} {:>4}",
            q.bin,
            q.bin_start,
            q.rate,
            q.variance.sqrt(),
            q.alpha,
            q.beta,
            q.observed_seconds,
            if q.observed { "yes" } else { "no" }
        );
        if let Some(f) = &q.found {
            // Unobserved: the planner expects nobody there, so no chance is shown.
            let p60 = f
                .p_found_60s
                .map_or_else(|| "–".to_string(), |p| format!("{p:.3}"));
            let _ = write!(
                s,
                " {:>10.0} {:>4} {:>7.3} {:>10.3e} {:>8}",
                f.wait_exposure,
                if f.observed { "yes" } else { "no" },
                f.present,
                f.arrival_rate,
                p60
            );
        }
        s.push('\n');
    }
    s
}

/// Runs `model render`.
pub fn render(a: &ModelRenderArgs) -> Result<()> {
    let mut inputs: Vec<(&str, &std::path::Path)> = vec![("MODEL", &a.model)];
    inputs.extend(a.map.as_deref().map(|p| ("--map", p)));
    crate::shared::paths::check_out_is_not_input("--out", &a.out, &inputs)?;
    let (model, _) = read_model(&a.model)?;
    let map = a.map.as_deref().map(load_map).transpose()?;
    if let (Some(m), Some(path)) = (&map, a.map.as_deref()) {
        let (a0, a1) = m.grid.geometry().world_bounds();
        let (b0, b1) = model.geometry().world_bounds();
        if a1.x <= b0.x || b1.x <= a0.x || a1.y <= b0.y || b1.y <= a0.y {
            bail!(
                "--map {}: spans {a0}–{a1}, the model {} spans {b0}–{b1}: they do not overlap \
                 (expected the map the model was learned on)",
                path.display(),
                a.model.display()
            );
        }
    }
    let bin = a.when.resolve_or_busiest(&model)?;
    let b = model.bins();
    let title = format!(
        "people rate, bin {bin} ({} to {}), {}",
        clock(&model, b.bin_start(bin)),
        clock(&model, b.bin_end(bin)),
        a.model
            .file_name()
            .map_or_else(String::new, |n| n.to_string_lossy().into_owned())
    );
    let svg = rate_heatmap(
        map.as_ref().map(|m| &m.grid),
        &model,
        bin,
        &HeatmapOptions {
            title,
            ..HeatmapOptions::default()
        },
    );
    write_atomic(&a.out, svg.as_bytes())?;
    crate::outln!(
        "wrote {} (bin {bin}, {} observed cells)",
        a.out.display(),
        model.observed_count(bin)
    );
    Ok(())
}
