//! The output files of a plan (`plan`, and each plan of `demo`).

use std::path::Path;

use anyhow::{Context, Result};
use person_search_core::planner::Plan;
use person_search_io::atomic::write_atomic;
use person_search_io::bt_xml::{ExportOptions, export, facing_yaws, write_tree};
use person_search_io::plan_file::{InputsJson, plan_json};
use person_search_report::plan_svg::{PlanPictureOptions, plan_picture};
use person_search_sbt::Engine;
use person_search_sim::files::config::Config;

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
            "{} from {} at bin {}: p_s,T({t_max} s) = {p_tmax:.3} ({}), exact {:.3}",
            plan.strategy.id(),
            plan.actions.places[0].id,
            plan.bin,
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

    /// Writes the files into `dir` (each atomically).
    pub fn write(&self, dir: &Path) -> Result<()> {
        write_atomic(&dir.join("tree.xml"), &self.xml)?;
        write_atomic(&dir.join("plan.json"), self.json.as_bytes())?;
        write_atomic(&dir.join("plan.svg"), self.svg.as_bytes())?;
        Ok(())
    }
}
