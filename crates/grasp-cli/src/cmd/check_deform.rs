//! `grasp check-deform`: our deformable convolution against torchvision's reference cases.
use std::path::PathBuf;

use anyhow::Context;
use grasp_net::deform::fixtures::{check_dir, default_dir, TOLERANCE};

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Folder of `*.json` cases [default: $GRASP_DEFORM_FIXTURES, else $GRASP_SHARED/fixtures/deform_conv]
    #[arg(long)]
    pub fixtures: Option<PathBuf>,
    /// Print `{"cases", "max_rel_error_output", "max_rel_error_grad"}` as JSON.
    #[arg(long)]
    pub json: bool,
    /// Where to run the check: cpu, cuda, cuda:N.
    #[arg(long, default_value = "cpu")]
    pub device: String,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let dir = args.fixtures.unwrap_or_else(default_dir);
    let device = grasp_net::parse_device(&args.device)?;
    let summary =
        check_dir(&dir, device).with_context(|| format!("checking fixtures in {}", dir.display()))?;
    if args.json {
        let doc = serde_json::json!({
            "cases": summary.cases,
            "max_rel_error_output": summary.max_rel_error_output,
            "max_rel_error_grad": summary.max_rel_error_grad,
        });
        println!("{doc}");
    } else {
        for r in &summary.results {
            let grads: Vec<String> = r.rel_error_grads.iter().map(|(n, e)| format!("{n} {e:.2e}")).collect();
            println!("{:<12} output {:.2e}  grads: {}", r.name, r.rel_error_output, grads.join(", "));
        }
        println!(
            "{} cases: max relative error output {:.2e}, gradients {:.2e} (tolerance {TOLERANCE:.0e})",
            summary.cases, summary.max_rel_error_output, summary.max_rel_error_grad
        );
    }
    if !summary.passed() {
        anyhow::bail!(
            "deformable conv differs from torchvision: output {:.3e}, gradients {:.3e} (tolerance {TOLERANCE:.0e})",
            summary.max_rel_error_output,
            summary.max_rel_error_grad
        );
    }
    Ok(())
}
