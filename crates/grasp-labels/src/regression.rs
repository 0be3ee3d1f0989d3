//! Targets of the GR-ConvNet baseline (Kumra et al.), as its `GraspRectangles.draw` makes them:
//! binary quality inside the middle-third region, `cos 2 theta`, `sin 2 theta` and width there;
//! or, to test the paper's label claim on this net, the graded quality of `ggt` / `gauss2d`.
//!
//! Same regions, scales and pixel rule as [`crate::encode`]. With binary labels, as in the
//! anchors, a later rectangle overwrites an earlier one where they overlap; outside every region
//! the angle is 0, so `cos2 = 1`, `sin2 = 0`, quality and width 0.
use crate::config::{EncodeConfig, LabelMode};
use crate::encode::{to_scale, QualityFn};
use crate::region::Region;
use grasp_core::GraspRect;
use ndarray::Array2;

/// One scale of regression targets, each `H x W`.
#[derive(Clone, Debug, PartialEq)]
pub struct RegressionMaps {
    pub quality: Array2<f32>,
    pub cos2: Array2<f32>,
    pub sin2: Array2<f32>,
    pub width: Array2<f32>,
}

impl RegressionMaps {
    /// The background: no grasp anywhere (angle 0).
    pub fn empty(side: usize) -> Self {
        Self {
            quality: Array2::zeros((side, side)),
            cos2: Array2::ones((side, side)),
            sin2: Array2::zeros((side, side)),
            width: Array2::zeros((side, side)),
        }
    }
}

/// Regression targets at every scale of `cfg` (index 0 = S). Quality follows `cfg.mode` as in
/// [`crate::encode()`]; with binary labels a later rectangle overwrites an earlier one at a pixel (as
/// GR-ConvNet's own targets do), with graded labels (`ggt`, `gauss2d`) the rectangle of greatest
/// quality at the pixel gives angle and width, so a region's centre is not overwritten by a
/// neighbour's edge.
pub fn encode_regression(rects: &[GraspRect], cfg: &EncodeConfig) -> Vec<RegressionMaps> {
    (0..cfg.scales)
        .map(|s| {
            let side = cfg.scale_size(s);
            let mut maps = RegressionMaps::empty(side);
            for rect in rects {
                let Some(region) = Region::new(&to_scale(rect, s), cfg.region_ratio) else { continue };
                let (sin2, cos2) = (2.0 * rect.theta).sin_cos();
                let width = (rect.length_px / cfg.width_max_px).clamp(0.0, 1.0) as f32;
                let quality = QualityFn::new(cfg.mode, &region);
                region.for_each_pixel(side, side, |col, row, a, b| {
                    let q = quality.eval(a, b);
                    if cfg.mode != LabelMode::Binary && q < maps.quality[[row, col]] {
                        return;
                    }
                    maps.quality[[row, col]] = q;
                    maps.cos2[[row, col]] = cos2 as f32;
                    maps.sin2[[row, col]] = sin2 as f32;
                    maps.width[[row, col]] = width;
                });
            }
            maps
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn quality_is_the_class_labels_quality_in_every_mode() {
        let rects = [
            GraspRect::new(30.0, 30.0, 0.3, 30.0, 20.0),
            GraspRect::new(36.0, 28.0, -1.1, 24.0, 14.0),
            GraspRect::new(12.0, 50.0, 1.4, 18.0, 9.0),
        ];
        for mode in [LabelMode::Binary, LabelMode::Ggt, LabelMode::Gauss2d] {
            let cfg = EncodeConfig::new(64, mode);
            let reg = encode_regression(&rects, &cfg);
            let cls = crate::encode(&rects, &cfg);
            for (s, (r, c)) in reg.iter().zip(&cls.scales).enumerate() {
                assert_eq!(r.quality, c.quality, "{mode:?} scale {s}");
            }
        }
        // Graded labels: where two regions overlap, angle and width come from the higher quality.
        let cfg = EncodeConfig::new(64, LabelMode::Ggt);
        let centre = GraspRect::new(30.0, 30.0, 0.0, 30.0, 20.0);
        let beside = GraspRect::new(34.0, 30.0, std::f64::consts::FRAC_PI_4, 30.0, 20.0);
        let m = &encode_regression(&[centre, beside], &cfg)[0];
        assert_relative_eq!(m.cos2[[30, 30]], 1.0);
        assert_relative_eq!(m.width[[30, 30]], 30.0 / 32.0);
    }

    #[test]
    fn later_rectangle_overwrites_and_background_is_angle_zero() {
        let cfg = EncodeConfig::new(64, LabelMode::Binary);
        let a = GraspRect::new(30.0, 30.0, 0.0, 30.0, 20.0);
        let b = GraspRect::new(30.0, 30.0, std::f64::consts::FRAC_PI_4, 24.0, 20.0);
        let m = encode_regression(&[a, b], &cfg);
        assert_eq!(m.len(), 3);
        let top = &m[0];
        assert_eq!(top.quality[[30, 30]], 1.0);
        assert_relative_eq!(top.cos2[[30, 30]], 0.0, epsilon = 1e-6);
        assert_relative_eq!(top.sin2[[30, 30]], 1.0);
        assert_relative_eq!(top.width[[30, 30]], 24.0 / 32.0);
        assert_eq!(
            (top.quality[[0, 0]], top.cos2[[0, 0]], top.sin2[[0, 0]], top.width[[0, 0]]),
            (0.0, 1.0, 0.0, 0.0)
        );
        assert_eq!(m[2].quality.dim(), (16, 16));
        assert_eq!(m[2].quality[[7, 7]], 1.0);
    }
}
