//! `grasp synth`: writes a synthetic table-top data set in the Cornell layout.
use grasp_dataset::synth::{generate, SynthConfig};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Output folder (created if needed).
    #[arg(long)]
    pub out: PathBuf,
    /// Number of images.
    #[arg(long, default_value_t = 200)]
    pub count: usize,
    /// Random seed: the same seed gives the same images.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Image width in pixels (height = 3/4 of it, 640 x 480 like Cornell).
    #[arg(long, default_value_t = 640)]
    pub size: usize,
    #[arg(long, default_value_t = 1)]
    pub min_objects: usize,
    #[arg(long, default_value_t = 4)]
    pub max_objects: usize,
    /// Camera looking straight down from 0.55-0.68 m instead of Cornell's oblique view at ~1.1 m.
    #[arg(long)]
    pub top_down: bool,
    /// A finite table with the floor beyond its edges and, in half the scenes, a wall behind it
    /// (default: an endless table). The objects, camera and light stay those of the same seed.
    #[arg(long)]
    pub backdrop: bool,
    /// Also write the point clouds pcdXXXX.txt (large).
    #[arg(long)]
    pub write_pcd: bool,
    /// Print the summary as one JSON object.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let base = if args.top_down { SynthConfig::top_down() } else { SynthConfig::default() };
    let cfg = SynthConfig {
        count: args.count,
        seed: args.seed,
        size_px: args.size,
        min_objects: args.min_objects,
        max_objects: args.max_objects,
        write_pcd: args.write_pcd,
        backdrop: args.backdrop,
        ..base
    };
    let started = std::time::Instant::now();
    let s = generate(&args.out, &cfg)?;
    if args.json {
        println!("{}", serde_json::to_string(&s)?);
    } else {
        println!(
            "wrote {} images ({} objects, {} positive and {} negative grasps) to {} in {:.1} s",
            s.images,
            s.objects,
            s.positive_grasps,
            s.negative_grasps,
            s.path,
            started.elapsed().as_secs_f64()
        );
    }
    Ok(())
}
