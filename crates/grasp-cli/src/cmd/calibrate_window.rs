//! `grasp calibrate-window`: which test-time crop window suits a camera, chosen on labelled
//! images of it, with the nested cross-validated success of that choice (library:
//! `grasp_train::calibrate_window`).
use anyhow::{Context, Result};
use grasp_net::Precision;
use grasp_train::{DatasetKind, DeviceKind, EvalOptions, EvalRequest, WindowCalibration};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Checkpoint: its .safetensors or .json sidecar, or a run folder (its best checkpoint).
    #[arg(long, value_name = "FILE")]
    pub checkpoint: PathBuf,
    #[arg(long)]
    pub dataset: DatasetKind,
    /// Labelled images of the camera (a Cornell or Jacquard layout folder).
    #[arg(long, value_name = "DIR")]
    pub path: PathBuf,
    /// Windows to try, original pixels: a list (`192,224,256`) or `FROM:TO:STEP` (`160:320:16`).
    #[arg(long, value_name = "LIST|FROM:TO:STEP", value_parser = parse_windows)]
    pub windows: Windows,
    /// Folds of the nested estimate (whole objects per fold where the data set names them).
    #[arg(long, default_value_t = 5)]
    pub folds: usize,
    /// Seed of the folds' deal.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    #[arg(long, default_value = "fp32")]
    pub precision: Precision,
    #[arg(long, default_value = "cpu")]
    pub device: DeviceKind,
    #[arg(long)]
    pub threads: Option<usize>,
    /// Also write the result to this JSON file (atomically).
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Print one JSON object (windows, best_window_px, folds, nested_success_rate, ...).
    #[arg(long)]
    pub json: bool,
}

#[derive(Clone, Debug)]
pub struct Windows(Vec<f64>);

/// At most this many windows: each is a full evaluation.
const MAX_WINDOWS: usize = 64;

fn parse_windows(s: &str) -> std::result::Result<Windows, String> {
    let num = |t: &str| -> std::result::Result<f64, String> { super::window_px(t.trim()) };
    let list: Vec<f64> = if s.contains(':') {
        let parts: Vec<&str> = s.split(':').collect();
        let [from, to, step] = parts[..] else {
            return Err(format!("expected FROM:TO:STEP, got {s:?}"));
        };
        let (from, to, step) = (num(from)?, num(to)?, num(step)?);
        if to < from {
            return Err(format!("{s:?}: TO is below FROM"));
        }
        let count = ((to - from) / step + 1e-9).floor() as usize + 1;
        if count > MAX_WINDOWS {
            return Err(format!("{s:?} gives {count} windows: at most {MAX_WINDOWS}"));
        }
        (0..count).map(|k| from + k as f64 * step).collect()
    } else {
        s.split(',').map(num).collect::<std::result::Result<_, _>>()?
    };
    if list.is_empty() || list.len() > MAX_WINDOWS {
        return Err(format!("{s:?}: expected 1 to {MAX_WINDOWS} windows"));
    }
    Ok(Windows(list))
}

pub fn run(a: Args) -> Result<()> {
    if let Some(t) = a.threads {
        tch::set_num_threads(t.max(1) as i32);
    }
    let req = EvalRequest {
        checkpoint: a.checkpoint.clone(),
        dataset: a.dataset,
        path: Some(a.path.clone()),
        split: None,
        top_n: 1,
        precision: a.precision,
        device: a.device.device()?,
        options: EvalOptions::default(),
    };
    let cal = grasp_train::calibrate_window(&req, &a.windows.0, a.folds, a.seed)
        .with_context(|| format!("calibrating {} on {}", a.checkpoint.display(), a.path.display()))?;
    if let Some(p) = &a.out {
        cal.write(p)?;
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&cal)?);
    } else {
        print_table(&cal);
    }
    Ok(())
}

fn print_table(c: &WindowCalibration) {
    println!(
        "{} images of {}; the checkpoint's window: {} px",
        c.images, c.data_path, c.checkpoint_window_px
    );
    println!("window_px  success (every image; chosen on them, optimistic)");
    for w in &c.windows {
        let mark = if w.window_px == c.best_window_px { "  <- best" } else { "" };
        println!("{:9}  {:5.1} % ({}/{}){mark}", w.window_px, 100.0 * w.success_rate, w.successes, c.images);
    }
    let kind = if c.by_object { "object-wise" } else { "image-wise" };
    println!(
        "nested estimate ({} folds, {kind}; each fold's window chosen on the other folds):",
        c.folds.len()
    );
    for f in &c.folds {
        println!("  fold {}: window {} px, {}/{} images", f.fold, f.window_px, f.successes, f.images);
    }
    println!(
        "nested success: {:.1} % ({}/{}); use --window {} with this camera",
        100.0 * c.nested_success_rate,
        c.nested_successes,
        c.images,
        c.best_window_px
    );
}

#[cfg(test)]
mod tests {
    use super::parse_windows;

    #[test]
    fn windows_parse_as_a_list_or_a_range_and_refuse_nonsense() {
        assert_eq!(parse_windows("192,224").unwrap().0, vec![192.0, 224.0]);
        assert_eq!(parse_windows("160:224:32").unwrap().0, vec![160.0, 192.0, 224.0]);
        assert_eq!(parse_windows("200:210:16").unwrap().0, vec![200.0]);
        for bad in ["", "0", "-5", "100:50:10", "1:2", "1:10000:1", "a,b", "100:200:0"] {
            assert!(parse_windows(bad).is_err(), "{bad:?} was accepted");
        }
    }
}
