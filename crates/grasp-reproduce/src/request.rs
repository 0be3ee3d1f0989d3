//! A reproduction's request: which runs of the matrix, on what device, and where their folders,
//! the bank and the report go.
use crate::matrix::{self, Budget, RunSpec};
use crate::ReproduceError;
use grasp_net::ScaleWeights;
use grasp_train::{DeviceKind, TrainConfig};
use std::path::PathBuf;

/// One reproduction: which runs, on what, and where they and the report go.
#[derive(Clone, Debug)]
pub struct Request {
    pub budget: Budget,
    pub device: DeviceKind,
    /// Where the report and plots go.
    pub out: PathBuf,
    /// Where the training runs go (kept, so a rerun continues).
    pub work: PathBuf,
    /// Every finished run, read for runs to reuse and added to after each ([`crate::Bank`]).
    pub bank: PathBuf,
    /// Seeds per configuration (at least one; three for a spread).
    pub seeds: u64,
    pub cornell: PathBuf,
    pub jacquard: PathBuf,
    /// Only these data sets (their names); empty: all.
    pub datasets: Vec<String>,
    /// Only these configurations (their names); empty: all.
    pub variants: Vec<String>,
    /// Only these seeds (each below `seeds`, which still sets the real samples' folds); empty:
    /// all. Lets the seeds of one configuration train in parallel, one process each.
    pub only_seeds: Vec<u64>,
    /// libtorch threads (none: libtorch's choice).
    pub threads: Option<usize>,
    /// Input sizes of the label study ([`crate::label_study`]); empty: not run.
    pub label_sizes: Vec<usize>,
    /// How the multi-scale loss weighs its scales ([`ScaleWeights`]); applies to the nets with
    /// three outputs only, so the single-output runs (single scale, GR-ConvNet) are the same
    /// experiments under either weighting and are trained once for both.
    pub scale_loss: ScaleWeights,
    /// Train nothing: the report is written from the runs already finished (their folders, the
    /// bank, another device's folders) and names the selected runs that are not.
    pub report_only: bool,
    /// The command line the report names.
    pub command: String,
}

impl Request {
    /// The defaults of `grasp reproduce` on the given real samples.
    pub fn new(budget: Budget, cornell: impl Into<PathBuf>, jacquard: impl Into<PathBuf>) -> Self {
        Self {
            budget,
            device: DeviceKind::Cpu,
            out: PathBuf::from("docs/results"),
            work: PathBuf::from("runs/reproduce"),
            bank: PathBuf::from("docs/results/runs.json"),
            seeds: 3,
            cornell: cornell.into(),
            jacquard: jacquard.into(),
            datasets: Vec::new(),
            variants: Vec::new(),
            only_seeds: Vec::new(),
            threads: None,
            label_sizes: Vec::new(),
            scale_loss: ScaleWeights::Pixels,
            report_only: false,
            command: "grasp reproduce".into(),
        }
    }

    /// The runs of the matrix this request selects, in training order.
    pub fn specs(&self) -> Result<Vec<RunSpec>, ReproduceError> {
        if self.seeds < 1 {
            return Err(ReproduceError::NoSeeds);
        }
        let mut specs = matrix::runs(self.budget, self.seeds, &self.cornell, &self.jacquard, &self.work);
        if !self.datasets.is_empty() {
            specs.retain(|s| self.datasets.iter().any(|d| d == s.dataset.name()));
            if specs.is_empty() {
                return Err(ReproduceError::NoDataset(self.datasets.clone()));
            }
        }
        specs.extend(crate::label_study::label_runs(self.budget, self.seeds, &self.label_sizes, &self.work));
        if !self.variants.is_empty() {
            specs.retain(|s| self.variants.iter().any(|v| v == s.variant.name()));
            if specs.is_empty() {
                return Err(ReproduceError::NoVariant(self.variants.clone()));
            }
        }
        if let Some(&seed) = self.only_seeds.iter().find(|&&s| s >= self.seeds) {
            return Err(ReproduceError::SeedOutOfRange { seed, seeds: self.seeds });
        }
        if !self.only_seeds.is_empty() {
            specs.retain(|s| self.only_seeds.contains(&s.seed));
        }
        // A size the network cannot take fails here, not after an hour of other runs.
        for spec in specs.iter().filter(|s| s.size_px.is_some()) {
            spec.config
                .validate()
                .map_err(|e| ReproduceError::train("checking", &self.config(spec).runtime.out, e))?;
        }
        Ok(specs)
    }

    /// A run's configuration as trained: the matrix's, on this request's machine and folder.
    pub fn config(&self, spec: &RunSpec) -> TrainConfig {
        let mut cfg = spec.config.clone();
        if cfg.experiment.net.num_scales() > 1 {
            cfg.experiment.loss.scale_weights = self.scale_loss;
        }
        cfg.runtime.device = self.device;
        cfg.runtime.threads = self.threads;
        cfg.runtime.out = self.runs_root().join(run_dir(spec));
        cfg
    }

    /// The `result.json` files where runs of this budget on other devices would be, for `spec`:
    /// a finished run of the same experiment is merged into the report instead of being trained
    /// again (the report marks its device).
    pub(crate) fn elsewhere(&self, spec: &RunSpec) -> Vec<PathBuf> {
        let own = self.runs_root();
        let mut roots = Vec::new();
        if self.budget == Budget::Quick {
            roots.push(self.work.clone());
        }
        let prefix = format!("{}-", self.budget.name());
        if let Ok(dir) = std::fs::read_dir(&self.work) {
            let mut names: Vec<String> =
                dir.flatten().filter_map(|e| e.file_name().into_string().ok()).collect();
            names.sort();
            roots.extend(names.iter().filter(|n| n.starts_with(&prefix)).map(|n| self.work.join(n)));
        }
        roots.into_iter().filter(|r| *r != own).map(|r| r.join(run_dir(spec)).join("result.json")).collect()
    }

    /// Where this request's runs live under `work`: the quick budget on the CPU at the top (the
    /// layout of every run so far), any other budget or device in a folder of its own (e.g.
    /// `full-cuda`), so that a `--budget full --device cuda` reproduction never clears the CPU's
    /// runs of the same configuration names.
    ///
    /// A scale weighting other than the default adds its name (`quick-cpu-pixels`): its runs of
    /// the multi-scale nets are other experiments under the same folder names.
    fn runs_root(&self) -> PathBuf {
        let weights = match self.scale_loss {
            ScaleWeights::Equal => String::new(),
            w => format!("-{w}"),
        };
        if self.budget == Budget::Quick && self.device == DeviceKind::Cpu && weights.is_empty() {
            return self.work.clone();
        }
        let device: String = self.device.to_string().chars().filter(char::is_ascii_alphanumeric).collect();
        self.work.join(format!("{}-{device}{weights}", self.budget.name()))
    }
}

/// A run's folder under its request's runs root: data set (and input size), configuration, seed.
pub(crate) fn run_dir(spec: &RunSpec) -> PathBuf {
    let dataset = match spec.size_px {
        Some(px) => format!("{}-{px}px", spec.dataset.name()),
        None => spec.dataset.name().to_string(),
    };
    PathBuf::from(dataset).join(spec.variant.name()).join(format!("seed{}", spec.seed))
}
