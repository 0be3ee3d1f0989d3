//! `grasp import-grconvnet`: an official GR-ConvNet3 file (pickled model or state dict) as one of
//! our checkpoints (library: `grasp_train::grconvnet_import`).
use anyhow::{Context, Result};
use grasp_dataset::InputMode;
use grasp_train::grconvnet_import::{import_grconvnet, ImportRequest};
use std::path::PathBuf;

const NOTES: &str = "\
Reading: the file is read by the PyTorch that `cargo xtask libtorch` provisions (python3 with that
torch on PYTHONPATH, or $GRASP_PYTHON), because a pickle is code: the safe weights_only loader is
tried first, and a whole pickled model is read with an unpickler that only resolves torch.nn
layers, tensors and stand-ins for the official inference.models classes; nothing else is run.

Decoding differs from the official evaluation: it multiplies the width output by 150 px, while
its training divided label widths by S/2 (112 px at S = 224). Our checkpoint decodes with the
training scale (S/2), so our widths are 112/150 of what the official post_process reports.";

#[derive(clap::Args, Debug)]
#[command(after_long_help = NOTES)]
pub struct Args {
    /// The official file: a pickled GenerativeResnet (`torch.save(net)` of train_network.py, often
    /// without an extension) or a state dict (.pt, .pth).
    #[arg(long, value_name = "FILE")]
    pub weights: PathBuf,
    /// Folder for the checkpoint (best.safetensors + best.json); pass it as --checkpoint DIR.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// The model's input: rgbd, depth or rgb. Inferred from conv1.weight when left out.
    #[arg(long, value_name = "rgbd|depth|rgb")]
    pub input: Option<InputMode>,
    /// Print the outcome as JSON.
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: Args) -> Result<()> {
    let req = ImportRequest { weights: a.weights.clone(), out: a.out.clone(), input: a.input };
    let done = import_grconvnet(&req).with_context(|| format!("importing {}", a.weights.display()))?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&done)?);
        return Ok(());
    }
    println!(
        "read {} ({}, {} tensors): GR-ConvNet3, channel_size {}, input {}, {} parameters",
        a.weights.display(),
        done.read,
        done.tensors,
        done.channel_size,
        done.input,
        done.parameters
    );
    println!("wrote {}", done.checkpoint.display());
    println!(
        "use it: grasp eval --checkpoint {} ... (widths decode at S/2, not x150: see --help)",
        a.out.display()
    );
    Ok(())
}
