//! `person-search import`: the public datasets → the track CSV (ETH/UCY, Edinburgh) or a model
//! (the ATC rate grid); a robot's ROS bag → poses, tracks and map.

use std::path::{Path, PathBuf};

use anyhow::{Result, bail};
use clap::{Args, Subcommand};
use person_search_io::atomic::create_dir;
use person_search_io::import::{
    AtcOptions, EdinburghOptions, ObsmatOptions, atc_model, read_atc_grid, read_edinburgh,
    read_obsmat,
};
use person_search_io::logs::{write_poses, write_tracks};
use person_search_io::map::{load_map, write_map};
use person_search_io::model_file::{ModelMeta, write_model};
use person_search_io::rosbag::{ImportOptions, import_bag};

/// `person-search import ...`
#[derive(Debug, Subcommand)]
pub enum ImportCommand {
    /// ETH/UCY `obsmat.txt` (or its scene folder) → DIR/tracks.csv (metres, seconds).
    EthUcy(EthUcyArgs),
    /// Edinburgh Informatics Forum `tracks.*.txt` → DIR/tracks.csv (metres, y up, seconds).
    Edinburgh(EdinburghArgs),
    /// ATC rate grid CSV `x1,x2,t,y` (people per hour per 0.5 m cell) → DIR/model.json.
    AtcGrid(AtcGridArgs),
    /// A robot's ROS bag (ROS 2 MCAP or sqlite3, ROS 1 `.bag`) → DIR/poses.csv, DIR/tracks.csv
    /// and, when it holds an OccupancyGrid, DIR/map.yaml + DIR/map.pgm.
    Rosbag(RosbagArgs),
}

/// `person-search import rosbag`
#[derive(Debug, Args)]
pub struct RosbagArgs {
    /// The bag: a `.mcap`, `.db3` or `.bag` file, or a ROS 2 bag folder (with metadata.yaml).
    pub bag: PathBuf,
    /// Output folder (created if needed).
    #[arg(long)]
    pub out: PathBuf,
    /// The nav_msgs/OccupancyGrid topic (default: found by type).
    #[arg(long)]
    pub map_topic: Option<String>,
    /// The robot pose topic: PoseWithCovarianceStamped (amcl), Odometry, or /tf for poses from
    /// tf (default: found by type, in that order).
    #[arg(long)]
    pub pose_topic: Option<String>,
    /// The people topic: spencer TrackedPersons, people_msgs People or PoseArray (default:
    /// found by type, in that order).
    #[arg(long)]
    pub people_topic: Option<String>,
    /// The map frame poses and people are put in.
    #[arg(long, default_value = "map")]
    pub frame: String,
    /// The robot's frame when poses come from tf (default: base_link, else base_footprint).
    #[arg(long)]
    pub robot_frame: Option<String>,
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
    #[arg(long, allow_negative_numbers = true)]
    pub fps: Option<f64>,
    /// Put the tracks into a map's frame: `DX,DY[,YAW]`, the dataset frame's pose in the map
    /// (x' = DX + cos YAW · x − sin YAW · y, y' = DY + sin YAW · x + cos YAW · y; metres,
    /// radians).
    #[arg(long, allow_hyphen_values = true)]
    pub transform: Option<String>,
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
    #[arg(long, default_value_t = 9.0, allow_negative_numbers = true)]
    pub fps: f64,
    /// Metres per pixel.
    #[arg(long, default_value_t = 0.0247, allow_negative_numbers = true)]
    pub pixel_size: f64,
    /// Image height in pixels (y is flipped: y_m = (height − y_px) · pixel size).
    #[arg(long, default_value_t = 480.0, allow_negative_numbers = true)]
    pub image_height: f64,
    /// Put the tracks into a map's frame: `DX,DY[,YAW]`, the dataset frame's pose in the map
    /// (as for eth-ucy).
    #[arg(long, allow_hyphen_values = true)]
    pub transform: Option<String>,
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
    #[arg(long, default_value_t = 3600.0, allow_negative_numbers = true)]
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
            let transform = a.transform.as_deref().map(parse_transform).transpose()?;
            let (mut points, info) = read_obsmat(&input, &opts)?;
            apply_transform(&mut points, transform)?;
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
            let transform = a.transform.as_deref().map(parse_transform).transpose()?;
            let (mut points, info) = read_edinburgh(&a.input, &opts)?;
            apply_transform(&mut points, transform)?;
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
        ImportCommand::Rosbag(a) => rosbag(a)?,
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

fn rosbag(a: &RosbagArgs) -> Result<()> {
    let opts = ImportOptions {
        map_topic: a.map_topic.clone(),
        pose_topic: a.pose_topic.clone(),
        people_topic: a.people_topic.clone(),
        frame: a.frame.clone(),
        robot_frame: a.robot_frame.clone(),
    };
    // indicatif draws nothing when stderr is not a terminal.
    let bar = indicatif::ProgressBar::new(0);
    if crate::output::quiet() {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "reading the bag [{bar:40}] {percent}% ({eta} left)",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let result = import_bag(&a.bag, &opts, &mut |done, total| {
        if bar.length() != Some(total) {
            bar.set_length(total);
        }
        bar.set_position(done);
    });
    bar.finish_and_clear();
    let bag = result?;
    crate::outln!("bag: {} ({})", a.bag.display(), bag.storage);
    for n in &bag.notes {
        crate::outln!("{n}");
    }
    for w in &bag.warnings {
        eprintln!("warning: {}: {w}", a.bag.display());
    }
    let tracks = tracks_out(&a.out)?;
    let poses = a.out.join("poses.csv");
    write_poses(&poses, &bag.poses)?;
    write_tracks(&tracks, &bag.tracks)?;
    crate::outln!("wrote {}: {} poses", poses.display(), bag.poses.len());
    let ids: std::collections::BTreeSet<u64> = bag.tracks.iter().map(|p| p.track).collect();
    crate::outln!(
        "wrote {}: {} points of {} tracks",
        tracks.display(),
        bag.tracks.len(),
        ids.len()
    );
    if let Some(map) = &bag.map {
        let yaml = write_map(&a.out, "map", map)?;
        let g = map.geometry();
        crate::outln!(
            "wrote {}: {} x {} cells of {} m",
            yaml.display(),
            g.width(),
            g.height(),
            g.resolution()
        );
    }
    print_span(&bag.tracks)?;
    Ok(())
}

/// `--transform DX,DY[,YAW]`.
fn parse_transform(text: &str) -> Result<[f64; 3]> {
    let v: Vec<Option<f64>> = text
        .split(',')
        .map(|p| p.trim().parse::<f64>().ok().filter(|v| v.is_finite()))
        .collect();
    match v[..] {
        [Some(dx), Some(dy)] => Ok([dx, dy, 0.0]),
        [Some(dx), Some(dy), Some(yaw)] => Ok([dx, dy, yaw]),
        _ => bail!(
            "--transform: expected DX,DY or DX,DY,YAW (finite numbers: metres, metres, \
             radians), got {text:?}"
        ),
    }
}

/// Moves points by the dataset frame's pose in the map (rotation about the dataset's origin,
/// then translation), and says so.
fn apply_transform(
    points: &mut [person_search_core::model::TrackPoint],
    t: Option<[f64; 3]>,
) -> Result<()> {
    let Some([dx, dy, yaw]) = t else {
        return Ok(());
    };
    let (sn, cs) = yaw.sin_cos();
    for p in points.iter_mut() {
        let (x, y) = (p.x, p.y);
        p.x = dx + cs * x - sn * y;
        p.y = dy + sn * x + cs * y;
    }
    crate::outln!(
        "transform: rotated by {yaw} rad about the dataset origin, then moved by ({dx}, {dy}) m"
    );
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
