//! The `--format` / `--path` pair shared by the commands that read one Cornell or Jacquard folder,
//! and the sample lookup of those that show one sample.
use anyhow::Context;
use grasp_dataset::{Dataset, DatasetFormat};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct DatasetArgs {
    /// Data set layout: cornell or jacquard.
    #[arg(long)]
    pub format: DatasetFormat,
    /// The data set folder.
    #[arg(long)]
    pub path: PathBuf,
}

impl DatasetArgs {
    pub fn open(&self) -> anyhow::Result<Box<dyn Dataset>> {
        grasp_dataset::open(self.format, &self.path)
            .with_context(|| format!("cannot open {} data set {}", self.format, self.path.display()))
    }

    /// The index of `sample`: an id (Cornell `pcd0100`, Jacquard `<view>_<objectid>`) or a
    /// position in the data set.
    pub fn find(&self, ds: &dyn Dataset, sample: &str) -> anyhow::Result<usize> {
        if let Some(i) = ds.find(sample).or_else(|| sample.parse::<usize>().ok().filter(|&i| i < ds.len())) {
            return Ok(i);
        }
        let some: Vec<&str> = (0..ds.len().min(5)).map(|i| ds.sample_id(i)).collect();
        anyhow::bail!(
            "no sample {sample:?} in {} ({} samples; ids look like {}, or give an index below {})",
            self.path.display(),
            ds.len(),
            some.join(", "),
            ds.len()
        )
    }
}
