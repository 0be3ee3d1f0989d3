//! The threshold grids of SPEC.md (the paper's fig. 9 and 10).

use crate::MetricsError;
use serde::{Deserialize, Serialize};

/// Which thresholds an evaluation reports.
///
/// The Jaccard sweep is taken at `default_angle_deg`, the angle sweep at `default_jaccard`, and
/// the headline success rate at both defaults. `top_n` predictions per image (best first) may
/// match.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepConfig {
    pub jaccard: Vec<f64>,
    pub angle_deg: Vec<f64>,
    pub default_jaccard: f64,
    pub default_angle_deg: f64,
    pub top_n: usize,
}

impl Default for SweepConfig {
    fn default() -> Self {
        Self {
            jaccard: vec![0.25, 0.30, 0.35, 0.40, 0.45],
            angle_deg: vec![30.0, 25.0, 20.0, 15.0, 10.0],
            default_jaccard: 0.25,
            default_angle_deg: 30.0,
            top_n: 1,
        }
    }
}

impl SweepConfig {
    /// Jaccard thresholds in `[0, 1)`, angles in `(0, 90]` degrees, `top_n >= 1`.
    pub fn validate(&self) -> Result<(), MetricsError> {
        let jaccard_ok = |j: f64| (0.0..1.0).contains(&j);
        let angle_ok = |a: f64| a > 0.0 && a <= 90.0;
        if let Some(j) = self.jaccard.iter().chain([&self.default_jaccard]).find(|&&j| !jaccard_ok(j)) {
            return Err(MetricsError::Config(format!("Jaccard threshold {j} is not in [0, 1)")));
        }
        if let Some(a) = self.angle_deg.iter().chain([&self.default_angle_deg]).find(|&&a| !angle_ok(a)) {
            return Err(MetricsError::Config(format!("angle threshold {a} degrees is not in (0, 90]")));
        }
        if self.top_n == 0 {
            return Err(MetricsError::Config("top_n must be at least 1".into()));
        }
        Ok(())
    }
}

/// The key of a Jaccard threshold in [`crate::EvalSummary::jaccard_sweep`]: two decimals
/// (`"0.25"`, `"0.30"`), more only when needed (`"0.325"`).
pub fn jaccard_key(tau_j: f64) -> String {
    let two = format!("{tau_j:.2}");
    if two.parse::<f64>().ok() == Some(tau_j) {
        two
    } else {
        format!("{tau_j}")
    }
}

/// The key of an angle threshold in [`crate::EvalSummary::angle_sweep`]: degrees, shortest form
/// (`"30"`, `"12.5"`).
pub fn angle_key(tau_a_deg: f64) -> String {
    format!("{tau_a_deg}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys() {
        assert_eq!(jaccard_key(0.25), "0.25");
        assert_eq!(jaccard_key(0.3), "0.30");
        assert_eq!(jaccard_key(0.325), "0.325");
        assert_eq!(angle_key(30.0), "30");
        assert_eq!(angle_key(12.5), "12.5");
    }

    #[test]
    fn validation() {
        assert!(SweepConfig::default().validate().is_ok());
        let bad = SweepConfig { top_n: 0, ..SweepConfig::default() };
        assert!(bad.validate().is_err());
        let bad = SweepConfig { jaccard: vec![1.0], ..SweepConfig::default() };
        assert!(bad.validate().unwrap_err().to_string().contains("Jaccard threshold 1"));
        let bad = SweepConfig { default_angle_deg: f64::NAN, ..SweepConfig::default() };
        assert!(bad.validate().is_err());
    }
}
