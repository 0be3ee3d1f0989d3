//! Local maxima of a (blurred) quality map.
//!
//! The rule, close to skimage's `peak_local_max(min_distance=d, threshold_abs=t,
//! exclude_border=e)`:
//! 1. a candidate is a pixel with value `> t` that equals the maximum of the `(2d + 1)^2` window
//!    around it (the window clipped to the image), at least `e` pixels from every border;
//! 2. candidates are taken by decreasing value, ties in row-major order; one is accepted when its
//!    Chebyshev distance to every accepted candidate is `> d` and it does not lie on an accepted
//!    peak's top;
//! 3. an accepted peak's top is the set of pixels 8-connected to it with value `>= v - |v| tol`;
//!    the other maps are read at the top's pixel nearest the top's centroid (first in row-major
//!    order on ties), and the peak's position is that centroid, or that pixel when the centroid
//!    lies more than 1 px from every pixel of the top (a bent top).
//!
//! Step 3 is ours: labels have flat tops (the ggt central axis has quality 1 all along it, binary
//! regions are flat), where step 1 leaves rounding noise to pick a pixel anywhere on the top; the
//! centroid puts such a grasp in the middle. With a blur of sigma >= 2 px, a tolerance of 5 %
//! keeps the top of any ridge, at any angle, at least 1 px wide, so it stays connected.
use grasp_core::van_herk::VanHerk;
use ndarray::ArrayView2;

/// One accepted peak.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Peak {
    /// The peak's (maximum) value.
    pub value: f32,
    /// Centroid of its top (step 3), pixels.
    pub x: f64,
    pub y: f64,
    /// The top's pixel nearest the centroid, where the other maps are read.
    pub col: usize,
    pub row: usize,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PeakConfig {
    pub threshold: f32,
    pub min_distance: usize,
    pub exclude_border: usize,
    pub plateau_tolerance: f32,
    pub max_peaks: usize,
}

/// Peaks of `image`, best first.
///
/// Only pixels that are maxima of their 3 x 3 neighbourhood (a necessary condition) are sorted,
/// and the window test of step 1 runs lazily, on those that pass step 2's cheap tests, which
/// gives the same peaks. Windows are scanned directly until that has cost a few passes over the
/// image; then one van Herk / Gil-Werman max filter answers the rest.
pub fn find_peaks(image: ArrayView2<f32>, cfg: &PeakConfig) -> Vec<Peak> {
    let (h, w) = image.dim();
    let img = image.as_standard_layout();
    find_peaks_in(img.as_slice().expect("standard layout"), h, w, cfg, &mut Vec::new())
}

/// [`find_peaks`] on a row-major `h x w` slice, with `claimed` as reusable scratch space.
pub fn find_peaks_in(
    img: &[f32],
    h: usize,
    w: usize,
    cfg: &PeakConfig,
    claimed: &mut Vec<bool>,
) -> Vec<Peak> {
    assert_eq!(img.len(), h * w, "find_peaks_in: the slice does not hold h x w values");
    if h == 0 || w == 0 || cfg.max_peaks == 0 {
        return Vec::new();
    }
    let (d, e) = (cfg.min_distance, cfg.exclude_border);
    let mut candidates = local_maxima(img, h, w, cfg.threshold, d.min(1), e);
    // Stable: equal values stay in row-major order.
    candidates.sort_by(|&a, &b| img[b].total_cmp(&img[a]));

    let window = (2 * d + 1) * (2 * d + 1);
    let mut scan_budget = 4 * h * w;
    let mut window_max: Option<Vec<f32>> = None;
    claimed.clear();
    claimed.resize(h * w, false);
    let mut accepted: Vec<(usize, usize)> = Vec::new();
    let mut peaks = Vec::new();
    for idx in candidates {
        if peaks.len() >= cfg.max_peaks {
            break;
        }
        let (row, col) = (idx / w, idx % w);
        if claimed[idx] || accepted.iter().any(|&(r, c)| row.abs_diff(r).max(col.abs_diff(c)) <= d) {
            continue;
        }
        let is_max = if d <= 1 {
            true
        } else if let Some(m) = &window_max {
            img[idx] >= m[idx]
        } else if scan_budget >= window {
            scan_budget -= window;
            is_window_max(img, h, w, idx, d)
        } else {
            let m = max_filter(img, h, w, d);
            let is_max = img[idx] >= m[idx];
            window_max = Some(m);
            is_max
        };
        if !is_max {
            continue;
        }
        accepted.push((row, col));
        peaks.push(plateau_peak(img, h, w, idx, cfg.plateau_tolerance, claimed));
    }
    peaks
}

/// Row-major indices of pixels `> threshold`, at least `border` from every edge, not below any
/// pixel within Chebyshev distance `r` (0 or 1; 1 for anything larger).
fn local_maxima(img: &[f32], h: usize, w: usize, threshold: f32, r: usize, border: usize) -> Vec<usize> {
    let mut out = Vec::new();
    if 2 * border >= h || 2 * border >= w {
        return out;
    }
    let line = |y: usize| &img[y * w..(y + 1) * w];
    if r == 0 {
        for row in border..h - border {
            let v_line = line(row);
            out.extend((border..w - border).filter(|&col| v_line[col] > threshold).map(|col| row * w + col));
        }
        return out;
    }
    // Rolling maxima of each pixel and its left and right neighbours for rows above, at, below.
    let mut across = [vec![0f32; w], vec![0f32; w], vec![0f32; w]];
    let first = border.saturating_sub(1);
    max3(line(first), &mut across[0]);
    max3(line(border), &mut across[1]);
    for row in border..h - border {
        let (up, down) = (row.saturating_sub(1), (row + 1).min(h - 1));
        max3(line(down), &mut across[2]);
        let (a, b, c) = if up == row {
            (&across[1], &across[1], &across[2])
        } else {
            (&across[0], &across[1], &across[2])
        };
        let v_line = line(row);
        for col in border..w - border {
            let v = v_line[col];
            if v > threshold && v >= a[col] && v >= b[col] && v >= c[col] {
                out.push(row * w + col);
            }
        }
        across.rotate_left(1);
    }
    out
}

/// `out[x] = max(line[x - 1], line[x], line[x + 1])`, clipped at the ends.
fn max3(line: &[f32], out: &mut [f32]) {
    let w = line.len();
    if w < 2 {
        out.copy_from_slice(line);
        return;
    }
    out[0] = line[0].max(line[1]);
    out[w - 1] = line[w - 1].max(line[w - 2]);
    let triples = line.iter().zip(&line[1..]).zip(&line[2..]);
    for (o, ((&a, &b), &c)) in out[1..w - 1].iter_mut().zip(triples) {
        *o = a.max(b).max(c);
    }
}

/// Whether no pixel within Chebyshev distance `r` of `idx` is greater.
fn is_window_max(img: &[f32], h: usize, w: usize, idx: usize, r: usize) -> bool {
    let (row, col) = (idx / w, idx % w);
    let v = img[idx];
    let (c0, c1) = (col.saturating_sub(r), (col + r).min(w - 1));
    (row.saturating_sub(r)..=(row + r).min(h - 1))
        .all(|y| img[y * w + c0..=y * w + c1].iter().all(|&n| v >= n))
}

/// Flood-fills the top of `seed`, marks it claimed and returns its peak.
fn plateau_peak(img: &[f32], h: usize, w: usize, seed: usize, tol: f32, claimed: &mut [bool]) -> Peak {
    let value = img[seed];
    let floor = value - value.abs() * tol.max(0.0);
    let mut members = vec![seed];
    claimed[seed] = true;
    let mut next = 0;
    while next < members.len() {
        let idx = members[next];
        next += 1;
        let (row, col) = (idx / w, idx % w);
        for r in row.saturating_sub(1)..=(row + 1).min(h - 1) {
            for c in col.saturating_sub(1)..=(col + 1).min(w - 1) {
                let n = r * w + c;
                if !claimed[n] && img[n] >= floor {
                    claimed[n] = true;
                    members.push(n);
                }
            }
        }
    }
    let count = members.len() as f64;
    let x = members.iter().map(|&i| (i % w) as f64).sum::<f64>() / count;
    let y = members.iter().map(|&i| (i / w) as f64).sum::<f64>() / count;
    members.sort_unstable();
    let dist_sq = |i: usize| ((i % w) as f64 - x).powi(2) + ((i / w) as f64 - y).powi(2);
    let nearest = members
        .iter()
        .copied()
        .min_by(|&a, &b| dist_sq(a).total_cmp(&dist_sq(b)))
        .expect("a top holds its seed");
    let (col, row) = (nearest % w, nearest / w);
    if dist_sq(nearest) <= 1.0 {
        Peak { value, x, y, col, row }
    } else {
        Peak { value, x: col as f64, y: row as f64, col, row }
    }
}

/// Maximum over the `(2r + 1)^2` window around each pixel, clipped to the image (van Herk /
/// Gil-Werman, [`grasp_core::van_herk`]: three comparisons per pixel and axis, whatever `r`).
pub fn max_filter(img: &[f32], h: usize, w: usize, r: usize) -> Vec<f32> {
    if r == 0 {
        return img.to_vec();
    }
    let mut rows = vec![0f32; h * w];
    let mut line = Vec::new();
    let mut scratch = Scratch::default();
    for j in 0..h {
        line.clear();
        line.extend_from_slice(&img[j * w..(j + 1) * w]);
        scratch.run(&line, r, &mut rows[j * w..(j + 1) * w]);
    }
    let mut out = vec![0f32; h * w];
    let mut col_out = vec![0f32; h];
    for i in 0..w {
        line.clear();
        line.extend((0..h).map(|j| rows[j * w + i]));
        scratch.run(&line, r, &mut col_out);
        for (j, &v) in col_out.iter().enumerate() {
            out[j * w + i] = v;
        }
    }
    out
}

#[derive(Default)]
struct Scratch {
    padded: Vec<f32>,
    filter: VanHerk,
}

impl Scratch {
    /// `out[x] = max(line[x - r ..= x + r])` (clipped): the line padded with `-inf`, which no
    /// maximum takes, then the running maximum of its `2r + 1` windows.
    fn run(&mut self, line: &[f32], r: usize, out: &mut [f32]) {
        let n = line.len();
        self.padded.clear();
        self.padded.resize(n + 2 * r, f32::NEG_INFINITY);
        self.padded[r..r + n].copy_from_slice(line);
        self.filter.run(&self.padded, 1, 2 * r + 1, f32::max, out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::Array2;
    use proptest::prelude::*;

    fn cfg(d: usize) -> PeakConfig {
        PeakConfig {
            threshold: 0.1,
            min_distance: d,
            exclude_border: 0,
            plateau_tolerance: 0.0,
            max_peaks: 100,
        }
    }

    /// The rule of the module docs, step by step with brute-force windows and a full sort.
    fn reference(img: &Array2<f32>, cfg: &PeakConfig) -> Vec<Peak> {
        let (h, w) = img.dim();
        let flat = img.as_slice().unwrap();
        let (d, e) = (cfg.min_distance, cfg.exclude_border);
        let mut candidates: Vec<usize> = (0..h * w)
            .filter(|&idx| {
                let (row, col) = (idx / w, idx % w);
                let v = flat[idx];
                let window_max = (row.saturating_sub(d)..=(row + d).min(h - 1))
                    .flat_map(|y| (col.saturating_sub(d)..=(col + d).min(w - 1)).map(move |x| (y, x)))
                    .map(|(y, x)| flat[y * w + x])
                    .fold(f32::NEG_INFINITY, f32::max);
                v > cfg.threshold && v >= window_max && row >= e && col >= e && row + e < h && col + e < w
            })
            .collect();
        candidates.sort_by(|&a, &b| flat[b].total_cmp(&flat[a]));
        let mut claimed = vec![false; h * w];
        let mut accepted: Vec<(usize, usize)> = Vec::new();
        let mut out = Vec::new();
        for idx in candidates {
            let (row, col) = (idx / w, idx % w);
            if out.len() >= cfg.max_peaks
                || claimed[idx]
                || accepted.iter().any(|&(r, c)| row.abs_diff(r).max(col.abs_diff(c)) <= d)
            {
                continue;
            }
            accepted.push((row, col));
            out.push(plateau_peak(flat, h, w, idx, cfg.plateau_tolerance, &mut claimed));
        }
        out
    }

    proptest! {
        #[test]
        fn max_filter_matches_brute_force(
            h in 1usize..12, w in 1usize..12, r in 0usize..6, seed in 0u64..1000,
        ) {
            let img: Vec<f32> = (0..h * w).map(|i| ((i as u64 * 2654435761 + seed * 97) % 1000) as f32).collect();
            let got = max_filter(&img, h, w, r);
            for j in 0..h {
                for i in 0..w {
                    let mut m = f32::NEG_INFINITY;
                    for y in j.saturating_sub(r)..=(j + r).min(h - 1) {
                        for x in i.saturating_sub(r)..=(i + r).min(w - 1) {
                            m = m.max(img[y * w + x]);
                        }
                    }
                    prop_assert_eq!(got[j * w + i], m);
                }
            }
        }

        #[test]
        fn fast_search_matches_the_reference_rule(
            h in 1usize..24, w in 1usize..24, d in 0usize..7, e in 0usize..3, levels in 2u64..9,
            tol in prop::sample::select(vec![0.0f32, 0.05, 0.3]), max_peaks in 1usize..6, seed in 0u64..10_000,
        ) {
            // Few distinct levels, so ties and plateaus are common.
            let img = Array2::from_shape_fn((h, w), |(y, x)| {
                let hash = ((y * 31 + x) as u64 * 2654435761 + seed * 40503) % 1_000_003;
                (hash % levels) as f32 / levels as f32
            });
            let c = PeakConfig { threshold: 0.1, min_distance: d, exclude_border: e, plateau_tolerance: tol, max_peaks };
            prop_assert_eq!(find_peaks(img.view(), &c), reference(&img, &c));
        }
    }

    #[test]
    fn peaks_are_spaced_sorted_and_thresholded() {
        let mut img = Array2::<f32>::zeros((40, 40));
        img[[10, 10]] = 0.9;
        img[[10, 14]] = 0.95; // within 5 of the first: only the higher survives
        img[[30, 30]] = 0.5;
        img[[35, 5]] = 0.05; // below threshold
        let p = find_peaks(img.view(), &cfg(5));
        let at: Vec<(usize, usize)> = p.iter().map(|p| (p.row, p.col)).collect();
        assert_eq!(at, vec![(10, 14), (30, 30)]);
        assert!(p[0].value > p[1].value);
        // Border exclusion drops the peak 5 px from the border, only when asked.
        let mut img2 = img.clone();
        img2[[5, 20]] = 0.99;
        assert_eq!(find_peaks(img2.view(), &cfg(3))[0].row, 5);
        let excl = PeakConfig { exclude_border: 6, ..cfg(3) };
        assert!(find_peaks(img2.view(), &excl).iter().all(|p| p.row != 5));
    }

    #[test]
    fn plateau_decodes_to_its_middle_once() {
        let mut img = Array2::<f32>::zeros((30, 30));
        for c in 4..=20 {
            img[[12, c]] = 1.0;
        }
        let p = find_peaks(img.view(), &cfg(2));
        assert_eq!(p.len(), 1);
        assert_eq!((p[0].x, p[0].y, p[0].col, p[0].row), (12.0, 12.0, 12, 12));
    }

    #[test]
    fn bent_top_keeps_a_pixel_of_its_own() {
        // An L: the centroid falls off the top, so the nearest top pixel is the position.
        let mut img = Array2::<f32>::zeros((30, 30));
        for k in 0..12 {
            img[[5, 5 + k]] = 1.0;
            img[[5 + k, 5]] = 1.0;
        }
        let p = find_peaks(img.view(), &cfg(2));
        assert_eq!(p.len(), 1);
        assert_eq!(img[[p[0].row, p[0].col]], 1.0);
        assert_eq!((p[0].x, p[0].y), (p[0].col as f64, p[0].row as f64));
    }
}
