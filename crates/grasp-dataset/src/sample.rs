use crate::mask::object_mask_from_depth;
use grasp_core::GraspRect;
use ndarray::{Array2, Array3};

/// One RGB-D image with its grasp rectangles (pixels of this image).
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    pub id: String,
    pub object_id: String,
    /// `(rows, cols, 3)`.
    pub rgb: Array3<u8>,
    /// `(rows, cols)`, metres, holes inpainted.
    pub depth: Array2<f32>,
    /// The object mask when the data set has one (Jacquard `mask.png`).
    pub mask: Option<Array2<bool>>,
    pub positives: Vec<GraspRect>,
    pub negatives: Vec<GraspRect>,
}

impl Sample {
    /// The data set's mask if present, else [`object_mask_from_depth`].
    pub fn object_mask(&self) -> Array2<bool> {
        match &self.mask {
            Some(m) => m.clone(),
            None => object_mask_from_depth(&self.depth),
        }
    }

    pub fn rows(&self) -> usize {
        self.depth.nrows()
    }

    pub fn cols(&self) -> usize {
        self.depth.ncols()
    }

    /// Bytes held by the decoded arrays (for cache budgets).
    pub fn heap_bytes(&self) -> usize {
        self.rgb.len() + self.depth.len() * 4 + self.mask.as_ref().map_or(0, |m| m.len())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mask::{object_centre, object_mask_from_depth};

    #[test]
    fn finds_a_box_on_an_oblique_table() {
        let (rows, cols) = (120, 160);
        // A table seen obliquely (range grows towards the top of the image, faster than linearly
        // as in Cornell) and a 3 cm box on it.
        let mut depth = Array2::from_shape_fn((rows, cols), |(r, c)| {
            let t = (rows - r) as f32 / rows as f32;
            0.85 + 0.3 * t + 0.2 * t * t + 0.0003 * c as f32
        });
        for r in 40..70 {
            for c in 50..70 {
                depth[(r, c)] -= 0.03;
            }
        }
        let mask = object_mask_from_depth(&depth);
        for ((r, c), &m) in mask.indexed_iter() {
            // The 5x5 smoothing may blur the mask's edge by a pixel.
            let in_box = (41..69).contains(&r) && (51..69).contains(&c);
            let near_box = (38..72).contains(&r) && (48..72).contains(&c);
            assert!(!in_box || m, "box pixel ({r},{c}) missing");
            assert!(near_box || !m, "table/floor pixel ({r},{c}) marked");
        }
        let centre = object_centre(&mask).unwrap();
        assert!((centre.x - 59.5).abs() < 1.0 && (centre.y - 54.5).abs() < 1.0, "{centre:?}");
    }
}
