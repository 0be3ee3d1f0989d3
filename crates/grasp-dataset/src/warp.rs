//! Resampling of the images under a crop map: bilinear for RGB and depth (edges replicated, so
//! turned windows see no black corners in depth), nearest for the mask (outside the image is
//! background). When the window shrinks the image by more than 1.25x, each output pixel averages
//! a k x k grid of bilinear samples, so downscaled crops do not alias.
use crate::affine::Affine;
use crate::Sample;
use ndarray::{Array2, Array3};

pub(crate) fn warp(
    sample: &Sample,
    mask: &Array2<bool>,
    orig_from_crop: &Affine,
    size: usize,
) -> (Array3<u8>, Array2<f32>, Array2<bool>) {
    let rgb_src = sample.rgb.as_standard_layout();
    let depth_src = sample.depth.as_standard_layout();
    let rgb_src = rgb_src.as_slice().unwrap_or(&[]);
    let depth_src = depth_src.as_slice().unwrap_or(&[]);
    let (rows, cols) = sample.depth.dim();
    let mut rgb = vec![0u8; size * size * 3];
    let mut depth = vec![0f32; size * size];
    let mut out_mask = vec![false; size * size];
    if rows == 0 || cols == 0 || rgb_src.len() != rows * cols * 3 {
        return (
            Array3::from_shape_vec((size, size, 3), rgb).expect("shape"),
            Array2::from_shape_vec((size, size), depth).expect("shape"),
            Array2::from_shape_vec((size, size), out_mask).expect("shape"),
        );
    }
    let m = &orig_from_crop.m;
    let scale = orig_from_crop.scale_factor();
    let k = if scale > 1.25 { scale.ceil().min(4.0) as usize } else { 1 };
    let offsets: Vec<f64> = (0..k).map(|a| (a as f64 + 0.5) / k as f64 - 0.5).collect();
    let inv = 1.0 / (k * k) as f32;
    let (xmax, ymax) = ((cols - 1) as f64, (rows - 1) as f64);
    let mask_ok = mask.dim() == (rows, cols);
    let mask_src = mask.as_standard_layout();
    let mask_src = mask_src.as_slice().unwrap_or(&[]);
    // One bilinear tap: accumulates weight * (depth, r, g, b) at original point (x, y).
    let tap = |x: f64, y: f64, acc: &mut [f32; 4]| {
        let (x, y) = (x.clamp(0.0, xmax), y.clamp(0.0, ymax));
        let (x0, y0) = (x as usize, y as usize);
        let (x1, y1) = ((x0 + 1).min(cols - 1), (y0 + 1).min(rows - 1));
        let (fx, fy) = ((x - x0 as f64) as f32, (y - y0 as f64) as f32);
        let w = [(1.0 - fx) * (1.0 - fy), fx * (1.0 - fy), (1.0 - fx) * fy, fx * fy];
        let idx = [y0 * cols + x0, y0 * cols + x1, y1 * cols + x0, y1 * cols + x1];
        for q in 0..4 {
            let p = idx[q] * 3;
            acc[0] += w[q] * depth_src[idx[q]];
            acc[1] += w[q] * f32::from(rgb_src[p]);
            acc[2] += w[q] * f32::from(rgb_src[p + 1]);
            acc[3] += w[q] * f32::from(rgb_src[p + 2]);
        }
    };
    for i in 0..size {
        let (ic, row_x, row_y) = (i as f64, m[1] * i as f64 + m[2], m[4] * i as f64 + m[5]);
        for j in 0..size {
            let o = i * size + j;
            let jc = j as f64;
            let (x, y) = (m[0] * jc + row_x, m[3] * jc + row_y);
            let mut acc = [0f32; 4];
            if k == 1 {
                tap(x, y, &mut acc);
            } else {
                for &oy in &offsets {
                    for &ox in &offsets {
                        let (cj, ci) = (jc + ox, ic + oy);
                        tap(m[0] * cj + m[1] * ci + m[2], m[3] * cj + m[4] * ci + m[5], &mut acc);
                    }
                }
                acc.iter_mut().for_each(|a| *a *= inv);
            }
            depth[o] = acc[0];
            for ch in 0..3 {
                rgb[o * 3 + ch] = (acc[ch + 1] + 0.5).clamp(0.0, 255.0) as u8;
            }
            let (xr, yr) = (x.round(), y.round());
            if mask_ok && xr >= 0.0 && yr >= 0.0 && xr <= xmax && yr <= ymax {
                out_mask[o] = mask_src[yr as usize * cols + xr as usize];
            }
        }
    }
    (
        Array3::from_shape_vec((size, size, 3), rgb).expect("shape"),
        Array2::from_shape_vec((size, size), depth).expect("shape"),
        Array2::from_shape_vec((size, size), out_mask).expect("shape"),
    )
}
