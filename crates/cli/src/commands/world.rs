//! `person-search world demo`: the built-in demo world (a university ground floor, its people
//! and a patrolling robot) and its patrol logs, as `demo` uses them.

use std::path::PathBuf;

use anyhow::Result;
use clap::{Args, Subcommand};
use person_search_sim::files::world::write_demo;
use person_search_sim::world::{DemoParams, DemoStage, RateParams, generate_demo};

/// `person-search world ...`
#[derive(Debug, Subcommand)]
pub enum WorldCommand {
    /// Generate the demo world: a university ground floor (50 m x 25 m) with its truth people
    /// process, and a robot that patrols it for N working days. Writes map.yaml + map.pgm,
    /// truth.json, places.json, poses.csv and tracks.csv. Log times are seconds since 00:00 of
    /// the first day (day k starts at 86400 k).
    Demo(WorldDemoArgs),
}

/// `person-search world demo`
#[derive(Debug, Args)]
pub struct WorldDemoArgs {
    /// Output folder (created if needed).
    #[arg(long, default_value = "person-search-world")]
    pub out: PathBuf,
    /// Working days the robot patrols (8:00-18:00 each; the paper trained on two).
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u16).range(1..=366), allow_negative_numbers = true)]
    pub days: u16,
    /// Seed of the world, the people and the robot (0 to 2^64 - 1).
    #[arg(long, default_value_t = 1, allow_negative_numbers = true)]
    pub seed: u64,
    /// Simulated days behind the expected rates in truth.json (0 leaves them out).
    #[arg(long, default_value_t = 20, value_parser = clap::value_parser!(u16).range(0..=1000), allow_negative_numbers = true)]
    pub rate_days: u16,
}

/// Runs `person-search world ...`.
pub fn run(cmd: &WorldCommand) -> Result<()> {
    match cmd {
        WorldCommand::Demo(a) => demo(a),
    }
}

fn demo(a: &WorldDemoArgs) -> Result<()> {
    let params = DemoParams {
        seed: a.seed,
        days: usize::from(a.days),
        rates: (a.rate_days > 0).then(|| RateParams {
            days: usize::from(a.rate_days),
            ..RateParams::default()
        }),
        ..DemoParams::default()
    };
    let steps = 2 + params.days as u64 + u64::from(a.rate_days > 0);
    let bar = if crate::output::show_progress() {
        let b = indicatif::ProgressBar::new(steps);
        b.set_style(
            indicatif::ProgressStyle::with_template("{msg:32} [{bar:30}] {pos}/{len} ({elapsed})")
                .expect("the template is valid")
                .progress_chars("=> "),
        );
        b
    } else {
        indicatif::ProgressBar::hidden()
    };
    let demo = generate_demo(&params, |stage| match stage {
        DemoStage::World => bar.set_message("building the world"),
        DemoStage::Day { day, days } => {
            bar.inc(1);
            bar.set_message(format!("patrolling day {} of {days}", day + 1));
        }
        DemoStage::Rates { days } => {
            bar.inc(1);
            bar.set_message(format!("expected rates ({days} days)"));
        }
    })?;
    bar.inc(1);
    bar.set_message("writing files");
    let files = write_demo(&a.out, &demo)?;
    bar.finish_and_clear();

    let poses: usize = demo.days.iter().map(|d| d.poses.len()).sum();
    let rows: usize = demo.days.iter().map(|d| d.tracks.len()).sum();
    let ids: u64 = demo.days.iter().map(|d| d.tracks_started).sum();
    let people: usize = demo.days.iter().map(|d| d.people).sum();
    let seen: usize = demo.days.iter().map(|d| d.people_seen).sum();
    let km: f64 = demo.days.iter().map(|d| d.distance_m).sum::<f64>() / 1000.0;
    crate::outln!(
        "demo world (seed {}): {} patrol day(s), 8:00-18:00, times in seconds since 00:00 of day 1",
        a.seed,
        a.days
    );
    crate::outln!("  map       {}", files.map.display());
    crate::outln!("  truth     {}", files.truth.display());
    crate::outln!("  places    {}", files.places.display());
    crate::outln!(
        "  poses     {} ({poses} poses, {km:.1} km driven)",
        files.poses.display()
    );
    crate::outln!(
        "  tracks    {} ({rows} rows, {ids} track ids; {seen} of {people} people seen)",
        files.tracks.display()
    );
    let names: Vec<String> = demo
        .world
        .places()
        .iter()
        .map(|p| format!("{} ({:.2}, {:.2})", p.name, p.x, p.y))
        .collect();
    crate::outln!("  places:   {}", names.join(", "));
    Ok(())
}
