//! Separable Gaussian blur with skimage's defaults (`filters.gaussian`: truncate 4, `mode='nearest'`).
//!
//! Speed: the kernel is symmetric (one multiply per tap pair), each tap is one vectorised pass
//! over a row, and runs of exact zeros (most of a label map) are skipped: a row of the
//! first pass is computed only within `r` pixels of its input's nonzero span, and a row of the
//! second pass only where one of its `2r + 1` input rows is nonzero. Skipped outputs are exactly
//! 0 in the definition too, so the result is the same.
use ndarray::{Array2, ArrayView2};

/// The normalised 1-D kernel, radius `round(4 sigma)` (scipy's `int(4 sigma + 0.5)`).
pub fn gaussian_kernel(sigma: f64) -> Vec<f32> {
    let radius = (4.0 * sigma + 0.5) as usize;
    let w: Vec<f64> = (0..=2 * radius)
        .map(|i| {
            let d = i as f64 - radius as f64;
            (-d * d / (2.0 * sigma * sigma)).exp()
        })
        .collect();
    let sum: f64 = w.iter().sum();
    w.iter().map(|v| (v / sum) as f32).collect()
}

/// `image` blurred with a Gaussian of `sigma` pixels (edges replicated); a copy when `sigma <= 0`.
pub fn gaussian_blur(image: ArrayView2<f32>, sigma: f64) -> Array2<f32> {
    let (mut rows, mut out) = (Vec::new(), Vec::new());
    gaussian_blur_into(image, sigma, &mut rows, &mut out);
    Array2::from_shape_vec(image.dim(), out).expect("shape matches")
}

/// [`gaussian_blur`] into `out` (row-major, resized to `H * W`), with `rows` as scratch space:
/// reusing both avoids fresh pages on every call.
pub fn gaussian_blur_into(image: ArrayView2<f32>, sigma: f64, rows: &mut Vec<f32>, out: &mut Vec<f32>) {
    let (h, w) = image.dim();
    out.clear();
    if sigma <= 0.0 || !sigma.is_finite() || h == 0 || w == 0 {
        out.extend(image.iter());
        return;
    }
    let kernel = gaussian_kernel(sigma);
    let r = kernel.len() / 2;
    // half[t] weighs the taps at distance t from the centre.
    let half = &kernel[r..];
    let src = image.as_standard_layout();
    let src = src.as_slice().expect("standard layout");

    rows.clear();
    rows.resize(h * w, 0.0);
    let mut spans: Vec<Option<(usize, usize)>> = vec![None; h];
    let mut pad = vec![0f32; w + 2 * r];
    for (j, (row_in, row_out)) in src.chunks_exact(w).zip(rows.chunks_exact_mut(w)).enumerate() {
        let Some((first, last)) = nonzero_span(row_in) else { continue };
        pad[..r].fill(row_in[0]);
        pad[r..r + w].copy_from_slice(row_in);
        pad[r + w..].fill(row_in[w - 1]);
        let span = (first.saturating_sub(r), (last + r).min(w - 1));
        spans[j] = Some(span);
        // Output x reads pad[x ..= x + 2r], centred on pad[x + r].
        convolve_span(span, half, row_out, |t| (&pad[r - t..], &pad[r + t..]));
    }

    out.resize(h * w, 0.0);
    for (j, row_out) in out.chunks_exact_mut(w).enumerate() {
        let (lo, hi) = (j.saturating_sub(r), (j + r).min(h - 1));
        let span = spans[lo..=hi].iter().flatten().fold(None, |acc: Option<(usize, usize)>, &(a, b)| {
            Some(acc.map_or((a, b), |(x, y)| (x.min(a), y.max(b))))
        });
        let Some(span) = span else { continue };
        let row = |k: isize| {
            let jj = (j as isize + k).clamp(0, h as isize - 1) as usize;
            &rows[jj * w..(jj + 1) * w]
        };
        convolve_span(span, half, row_out, |t| (row(-(t as isize)), row(t as isize)));
    }
}

/// `out[x] = half[0] * c[x] + sum_{t >= 1} half[t] * (l_t[x] + r_t[x])` for `x` in `span`, with
/// `taps(t) = (l_t, r_t)` and `taps(0) = (c, c)`: one pass over the span per tap (the output row
/// stays in L1 and each pass vectorises).
fn convolve_span<'a>(
    span: (usize, usize),
    half: &[f32],
    out: &mut [f32],
    taps: impl Fn(usize) -> (&'a [f32], &'a [f32]),
) {
    let (first, last) = span;
    let out = &mut out[first..=last];
    let n = out.len();
    for (o, &c) in out.iter_mut().zip(&taps(0).0[first..first + n]) {
        *o = half[0] * c;
    }
    for (t, &wt) in half.iter().enumerate().skip(1) {
        let (l, r) = taps(t);
        for ((o, &a), &b) in out.iter_mut().zip(&l[first..first + n]).zip(&r[first..first + n]) {
            *o += wt * (a + b);
        }
    }
}

/// First and last index of a nonzero value (NaN counts as nonzero).
fn nonzero_span(row: &[f32]) -> Option<(usize, usize)> {
    let first = row.iter().position(|&v| v != 0.0)?;
    let last = row.iter().rposition(|&v| v != 0.0)?;
    Some((first, last))
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use ndarray::Array2;
    use proptest::prelude::*;

    /// Direct 2-D sum with clamped indices: the definition.
    fn direct(img: &Array2<f32>, sigma: f64) -> Array2<f32> {
        let k = gaussian_kernel(sigma);
        let r = (k.len() / 2) as i64;
        let (h, w) = img.dim();
        Array2::from_shape_fn((h, w), |(j, i)| {
            let mut acc = 0f64;
            for (a, &wa) in k.iter().enumerate() {
                for (b, &wb) in k.iter().enumerate() {
                    let y = (j as i64 + a as i64 - r).clamp(0, h as i64 - 1) as usize;
                    let x = (i as i64 + b as i64 - r).clamp(0, w as i64 - 1) as usize;
                    acc += wa as f64 * wb as f64 * img[[y, x]] as f64;
                }
            }
            acc as f32
        })
    }

    #[test]
    fn kernel_matches_scipy_radius_and_sums_to_one() {
        assert_eq!(gaussian_kernel(2.0).len(), 17);
        assert_eq!(gaussian_kernel(1.0).len(), 9);
        assert_relative_eq!(gaussian_kernel(2.0).iter().sum::<f32>(), 1.0, epsilon = 1e-6);
    }

    #[test]
    fn separable_equals_direct_with_nearest_edges() {
        let img = Array2::from_shape_fn((23, 31), |(j, i)| ((j * 7 + i * 13) % 11) as f32 / 10.0);
        let got = gaussian_blur(img.view(), 2.0);
        let want = direct(&img, 2.0);
        for (g, w) in got.iter().zip(&want) {
            assert_relative_eq!(g, w, epsilon = 1e-5);
        }
        // Constant images stay constant, also at the edges.
        let flat = gaussian_blur(Array2::from_elem((5, 4), 0.7f32).view(), 2.0);
        assert!(flat.iter().all(|&v| (v - 0.7).abs() < 1e-6));
    }

    proptest! {
        #[test]
        fn sparse_images_blur_as_the_definition(
            h in 1usize..40, w in 1usize..40, spots in prop::collection::vec((0usize..40, 0usize..40, 0.0f32..1.0), 0..6),
            sigma in 0.5f64..3.0,
        ) {
            let mut img = Array2::<f32>::zeros((h, w));
            for (y, x, v) in spots {
                img[[y % h, x % w]] = v;
            }
            let got = gaussian_blur(img.view(), sigma);
            let want = direct(&img, sigma);
            for (g, w) in got.iter().zip(&want) {
                prop_assert!((g - w).abs() < 1e-5, "{} vs {}", g, w);
            }
        }
    }
}
