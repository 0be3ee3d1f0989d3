//! Depth hole filling. Holes are values that are not finite or not positive (Cornell's missing
//! points are 0, Jacquard's stereo holes -1). Pull-push interpolation: valid pixels are averaged
//! into a coarse pyramid until every coarse cell has data, then holes take the bilinearly
//! upsampled coarse value, so a hole gets a smooth blend of its surroundings (as the anchors'
//! OpenCV inpainting does) in linear time. Valid pixels are never changed.
use ndarray::Array2;

pub fn is_hole(v: f32) -> bool {
    !(v.is_finite() && v > 0.0)
}

/// Number of holes filled. A map with no valid pixel at all is left at 0.
pub fn inpaint_depth(depth: &mut Array2<f32>) -> usize {
    let holes = depth.iter().filter(|v| is_hole(**v)).count();
    if holes == 0 {
        return 0;
    }
    let (rows, cols) = depth.dim();
    let vals: Vec<f32> = depth.iter().map(|&v| if is_hole(v) { 0.0 } else { v }).collect();
    let wts: Vec<f32> = depth.iter().map(|&v| if is_hole(v) { 0.0 } else { 1.0 }).collect();
    let filled = fill(vals, wts, rows, cols);
    for (v, f) in depth.iter_mut().zip(filled.iter()) {
        if is_hole(*v) {
            *v = *f;
        }
    }
    holes
}

/// Returns a fully filled copy of `vals` where `wts` > 0 marks valid data.
fn fill(vals: Vec<f32>, wts: Vec<f32>, rows: usize, cols: usize) -> Vec<f32> {
    if wts.iter().all(|&w| w > 0.0) || rows * cols <= 1 {
        return vals.iter().zip(&wts).map(|(v, w)| if *w > 0.0 { v / w } else { 0.0 }).collect();
    }
    // Pull: 2x2 block sums of weight * value and weight.
    let (r2, c2) = (rows.div_ceil(2), cols.div_ceil(2));
    let mut sv = vec![0.0f32; r2 * c2];
    let mut sw = vec![0.0f32; r2 * c2];
    for r in 0..rows {
        for c in 0..cols {
            let w = wts[r * cols + c];
            if w > 0.0 {
                let k = (r / 2) * c2 + c / 2;
                sv[k] += vals[r * cols + c];
                sw[k] += w;
            }
        }
    }
    let coarse = fill(sv, sw, r2, c2);
    // Push: holes take the bilinear interpolation of the coarse level (coarse cell centres sit at
    // fine coordinate 2k + 0.5).
    let mut out = vec![0.0f32; rows * cols];
    for r in 0..rows {
        let fy = ((r as f32 - 0.5) / 2.0).clamp(0.0, (r2 - 1) as f32);
        let y0 = fy.floor() as usize;
        let y1 = (y0 + 1).min(r2 - 1);
        let ty = fy - y0 as f32;
        for c in 0..cols {
            let i = r * cols + c;
            if wts[i] > 0.0 {
                out[i] = vals[i] / wts[i];
                continue;
            }
            let fx = ((c as f32 - 0.5) / 2.0).clamp(0.0, (c2 - 1) as f32);
            let x0 = fx.floor() as usize;
            let x1 = (x0 + 1).min(c2 - 1);
            let tx = fx - x0 as f32;
            let a = coarse[y0 * c2 + x0] * (1.0 - tx) + coarse[y0 * c2 + x1] * tx;
            let b = coarse[y1 * c2 + x0] * (1.0 - tx) + coarse[y1 * c2 + x1] * tx;
            out[i] = a * (1.0 - ty) + b * ty;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn fills_holes_smoothly_and_keeps_valid_pixels() {
        let mut d = Array2::from_shape_fn((40, 50), |(r, c)| 0.5 + 0.001 * (r + c) as f32);
        let orig = d.clone();
        for r in 10..20 {
            for c in 5..30 {
                d[(r, c)] = if c % 2 == 0 { 0.0 } else { -1.0 };
            }
        }
        d[(0, 0)] = f32::NAN;
        let n = inpaint_depth(&mut d);
        assert_eq!(n, 10 * 25 + 1);
        for ((r, c), v) in d.indexed_iter() {
            let hole = (10..20).contains(&r) && (5..30).contains(&c) || (r, c) == (0, 0);
            if hole {
                assert!((v - orig[(r, c)]).abs() < 0.02, "({r},{c}) {v} vs {}", orig[(r, c)]);
            } else {
                assert_eq!(*v, orig[(r, c)]);
            }
        }
    }

    proptest! {
        #[test]
        fn result_has_no_holes(vals in proptest::collection::vec(prop_oneof![Just(0.0f32), 0.3f32..1.5], 1..300), cols in 1usize..20) {
            let rows = vals.len().div_ceil(cols);
            let mut v = vals.clone();
            v.resize(rows * cols, 0.0);
            let any_valid = v.iter().any(|x| !is_hole(*x));
            let mut d = Array2::from_shape_vec((rows, cols), v).unwrap();
            inpaint_depth(&mut d);
            if any_valid {
                prop_assert!(d.iter().all(|x| !is_hole(*x) && *x >= 0.3 - 1e-4 && *x <= 1.5 + 1e-4));
            }
        }
    }
}
