//! `grasp`: train, evaluate and run the grasp detector from the command line.
//!
//! One module per subcommand under `cmd/`, each with its `Args` and `run`.
use clap::{Parser, Subcommand};

mod cmd;

#[derive(Parser, Debug)]
#[command(
    name = "grasp",
    version,
    about = "Robot grasp detection: Gaussian-guided labels, deformable convolution, global-local fusion"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Check the libtorch installation: path, version, CUDA, threads.
    Doctor(cmd::doctor::Args),
    /// Count images, grasps and objects of a Cornell or Jacquard folder.
    DatasetStats(cmd::dataset_stats::Args),
    /// Distributions of a data set's scenes and grasps beside the synthetic generator's.
    SceneStats(cmd::scene_stats::Args),
    /// Write a synthetic table-top data set in the Cornell layout.
    Synth(cmd::synth::Args),
    /// Draw a sample's ground-truth rectangles on its image.
    ShowSample(cmd::show_sample::Args),
    /// Render a sample's training labels to .npy and .png files.
    EncodeLabels(cmd::encode_labels::Args),
    /// Check the exact rectangle metric against a fixture file and time it.
    BenchMetric(cmd::bench_metric::Args),
    /// Check our deformable convolution against torchvision fixtures.
    CheckDeform(cmd::check_deform::Args),
    /// Print a model's parameter count and multiply-adds.
    ModelInfo(cmd::model_info::Args),
    /// Time inference of a model at batch 1.
    BenchInfer(cmd::bench_infer::Args),
    /// Turn image grasps into gripper poses in the robot's frame.
    Pose(cmd::pose::Args),
    /// Train a model.
    Train(Box<cmd::train::Args>),
    /// Evaluate a checkpoint with the rectangle metric and its sweeps.
    Eval(cmd::eval::Args),
    /// Choose the test-time crop window for a camera on labelled images, with a nested cross-validated estimate.
    CalibrateWindow(cmd::calibrate_window::Args),
    /// Detect grasps in an RGB-D image.
    Predict(cmd::predict::Args),
    /// Export a checkpoint as a TorchScript module.
    Export(cmd::export::Args),
    /// Import an official GR-ConvNet3 file (pickled model or state dict) as a checkpoint.
    ImportGrconvnet(cmd::import_grconvnet::Args),
    /// Serve ranked grasps with robot-frame poses over HTTP (loopback by default).
    Serve(cmd::serve::Args),
    /// Requests per second and latency percentiles of `serve`, on loopback.
    BenchServe(cmd::bench_serve::Args),
    /// Time training steps, with and without the data pipeline.
    BenchTrain(cmd::bench_train::Args),
    /// Train and evaluate the paper net, its ablations and GR-ConvNet; write the report.
    Reproduce(cmd::reproduce::Args),
}

fn main() -> anyhow::Result<()> {
    // Before any tensor: freed activations stay in the heap for the next step (grasp-net's alloc).
    grasp_net::alloc::keep_freed_memory();
    // Checkpoints, exports and reports record the commit this binary was built from.
    if let Some(describe) = option_env!("GRASP_GIT_DESCRIBE") {
        grasp_infer::checkpoint::set_git_describe(describe);
    }
    let cli = Cli::parse();
    match cli.command {
        Command::Doctor(a) => cmd::doctor::run(a),
        Command::DatasetStats(a) => cmd::dataset_stats::run(a),
        Command::SceneStats(a) => cmd::scene_stats::run(a),
        Command::Synth(a) => cmd::synth::run(a),
        Command::ShowSample(a) => cmd::show_sample::run(a),
        Command::EncodeLabels(a) => cmd::encode_labels::run(a),
        Command::BenchMetric(a) => cmd::bench_metric::run(a),
        Command::CheckDeform(a) => cmd::check_deform::run(a),
        Command::ModelInfo(a) => cmd::model_info::run(a),
        Command::BenchInfer(a) => cmd::bench_infer::run(a),
        Command::Pose(a) => cmd::pose::run(a),
        Command::Train(a) => cmd::train::run(*a),
        Command::Eval(a) => cmd::eval::run(a),
        Command::CalibrateWindow(a) => cmd::calibrate_window::run(a),
        Command::Predict(a) => cmd::predict::run(a),
        Command::Export(a) => cmd::export::run(a),
        Command::ImportGrconvnet(a) => cmd::import_grconvnet::run(a),
        Command::Serve(a) => cmd::serve::run(a),
        Command::BenchServe(a) => cmd::bench_serve::run(a),
        Command::BenchTrain(a) => cmd::bench_train::run(a),
        Command::Reproduce(a) => cmd::reproduce::run(a),
    }
}
