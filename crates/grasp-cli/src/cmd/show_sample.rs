//! `grasp show-sample`: a sample's image with its ground-truth rectangles drawn, to check the
//! angle convention by eye: jaws red, opening axis blue, the other sides green, negatives magenta.
use grasp_core::Point;
use grasp_dataset::draw::{draw_grasp, draw_line, draw_negative};
use grasp_dataset::{test_crop, CropConfig, CropMode};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub data: super::dataset_args::DatasetArgs,
    /// Sample id (e.g. pcd0100, 0_1a9fa4c269cfcc1b738e43095496b061) or index.
    #[arg(long)]
    pub sample: String,
    /// Output PNG.
    #[arg(long)]
    pub out: PathBuf,
    /// Draw the negative rectangles too (magenta).
    #[arg(long)]
    pub negatives: bool,
    /// Outline the test-time crop window of this mode (image-centre, object-from-depth,
    /// label-centred) in yellow.
    #[arg(long)]
    pub crop: Option<CropMode>,
    /// Crop output size for --crop.
    #[arg(long, default_value_t = 224)]
    pub crop_size: usize,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let ds = args.data.open()?;
    let index = args.data.find(ds.as_ref(), &args.sample)?;
    let s = ds.get(index)?;
    let mut img = s.rgb.clone();
    if args.negatives {
        for r in &s.negatives {
            draw_negative(&mut img, r);
        }
    }
    for r in &s.positives {
        draw_grasp(&mut img, r);
    }
    if let Some(mode) = args.crop {
        let cfg = CropConfig { mode, ..CropConfig::for_format(args.data.format, args.crop_size) };
        cfg.validate()?;
        let c = test_crop(&s, &cfg);
        let e = args.crop_size as f64 - 0.5;
        let corners = [(-0.5, -0.5), (e, -0.5), (e, e), (-0.5, e)]
            .map(|(x, y)| c.transform.to_original(Point::new(x, y)));
        for k in 0..4 {
            draw_line(&mut img, corners[k], corners[(k + 1) % 4], [255, 220, 0], 2);
        }
    }
    grasp_dataset::io::write_rgb_png(&args.out, &img)?;
    println!(
        "wrote {} ({}: {} positive, {} negative rectangles; jaws red, opening axis blue, sides green)",
        args.out.display(),
        s.id,
        s.positives.len(),
        if args.negatives { s.negatives.len() } else { 0 }
    );
    Ok(())
}
