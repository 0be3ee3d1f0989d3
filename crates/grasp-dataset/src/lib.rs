//! Grasp datasets: the Cornell and Jacquard loaders, the synthetic table-top scene generator (the
//! built-in default data), image-wise and object-wise splits, crops, augmentation and the network
//! input tensors. Conventions: `../shared/SPEC.md`.
//!
//! Reading is exact and strict: label files are parsed from raw bytes (CRLF, trailing spaces,
//! `NaN` rectangles dropped and counted), every error names the file (and the line), and no input
//! makes the loaders panic.

mod affine;
mod augment;
mod cache;
pub mod cornell;
mod crop;
mod dataset;
pub mod draw;
mod error;
pub mod inpaint;
mod input;
pub mod io;
pub mod jacquard;
pub mod labels;
mod loader;
pub mod pcd;
mod sample;
pub mod scene_stats;
pub mod split;
mod stats;
pub mod synth;
mod table;
mod warp;

pub use affine::Affine;
pub use augment::{augmented_crop, augmented_crop_with_mask, AugmentConfig, Rotation};
pub use cache::{default_cache_budget, CachedDataset, CachedSample};
pub use cornell::{CornellDataset, CornellOptions};
pub use crop::{
    test_crop, test_crop_with_mask, CropConfig, CropMode, CropTransform, CroppedSample, MAX_CROP_SIZE_PX,
};
pub use dataset::{depth_warning, labels_warning, open, Dataset, DatasetFormat};
pub use error::DatasetError;
pub use input::{to_input, write_input, InputMode};
pub use jacquard::{JacquardDataset, JacquardDepth, JacquardOptions};
pub use loader::{stack_inputs, training_loader, Loader, LoaderConfig, LoaderIter, TrainItem};
pub use sample::Sample;
pub use stats::{stats, DatasetStats};
pub use table::{
    height_above_table, object_centre, object_mask_above, object_mask_from_depth, ASSUMED_FOCAL_FRACTION,
    OBJECT_HEIGHT_M,
};
