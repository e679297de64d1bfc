//! The output files of a plan (`plan`, and each plan of `demo`).

use std::path::Path;

use anyhow::{Context, Result};
use person_search_core::planner::Plan;
use person_search_io::atomic::write_atomic_all;
use person_search_io::bt_xml::{ExportOptions, export, facing_yaws, write_tree};
use person_search_io::plan_file::{InputsJson, plan_json};
use person_search_report::plan_svg::{PlanPictureOptions, plan_picture};
use person_search_sbt::Engine;
use person_search_sim::files::config::Config;
use person_search_sim::files::trials_file::method_name;

use crate::output::json_text;
use crate::shared::world::World;

/// The three output files of a plan, rendered in memory (written only once all succeed).
pub struct PlanFiles {
    /// tree.xml
    pub xml: Vec<u8>,
    /// plan.json
    pub json: String,
    /// plan.svg
    pub svg: String,
    /// The strategy's prediction at t_max and its mean time to success.
    pub headline: (f64, Option<f64>, f64),
}

impl PlanFiles {
    /// Renders the files of `plan` made in `world` with `config`; `inputs` is the provenance
    /// written into plan.json.
    pub fn render(plan: &Plan, world: &World, config: &Config, inputs: InputsJson) -> Result<Self> {
        let (prediction, exact) = plan.predictions().context("analysing the chosen tree")?;
        let engine = Engine::from(plan.strategy.engine());
        let p_tmax = prediction.curves.final_success();
        let headline = (
            p_tmax,
            prediction.mean_time_to_success(),
            exact.curves.final_success(),
        );
        let t_max = config.planner.actions.t_max;
        let comment = format!(
            "person-search plan: strategy {}, time bin {}, help location ({:.3}, {:.3}); \
             predicted p_s,T({t_max} s) = {p_tmax:.4} ({}), exact {:.4}",
            plan.strategy.id(),
            plan.bin,
            plan.help.x,
            plan.help.y,
            engine.name(),
            headline.2
        );
        let export_options = ExportOptions {
            frame_id: config.map.frame_id.clone(),
            wait_yaws: facing_yaws(
                plan,
                world.rates.field(),
                config.planner.actions.detection_radius,
            ),
        };
        let xml = write_tree(&export(plan, &export_options), Some(&comment));
        let parameters = serde_json::to_value(&config.planner)?;
        let json = json_text(&plan_json(plan, &prediction, &exact, parameters, inputs))?;
        let title = format!(
            "{} from {}, {}: p_s,T({t_max} s) = {p_tmax:.3} ({}), exact {:.3}",
            method_name(plan.strategy),
            plan.actions.places[0].id,
            bin_text(world.model.bins(), plan.bin),
            engine.name(),
            headline.2
        );
        let svg = plan_picture(
            &world.map.grid,
            world.rates.field(),
            &world.observed(),
            plan,
            &PlanPictureOptions {
                title,
                detection_radius: config.planner.actions.detection_radius,
                label: method_name(plan.strategy).to_string(),
                ..PlanPictureOptions::default()
            },
        );
        Ok(Self {
            xml,
            json,
            svg,
            headline,
        })
    }

    /// The names of the files [`PlanFiles::write`] writes.
    pub const NAMES: [&'static str; 3] = ["tree.xml", "plan.json", "plan.svg"];

    /// Writes the files into `dir` (each atomically, the three at once).
    pub fn write(&self, dir: &Path) -> Result<()> {
        let [xml, json, svg] = Self::NAMES.map(|name| dir.join(name));
        write_atomic_all(&[
            (&xml, &self.xml),
            (&json, self.json.as_bytes()),
            (&svg, self.svg.as_bytes()),
        ])?;
        Ok(())
    }
}

/// A model's time bin in words: "whole-day model" for a model with one bin (so that bin 0 does
/// not read as midnight), else the bin's span of the day, e.g. "09:00–10:00 (bin 9)".
pub fn bin_text(bins: &person_search_core::model::TimeBins, bin: usize) -> String {
    if bins.count() == 1 {
        return "whole-day model".to_string();
    }
    let hhmm = |t: f64| {
        let m = (t / 60.0).round() as u64;
        format!("{:02}:{:02}", (m / 60) % 24, m % 60)
    };
    let start = bin as f64 * bins.bin_length();
    if (bins.period() - 86_400.0).abs() < 1e-9 {
        format!(
            "{}–{} (bin {bin})",
            hhmm(start),
            hhmm(start + bins.bin_length())
        )
    } else {
        format!("bin {bin} ({start} s to {} s)", start + bins.bin_length())
    }
}
