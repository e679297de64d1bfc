//! `person-search import`: the public datasets → the track CSV (ETH/UCY, Edinburgh) or a model
//! (the ATC rate grid).

use std::path::{Path, PathBuf};

use anyhow::{Result, bail};
use clap::{Args, Subcommand};
use person_search_io::atomic::create_dir;
use person_search_io::import::{
    AtcOptions, EdinburghOptions, ObsmatOptions, atc_model, read_atc_grid, read_edinburgh,
    read_obsmat,
};
use person_search_io::logs::write_tracks;
use person_search_io::map::load_map;
use person_search_io::model_file::{ModelMeta, write_model};

/// `person-search import ...`
#[derive(Debug, Subcommand)]
pub enum ImportCommand {
    /// ETH/UCY `obsmat.txt` (or its scene folder) → DIR/tracks.csv (metres, seconds).
    EthUcy(EthUcyArgs),
    /// Edinburgh Informatics Forum `tracks.*.txt` → DIR/tracks.csv (metres, y up, seconds).
    Edinburgh(EdinburghArgs),
    /// ATC rate grid CSV `x1,x2,t,y` (people per hour per 0.5 m cell) → DIR/model.json.
    AtcGrid(AtcGridArgs),
}

/// `person-search import eth-ucy`
#[derive(Debug, Args)]
pub struct EthUcyArgs {
    /// `obsmat.txt`, or the scene folder holding it.
    pub input: PathBuf,
    /// Output folder (created if needed).
    #[arg(long)]
    pub out: PathBuf,
    /// Video frames per second (t = frame / fps). Default: inferred from the frame step
    /// (step / 0.4 s: 15 for eth, 25 for the others).
    #[arg(long)]
    pub fps: Option<f64>,
}

/// `person-search import edinburgh`
#[derive(Debug, Args)]
pub struct EdinburghArgs {
    /// A `tracks.*.txt` file.
    pub input: PathBuf,
    /// Output folder (created if needed).
    #[arg(long)]
    pub out: PathBuf,
    /// Frames per second (t = frame / fps).
    #[arg(long, default_value_t = 9.0)]
    pub fps: f64,
    /// Metres per pixel.
    #[arg(long, default_value_t = 0.0247)]
    pub pixel_size: f64,
    /// Image height in pixels (y is flipped: y_m = (height − y_px) · pixel size).
    #[arg(long, default_value_t = 480.0)]
    pub image_height: f64,
}

/// `person-search import atc-grid`
#[derive(Debug, Args)]
pub struct AtcGridArgs {
    /// The rate grid CSV (`grid_atc_50cm_60min_*_xy.csv`).
    pub input: PathBuf,
    /// The ATC map YAML (the model's grid covers it, 0.5 m cells aligned with its origin).
    #[arg(long)]
    pub map: PathBuf,
    /// Output folder (created if needed).
    #[arg(long)]
    pub out: PathBuf,
    /// Seconds of observation assumed behind each listed (cell, hour).
    #[arg(long, default_value_t = 3600.0)]
    pub exposure: f64,
}

/// Runs `import`.
pub fn run(cmd: &ImportCommand) -> Result<()> {
    match cmd {
        ImportCommand::EthUcy(a) => {
            let input = if a.input.is_dir() {
                a.input.join("obsmat.txt")
            } else {
                a.input.clone()
            };
            let opts = ObsmatOptions {
                fps: a.fps,
                ..ObsmatOptions::default()
            };
            let (points, info) = read_obsmat(&input, &opts)?;
            let out = tracks_out(&a.out)?;
            write_tracks(&out, &points)?;
            crate::outln!(
                "wrote {}: {} points of {} pedestrians, t = frame / {} ({}; frame step {})",
                out.display(),
                points.len(),
                info.pedestrians,
                info.fps,
                if info.fps_inferred {
                    "inferred"
                } else {
                    "given"
                },
                info.frame_step
            );
            print_span(&points)?;
        }
        ImportCommand::Edinburgh(a) => {
            let opts = EdinburghOptions {
                fps: a.fps,
                pixel_size: a.pixel_size,
                image_height: a.image_height,
            };
            let (points, info) = read_edinburgh(&a.input, &opts)?;
            if let Some(n) = info.declared_tracks
                && n != info.tracks
            {
                eprintln!(
                    "warning: {}: the header announces {n} trajectories, the file has {}",
                    a.input.display(),
                    info.tracks
                );
            }
            let out = tracks_out(&a.out)?;
            write_tracks(&out, &points)?;
            crate::outln!(
                "wrote {}: {} points of {} tracks",
                out.display(),
                points.len(),
                info.tracks
            );
            print_span(&points)?;
        }
        ImportCommand::AtcGrid(a) => {
            let map = load_map(&a.map)?;
            let rows = read_atc_grid(&a.input)?;
            let opts = AtcOptions {
                exposure: a.exposure,
                ..AtcOptions::default()
            };
            let model = atc_model(&a.input, &rows, map.grid.geometry(), &opts)?;
            if !(a.out.is_dir()) {
                create_dir(&a.out)?;
            }
            let out = a.out.join("model.json");
            let name = a
                .input
                .file_name()
                .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
            let meta = ModelMeta {
                source: format!(
                    "import atc-grid: {name} (bin k = CSV hour index k; {} s of observation \
                     assumed per listed cell and hour)",
                    a.exposure
                ),
                learning: None,
            };
            write_model(&out, &model, &meta)?;
            let g = model.geometry();
            crate::outln!(
                "wrote {}: {} rows, {} x {} cells of {} m, {} hourly bins",
                out.display(),
                rows.len(),
                g.width(),
                g.height(),
                g.resolution(),
                model.bins().count()
            );
        }
    }
    Ok(())
}

fn tracks_out(dir: &Path) -> Result<PathBuf> {
    if dir.exists() && !dir.is_dir() {
        bail!("--out {}: exists and is not a folder", dir.display());
    }
    create_dir(dir)?;
    Ok(dir.join("tracks.csv"))
}

fn print_span(points: &[person_search_core::model::TrackPoint]) -> Result<()> {
    if let (Some(a), Some(b)) = (points.first(), points.last()) {
        crate::outln!(
            "time:  {:.1} s … {:.1} s ({:.1} min)",
            a.t,
            b.t,
            (b.t - a.t) / 60.0
        );
    }
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in points {
        lo = [lo[0].min(p.x), lo[1].min(p.y)];
        hi = [hi[0].max(p.x), hi[1].max(p.y)];
    }
    crate::outln!(
        "space: x {:.2} … {:.2} m, y {:.2} … {:.2} m",
        lo[0],
        hi[0],
        lo[1],
        hi[1]
    );
    Ok(())
}
