//! Adam (`torch.optim.Adam`'s update, bias-corrected, optional L2 weight decay) on the trainable
//! variables of a var store, with its moments exposed so that a checkpoint holds them and a
//! resumed run continues exactly. tch's `nn::Optimizer` keeps its state inside libtorch, out of
//! reach of a checkpoint; this is why the crate has its own.
use crate::config::AdamConfig;
use std::collections::BTreeMap;
use tch::{nn::VarStore, Kind, Tensor};

/// Names under which the moments are stored in a `*.optim.safetensors` file.
pub const EXP_AVG: &str = "exp_avg.";
pub const EXP_AVG_SQ: &str = "exp_avg_sq.";
pub const STEP_KEY: &str = "adam.step";

/// Keys of a saved optimizer state that do not fit the variables.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct StateMismatch {
    pub missing: Vec<String>,
    pub unexpected: Vec<String>,
    pub shapes: Vec<String>,
}

pub struct Adam {
    cfg: AdamConfig,
    lr: f64,
    step: i64,
    /// Trainable variables sorted by name, with their first and second moments (fp32).
    params: Vec<(String, Tensor, Tensor, Tensor)>,
}

impl std::fmt::Debug for Adam {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Adam")
            .field("lr", &self.lr)
            .field("step", &self.step)
            .field("params", &self.params.len())
            .finish()
    }
}

/// The trainable variables of `vs` by name, sorted (trainable = requires grad).
pub fn trainable_named(vs: &VarStore) -> Vec<(String, Tensor)> {
    let mut v: Vec<(String, Tensor)> =
        vs.variables().into_iter().filter(|(_, t)| t.requires_grad()).collect();
    v.sort_by(|a, b| a.0.cmp(&b.0));
    v
}

impl Adam {
    pub fn new(vs: &VarStore, cfg: AdamConfig, lr: f64) -> Self {
        let params = trainable_named(vs)
            .into_iter()
            .map(|(name, t)| {
                let m = t.zeros_like().to_kind(Kind::Float);
                let v = t.zeros_like().to_kind(Kind::Float);
                (name, t, m, v)
            })
            .collect();
        Self { cfg, lr, step: 0, params }
    }

    pub fn lr(&self) -> f64 {
        self.lr
    }

    pub fn set_lr(&mut self, lr: f64) {
        self.lr = lr;
    }

    pub fn step_count(&self) -> i64 {
        self.step
    }

    pub fn zero_grad(&mut self) {
        for (_, p, _, _) in &mut self.params {
            p.zero_grad();
        }
    }

    /// One update with each variable's own gradient.
    pub fn step(&mut self) {
        self.step_with(|_, p| {
            let g = p.grad();
            g.defined().then_some(g)
        });
    }

    /// One update with gradients supplied per variable (`None`: the variable is left as it is,
    /// its moments too, as PyTorch does for parameters without a gradient). Used by mixed
    /// precision, where the gradients live on the bf16 copy.
    pub fn step_with(&mut self, mut grad: impl FnMut(&str, &Tensor) -> Option<Tensor>) {
        self.step += 1;
        let t = self.step as f64;
        let (b1, b2) = (self.cfg.beta1, self.cfg.beta2);
        let bc1 = 1.0 - b1.powf(t);
        let bc2_sqrt = (1.0 - b2.powf(t)).sqrt();
        let step_size = self.lr / bc1;
        tch::no_grad(|| {
            for (name, p, m, v) in &mut self.params {
                let Some(g) = grad(name, p) else { continue };
                let mut g = g.to_kind(Kind::Float);
                if self.cfg.weight_decay != 0.0 {
                    g += p.to_kind(Kind::Float) * self.cfg.weight_decay;
                }
                let _ = m.g_mul_scalar_(b1);
                let _ = m.g_add_(&(&g * (1.0 - b1)));
                let _ = v.g_mul_scalar_(b2);
                let _ = v.g_add_(&(&g * &g * (1.0 - b2)));
                let denom = v.sqrt() / bc2_sqrt + self.cfg.eps;
                let update = (&*m / denom) * step_size;
                let _ = p.g_sub_(&update.to_kind(p.kind()));
            }
        });
    }

    /// The moments and the step count, for a checkpoint.
    pub fn state(&self) -> Vec<(String, Tensor)> {
        let mut out = Vec::with_capacity(2 * self.params.len() + 1);
        for (name, _, m, v) in &self.params {
            out.push((format!("{EXP_AVG}{name}"), m.shallow_clone()));
            out.push((format!("{EXP_AVG_SQ}{name}"), v.shallow_clone()));
        }
        out.push((STEP_KEY.to_string(), Tensor::from_slice(&[self.step])));
        out
    }

    /// Restores [`Adam::state`]; `Err` lists the keys that are missing, unexpected or of the
    /// wrong shape.
    pub fn load_state(&mut self, state: Vec<(String, Tensor)>) -> Result<(), StateMismatch> {
        let mut map: BTreeMap<String, Tensor> = state.into_iter().collect();
        let (mut missing, mut shapes) = (Vec::new(), Vec::new());
        let step = map.remove(STEP_KEY);
        if step.is_none() {
            missing.push(STEP_KEY.to_string());
        }
        let mut found = Vec::new();
        for (name, p, _, _) in &self.params {
            for prefix in [EXP_AVG, EXP_AVG_SQ] {
                let key = format!("{prefix}{name}");
                match map.remove(&key) {
                    None => missing.push(key),
                    Some(t) if t.size() != p.size() => {
                        shapes.push(format!("{key} (file {:?}, network {:?})", t.size(), p.size()))
                    }
                    Some(t) => found.push(t),
                }
            }
        }
        let unexpected: Vec<String> = map.into_keys().collect();
        if !missing.is_empty() || !unexpected.is_empty() || !shapes.is_empty() {
            return Err(StateMismatch { missing, unexpected, shapes });
        }
        let mut it = found.into_iter();
        tch::no_grad(|| {
            for (_, _, m, v) in &mut self.params {
                m.copy_(&it.next().expect("one first moment per parameter"));
                v.copy_(&it.next().expect("one second moment per parameter"));
            }
        });
        self.step = step.map_or(0, |s| s.int64_value(&[0]));
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tch::{nn, Device};

    /// The first steps of Adam on f(x) = sum(x^2) / 2 (gradient x), against the closed form:
    /// with a constant-sign gradient the bias-corrected first step moves every weight by lr.
    #[test]
    fn first_step_moves_by_lr_and_state_round_trips() {
        let vs = VarStore::new(Device::Cpu);
        let w = vs.root().var_copy("w", &Tensor::from_slice(&[1.0f32, -2.0, 3.0]));
        let mut opt = Adam::new(&vs, AdamConfig::default(), 0.1);
        let loss = (&w * &w).sum(Kind::Float) / 2.0;
        opt.zero_grad();
        loss.backward();
        opt.step();
        let got: Vec<f32> = Vec::try_from(&w.detach()).unwrap();
        for (g, e) in got.iter().zip([0.9f32, -1.9, 2.9]) {
            assert!((g - e).abs() < 1e-5, "{got:?}");
        }
        let state = opt.state();
        let mut other = Adam::new(&vs, AdamConfig::default(), 0.1);
        other.load_state(state).unwrap();
        assert_eq!(other.step_count(), 1);
        let mut bad = opt.state();
        bad.retain(|(k, _)| !k.starts_with(EXP_AVG_SQ));
        bad.push(("exp_avg.nothing".into(), Tensor::zeros([1], (Kind::Float, Device::Cpu))));
        let e = other.load_state(bad).unwrap_err();
        assert_eq!(e.missing, vec!["exp_avg_sq.w".to_string()]);
        assert_eq!(e.unexpected, vec!["exp_avg.nothing".to_string()]);
        let _ = nn::VarStore::new(Device::Cpu);
    }
}
