//! `grasp scene-stats`: the distributions of a real data set's scenes and grasps beside those of
//! the synthetic generator (grasp sizes, grasps per image, object area, camera distance and
//! pitch, brightness), as JSON and side-by-side histograms.
use anyhow::Context;
use grasp_dataset::scene_stats::{scene_stats, SceneStats};
use grasp_dataset::synth::{SynthConfig, SynthDataset};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub data: super::dataset_args::DatasetArgs,
    /// Synthetic scenes to measure beside the data set (rendered in memory; 0 = none).
    #[arg(long, value_name = "N", default_value_t = 64)]
    pub synthetic: usize,
    /// Seed of the synthetic scenes.
    #[arg(long, default_value_t = 0)]
    pub synthetic_seed: u64,
    /// Objects per synthetic scene, `N` or `MIN-MAX`.
    #[arg(long, value_name = "N|MIN-MAX", default_value = "1")]
    pub synthetic_objects: String,
    /// Write one histogram PNG per distribution into this folder.
    #[arg(long, value_name = "DIR")]
    pub plot_dir: Option<PathBuf>,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// The range drawn for each distribution (fixed, so that plots of different runs compare).
fn plot_range(name: &str) -> (f64, f64) {
    match name {
        "opening_px" => (0.0, 160.0),
        "jaw_px" => (0.0, 80.0),
        "jaw_over_opening" => (0.0, 2.0),
        "grasps_per_image" => (0.0, 40.0),
        "centre_offset_px" => (0.0, 100.0),
        "object_area_frac" => (0.0, 0.1),
        "depth_centre_m" => (0.5, 1.5),
        "depth_slope_m_per_100px" => (-0.3, 0.1),
        _ => (0.0, 255.0),
    }
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let real = scene_stats(args.data.open()?.as_ref())
        .with_context(|| format!("measuring {}", args.data.path.display()))?;
    let synth = if args.synthetic > 0 {
        let (lo, hi) = super::train::parse_range(&args.synthetic_objects)
            .with_context(|| format!("--synthetic-objects {:?}", args.synthetic_objects))?;
        let cfg = SynthConfig {
            count: args.synthetic,
            seed: args.synthetic_seed,
            min_objects: lo,
            max_objects: hi,
            ..SynthConfig::default()
        };
        Some(scene_stats(&SynthDataset::new(cfg)?)?)
    } else {
        None
    };
    if let Some(dir) = &args.plot_dir {
        plot(dir, &args, &real, synth.as_ref())?;
    }
    if args.json {
        let doc = serde_json::json!({ "data": args.data.path, "real": real, "synthetic": synth });
        println!("{}", serde_json::to_string_pretty(&doc)?);
        return Ok(());
    }
    println!("{:<26} {:>34} {:>34}", "quantiles 5/25/50/75/95 %", args.data.format.to_string(), "synthetic");
    let q = |s: Option<&SceneStats>, k: &str| {
        s.and_then(|s| s.distributions.get(k)).map_or("-".to_string(), |d| {
            d.quantiles.iter().map(|v| format!("{v:.3}")).collect::<Vec<_>>().join(" ")
        })
    };
    for (k, _) in SceneStats::DESCRIPTIONS {
        println!("{k:<26} {:>34} {:>34}", q(Some(&real), k), q(synth.as_ref(), k));
    }
    Ok(())
}

fn plot(
    dir: &std::path::Path,
    args: &Args,
    real: &SceneStats,
    synth: Option<&SceneStats>,
) -> anyhow::Result<()> {
    for (k, desc) in SceneStats::DESCRIPTIONS {
        let range = plot_range(k);
        let mut series = Vec::new();
        if let Some(d) = real.distributions.get(k) {
            series.push((
                format!("{} ({} images)", args.data.format, real.images),
                d.histogram(range.0, range.1, 16),
            ));
        }
        if let Some(d) = synth.and_then(|s| s.distributions.get(k)) {
            series
                .push((format!("synthetic ({} scenes)", args.synthetic), d.histogram(range.0, range.1, 16)));
        }
        let path = dir.join(format!("{}_{k}.png", args.data.format));
        grasp_train::plots::histograms_plot(&path, desc, k, range, &series)?;
    }
    Ok(())
}
