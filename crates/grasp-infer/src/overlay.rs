//! The overlay image of `grasp predict --overlay` (fig. 12 style): the grasps on the image and
//! the quality map beside it.
use crate::error::Result;
use crate::predictor::SamplePrediction;
use grasp_core::Point;
use ndarray::Array3;
use std::path::Path;

/// A blue-cyan-yellow-red ramp for `v` in [0, 1].
fn heat(v: f32) -> [u8; 3] {
    let v = v.clamp(0.0, 1.0);
    let stops = [[0.0f32, 0.0, 0.5], [0.0, 0.6, 1.0], [1.0, 0.9, 0.0], [0.9, 0.0, 0.0]];
    let p = v * 3.0;
    let i = (p.floor() as usize).min(2);
    let t = p - i as f32;
    let c: Vec<u8> =
        (0..3).map(|k| ((stops[i][k] * (1.0 - t) + stops[i + 1][k] * t) * 255.0) as u8).collect();
    [c[0], c[1], c[2]]
}

/// Two panels side by side: the image with the grasps (best drawn last, on top; the crop window
/// in grey), and the quality map blended over a darkened image inside the crop window.
pub fn overlay_image(rgb: &Array3<u8>, pred: &SamplePrediction) -> Array3<u8> {
    let (rows, cols, _) = rgb.dim();
    let mut out = Array3::<u8>::zeros((rows, 2 * cols, 3));
    let mut left = rgb.clone();
    let s = pred.transform.size as f64;
    let frame = [
        Point::new(-0.5, -0.5),
        Point::new(s - 0.5, -0.5),
        Point::new(s - 0.5, s - 0.5),
        Point::new(-0.5, s - 0.5),
    ]
    .map(|p| pred.transform.to_original(p));
    for i in 0..4 {
        grasp_dataset::draw::draw_line(&mut left, frame[i], frame[(i + 1) % 4], [160, 160, 160], 1);
    }
    for g in pred.grasps.iter().rev() {
        grasp_dataset::draw::draw_grasp(&mut left, &g.rect);
    }
    let (qh, qw) = pred.quality.dim();
    for r in 0..rows {
        for c in 0..cols {
            for k in 0..3 {
                out[(r, c, k)] = left[(r, c, k)];
            }
            let grey = (rgb.slice(ndarray::s![r, c, ..]).iter().map(|&v| u32::from(v)).sum::<u32>() / 3)
                as f32
                * 0.45;
            let p = pred.transform.to_crop(Point::new(c as f64, r as f64));
            let (qx, qy) = (p.x.round(), p.y.round());
            let px = if qx >= 0.0 && qy >= 0.0 && (qx as usize) < qw && (qy as usize) < qh {
                let h = heat(pred.quality[(qy as usize, qx as usize)]);
                [0, 1, 2].map(|k| (0.35 * grey + 0.65 * f32::from(h[k])) as u8)
            } else {
                [grey as u8; 3]
            };
            for k in 0..3 {
                out[(r, cols + c, k)] = px[k];
            }
        }
    }
    out
}

pub fn write_overlay(path: &Path, rgb: &Array3<u8>, pred: &SamplePrediction) -> Result<()> {
    let img = overlay_image(rgb, pred);
    let (rows, cols, _) = img.dim();
    let (raw, _) = img.into_raw_vec_and_offset();
    let png = crate::files::png_bytes(path, (cols as u32, rows as u32), raw)?;
    crate::files::write_bytes(path, &png, |_| {})
}
