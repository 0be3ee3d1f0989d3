//! Reads one sample of a Cornell or Jacquard folder and prints what the loader gives.
//!
//! `cargo run -p grasp-dataset --example read_sample [-- cornell|jacquard FOLDER [SAMPLE_ID]]`;
//! without arguments, the first shared Cornell sample (`$GRASP_SHARED` or `../shared`).
use grasp_dataset::{open, DatasetFormat};
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let shared = || {
        std::env::var_os("GRASP_SHARED")
            .map(PathBuf::from)
            .unwrap_or_else(|| PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared")))
    };
    let (format, folder): (DatasetFormat, PathBuf) = match args.as_slice() {
        [] => (DatasetFormat::Cornell, shared().join("datasets/cornell")),
        [f, dir, ..] => (f.parse()?, PathBuf::from(dir)),
        _ => return Err("usage: read_sample [cornell|jacquard FOLDER [SAMPLE_ID]]".into()),
    };
    let ds = open(format, &folder)?;
    let index = match args.get(2) {
        Some(id) => ds.find(id).ok_or_else(|| format!("{}: no sample {id}", folder.display()))?,
        None => 0,
    };
    let s = ds.get(index)?;
    let (lo, hi) = s.depth.iter().fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &d| (a.min(d), b.max(d)));
    println!(
        "{} samples in {}; sample {index}: {} (object {})",
        ds.len(),
        folder.display(),
        s.id,
        s.object_id
    );
    println!(
        "rgb {:?}, depth {:?} from {lo:.3} m to {hi:.3} m, mask: {}",
        s.rgb.dim(),
        s.depth.dim(),
        s.mask.is_some()
    );
    println!("{} positive and {} negative rectangles", s.positives.len(), s.negatives.len());
    for r in s.positives.iter().take(3) {
        println!(
            "  centre ({:.1}, {:.1}), {:.1} degrees, {:.1} x {:.1} px",
            r.x,
            r.y,
            r.theta.to_degrees(),
            r.length_px,
            r.jaw_px
        );
    }
    Ok(())
}
