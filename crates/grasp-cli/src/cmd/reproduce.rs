//! `grasp reproduce`: trains the paper net, each ablation and GR-ConvNet with the same seeds, data
//! and epochs on the synthetic benchmark and the real Cornell and Jacquard samples, evaluates every
//! model on the same held-apart images, and writes `docs/results/README.md` with tables and plots.
//!
//! Runs are kept under `--work` (another budget or device than the quick budget on the CPU in a
//! folder of its own, such as `full-cuda`); a run whose `result.json` matches its configuration is
//! not trained again, and an interrupted one resumes, so a reproduction continues where it stopped. The work is
//! `grasp-reproduce`'s; this module parses the arguments and prints the progress.
use clap::builder::{PossibleValuesParser, TypedValueParser};
use grasp_reproduce::{Budget, Planned, Progress, Request, Source};
use grasp_train::DeviceKind;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// `quick`: small inputs and few epochs for a 2-core CPU (about an hour); `full`: the paper's
    /// schedule (224 px, 60 epochs) for a GPU.
    #[arg(long, default_value = "quick",
          value_parser = PossibleValuesParser::new(Budget::ALL.map(Budget::name)).try_map(|s| s.parse::<Budget>()))]
    budget: Budget,
    #[arg(long, default_value = "cpu")]
    device: DeviceKind,
    /// Where the report and plots go.
    #[arg(long, default_value = "docs/results")]
    out: PathBuf,
    /// Where the training runs go (kept, so a rerun continues).
    #[arg(long, default_value = "runs/reproduce")]
    work: PathBuf,
    /// The bank of finished runs (committed beside the report): a run of the same experiment in
    /// it is reused, whichever machine or device made it, and every finished run is added, so a
    /// matrix can be trained over several sessions and machines. It does not follow `--out`: a
    /// report written elsewhere still banks here unless `--bank` names another file too.
    #[arg(long, default_value = "docs/results/runs.json")]
    bank: PathBuf,
    /// Seeds per configuration (at least three for a spread).
    #[arg(long, default_value_t = 3)]
    seeds: u64,
    /// The real Cornell samples (default: `$GRASP_SHARED/datasets/cornell`, else
    /// `../shared/datasets/cornell`).
    #[arg(long)]
    cornell: Option<PathBuf>,
    /// The real Jacquard samples (default like `--cornell`).
    #[arg(long)]
    jacquard: Option<PathBuf>,
    /// Only these data sets (comma separated: synthetic,cornell,jacquard).
    #[arg(long, value_delimiter = ',')]
    datasets: Vec<String>,
    /// Only these configurations (comma separated, e.g. paper,grconvnet).
    #[arg(long, value_delimiter = ',')]
    variants: Vec<String>,
    /// Only these seeds (comma separated, each below --seeds, which still sets the real
    /// samples' folds), e.g. to train the seeds of one configuration in parallel, one process
    /// each, or one after another: `--seeds 3 --only-seeds 2`. On a 2-core CPU one process with
    /// `--threads 2` trains an epoch about twice as fast as each of two with `--threads 1`.
    #[arg(long, value_delimiter = ',')]
    only_seeds: Vec<u64>,
    /// libtorch threads (default: libtorch's choice).
    #[arg(long)]
    threads: Option<usize>,
    /// Also the label study: the paper net with each label mode on the synthetic scenes at
    /// these input sizes (comma separated px, e.g. 112,224), and whether their ranking changes.
    #[arg(long, value_delimiter = ',', value_name = "PX")]
    label_sizes: Vec<usize>,
    /// How the multi-scale loss weighs its three scales: `pixels` (by pixel count, 16 : 4 : 1,
    /// the paper's eq. 15; their runs live in a folder of their own, `quick-cpu-pixels`) or
    /// `equal` (each scale's mean, alike: the matrix before stop 37). The two differ in the
    /// multi-scale nets' runs only; single scale and GR-ConvNet are the same runs under both.
    #[arg(long, default_value = "pixels", value_name = "pixels|equal")]
    scale_loss: grasp_net::ScaleWeights,
    /// Only print where each selected run would come from (its folder, the bank, another
    /// device's folder, a resume, or training from the start) and how many epochs are left to
    /// train; trains, evaluates and writes nothing.
    #[arg(long)]
    plan: bool,
    /// Train nothing: write the report from the runs already finished (their folders, the
    /// bank, another device's folders) and name in it the selected runs that are not, with how
    /// far each got; e.g. a report of a matrix that several sessions are still training.
    #[arg(long, conflicts_with = "plan")]
    report_only: bool,
}

fn shared_dataset(name: &str) -> PathBuf {
    let root =
        std::env::var_os("GRASP_SHARED").map(PathBuf::from).unwrap_or_else(|| PathBuf::from("../shared"));
    root.join("datasets").join(name)
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let plan_only = args.plan;
    let req = request(args);
    if plan_only {
        return print_plan(&grasp_reproduce::plan(&req)?);
    }
    let readme = grasp_reproduce::reproduce(&req, &mut print_progress)?;
    println!("report: {}", readme.display());
    Ok(())
}

/// The request the arguments ask for. Its defaults are clap's, written beside each flag for
/// `--help`; a test holds them equal to [`Request::new`]'s, the library's defaults.
fn request(args: Args) -> Request {
    Request {
        budget: args.budget,
        device: args.device,
        out: args.out,
        work: args.work,
        bank: args.bank,
        seeds: args.seeds,
        cornell: args.cornell.unwrap_or_else(|| shared_dataset("cornell")),
        jacquard: args.jacquard.unwrap_or_else(|| shared_dataset("jacquard")),
        datasets: args.datasets,
        variants: args.variants,
        only_seeds: args.only_seeds,
        threads: args.threads,
        label_sizes: args.label_sizes,
        scale_loss: args.scale_loss,
        report_only: args.report_only,
        command: std::env::var("GRASP_INVOKED_AS")
            .unwrap_or_else(|_| std::env::args().collect::<Vec<_>>().join(" ")),
    }
}

fn print_plan(plan: &[Planned]) -> anyhow::Result<()> {
    let mut left_epochs = 0;
    for p in plan {
        let size = p.size_px.map_or(String::new(), |px| format!(" at {px} px"));
        let (what, left) = match &p.source {
            Source::Folder => ("done (its run folder)".to_string(), 0),
            Source::Bank { machine, device } => (
                format!(
                    "done (the bank: made on {}, {device})",
                    machine.as_deref().unwrap_or("a machine not recorded")
                ),
                0,
            ),
            Source::OtherDevice(path) => (format!("done (merged from {})", path.display()), 0),
            Source::Earlier { dataset, size_px, variant, seed } => {
                let size = size_px.map_or(String::new(), |px| format!(" at {px} px"));
                (format!("the run of {dataset}{size} / {} / seed {seed} above", variant.name()), 0)
            }
            Source::Resume { epochs } => {
                (format!("resumes after epoch {epochs}"), p.epochs.saturating_sub(*epochs))
            }
            Source::Train => ("to train".to_string(), p.epochs),
        };
        left_epochs += left;
        println!("{}{size} / {} / seed {}: {what}", p.dataset, p.variant.name(), p.seed);
    }
    let count = |f: fn(&Source) -> bool| plan.iter().filter(|p| f(&p.source)).count();
    let to_do = count(|s| matches!(s, Source::Train | Source::Resume { .. }));
    let twins = count(|s| matches!(s, Source::Earlier { .. }));
    let twins_text = if twins > 0 { format!(", {twins} the same as a run above") } else { String::new() };
    println!(
        "{} runs: {} done, {to_do} to train{twins_text} (at most {left_epochs} epochs in all)",
        plan.len(),
        count(Source::is_finished)
    );
    Ok(())
}

fn print_progress(p: Progress) {
    match p {
        Progress::Run { index, total, spec, elapsed_s } => eprintln!(
            "[{index}/{total}] {}{} / {} / seed {} ({elapsed_s:.0} s so far)",
            spec.dataset,
            spec.size_px.map_or(String::new(), |px| format!(" at {px} px")),
            spec.variant.name(),
            spec.seed
        ),
        Progress::Reusing { result } => eprintln!("  reusing {}", result.display()),
        Progress::Merging { result, device } => {
            eprintln!("  merging {} (trained on {device})", result.display())
        }
        Progress::Banked { bank, machine, device } => eprintln!(
            "  reusing the run of {} (made on {}, {device})",
            bank.display(),
            machine.unwrap_or("a machine not recorded")
        ),
        Progress::Resuming { checkpoint, epochs } => {
            eprintln!("  resuming {} after {epochs} epochs", checkpoint.display())
        }
        Progress::Unfinished => eprintln!("  not finished: left out of the report (--report-only)"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        args: Args,
    }

    #[test]
    fn the_flags_defaults_are_the_librarys() {
        let cli = request(Cli::try_parse_from(["grasp-reproduce"]).unwrap().args);
        let lib = Request::new(cli.budget, shared_dataset("cornell"), shared_dataset("jacquard"));
        assert_eq!(cli.budget, Budget::Quick);
        assert_eq!(
            (cli.device, &cli.out, &cli.work, &cli.bank, cli.seeds, cli.threads, cli.scale_loss),
            (lib.device, &lib.out, &lib.work, &lib.bank, lib.seeds, lib.threads, lib.scale_loss),
        );
        assert_eq!(cli.report_only, lib.report_only);
        assert_eq!((&cli.cornell, &cli.jacquard), (&lib.cornell, &lib.jacquard));
        assert_eq!(
            (&cli.datasets, &cli.variants, &cli.only_seeds, &cli.label_sizes),
            (&lib.datasets, &lib.variants, &lib.only_seeds, &lib.label_sizes),
        );
    }

    #[test]
    fn report_only_and_plan_exclude_each_other() {
        let parsed = Cli::try_parse_from(["grasp-reproduce", "--plan", "--report-only"]);
        assert!(parsed.is_err());
        assert!(request(Cli::try_parse_from(["grasp-reproduce", "--report-only"]).unwrap().args).report_only);
    }
}
