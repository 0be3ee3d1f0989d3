//! Encodes the labels of a Cornell sample: reads `pcdXXXXcpos.txt` (4 corner lines `x y` per
//! rectangle), renders the Gaussian-guided maps at three scales, and decodes the full-scale maps
//! back into grasps.
//!
//! `cargo run -p grasp-labels --example encode_cornell [-- CPOS_FILE [SIZE]]`; without a file it
//! reads `pcd0100cpos.txt` of the shared Cornell samples (`$GRASP_SHARED` or `../shared`).
use grasp_core::{GraspRect, Point};
use grasp_labels::{decode, encode, DecodeConfig, EncodeConfig, LabelMode};
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let path = args.next().map(PathBuf::from).unwrap_or_else(|| {
        let shared = std::env::var_os("GRASP_SHARED")
            .map(PathBuf::from)
            .unwrap_or_else(|| PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared")));
        shared.join("datasets/cornell/01/pcd0100cpos.txt")
    });
    let size: usize = args.next().map(|s| s.parse()).transpose()?.unwrap_or(480);
    let rects = read_cornell_rects(&path)?;
    println!("{}: {} rectangles", path.display(), rects.len());

    let cfg = EncodeConfig::new(size, LabelMode::Ggt);
    let maps = encode(&rects, &cfg);
    for (s, m) in maps.scales.iter().enumerate() {
        let labelled = m.quality.iter().filter(|&&q| q > 0.0).count();
        let peak = m.quality.iter().copied().fold(0f32, f32::max);
        println!(
            "scale {s}: {}x{} px, {labelled} labelled pixels, peak quality {peak:.3}",
            m.quality.nrows(),
            m.quality.ncols()
        );
    }
    let full = &maps.scales[0];
    let dcfg = DecodeConfig { top_n: 3, ..DecodeConfig::for_encoding(&cfg) };
    for g in decode(full.quality.view(), full.angle.view(), full.width.view(), &dcfg) {
        let r = g.rect;
        println!(
            "decoded: centre ({:.1}, {:.1}), {:.1} degrees, length {:.1} px, quality {:.3}",
            r.x,
            r.y,
            r.theta.to_degrees(),
            r.length_px,
            g.quality
        );
    }
    Ok(())
}

/// The Cornell label format without grasp-dataset (which this crate does not depend on): pairs
/// of numbers, four per rectangle; rectangles with NaN corners are skipped as the loader does.
fn read_cornell_rects(path: &std::path::Path) -> Result<Vec<GraspRect>, Box<dyn std::error::Error>> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut points = Vec::new();
    for (i, line) in text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty()) {
        let nums: Vec<f64> =
            line.split_whitespace().map(str::parse).collect::<Result<_, _>>().map_err(|e| {
                format!("{}, line {}: expected two numbers `x y`: {e}", path.display(), i + 1)
            })?;
        match nums.as_slice() {
            [x, y] => points.push(Point::new(*x, *y)),
            _ => return Err(format!("{}, line {}: expected two numbers `x y`", path.display(), i + 1).into()),
        }
    }
    Ok(points
        .chunks_exact(4)
        .filter(|c| c.iter().all(|p| p.x.is_finite() && p.y.is_finite()))
        .map(|c| GraspRect::from_corners(&[c[0], c[1], c[2], c[3]]))
        .collect())
}
