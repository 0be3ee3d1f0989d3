//! `grasp dataset-stats`: counts of a Cornell or Jacquard folder, read from its label files.
use grasp_dataset::stats;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub data: super::dataset_args::DatasetArgs,
    /// Print one JSON object (images, positive_grasps, negative_grasps, dropped_nan_grasps,
    /// objects, ...) instead of a table.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let s = stats(args.data.format, &args.data.path)?;
    if args.json {
        println!("{}", serde_json::to_string(&s)?);
        return Ok(());
    }
    println!("{} data set at {}", s.format, s.path);
    println!("  images                 {}", s.images);
    println!(
        "  positive grasps        {} ({} distinct across jaw sizes)",
        s.positive_grasps, s.distinct_positive_grasps
    );
    println!("  negative grasps        {}", s.negative_grasps);
    println!("  dropped (NaN) grasps   {}", s.dropped_nan_grasps);
    let note = if s.object_ids_known { "" } else { " (no object map: one per image)" };
    println!("  objects                {}{note}", s.objects);
    if s.images_without_depth_tiff > 0 {
        println!("  depth from point cloud {} images (no d.tiff)", s.images_without_depth_tiff);
    }
    for f in &s.files_with_nan {
        println!("  NaN rectangles in      {f}");
    }
    Ok(())
}
