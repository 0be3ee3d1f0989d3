//! `grasp encode-labels`: one sample's training labels as `.npy` maps, `rects.json` and PNGs.
//!
//! The sample goes through the test-time crop (`CropConfig::for_format`: image centre; Cornell
//! 1:1, Jacquard's whole image resized to `--size`), and its positive rectangles, in crop pixels,
//! are rendered with `grasp_labels::encode`. Files in `--out`: `quality.npy` (S x S), `angle.npy`
//! (K x S x S), `width.npy` (S x S) and the same for S/2 and S/4 with suffixes `_s2`, `_s4`, all
//! little-endian f32; `rects.json` (the rectangles rendered, full-scale crop pixels);
//! `quality.png`, `angle.png` (hue = arg-max class, brightness = its value), `width.png`.
use anyhow::{bail, Context};
use grasp_core::GraspRect;
use grasp_dataset::{test_crop, CropConfig};
use grasp_labels::{encode, EncodeConfig, LabelMode};
use ndarray::{Array2, Array3};
use ndarray_npy::WriteNpyExt;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub data: super::dataset_args::DatasetArgs,
    /// Sample id (Cornell `pcd0100`, Jacquard `<view>_<objectid>`).
    #[arg(long)]
    pub sample: String,
    /// Side S of the network input and full-scale maps, pixels.
    #[arg(long, default_value_t = 224)]
    pub size: usize,
    /// Quality encoding: ggt (this paper), binary (GG-CNN) or gauss2d.
    #[arg(long, default_value = "ggt")]
    pub mode: LabelMode,
    /// Output folder (created if missing).
    #[arg(long)]
    pub out: PathBuf,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    if args.size < 4 {
        bail!("--size {} is too small: expected at least 4 (three scales down to S/4)", args.size);
    }
    let ds = args.data.open()?;
    let index = args.data.find(ds.as_ref(), &args.sample)?;
    let sample = ds.get(index)?;
    let crop = test_crop(&sample, &CropConfig::for_format(args.data.format, args.size));
    let rects: Vec<GraspRect> = crop.positives.iter().copied().filter(GraspRect::is_finite).collect();

    let cfg = EncodeConfig::new(args.size, args.mode);
    let maps = encode(&rects, &cfg);

    std::fs::create_dir_all(&args.out).with_context(|| format!("cannot create {}", args.out.display()))?;
    let mut written = Vec::new();
    for (s, m) in maps.scales.iter().enumerate() {
        let suffix = if s == 0 { String::new() } else { format!("_s{}", 1usize << s) };
        written.push(write_npy2(&args.out, &format!("quality{suffix}.npy"), &m.quality)?);
        written.push(write_npy3(&args.out, &format!("angle{suffix}.npy"), &m.angle)?);
        written.push(write_npy2(&args.out, &format!("width{suffix}.npy"), &m.width)?);
    }
    let json = serde_json::to_vec_pretty(&rects)?;
    written.push(write_atomic(&args.out, "rects.json", |w| Ok(w.write_all(&json)?))?);

    let full = &maps.scales[0];
    let gray = |a: &Array2<u8>| {
        image::GrayImage::from_raw(a.ncols() as u32, a.nrows() as u32, a.iter().copied().collect())
            .expect("buffer matches the image size")
    };
    let quality = gray(&grasp_labels::visual::gray(full.quality.view()));
    let width = gray(&grasp_labels::visual::gray(full.width.view()));
    let angle = grasp_labels::visual::angle_rgb(full.angle.view());
    let (h, w) = (angle.shape()[0] as u32, angle.shape()[1] as u32);
    let angle = image::RgbImage::from_raw(w, h, angle.into_raw_vec_and_offset().0).expect("H x W x 3 buffer");
    written.push(write_png(&args.out, "quality.png", &image::DynamicImage::ImageLuma8(quality))?);
    written.push(write_png(&args.out, "angle.png", &image::DynamicImage::ImageRgb8(angle))?);
    written.push(write_png(&args.out, "width.png", &image::DynamicImage::ImageLuma8(width))?);

    println!(
        "{} {}: {} positive rectangle(s) in the {} px crop, {} labels, {} files in {}",
        args.data.format,
        crop.id,
        rects.len(),
        args.size,
        args.mode,
        written.len(),
        args.out.display()
    );
    Ok(())
}

fn write_npy2(dir: &Path, name: &str, a: &Array2<f32>) -> anyhow::Result<PathBuf> {
    write_atomic(dir, name, |w| Ok(a.write_npy(w)?))
}

fn write_npy3(dir: &Path, name: &str, a: &Array3<f32>) -> anyhow::Result<PathBuf> {
    write_atomic(dir, name, |w| Ok(a.write_npy(w)?))
}

fn write_png(dir: &Path, name: &str, img: &image::DynamicImage) -> anyhow::Result<PathBuf> {
    write_atomic(dir, name, |w| Ok(img.write_to(w, image::ImageFormat::Png)?))
}

/// Writes `dir/name` atomically ([`grasp_core::atomic`]).
fn write_atomic(
    dir: &Path,
    name: &str,
    fill: impl FnOnce(&mut BufWriter<File>) -> anyhow::Result<()>,
) -> anyhow::Result<PathBuf> {
    let path = dir.join(name);
    grasp_core::atomic::write_buffered(&path, fill)
        .with_context(|| format!("cannot write {}", path.display()))?;
    Ok(path)
}
