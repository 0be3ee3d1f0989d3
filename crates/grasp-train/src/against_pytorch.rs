//! `bench-infer --against-pytorch` and `bench-train --against-pytorch`: our passes and the same
//! architecture's passes in PyTorch (GR-ConvNet3, official code, eager NCHW and channels-last),
//! alternating pass by pass in one run so that host noise hits every side alike, and the ratios
//! of each round with their spread.
//!
//! The PyTorch side is `python/pytorch_bench.py` (with `python/official_grconvnet.py`), run by
//! the provisioned PyTorch ([`python_command`]) as a child that times one pass per request on
//! stdin. Only one side runs at a time, each with the same thread count.
use crate::error::{Result, TrainError};
use crate::grconvnet_import::python_command;
use serde::Serialize;
use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, Write};
use std::path::PathBuf;
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};

const BENCH_SCRIPT: &str = include_str!("../python/pytorch_bench.py");
const OFFICIAL_GRCONVNET: &str = include_str!("../python/official_grconvnet.py");

/// The PyTorch layouts the script times, as it names them.
pub const PYTORCH_LAYOUTS: [&str; 2] = ["nchw", "channels_last"];

/// Inference (a forward in eval mode without grad) or a training step (forward, loss, backward,
/// Adam).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum PassKind {
    Infer,
    Train,
}

/// What the PyTorch side reported when it was ready.
#[derive(Clone, Debug, Serialize, serde::Deserialize)]
pub struct PytorchInfo {
    pub torch: String,
    pub threads: i64,
    pub parameters: i64,
}

/// A running PyTorch side: GR-ConvNet3 built in both layouts, waiting for pass requests.
pub struct PytorchSide {
    child: Child,
    stdin: ChildStdin,
    stdout: BufReader<ChildStdout>,
    scripts: PathBuf,
    pub info: PytorchInfo,
}

fn side_error(message: impl std::fmt::Display) -> TrainError {
    TrainError::Config(format!("the PyTorch side of the benchmark: {message}"))
}

impl PytorchSide {
    /// Starts the script for `kind` passes of a `[batch, inputs, size, size]` input with
    /// `channel_size` (GR-ConvNet's width; ours is 32) on `threads` threads.
    pub fn start(
        kind: PassKind,
        size: usize,
        batch: usize,
        threads: usize,
        channel_size: i64,
        inputs: i64,
    ) -> Result<Self> {
        let scripts = std::env::temp_dir().join(format!("grasp-pytorch-bench-{}", std::process::id()));
        std::fs::create_dir_all(&scripts).map_err(|e| TrainError::io(&scripts, e))?;
        for (name, text) in
            [("pytorch_bench.py", BENCH_SCRIPT), ("official_grconvnet.py", OFFICIAL_GRCONVNET)]
        {
            let path = scripts.join(name);
            std::fs::write(&path, text).map_err(|e| TrainError::io(&path, e))?;
        }
        let mode = match kind {
            PassKind::Infer => "infer",
            PassKind::Train => "train",
        };
        let mut cmd: Command = python_command();
        cmd.arg(scripts.join("pytorch_bench.py")).arg(mode);
        for v in [size as i64, batch as i64, threads as i64, channel_size, inputs] {
            cmd.arg(v.to_string());
        }
        let mut child =
            cmd.stdin(Stdio::piped()).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().map_err(|e| {
                side_error(format!(
                    "cannot start {:?}: {e} (install Python 3, or set GRASP_PYTHON)",
                    cmd.get_program()
                ))
            })?;
        let stdin = child.stdin.take().ok_or_else(|| side_error("no stdin"))?;
        let stdout = BufReader::new(child.stdout.take().ok_or_else(|| side_error("no stdout"))?);
        let mut side = Self {
            child,
            stdin,
            stdout,
            scripts,
            info: PytorchInfo { torch: String::new(), threads: 0, parameters: 0 },
        };
        let line = side.read_line()?;
        side.info = serde_json::from_str(&line)
            .map_err(|e| side_error(format!("expected its ready line, got {line:?} ({e})")))?;
        Ok(side)
    }

    /// One line of the script's answer; its stderr's last line when it ended instead.
    fn read_line(&mut self) -> Result<String> {
        let mut line = String::new();
        let n = self.stdout.read_line(&mut line).map_err(|e| side_error(e.to_string()))?;
        if n == 0 {
            let _ = self.child.kill();
            let out = stderr_of_ended(&mut self.child);
            let hint = if out.contains("No module named 'torch'") {
                " (python found no torch: run `cargo xtask libtorch`, or set LIBTORCH to the pip-installed torch folder)"
            } else {
                ""
            };
            let last = out.lines().rev().find(|l| !l.trim().is_empty()).unwrap_or("").trim().to_string();
            return Err(side_error(format!("it ended: {last}{hint}")));
        }
        Ok(line.trim().to_string())
    }

    /// Runs one pass in `layout` (one of [`PYTORCH_LAYOUTS`]); its wall time in ms, measured by
    /// the script around the pass alone.
    pub fn pass(&mut self, layout: &str) -> Result<f64> {
        writeln!(self.stdin, "{layout}").map_err(|e| side_error(e.to_string()))?;
        self.stdin.flush().map_err(|e| side_error(e.to_string()))?;
        let line = self.read_line()?;
        line.parse().map_err(|_| side_error(format!("expected a time in ms, got {line:?}")))
    }
}

/// Waits for an ended child and returns what it wrote on stderr.
fn stderr_of_ended(child: &mut Child) -> String {
    let _ = child.wait();
    let mut text = String::new();
    if let Some(mut e) = child.stderr.take() {
        let _ = std::io::Read::read_to_string(&mut e, &mut text);
    }
    text
}

impl Drop for PytorchSide {
    fn drop(&mut self) {
        let _ = writeln!(self.stdin, "quit");
        let _ = self.stdin.flush();
        let _ = self.child.wait();
        let _ = std::fs::remove_dir_all(&self.scripts);
    }
}

/// Median, extremes and the 10th and 90th percentiles of some samples.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Spread {
    pub median: f64,
    pub p10: f64,
    pub p90: f64,
    pub min: f64,
    pub max: f64,
}

impl Spread {
    pub fn of(samples: &[f64]) -> Self {
        let mut v = samples.to_vec();
        v.sort_by(f64::total_cmp);
        let q = |p| grasp_net::bench::percentile(&v, p);
        Self { median: q(0.5), p10: q(0.1), p90: q(0.9), min: q(0.0), max: q(1.0) }
    }
}

/// A ratio of two sides' times, round by round (`scale * of[i] / over[i]`), against the issue's
/// goal. `scale` normalises what the sides do differently (e.g. their multiply-adds).
#[derive(Clone, Debug, Serialize)]
pub struct Ratio {
    pub of: String,
    pub over: String,
    pub scale: f64,
    pub spread: Spread,
    /// The goal for the median ratio: at most this (a time ratio; lower is faster).
    pub goal_at_most: f64,
    pub met: bool,
}

impl Ratio {
    pub fn new(
        ms: &BTreeMap<String, Vec<f64>>,
        of: &str,
        over: &str,
        goal_at_most: f64,
        scale: f64,
    ) -> Option<Self> {
        let (a, b) = (ms.get(of)?, ms.get(over)?);
        let per_round: Vec<f64> = a.iter().zip(b).map(|(x, y)| scale * x / y).collect();
        let spread = Spread::of(&per_round);
        Some(Self {
            of: of.into(),
            over: over.into(),
            scale,
            spread,
            goal_at_most,
            met: spread.median <= goal_at_most,
        })
    }
}

/// A side of an interleaved run: its name and one timed pass (ms).
pub type Pass<'a> = (String, Box<dyn FnMut() -> Result<f64> + 'a>);

/// Runs `warmup` untimed rounds, then `rounds` rounds of one pass of every side in turn (ABAB..),
/// and returns each side's times in round order.
pub fn interleave(
    sides: &mut [Pass<'_>],
    warmup: usize,
    rounds: usize,
) -> Result<BTreeMap<String, Vec<f64>>> {
    let mut ms: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    for round in 0..warmup + rounds {
        for (name, pass) in sides.iter_mut() {
            let t = pass()?;
            if round >= warmup {
                ms.entry(name.clone()).or_default().push(t);
            }
        }
    }
    Ok(ms)
}

/// The CPU as `/proc/cpuinfo` names it, with its family, model and bf16 flags (the figures
/// depend on all three: a virtual machine's "AMD EPYC" is a Zen 1 at family 23 model 1 and a
/// Zen 3 at family 25, 3-5x apart in training speed).
pub fn cpu_name() -> String {
    cpu_name_from(&std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default())
}

/// [`cpu_name`] from the text of a `/proc/cpuinfo`; fields it lacks are left out.
pub fn cpu_name_from(cpuinfo: &str) -> String {
    // The first processor's fields: every core of a machine reports the same.
    let field = |key: &str| {
        cpuinfo.lines().find_map(|l| {
            let (k, v) = l.split_once(':')?;
            (k.trim() == key).then(|| v.trim())
        })
    };
    let model = field("model name").unwrap_or("unknown CPU");
    let mut tags = Vec::new();
    if let (Some(family), Some(number)) = (field("cpu family"), field("model")) {
        tags.push(format!("family {family} model {number}"));
    }
    let flags = grasp_net::cpu_bf16_flags(cpuinfo);
    if flags.is_empty() {
        tags.push("no bf16 flags".into());
    } else {
        tags.extend(flags);
    }
    format!("{model} ({})", tags.join(", "))
}

#[cfg(test)]
mod tests {
    use super::cpu_name_from;

    #[test]
    fn the_cpu_name_tells_apart_chips_that_share_a_model_name() {
        let info = |family: u32, bf16: &str| {
            format!(
                "processor\t: 0\nvendor_id\t: AuthenticAMD\ncpu family\t: {family}\nmodel\t\t: 1\n\
                 model name\t: AMD EPYC\nflags\t\t: fpu avx2 fma{bf16}\n\nprocessor\t: 1\n"
            )
        };
        assert_eq!(cpu_name_from(&info(23, "")), "AMD EPYC (family 23 model 1, no bf16 flags)");
        assert_eq!(cpu_name_from(&info(25, " avx512_bf16")), "AMD EPYC (family 25 model 1, avx512_bf16)");
        assert_ne!(cpu_name_from(&info(23, "")), cpu_name_from(&info(25, "")));
        // Nothing readable (no /proc, another OS) still names something.
        assert_eq!(cpu_name_from(""), "unknown CPU (no bf16 flags)");
    }
}
