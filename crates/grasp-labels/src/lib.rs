//! Training labels: Gaussian-guided (the paper's section III-B), binary (GG-CNN) and 2-D Gaussian
//! encodings of grasp rectangles into quality, angle-class and width maps at three scales, and the
//! decoding of such maps back into ranked grasps. Conventions: `../shared/SPEC.md`; the exact
//! pixel rules are in the docs of [`encode`](mod@encode), [`region`], [`peaks`] and
//! [`decode`](mod@decode).
//!
//! ```
//! use grasp_core::GraspRect;
//! use grasp_labels::{decode, encode, DecodeConfig, EncodeConfig, LabelMode};
//!
//! let cfg = EncodeConfig::new(224, LabelMode::Ggt);
//! let rect = GraspRect::new(100.0, 120.0, 0.5, 60.0, 20.0);
//! let maps = encode(&[rect], &cfg);
//! let full = &maps.scales[0];
//! let grasps = decode(full.quality.view(), full.angle.view(), full.width.view(), &DecodeConfig::for_encoding(&cfg));
//! assert!((grasps[0].rect.x - 100.0).abs() <= 1.0 && (grasps[0].rect.length_px - 60.0).abs() < 1.0);
//! ```

pub mod angle_class;
pub mod blur;
mod config;
pub mod decode;
pub mod encode;
pub mod peaks;
pub mod region;
mod regression;
pub mod visual;

pub use config::{default_width_max, DecodeConfig, EncodeConfig, LabelMode, ParseLabelModeError};
pub use decode::{decode, decode_cos_sin, try_decode, try_decode_cos_sin, DecodeError};
pub use encode::{encode, encode_into, GraspMaps, ScaleMaps};
pub use regression::{encode_regression, RegressionMaps};
