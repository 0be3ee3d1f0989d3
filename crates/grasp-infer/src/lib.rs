//! Running a trained grasp network, without the training loop: a checkpoint (its sidecar's model
//! settings and checked weights) to the network, the test-time crop, the forward pass, decoding
//! into ranked grasps in original image pixels, robot-frame gripper poses (`robot-pose`), the
//! overlay image, the schema-1 JSON of `grasp predict`, `grasp pose` and `grasp serve`
//! ([`grasps_json`]), and TorchScript export. `grasp-train` builds on it for evaluation.
//!
//! # Library use
//! ```no_run
//! use grasp_infer::{predict_input, read_input, ModelCheckpoint, Predictor, Sources};
//! use std::path::Path;
//!
//! let ckpt = ModelCheckpoint::open(Path::new("runs/example")).unwrap(); // the run's `best`
//! let mut predictor = Predictor::from_checkpoint(&ckpt, tch::Device::Cpu, grasp_net::Precision::Fp32).unwrap();
//! predictor.set_top_n(3);
//! let input = read_input(Path::new("rgb.png"), Path::new("depth.tiff")).unwrap();
//! let sources = Sources { command: "predict", rgb: "rgb.png".into(), depth: "depth.tiff".into(), checkpoint: "best".into() };
//! let (out, _maps) = predict_input(&predictor, &input, None, sources).unwrap();
//! println!("{}", serde_json::to_string(&out).unwrap());
//! ```

pub mod checkpoint;
mod device;
mod error;
pub mod export;
pub mod files;
pub mod grasps_json;
pub mod guard;
pub mod maps;
pub mod overlay;
pub mod predict;
pub mod predictor;

pub use checkpoint::{ModelCheckpoint, ModelMeta};
pub use device::DeviceKind;
pub use error::{describe_mismatch, InferError, Result};
pub use export::{export, ExportInfo};
pub use maps::{input_tensor, to_vec_f32, OutputMaps};
pub use predict::{
    predict_files, predict_input, read_input, Calibration, PoseFrame, PredictOutput, PredictRequest,
    RgbdInput, Sources,
};
pub use predictor::{Predictor, SamplePrediction, WindowChoice};
