//! Mean and spread over seeds, and whether a difference is larger than the spread.
use crate::matrix::{RunResult, Variant};
use grasp_train::{DatasetKind, EvalReport};

pub const JACCARD_KEYS: [&str; 5] = ["0.25", "0.30", "0.35", "0.40", "0.45"];
pub const ANGLE_KEYS: [&str; 5] = ["30", "25", "20", "15", "10"];

/// Mean, sample standard deviation (n - 1; 0 for one value), and range of some values.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spread {
    pub mean: f64,
    pub std: f64,
    pub min: f64,
    pub max: f64,
    pub n: usize,
}

impl Spread {
    pub fn of(values: &[f64]) -> Option<Self> {
        let v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
        if v.is_empty() {
            return None;
        }
        let n = v.len();
        let mean = v.iter().sum::<f64>() / n as f64;
        let var =
            if n > 1 { v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64 } else { 0.0 };
        let min = v.iter().copied().fold(f64::INFINITY, f64::min);
        let max = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        Some(Self { mean, std: var.sqrt(), min, max, n })
    }
}

/// How two configurations compare at one metric.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// `a` is higher by more than the sum of the two standard deviations.
    Higher,
    Lower,
    /// The difference is within the seeds' spread.
    WithinSpread,
    /// One side has a single run: it has no spread, so the difference cannot be judged.
    OneRun,
}

/// Whether `a` differs from `b` by more than the sum of their standard deviations over seeds.
/// Each side needs two runs at least: a single run's zero deviation is no measured agreement of
/// seeds, and would let any difference count.
pub fn compare(a: &Spread, b: &Spread) -> Verdict {
    let d = a.mean - b.mean;
    if a.n < 2 || b.n < 2 {
        Verdict::OneRun
    } else if d.abs() <= a.std + b.std || d == 0.0 {
        Verdict::WithinSpread
    } else if d > 0.0 {
        Verdict::Higher
    } else {
        Verdict::Lower
    }
}

/// One metric of every seed of `(dataset, variant)`.
pub fn metric(
    results: &[RunResult],
    dataset: DatasetKind,
    variant: Variant,
    pick: impl Fn(&RunResult) -> Option<f64>,
) -> Option<Spread> {
    let v: Vec<f64> =
        results.iter().filter(|r| r.dataset == dataset && r.variant == variant).filter_map(pick).collect();
    Spread::of(&v)
}

/// Which evaluation of a run: the decoder of training, or every image's best peak.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Decoder {
    /// Peaks must exceed 0.2, as in GR-ConvNet's evaluation: a faint map gives no grasp.
    Default,
    /// The best peak of every image, however weak.
    BestGuess,
}

impl Decoder {
    pub fn report(self, r: &RunResult) -> Option<&EvalReport> {
        match self {
            Decoder::Default => Some(&r.eval),
            Decoder::BestGuess => r.best_guess.as_ref(),
        }
    }

    pub fn describe(self) -> &'static str {
        match self {
            Decoder::Default => "default decoder (peak threshold 0.2)",
            Decoder::BestGuess => "best guess (every image's best peak)",
        }
    }
}

pub fn success(dec: Decoder) -> impl Fn(&RunResult) -> Option<f64> {
    move |r| dec.report(r).map(|e| e.summary.success_rate)
}

pub fn jaccard(dec: Decoder, key: &'static str) -> impl Fn(&RunResult) -> Option<f64> {
    move |r| dec.report(r)?.summary.jaccard_sweep.get(key).copied()
}

pub fn angle(dec: Decoder, key: &'static str) -> impl Fn(&RunResult) -> Option<f64> {
    move |r| dec.report(r)?.summary.angle_sweep.get(key).copied()
}

/// The share of the test images for which the decoder returned no grasp.
pub fn no_grasp(dec: Decoder) -> impl Fn(&RunResult) -> Option<f64> {
    move |r| {
        let s = &dec.report(r)?.summary;
        (s.images > 0).then(|| s.images_without_predictions as f64 / s.images as f64)
    }
}

/// The share of the default-threshold successes still counted at a stricter threshold of a sweep
/// (`jaccard_sweep` or `angle_sweep`): 1.0 when tightening loses nothing.
pub fn retention(dec: Decoder, sweep: Sweep, strict: &'static str) -> impl Fn(&RunResult) -> Option<f64> {
    move |r| {
        let s = &dec.report(r)?.summary;
        let map = match sweep {
            Sweep::Jaccard => &s.jaccard_sweep,
            Sweep::Angle => &s.angle_sweep,
        };
        share_kept(map, sweep.loosest(), strict)
    }
}

/// `map[strict] / map[loose]`; none when nothing succeeded at `loose` (nothing to keep).
fn share_kept(map: &std::collections::BTreeMap<String, f64>, loose: &str, strict: &str) -> Option<f64> {
    let loose = *map.get(loose)?;
    (loose > 0.0).then(|| map.get(strict).map(|t| t / loose)).flatten()
}

#[derive(Clone, Copy, Debug)]
pub enum Sweep {
    Jaccard,
    Angle,
}

impl Sweep {
    fn loosest(self) -> &'static str {
        match self {
            Sweep::Jaccard => JACCARD_KEYS[0],
            Sweep::Angle => ANGLE_KEYS[0],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn spread_of_three() {
        let s = Spread::of(&[0.5, 0.7, 0.9]).unwrap();
        assert_relative_eq!(s.mean, 0.7, epsilon = 1e-12);
        assert_relative_eq!(s.std, 0.2, epsilon = 1e-12);
        assert_eq!((s.min, s.max, s.n), (0.5, 0.9, 3));
        assert!(Spread::of(&[]).is_none());
        assert_eq!(Spread::of(&[0.4]).unwrap().std, 0.0);
    }

    #[test]
    fn differences_inside_the_spread_are_not_called() {
        let a = Spread::of(&[0.80, 0.84, 0.88]).unwrap();
        let b = Spread::of(&[0.78, 0.82, 0.86]).unwrap();
        assert_eq!(compare(&a, &b), Verdict::WithinSpread);
        let c = Spread::of(&[0.50, 0.52, 0.54]).unwrap();
        assert_eq!(compare(&a, &c), Verdict::Higher);
        assert_eq!(compare(&c, &a), Verdict::Lower);
    }

    #[test]
    fn a_single_run_on_either_side_is_not_judged() {
        let many = Spread::of(&[0.20, 0.19, 0.21]).unwrap();
        let one = Spread::of(&[1.0]).unwrap();
        assert_eq!(compare(&many, &one), Verdict::OneRun);
        assert_eq!(compare(&one, &many), Verdict::OneRun);
        assert_eq!(compare(&one, &one), Verdict::OneRun);
    }

    #[test]
    fn share_kept_is_the_strict_rate_over_the_loose_one() {
        let map: std::collections::BTreeMap<String, f64> =
            [("0.25", 0.5), ("0.45", 0.2)].into_iter().map(|(k, v)| (k.to_string(), v)).collect();
        assert_relative_eq!(share_kept(&map, "0.25", "0.45").unwrap(), 0.4, epsilon = 1e-12);
        assert_eq!(share_kept(&map, "0.25", "0.30"), None);
        let none: std::collections::BTreeMap<String, f64> =
            [("0.25", 0.0), ("0.45", 0.0)].into_iter().map(|(k, v)| (k.to_string(), v)).collect();
        assert_eq!(share_kept(&none, "0.25", "0.45"), None);
    }
}
