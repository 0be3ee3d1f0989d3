//! Grasp datasets: the Cornell and Jacquard loaders, the synthetic table-top scene generator (the
//! built-in default data), image-wise and object-wise splits, crops, augmentation and the network
//! input tensors. Conventions: `../shared/SPEC.md`.
//!
//! Reading is exact and strict: label files are parsed from raw bytes (CRLF, trailing spaces,
//! `NaN` rectangles dropped and counted), every error names the file (and the line), and no input
//! makes the loaders panic.
//!
//! ```
//! use grasp_dataset::{io, CornellDataset, Dataset};
//! use ndarray::{Array2, Array3};
//!
//! // A one-image Cornell folder: RGB, depth (metres) and positive rectangles (4 corners each).
//! let root = std::env::temp_dir().join(format!("grasp-dataset-doc-{}", std::process::id()));
//! std::fs::create_dir_all(root.join("01"))?;
//! io::write_rgb_png(&root.join("01/pcd0100r.png"), &Array3::from_elem((48, 64, 3), 128))?;
//! io::write_depth_tiff(&root.join("01/pcd0100d.tiff"), &Array2::from_elem((48, 64), 0.7))?;
//! io::write_text(&root.join("01/pcd0100cpos.txt"), "10 20\r\n30 20\r\n30 30\r\n10 30\r\n")?;
//! io::write_text(&root.join("01/pcd0100cneg.txt"), "")?;
//!
//! let ds = CornellDataset::open(&root, &Default::default())?;
//! let sample = ds.get(0)?;
//! assert_eq!((ds.len(), sample.id.as_str()), (1, "pcd0100"));
//! assert_eq!(sample.rgb.dim(), (48, 64, 3));
//! let r = sample.positives[0]; // centre (20, 25), opening 20 px along x, jaw 10 px
//! assert_eq!((r.x, r.y, r.length_px, r.jaw_px), (20.0, 25.0, 20.0, 10.0));
//! std::fs::remove_dir_all(&root)?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod affine;
mod augment;
mod cache;
mod combine;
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
mod mask;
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
pub use combine::{ConcatDataset, TruncatedDataset};
pub use cornell::{CornellDataset, CornellOptions};
pub use crop::{
    centre_depth_m, test_crop, test_crop_with_mask, CropConfig, CropMode, CropTransform, CroppedSample,
    MAX_CROP_SIZE_PX, MAX_FOCAL_PX, MAX_WINDOW_M,
};
pub use dataset::{depth_warning, labels_warning, open, Dataset, DatasetFormat};
pub use error::DatasetError;
pub use input::{to_input, write_input, InputMode};
pub use jacquard::{JacquardDataset, JacquardDepth, JacquardOptions};
pub use loader::{stack_inputs, training_loader, Loader, LoaderConfig, LoaderIter, TrainItem};
pub use mask::{mask_iou, object_centre, object_mask_above, object_mask_from_depth, OBJECT_HEIGHT_M};
pub use sample::Sample;
pub use stats::{stats, DatasetStats};
pub use table::{height_above_table, ASSUMED_FOCAL_FRACTION};
