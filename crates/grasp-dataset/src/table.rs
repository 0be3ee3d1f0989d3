//! The table surface and the objects standing on it, found from the depth image alone.
use crate::inpaint;
use grasp_core::van_herk::VanHerk;
use ndarray::Array2;

/// Focal length, as a fraction of the image width, assumed when range images are turned into
/// inverse depth (Kinect-class sensors: about 575 px at 640 px). A wrong value only bends the
/// table slightly, which the quadric detrending absorbs.
pub const ASSUMED_FOCAL_FRACTION: f64 = 0.9;

/// `table range - range` per pixel (metres, positive towards the camera); 0 where depth is
/// invalid (holes are inpainted for the estimate).
pub fn height_above_table(depth: &Array2<f32>) -> Array2<f32> {
    let (rows, cols) = depth.dim();
    if rows < 2 || cols < 2 {
        return Array2::zeros((rows, cols));
    }
    let valid: Vec<bool> = depth.iter().map(|v| !inpaint::is_hole(*v)).collect();
    let filled;
    let depth = if valid.iter().all(|v| *v) {
        depth
    } else {
        let mut d = depth.clone();
        inpaint::inpaint_depth(&mut d);
        filled = d;
        &filled
    };
    let f_px = (ASSUMED_FOCAL_FRACTION * cols as f64) as f32;
    let (cx, cy) = ((cols as f32 - 1.0) / 2.0, (rows as f32 - 1.0) / 2.0);
    // Range = z * |ray| for the ray (x', y', 1) through each pixel.
    let mut ray_len = vec![0f32; rows * cols];
    for r in 0..rows {
        let y = (r as f32 - cy) / f_px;
        for c in 0..cols {
            let x = (c as f32 - cx) / f_px;
            ray_len[r * cols + c] = (1.0 + x * x + y * y).sqrt();
        }
    }
    let inv: Vec<f32> =
        depth.iter().zip(&ray_len).map(|(&d, &l)| if d > 0.0 { l / d } else { 0.0 }).collect();
    let smooth = blur3(&inv, rows, cols);
    // The surface is smooth: estimate it at half resolution.
    let (hr, hc) = (rows.div_ceil(2), cols.div_ceil(2));
    let mut half = vec![0f32; hr * hc];
    let mut count = vec![0f32; hr * hc];
    for r in 0..rows {
        for c in 0..cols {
            half[(r / 2) * hc + c / 2] += smooth[r * cols + c];
            count[(r / 2) * hc + c / 2] += 1.0;
        }
    }
    half.iter_mut().zip(&count).for_each(|(v, n)| *v /= *n);
    let bowl = fit_quadric(&half, hr, hc);
    let detrended: Vec<f32> = half.iter().zip(&bowl).map(|(a, b)| a - b).collect();
    let window = (cols.max(rows) / 16).max(3) | 1;
    let eroded = run_cols(&run_rows(&detrended, hr, hc, window, f32::min), hr, hc, window, f32::min);
    let opened = run_cols(&run_rows(&eroded, hr, hc, window, f32::max), hr, hc, window, f32::max);
    let surface: Vec<f32> = opened.iter().zip(&bowl).map(|(a, b)| a + b).collect();
    let mut out = Array2::<f32>::zeros((rows, cols));
    for r in 0..rows {
        // Half-resolution cell centres sit at full-resolution coordinate 2k + 0.5.
        let fy = ((r as f32 - 0.5) / 2.0).clamp(0.0, (hr - 1) as f32);
        let (y0, ty) = (fy as usize, fy.fract());
        let y1 = (y0 + 1).min(hr - 1);
        for c in 0..cols {
            let k = r * cols + c;
            if !valid[k] {
                continue;
            }
            let fx = ((c as f32 - 0.5) / 2.0).clamp(0.0, (hc - 1) as f32);
            let (x0, tx) = (fx as usize, fx.fract());
            let x1 = (x0 + 1).min(hc - 1);
            let a = surface[y0 * hc + x0] * (1.0 - tx) + surface[y0 * hc + x1] * tx;
            let b = surface[y1 * hc + x0] * (1.0 - tx) + surface[y1 * hc + x1] * tx;
            let table_inv = a * (1.0 - ty) + b * ty;
            if table_inv > 0.0 && smooth[k] > 0.0 {
                out[(r, c)] = (ray_len[k] / table_inv - ray_len[k] / smooth[k]).max(0.0);
            }
        }
    }
    out
}

/// Least-squares quadric `a + bu + cv + du^2 + euv + fv^2` (u, v scaled to [-1, 1]), evaluated
/// everywhere; two refits drop the points far from the fit (objects, clutter).
fn fit_quadric(v: &[f32], rows: usize, cols: usize) -> Vec<f32> {
    let (su, sv) = (2.0 / cols.max(2) as f64, 2.0 / rows.max(2) as f64);
    let basis = |r: usize, c: usize| {
        let (u, w) = (su * c as f64 - 1.0, sv * r as f64 - 1.0);
        [1.0, u, w, u * u, u * w, w * w]
    };
    let step = ((rows * cols) as f64 / 3000.0).sqrt().max(1.0) as usize;
    let pts: Vec<(usize, usize)> =
        (0..rows).step_by(step).flat_map(|r| (0..cols).step_by(step).map(move |c| (r, c))).collect();
    let eval = |k: &[f64; 6], r: usize, c: usize| basis(r, c).iter().zip(k).map(|(b, k)| b * k).sum::<f64>();
    let mut k = [f64::from(v[0]), 0.0, 0.0, 0.0, 0.0, 0.0];
    let mut tol = f64::INFINITY;
    for _ in 0..3 {
        let mut ata = [[0.0; 6]; 6];
        let mut atb = [0.0; 6];
        let mut used = 0usize;
        for &(r, c) in &pts {
            let z = f64::from(v[r * cols + c]);
            if (z - eval(&k, r, c)).abs() > tol {
                continue;
            }
            used += 1;
            let b = basis(r, c);
            for i in 0..6 {
                atb[i] += b[i] * z;
                for j in 0..6 {
                    ata[i][j] += b[i] * b[j];
                }
            }
        }
        if used < 12 {
            break;
        }
        for (i, row) in ata.iter_mut().enumerate() {
            row[i] += 1e-9 * used as f64;
        }
        let Some(nk) = solve6(ata, atb) else { break };
        k = nk;
        let mut res: Vec<f64> =
            pts.iter().map(|&(r, c)| (f64::from(v[r * cols + c]) - eval(&k, r, c)).abs()).collect();
        let mid = res.len() / 2;
        let median = *res.select_nth_unstable_by(mid, f64::total_cmp).1;
        tol = 2.5 * 1.4826 * median + 1e-9;
    }
    let mut out = vec![0f32; rows * cols];
    for r in 0..rows {
        for c in 0..cols {
            out[r * cols + c] = eval(&k, r, c) as f32;
        }
    }
    out
}

/// Gaussian elimination with partial pivoting; `None` for a singular system.
fn solve6(mut a: [[f64; 6]; 6], mut b: [f64; 6]) -> Option<[f64; 6]> {
    const N: usize = 6;
    for col in 0..N {
        let piv = (col..N).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        if a[piv][col].abs() < 1e-15 {
            return None;
        }
        a.swap(col, piv);
        b.swap(col, piv);
        for row in col + 1..N {
            let f = a[row][col] / a[col][col];
            for k in col..N {
                a[row][k] -= f * a[col][k];
            }
            b[row] -= f * b[col];
        }
    }
    let mut x = [0.0; N];
    for row in (0..N).rev() {
        let s: f64 = (row + 1..N).map(|k| a[row][k] * x[k]).sum();
        x[row] = (b[row] - s) / a[row][row];
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}

/// 3 x 3 mean, edges replicated.
fn blur3(v: &[f32], rows: usize, cols: usize) -> Vec<f32> {
    let mut h = vec![0f32; v.len()];
    for r in 0..rows {
        let line = &v[r * cols..(r + 1) * cols];
        for c in 0..cols {
            let (a, b) = (line[c.saturating_sub(1)], line[(c + 1).min(cols - 1)]);
            h[r * cols + c] = (a + line[c] + b) / 3.0;
        }
    }
    let mut out = vec![0f32; v.len()];
    for r in 0..rows {
        let (up, down) = (r.saturating_sub(1), (r + 1).min(rows - 1));
        for c in 0..cols {
            out[r * cols + c] = (h[up * cols + c] + h[r * cols + c] + h[down * cols + c]) / 3.0;
        }
    }
    out
}

/// Running `op` (max or min) over `window` pixels along each row; van Herk / Gil-Werman
/// ([`grasp_core::van_herk`]), so the cost does not grow with the window. Beyond the image each
/// line is extended linearly (through its end pixel and the one half a window inside), so that a
/// closing or opening leaves planes unchanged up to the border.
fn run_rows(v: &[f32], rows: usize, cols: usize, window: usize, op: fn(f32, f32) -> f32) -> Vec<f32> {
    let r = window / 2;
    let padded = cols + 2 * r;
    let reach = r.min(cols - 1).max(1);
    let mut out = vec![0f32; v.len()];
    let mut line = vec![0f32; padded];
    let mut filter = VanHerk::default();
    for row in 0..rows {
        let src = &v[row * cols..(row + 1) * cols];
        let slope_lo = (src[reach.min(cols - 1)] - src[0]) / reach as f32;
        let slope_hi = (src[cols - 1] - src[cols - 1 - reach.min(cols - 1)]) / reach as f32;
        for (k, slot) in line.iter_mut().enumerate() {
            *slot = if k < r {
                src[0] - slope_lo * (r - k) as f32
            } else if k - r >= cols {
                src[cols - 1] + slope_hi * (k - r - (cols - 1)) as f32
            } else {
                src[k - r]
            };
        }
        filter.run(&line, 1, window, op, &mut out[row * cols..(row + 1) * cols]);
    }
    out
}

/// [`run_rows`] down the columns, working on whole rows at a time (cache friendly: each image row
/// is one element of `cols` lanes).
fn run_cols(v: &[f32], rows: usize, cols: usize, window: usize, op: fn(f32, f32) -> f32) -> Vec<f32> {
    let r = window / 2;
    let padded = rows + 2 * r;
    let reach = r.min(rows - 1).max(1);
    // A 1-row pass (a 2-row image at half resolution) has no second row: extend it flat.
    let step = reach.min(rows - 1);
    let row = |i: usize| &v[i * cols..(i + 1) * cols];
    let mut line = vec![0f32; padded * cols];
    for k in 0..padded {
        let dst = &mut line[k * cols..(k + 1) * cols];
        if k < r {
            let (a, b) = (row(0), row(step));
            for c in 0..cols {
                dst[c] = a[c] - (b[c] - a[c]) / reach as f32 * (r - k) as f32;
            }
        } else if k - r >= rows {
            let (a, b) = (row(rows - 1), row(rows - 1 - step));
            for c in 0..cols {
                dst[c] = a[c] + (a[c] - b[c]) / reach as f32 * (k - r - (rows - 1)) as f32;
            }
        } else {
            dst.copy_from_slice(row(k - r));
        }
    }
    let mut out = vec![0f32; v.len()];
    VanHerk::default().run(&line, cols, window, op, &mut out);
    out
}
