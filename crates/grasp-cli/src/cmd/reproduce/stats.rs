//! Mean and spread over seeds, and whether a difference is larger than the spread.
use super::matrix::{RunResult, Variant};
use grasp_train::DatasetKind;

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
}

pub fn compare(a: &Spread, b: &Spread) -> Verdict {
    let d = a.mean - b.mean;
    if d.abs() <= a.std + b.std || d == 0.0 {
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

pub fn jaccard(key: &'static str) -> impl Fn(&RunResult) -> Option<f64> {
    move |r| r.eval.summary.jaccard_sweep.get(key).copied()
}

pub fn angle(key: &'static str) -> impl Fn(&RunResult) -> Option<f64> {
    move |r| r.eval.summary.angle_sweep.get(key).copied()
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
}
