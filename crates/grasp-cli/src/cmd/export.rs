//! `grasp export`: a TorchScript module traced from a checkpoint (library: `grasp_infer::export`).
use anyhow::{Context, Result};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Checkpoint: its .safetensors or .json sidecar, or a run folder (its best checkpoint).
    #[arg(long, value_name = "FILE")]
    pub checkpoint: PathBuf,
    #[arg(long, value_name = "model.pt")]
    pub out: PathBuf,
    /// Print the description (input shape, output channels) as JSON.
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: Args) -> Result<()> {
    let info = grasp_infer::export(&a.checkpoint, &a.out)
        .with_context(|| format!("exporting {}", a.checkpoint.display()))?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&info)?);
        return Ok(());
    }
    println!(
        "wrote {} (input {:?}: {}; outputs {})",
        info.module,
        info.input_shape,
        info.input_channels,
        info.outputs.join(", ")
    );
    println!("description: {}", grasp_infer::export::sidecar_of(&a.out).display());
    println!("python: m = torch.jit.load({:?}); outputs = m(x)", info.module);
    Ok(())
}
