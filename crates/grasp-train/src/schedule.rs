//! `torch.optim.lr_scheduler.ReduceLROnPlateau` (mode `min`, relative threshold), with its state
//! serialisable so a resumed run continues the same schedule.
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Plateau {
    pub factor: f64,
    /// Epochs without improvement tolerated; the rate drops on the next one.
    pub patience: usize,
    /// Relative improvement that counts (PyTorch's default 1e-4).
    pub threshold: f64,
    pub min_lr: f64,
    pub lr: f64,
    /// Best metric so far (`None` before the first epoch).
    pub best: Option<f64>,
    pub bad_epochs: usize,
    pub reductions: usize,
}

impl Plateau {
    pub fn new(lr: f64, factor: f64, patience: usize, min_lr: f64) -> Self {
        Self { factor, patience, threshold: 1e-4, min_lr, lr, best: None, bad_epochs: 0, reductions: 0 }
    }

    /// Records an epoch's metric; returns the learning rate for the next epoch. A NaN metric
    /// counts as no improvement.
    pub fn step(&mut self, metric: f64) -> f64 {
        let improved = match self.best {
            None => metric.is_finite(),
            Some(b) => metric < b * (1.0 - self.threshold),
        };
        if improved {
            self.best = Some(metric);
            self.bad_epochs = 0;
        } else {
            self.bad_epochs += 1;
        }
        if self.bad_epochs > self.patience {
            let new_lr = (self.lr * self.factor).max(self.min_lr);
            // PyTorch's eps: changes smaller than 1e-8 are ignored.
            if self.lr - new_lr > 1e-8 {
                self.lr = new_lr;
                self.reductions += 1;
            }
            self.bad_epochs = 0;
        }
        self.lr
    }
}

/// The learning rate of step `step` (0-based) of `total` under linear warm-up for `warmup`
/// steps, then a cosine decay from `base` to `min_lr` at the last step (SGDR without restarts).
/// Why per step: quick runs have few epochs, and a per-epoch staircase wastes most of them at a
/// rate that is too high or too low.
pub fn cosine_lr(base: f64, min_lr: f64, warmup: usize, total: usize, step: usize) -> f64 {
    if step < warmup {
        return base * (step + 1) as f64 / warmup as f64;
    }
    let span = total.saturating_sub(warmup).max(1) as f64;
    let t = ((step - warmup) as f64 / span).min(1.0);
    min_lr + (base - min_lr) * 0.5 * (1.0 + (std::f64::consts::PI * t).cos())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cosine_warms_up_linearly_then_decays_to_min() {
        let lr = |s| cosine_lr(1e-3, 1e-5, 10, 110, s);
        assert!((lr(0) - 1e-4).abs() < 1e-12);
        assert!((lr(9) - 1e-3).abs() < 1e-12);
        assert!((lr(10) - 1e-3).abs() < 1e-12);
        assert!((lr(60) - (1e-5 + (1e-3 - 1e-5) * 0.5)).abs() < 1e-12);
        assert!((lr(110) - 1e-5).abs() < 1e-12);
        assert!((lr(500) - 1e-5).abs() < 1e-12);
        let mut prev = f64::INFINITY;
        for s in 10..=110 {
            assert!(lr(s) <= prev + 1e-15, "not decreasing at {s}");
            prev = lr(s);
        }
        assert!((cosine_lr(2e-3, 0.0, 0, 1, 0) - 2e-3).abs() < 1e-12);
    }

    #[test]
    fn drops_after_patience_bad_epochs_like_pytorch() {
        // PyTorch with patience 2: the lr drops on the 3rd epoch without improvement.
        let mut p = Plateau::new(1e-3, 0.1, 2, 0.0);
        let lrs: Vec<f64> = [1.0, 0.9, 0.95, 0.95, 0.95, 0.8, 0.85].iter().map(|&m| p.step(m)).collect();
        assert_eq!(lrs[..4], [1e-3; 4]);
        assert!((lrs[4] - 1e-4).abs() < 1e-12);
        assert!((lrs[6] - 1e-4).abs() < 1e-12);
        assert_eq!(p.reductions, 1);
        // A tiny relative improvement is not one.
        let mut q = Plateau::new(1.0, 0.5, 0, 0.0);
        q.step(1.0);
        assert_eq!(q.step(0.99999), 0.5);
    }

    #[test]
    fn state_round_trips_through_json() {
        let mut p = Plateau::new(1e-3, 0.1, 10, 1e-6);
        p.step(0.5);
        p.step(0.6);
        let back: Plateau = serde_json::from_str(&serde_json::to_string(&p).unwrap()).unwrap();
        assert_eq!(back, p);
    }
}
