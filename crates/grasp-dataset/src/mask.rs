//! The object mask from depth (the one every command and the metric's centre-on-object check use
//! where a data set has no mask), the objects' centre, and mask IoU.
use crate::table::height_above_table;
use grasp_core::Point;
use ndarray::Array2;

/// Height above the table surface (as a range difference, metres) from which a pixel counts as
/// object. Cornell's Kinect depth at about 1.1 m is noisy by a few millimetres; flat objects (a
/// remote) stand about 1.5 cm.
pub const OBJECT_HEIGHT_M: f32 = 0.008;
/// Steps of the hysteresis growth (one: measured on the shared Jacquard scenes, it lifts the
/// worst IoU with rendered depth from 0.88 to 0.89 and keeps stereo depth's above 0.74; two or
/// more lower stereo's to 0.68).
const GROW_STEPS: usize = 1;

/// Pixels of the objects standing on the table. The table surface comes from
/// [`height_above_table`] (inverse depth detrended by a robust quadric, then a grey-scale opening
/// over an eighth of the image width). A pixel is object when it stands at least
/// [`OBJECT_HEIGHT_M`] above that surface; connected regions of such pixels that touch the image
/// border or whose centroid lies over 0.3 image widths from the image centre are dropped (they
/// are the scene around the table: Cornell's back board and the floor past the table's edge,
/// Jacquard's rendering corners, not an object placed in front of the camera; specks are kept, as
/// a flashlight lying flat shows as little more). The rest grow by
/// `GROW_STEPS` pixel into the pixels at least half that high (hysteresis: the thin, low edges
/// of Jacquard's rendered objects join them; more steps follow stereo depth's fattened edges onto
/// the table).
pub fn object_mask_from_depth(depth: &Array2<f32>) -> Array2<bool> {
    object_mask_above(depth, OBJECT_HEIGHT_M)
}

/// Like [`object_mask_from_depth`] with another threshold. The threshold grows with the square of
/// range beyond 1.2 m, as structured-light noise does.
pub fn object_mask_above(depth: &Array2<f32>, height_m: f32) -> Array2<bool> {
    let h = height_above_table(depth);
    let threshold = |d: f32| height_m * (d / 1.2).powi(2).max(1.0);
    let strong = ndarray::Zip::from(&h).and(depth).map_collect(|&h, &d| h > threshold(d));
    let weak: Vec<bool> = h.iter().zip(depth).map(|(&h, &d)| h > 0.5 * threshold(d)).collect();
    let (rows, cols) = depth.dim();
    let mut mask = vec![false; rows * cols];
    let mut frontier = Vec::new();
    for region in regions(&strong).into_iter().filter(|g| !g.border && g.central(rows, cols)) {
        region.pixels.iter().for_each(|&k| mask[k] = true);
        frontier.extend(region.pixels);
    }
    // Bounded growth: noise connected to an object cannot carry the mask across the table.
    for _ in 0..GROW_STEPS {
        let mut next = Vec::new();
        for k in frontier {
            let (r, c) = (k / cols, k % cols);
            for kk in neighbours(k, r, c, rows, cols).into_iter().flatten() {
                if weak[kk] && !mask[kk] {
                    mask[kk] = true;
                    next.push(kk);
                }
            }
        }
        frontier = next;
    }
    Array2::from_shape_vec((rows, cols), mask).expect("one value per pixel")
}

/// Regions smaller than this are specks to [`object_centre`] (153 px at 640 x 480).
fn speck_px(rows: usize, cols: usize) -> usize {
    ((rows * cols) / 2000).max(20)
}

/// The 4-neighbours of pixel `k` at `(r, c)` that lie in the image.
fn neighbours(k: usize, r: usize, c: usize, rows: usize, cols: usize) -> [Option<usize>; 4] {
    [
        (r > 0).then(|| k - cols),
        (r + 1 < rows).then(|| k + cols),
        (c > 0).then(|| k - 1),
        (c + 1 < cols).then(|| k + 1),
    ]
}

/// A 4-connected region of a mask: its pixels (row-major indices) and whether it touches the
/// image border.
struct Region {
    pixels: Vec<usize>,
    border: bool,
}

impl Region {
    /// Pixel centroid `(column, row)`.
    fn centroid(&self, cols: usize) -> (f64, f64) {
        let n = self.pixels.len().max(1) as f64;
        let sx: f64 = self.pixels.iter().map(|&k| (k % cols) as f64).sum();
        let sy: f64 = self.pixels.iter().map(|&k| (k / cols) as f64).sum();
        (sx / n, sy / n)
    }

    /// The centroid lies within 0.3 image widths of the image centre, where objects are placed.
    fn central(&self, rows: usize, cols: usize) -> bool {
        let (x, y) = self.centroid(cols);
        (x - (cols as f64 - 1.0) / 2.0).hypot(y - (rows as f64 - 1.0) / 2.0) <= 0.3 * cols as f64
    }
}

/// The 4-connected regions of `mask`, in row-major order of their first pixel.
fn regions(mask: &Array2<bool>) -> Vec<Region> {
    let (rows, cols) = mask.dim();
    let m: Vec<bool> = mask.iter().copied().collect();
    let mut seen = vec![false; rows * cols];
    let mut out = Vec::new();
    let mut stack = Vec::new();
    for start in 0..rows * cols {
        if !m[start] || seen[start] {
            continue;
        }
        seen[start] = true;
        stack.push(start);
        let mut region = Region { pixels: Vec::new(), border: false };
        while let Some(k) = stack.pop() {
            let (r, c) = (k / cols, k % cols);
            region.pixels.push(k);
            region.border |= r == 0 || c == 0 || r + 1 == rows || c + 1 == cols;
            for kk in neighbours(k, r, c, rows, cols).into_iter().flatten() {
                if m[kk] && !seen[kk] {
                    seen[kk] = true;
                    stack.push(kk);
                }
            }
        }
        out.push(region);
    }
    out
}

/// Centre of the objects in a mask. Candidates are the connected regions that do not touch the
/// image border and are not specks (regions on the border are background clutter: Cornell's back
/// board, the floor) and lie within 0.3 image widths of the image centre (objects are placed in
/// front of the camera; Cornell's far clutter is not); the one nearest the image centre is taken,
/// together with the candidates within a fifth of the image width of it (the other objects of a
/// cluttered scene), and their pixel centroid returned. `None` when there is no candidate (an
/// object too flat for the depth sensor, such as Cornell's glasses): callers then use the image
/// centre.
pub fn object_centre(mask: &Array2<bool>) -> Option<Point> {
    let (rows, cols) = mask.dim();
    let min_px = speck_px(rows, cols);
    let (cx, cy) = ((cols as f64 - 1.0) / 2.0, (rows as f64 - 1.0) / 2.0);
    // (sum of columns, sum of rows, pixels) of each candidate.
    let candidates: Vec<(f64, f64, usize)> = regions(mask)
        .into_iter()
        .filter(|g| !g.border && g.pixels.len() >= min_px && g.central(rows, cols))
        .map(|g| {
            let (x, y) = g.centroid(cols);
            let n = g.pixels.len();
            (x * n as f64, y * n as f64, n)
        })
        .collect();
    let centroid = |g: &(f64, f64, usize)| (g.0 / g.2 as f64, g.1 / g.2 as f64);
    let nearest = candidates
        .iter()
        .map(centroid)
        .min_by(|a, b| (a.0 - cx).hypot(a.1 - cy).total_cmp(&(b.0 - cx).hypot(b.1 - cy)))?;
    let reach = cols as f64 / 5.0;
    let (mut sx, mut sy, mut n) = (0.0, 0.0, 0usize);
    for g in candidates.iter().filter(|g| {
        let c = centroid(g);
        (c.0 - nearest.0).hypot(c.1 - nearest.1) <= reach
    }) {
        sx += g.0;
        sy += g.1;
        n += g.2;
    }
    Some(Point::new(sx / n as f64, sy / n as f64))
}

/// Intersection over union of two masks of the same shape; `None` when their shapes differ or
/// both are empty.
pub fn mask_iou(a: &Array2<bool>, b: &Array2<bool>) -> Option<f64> {
    if a.dim() != b.dim() {
        return None;
    }
    let (mut inter, mut union) = (0usize, 0usize);
    for (&x, &y) in a.iter().zip(b) {
        inter += usize::from(x && y);
        union += usize::from(x || y);
    }
    (union > 0).then(|| inter as f64 / union as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regions_on_the_border_or_far_from_the_centre_are_not_objects() {
        // A flat table at 1 m, a 2 cm box in the middle, a raised strip along the right border
        // (clutter past the table's edge) and a bump near the top-left corner.
        let (rows, cols) = (120, 160);
        let mut depth = Array2::from_elem((rows, cols), 1.0f32);
        let box_px = |r: usize, c: usize| (50..70).contains(&r) && (70..90).contains(&c);
        for ((r, c), d) in depth.indexed_iter_mut() {
            if box_px(r, c) || (10..18).contains(&r) && (8..16).contains(&c) {
                *d -= 0.02;
            } else if c >= 150 {
                *d -= 0.05;
            }
        }
        let mask = object_mask_from_depth(&depth);
        for ((r, c), &m) in mask.indexed_iter() {
            let near_box = (49..71).contains(&r) && (69..91).contains(&c);
            assert!(near_box || !m, "({r}, {c}) marked");
        }
        assert!(mask[(60, 80)]);
        assert_eq!(mask_iou(&mask, &mask), Some(1.0));
        assert_eq!(mask_iou(&mask, &Array2::from_elem((2, 2), false)), None);
    }
}
