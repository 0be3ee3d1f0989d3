//! The checks a configuration passes before a run starts (or resumes): each error names the
//! setting and what it must be.
use super::{DatasetKind, Experiment, TrainConfig};
use crate::error::{Result, TrainError};

impl TrainConfig {
    /// The runtime settings need no check of their own: a bad device or folder fails where used.
    pub fn validate(&self) -> Result<()> {
        self.experiment.validate()
    }
}

impl Experiment {
    pub fn validate(&self) -> Result<()> {
        let bad = |m: String| Err(TrainError::Config(m));
        self.net.validate()?;
        self.input()?;
        self.net.check_input_size(self.crop.size_px as i64)?;
        self.crop.validate()?;
        let s = &self.schedule;
        if s.epochs == 0 || s.batch == 0 {
            return bad(format!("epochs and batch must be at least 1 (got {} and {})", s.epochs, s.batch));
        }
        if s.stop_patience == Some(0) {
            return bad("stop_patience must be at least 1 epoch".into());
        }
        if let Some(m) = s.stop_min_epochs {
            if s.stop_patience.is_none() || m > s.epochs {
                return bad(format!(
                    "stop_min_epochs ({m}) needs stop_patience and at most `epochs` ({})",
                    s.epochs
                ));
            }
        }
        if !(s.lr.is_finite() && s.lr > 0.0) {
            return bad(format!("the learning rate must be a positive number, got {}", s.lr));
        }
        if !(0.0 < s.lr_factor && s.lr_factor < 1.0) {
            return bad(format!("lr_factor must be in (0, 1), got {}", s.lr_factor));
        }
        let f = self.data.train_fraction;
        if !(f > 0.0 && f <= 1.0) {
            return bad(format!("train_fraction must be in (0, 1], got {f}"));
        }
        if !(0.0..1.0).contains(&self.data.val_fraction) {
            return bad(format!("val_fraction must be in [0, 1), got {}", self.data.val_fraction));
        }
        if self.data.dataset != DatasetKind::Synthetic && self.data.path.is_none() {
            return bad(format!("--dataset {} needs --path DIR", self.data.dataset));
        }
        if let Some(f) = self.data.fold {
            if f.count < 2 || f.index >= f.count {
                return bad(format!("fold {} of {} is not valid (need 2 or more folds)", f.index, f.count));
            }
        }
        if let Some(w) = self.crop.window_px {
            if !(w.is_finite() && w >= 8.0) {
                return bad(format!("the crop window must be at least 8 px, got {w}"));
            }
        }
        Ok(())
    }
}
