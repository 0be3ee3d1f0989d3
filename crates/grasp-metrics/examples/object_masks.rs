//! Measures the one depth object mask (`grasp_dataset::object_mask_from_depth`) and the metric's
//! centre-on-object check ([`grasp_metrics::center_on_object`]) on the shared real samples:
//! the mask's IoU with Jacquard's true masks (`*_mask.png`) per scene, for both depth kinds; how
//! often a ground-truth rectangle is flagged as off the object (the check's false alarms on
//! correct grasps), by the check and by the centre pixel alone; and, with `--overlays DIR`, two
//! small mosaics: the Cornell samples with the mask in red, and the Jacquard stereo-depth masks
//! against the true ones.
//!
//! `cargo run --release -p grasp-metrics --example object_masks -- [SHARED] [--overlays docs/masks]`
use grasp_core::GraspRect;
use grasp_dataset::{
    io, mask_iou, object_mask_from_depth, CornellDataset, Dataset, JacquardDataset, JacquardDepth,
    JacquardOptions,
};
use grasp_metrics::center_on_object;
use ndarray::{Array2, Array3};
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut shared = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared"));
    let mut overlays: Option<PathBuf> = None;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        if a == "--overlays" {
            overlays = Some(args.next().ok_or("--overlays needs a folder")?.into());
        } else {
            shared = a.into();
        }
    }
    if let Some(dir) = &overlays {
        std::fs::create_dir_all(dir)?;
    }
    let root = shared.join("datasets");
    let perfect = JacquardDataset::open(&root.join("jacquard"), &JacquardOptions::default())?;
    let stereo =
        JacquardDataset::open(&root.join("jacquard"), &JacquardOptions { depth: JacquardDepth::Stereo })?;
    println!("| Jacquard scene | IoU, perfect depth | IoU, stereo depth |\n| --- | ---: | ---: |");
    let (mut worst, mut true_mask, mut stereo_mask) = ([1f64; 2], Tally::default(), Tally::default());
    let (mut jacquard_tiles, mut cornell_tiles) = (Vec::new(), Vec::new());
    for i in 0..perfect.len() {
        let (p, s) = (perfect.get(i)?, stereo.get(i)?);
        let truth = p.mask.clone().ok_or("a Jacquard sample without mask.png")?;
        let masks = [object_mask_from_depth(&p.depth), object_mask_from_depth(&s.depth)];
        let iou = [0, 1].map(|k| mask_iou(&masks[k], &truth).unwrap_or(0.0));
        worst = [worst[0].min(iou[0]), worst[1].min(iou[1])];
        println!("| {} | {:.3} | {:.3} |", p.id, iou[0], iou[1]);
        true_mask.add(&truth, &p.positives);
        stereo_mask.add(&masks[1], &p.positives);
        jacquard_tiles.push(comparison(&masks[1], &truth, 8));
    }
    println!("\nworst IoU: perfect depth {:.3}, stereo depth {:.3}", worst[0], worst[1]);
    let cornell = CornellDataset::open(&root.join("cornell"), &Default::default())?;
    let mut cornell_mask = Tally::default();
    for i in 0..cornell.len() {
        let s = cornell.get(i)?;
        let mask = object_mask_from_depth(&s.depth);
        let before = cornell_mask.clone();
        cornell_mask.add(&mask, &s.positives);
        if cornell_mask.off > before.off || cornell_mask.no_object > before.no_object {
            println!(
                "{}: {} of {} flagged off the object",
                s.id,
                cornell_mask.off - before.off,
                s.positives.len()
            );
        }
        cornell_tiles.push(overlay(&s.rgb, &mask, 4));
    }
    println!("\nGround-truth rectangles flagged off the object (check; centre pixel alone):");
    println!("- Jacquard, true masks: {true_mask}");
    println!("- Jacquard, depth mask from stereo depth: {stereo_mask}");
    println!("- Cornell, depth mask: {cornell_mask}");
    if let Some(dir) = &overlays {
        io::write_rgb_png(&dir.join("cornell.png"), &mosaic(&cornell_tiles, 8))?;
        io::write_rgb_png(&dir.join("jacquard_stereo.png"), &mosaic(&jacquard_tiles, 6))?;
        println!("\nwrote {}/cornell.png and jacquard_stereo.png", dir.display());
    }
    Ok(())
}

/// Ground-truth rectangles scored, those flagged off the object by the check and by the centre
/// pixel alone, and those not scored (the mask holds no object: the metric counts such images as
/// without mask).
#[derive(Default, Clone)]
struct Tally {
    rects: usize,
    off: usize,
    off_centre_pixel: usize,
    no_object: usize,
}

impl Tally {
    fn add(&mut self, mask: &Array2<bool>, rects: &[GraspRect]) {
        if !mask.iter().any(|&v| v) {
            self.no_object += rects.len();
            return;
        }
        for r in rects {
            self.rects += 1;
            self.off += usize::from(!center_on_object(&mask.view(), r));
            let centre_only = GraspRect { length_px: 0.0, ..*r };
            self.off_centre_pixel += usize::from(!center_on_object(&mask.view(), &centre_only));
        }
    }
}

impl std::fmt::Display for Tally {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let pct = |n: usize| 100.0 * n as f64 / self.rects.max(1) as f64;
        write!(
            f,
            "{} of {} ({:.1} %); centre pixel {} ({:.1} %); {} more on images whose mask is empty",
            self.off,
            self.rects,
            pct(self.off),
            self.off_centre_pixel,
            pct(self.off_centre_pixel),
            self.no_object
        )
    }
}

/// The RGB image shrunk `k` times, in 8 greys, with the mask's pixels red.
fn overlay(rgb: &Array3<u8>, mask: &Array2<bool>, k: usize) -> Array3<u8> {
    let (rows, cols, _) = rgb.dim();
    Array3::from_shape_fn((rows / k, cols / k, 3), |(r, c, ch)| {
        let (r, c) = (k * r, k * c);
        // 8 grey levels keep the PNG small.
        let grey = (0..3).map(|i| u32::from(rgb[(r, c, i)])).sum::<u32>() / 3 / 32 * 32 + 16;
        match (mask[(r, c)], ch) {
            (true, 0) => 255,
            (true, _) => (grey / 3) as u8,
            (false, _) => grey as u8,
        }
    })
}

/// Depth mask against the true mask shrunk `k` times: white both, red the depth mask only (false
/// object), blue the true mask only (missed object), black neither.
fn comparison(ours: &Array2<bool>, truth: &Array2<bool>, k: usize) -> Array3<u8> {
    let (rows, cols) = ours.dim();
    Array3::from_shape_fn((rows / k, cols / k, 3), |(r, c, ch)| {
        let px = match (ours[(k * r, k * c)], truth[(k * r, k * c)]) {
            (true, true) => [255, 255, 255],
            (true, false) => [230, 40, 40],
            (false, true) => [40, 90, 255],
            (false, false) => [0, 0, 0],
        };
        px[ch]
    })
}

/// Tiles of one size in rows of `per_row`, with a 2 px gap.
fn mosaic(tiles: &[Array3<u8>], per_row: usize) -> Array3<u8> {
    let (h, w, _) = tiles[0].dim();
    let rows = tiles.len().div_ceil(per_row);
    let mut out = Array3::from_elem((rows * (h + 2), per_row * (w + 2), 3), 96u8);
    for (i, t) in tiles.iter().enumerate() {
        let (r0, c0) = ((i / per_row) * (h + 2), (i % per_row) * (w + 2));
        out.slice_mut(ndarray::s![r0..r0 + h, c0..c0 + w, ..]).assign(t);
    }
    out
}
