//! `grasp serve`: an HTTP endpoint for the grasp detector. It takes an RGB-D pair and returns the
//! ranked grasps with their robot-frame poses, in the JSON of `grasp predict --json` (schema 1,
//! `docs/formats.md`), so a robot can ask over the network instead of running the binary.
//!
//! # Endpoints
//! - `POST /grasps[?top_n=N]`: `multipart/form-data` with two file fields, `rgb` (a colour PNG)
//!   and `depth` (aligned to it: a float32 TIFF in metres, or a 16-bit PNG / integer TIFF in
//!   millimetres), read by `grasp predict`'s own functions ([`grasp_infer::read_input`]). 200
//!   with the schema-1 document (`"command": "serve"`); 400 with `{"error": ...}` for a bad upload.
//! - `GET /health`: 200 with `{"status": "ok", "schema": 1, "checkpoint": ..., ...}`.
//!
//! The network runs on blocking threads, one request at a time (libtorch uses every core for one
//! image); the HTTP side is axum on tokio. The server binds loopback unless told otherwise.
//!
//! # Library use
//! ```no_run
//! use grasp_serve::{start, GraspService, ServeConfig};
//! use std::sync::Arc;
//!
//! let cfg = ServeConfig::new("runs/quick".into(), "cam.yaml".into(), "T.json".into());
//! let service = Arc::new(GraspService::load(cfg).unwrap());
//! let server = start(service, "127.0.0.1:0".parse().unwrap(), grasp_serve::MAX_UPLOAD_BYTES).unwrap();
//! println!("listening on http://{}", server.addr());
//! server.join().unwrap();
//! ```
//! [`bench::bench_serve`] measures requests per second and latency percentiles on loopback.

pub mod bench;
mod error;
mod http;
mod service;

pub use error::ServeError;
pub use http::{router, start, Server, MAX_UPLOAD_BYTES};
pub use service::{GraspService, ServeConfig, Upload};
