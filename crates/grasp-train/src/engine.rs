//! One optimisation step of a grasp network, in fp32 or in bf16 mixed precision.
//!
//! Mixed precision keeps the fp32 master weights (what checkpoints hold and Adam updates) and a
//! bf16 copy of the network built from the same configuration. Each step copies the master
//! weights into the copy, runs forward and backward in bf16 (the deformable conv keeps its
//! sampling positions in fp32), computes the loss in fp32, and hands the bf16 gradients, cast to
//! fp32, to Adam on the master weights; batch-norm running statistics come back from the copy.
//! libtorch's CPU autocast is not reachable through tch (its `autocast` switches only CUDA), and
//! a full bf16 copy runs every op in bf16 without per-op casts.
use crate::adam::Adam;
use crate::config::AdamConfig;
use crate::error::Result;
use grasp_net::layers::to_channels_last;
use grasp_net::{multi_scale_loss, GraspModel, LossConfig, NetConfig, NetOutput, Precision, ScaleTargets};
use tch::{nn::VarStore, Device, Kind, Tensor};

/// The loss of one step (mean over the scales present; parts summed the same way).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepLoss {
    pub total: f64,
    pub quality: f64,
    pub angle: f64,
    pub width: f64,
}

struct Replica {
    _vs: VarStore,
    net: Box<dyn GraspModel>,
    /// (master, copy, trainable), in the master's sorted name order.
    pairs: Vec<(String, Tensor, Tensor, bool)>,
}

pub struct Engine {
    pub vs: VarStore,
    pub net: Box<dyn GraspModel>,
    pub adam: Adam,
    pub loss: LossConfig,
    pub device: Device,
    pub precision: Precision,
    replica: Option<Replica>,
}

impl std::fmt::Debug for Engine {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Engine").field("precision", &self.precision).field("adam", &self.adam).finish()
    }
}

impl Engine {
    /// A freshly initialised network, the same for the same `seed`.
    ///
    /// The initialisation draws from libtorch's one global generator, so seeding and building
    /// hold a process-wide lock: without it a second run starting in the same process (a test
    /// beside another, a caller training two models) draws from the generator in between and
    /// this run's initial weights, hence its result, depend on timing.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        net_cfg: &NetConfig,
        seed: u64,
        device: Device,
        precision: Precision,
        adam: AdamConfig,
        lr: f64,
        loss: LossConfig,
    ) -> Result<Self> {
        static INIT: std::sync::Mutex<()> = std::sync::Mutex::new(());
        let _init = INIT.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        tch::manual_seed(seed as i64);
        let vs = VarStore::new(device);
        let net = grasp_net::try_build(&vs.root(), net_cfg)?;
        let replica = match precision {
            Precision::Fp32 => None,
            Precision::Bf16 => {
                let mut rvs = VarStore::new(device);
                let rnet = grasp_net::try_build(&rvs.root(), net_cfg)?;
                rvs.bfloat16();
                let theirs = rvs.variables();
                let mut pairs: Vec<(String, Tensor, Tensor, bool)> = vs
                    .variables()
                    .into_iter()
                    .map(|(name, m)| {
                        let r = theirs[&name].shallow_clone();
                        let trainable = m.requires_grad();
                        (name, m, r, trainable)
                    })
                    .collect();
                pairs.sort_by(|a, b| a.0.cmp(&b.0));
                Some(Replica { _vs: rvs, net: rnet, pairs })
            }
        };
        let adam = Adam::new(&vs, adam, lr);
        Ok(Self { vs, net, adam, loss, device, precision, replica })
    }

    fn forward_train(&mut self, x: &Tensor) -> NetOutput {
        // oneDNN's convolutions are faster on channels-last activations (measured: GR-ConvNet's
        // step at 224 px takes 15 % less time in fp32, 20 % less in bf16).
        let x = &to_channels_last(x);
        match &mut self.replica {
            None => self.net.forward_t(x, true),
            Some(r) => {
                tch::no_grad(|| {
                    for (_, m, c, _) in &mut r.pairs {
                        c.copy_(m);
                    }
                });
                let out = r.net.forward_t(&x.to_kind(Kind::BFloat16), true);
                NetOutput { scales: out.scales.iter().map(|s| s.map(|t| t.to_kind(Kind::Float))).collect() }
            }
        }
    }

    /// Forward, loss, backward and an Adam update. A non-finite loss is returned without any
    /// update, so the weights stay those of the last good step.
    pub fn step(&mut self, x: &Tensor, targets: &[ScaleTargets]) -> StepLoss {
        let out = self.forward_train(x);
        let parts = multi_scale_loss(&out, targets, &self.loss);
        let n = parts.quality.len().max(1) as f64;
        let loss = StepLoss {
            total: parts.total.double_value(&[]),
            quality: parts.quality.iter().sum::<f64>() / n,
            angle: parts.angle.iter().sum::<f64>() / n,
            width: parts.width.iter().sum::<f64>() / n,
        };
        if !loss.total.is_finite() {
            return loss;
        }
        match &mut self.replica {
            None => {
                self.adam.zero_grad();
                parts.total.backward();
                self.adam.step();
            }
            Some(r) => {
                for (_, _, c, trainable) in &mut r.pairs {
                    if *trainable {
                        c.zero_grad();
                    }
                }
                parts.total.backward();
                let grads: std::collections::HashMap<&str, Tensor> = r
                    .pairs
                    .iter()
                    .filter(|p| p.3)
                    .filter_map(|(name, _, c, _)| {
                        let g = c.grad();
                        g.defined().then(|| (name.as_str(), g.to_kind(Kind::Float)))
                    })
                    .collect();
                self.adam.step_with(|name, _| grads.get(name).map(Tensor::shallow_clone));
                // Batch-norm running statistics were updated on the copy.
                tch::no_grad(|| {
                    for (_, m, c, trainable) in &mut r.pairs {
                        if !*trainable {
                            m.copy_(c);
                        }
                    }
                });
            }
        }
        loss
    }

    /// The loss of a batch in evaluation mode (fp32 master weights, no update).
    pub fn eval_loss(&self, x: &Tensor, targets: &[ScaleTargets]) -> (StepLoss, NetOutput) {
        tch::no_grad(|| {
            let out = self.net.forward_t(&to_channels_last(x), false);
            let parts = multi_scale_loss(&out, targets, &self.loss);
            let n = parts.quality.len().max(1) as f64;
            let loss = StepLoss {
                total: parts.total.double_value(&[]),
                quality: parts.quality.iter().sum::<f64>() / n,
                angle: parts.angle.iter().sum::<f64>() / n,
                width: parts.width.iter().sum::<f64>() / n,
            };
            (loss, out)
        })
    }
}
