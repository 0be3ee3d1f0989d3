//! Building blocks with their weights in the open: convolutions, transposed convolutions, batch
//! norm, and a conv followed by batch norm that folds into one conv for inference.
//!
//! tch's own `nn::Conv2D` keeps its stride and padding private, so it can neither be rebuilt with
//! other weights (BN folding, bf16, channels-last) nor counted; these structs can. Variable names
//! are PyTorch's (`weight`, `bias`, `running_mean`, `running_var`).
use tch::{nn, Device, Kind, Tensor};

use crate::deform::{ConvGeometry, DeformConv2d};
use crate::fastconv::FastConv;

/// PyTorch's `BatchNorm2d` defaults.
pub const BN_EPS: f64 = 1e-5;
pub const BN_MOMENTUM: f64 = 0.1;

/// How a layer's weights start.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WeightInit {
    /// Kaiming-uniform weights (fan-in, ReLU gain), zero bias: tch's default.
    Kaiming,
    /// Xavier-uniform weights (gain 1) and PyTorch's default bias `U(-1/sqrt(fan_in), 1/sqrt(fan_in))`:
    /// what the official GR-ConvNet code does.
    Xavier,
    /// All zeros (offset and mask convs of a deformable conv start as a plain conv).
    Zeros,
}

fn init_weight(p: &nn::Path, dims: &[i64], fan_in: i64, fan_out: i64, init: WeightInit) -> Tensor {
    match init {
        WeightInit::Kaiming => p.var("weight", dims, nn::init::DEFAULT_KAIMING_UNIFORM),
        WeightInit::Xavier => {
            let bound = (6.0 / (fan_in + fan_out) as f64).sqrt();
            p.var("weight", dims, nn::Init::Uniform { lo: -bound, up: bound })
        }
        WeightInit::Zeros => p.var("weight", dims, nn::Init::Const(0.0)),
    }
}

fn init_bias(p: &nn::Path, n: i64, fan_in: i64, init: WeightInit) -> Tensor {
    match init {
        WeightInit::Xavier => {
            let bound = 1.0 / (fan_in as f64).sqrt();
            p.var("bias", &[n], nn::Init::Uniform { lo: -bound, up: bound })
        }
        WeightInit::Kaiming | WeightInit::Zeros => p.var("bias", &[n], nn::Init::Const(0.0)),
    }
}

/// Channels-last strides for a 4-D tensor (`NHWC` memory, `NCHW` shape): libtorch's CPU
/// convolutions (oneDNN) run faster on it and keep it for their outputs.
pub fn to_channels_last(t: &Tensor) -> Tensor {
    t.permute([0, 2, 3, 1]).contiguous().permute([0, 3, 1, 2])
}

/// Where, in which precision and which memory layout an inference copy of a net lives.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Converter {
    pub device: Device,
    pub kind: Kind,
    pub channels_last: bool,
    pub fold_bn: bool,
    /// Winograd forms of the convolutions that have one ([`crate::winograd::Winograd::fits`]) and
    /// FFT forms of the large kernels ([`crate::fftconv::FftConv::fits`]); set only where they run
    /// (`InferenceOptions::uses_winograd`, `uses_fft`: the CPU in fp32).
    pub winograd: bool,
    pub fft: bool,
}

impl Converter {
    /// A detached copy on the target device and kind (never sharing storage with the trained
    /// variables, so further training does not change an inference model).
    pub fn tensor(&self, t: &Tensor) -> Tensor {
        let t = t.detach().to_device(self.device).to_dtype(self.kind, false, true);
        if self.channels_last && t.dim() == 4 {
            to_channels_last(&t)
        } else {
            t.contiguous()
        }
    }

    fn opt(&self, t: &Option<Tensor>) -> Option<Tensor> {
        t.as_ref().map(|t| self.tensor(t))
    }

    /// The fast form of a cross-correlation `[Cout, Cin, kh, kw]` (already converted) that this
    /// converter asks for and the shape has, if any.
    fn fast(&self, weight: &Tensor, bias: Option<&Tensor>, g: &ConvGeometry) -> Option<Box<FastConv>> {
        FastConv::choose(weight, bias, g, self.winograd, self.fft)
    }
}

/// A 2-D convolution.
pub struct Conv2d {
    /// `[Cout, Cin, kh, kw]`
    pub weight: Tensor,
    pub bias: Option<Tensor>,
    pub geometry: ConvGeometry,
    /// The same convolution as Winograd or FFT, in inference copies that asked for it.
    pub(crate) fast: Option<Box<FastConv>>,
}

impl Conv2d {
    pub fn new(
        p: &nn::Path,
        cin: i64,
        cout: i64,
        kernel: i64,
        geometry: ConvGeometry,
        bias: bool,
        init: WeightInit,
    ) -> Self {
        let fan_in = cin * kernel * kernel;
        let weight = init_weight(p, &[cout, cin, kernel, kernel], fan_in, cout * kernel * kernel, init);
        let bias = bias.then(|| init_bias(p, cout, fan_in, init));
        Self { weight, bias, geometry, fast: None }
    }

    pub fn forward(&self, x: &Tensor) -> Tensor {
        if let Some(f) = self.fast.as_ref().filter(|_| FastConv::takes(x)) {
            return f.forward(x);
        }
        let g = &self.geometry;
        let (w, b) = (&self.weight, self.bias.as_ref());
        if let Some(y) = crate::winograd::conv3x3_train(x, w, b, g)
            .or_else(|| crate::winograd::conv_down_train(x, w, b, g))
        {
            return y;
        }
        x.conv2d(&self.weight, self.bias.as_ref(), g.stride, g.padding, g.dilation, 1)
    }

    pub fn kernel(&self) -> [i64; 2] {
        let s = self.weight.size();
        [s[2], s[3]]
    }

    /// Output size and multiply-adds for an input of `hw` pixels.
    pub fn macs(&self, hw: [i64; 2]) -> ([i64; 2], i64) {
        let s = self.weight.size();
        let out = self.geometry.output_size(hw, self.kernel());
        (out, s[0] * s[1] * s[2] * s[3] * out[0] * out[1])
    }

    pub(crate) fn convert(&self, cv: &Converter) -> Self {
        Self::converted(cv.tensor(&self.weight), cv.opt(&self.bias), self.geometry, cv)
    }

    /// An inference conv from converted weights.
    pub(crate) fn converted(
        weight: Tensor,
        bias: Option<Tensor>,
        geometry: ConvGeometry,
        cv: &Converter,
    ) -> Self {
        let fast = cv.fast(&weight, bias.as_ref(), &geometry);
        Self { weight, bias, geometry, fast }
    }
}

/// A 2-D transposed convolution (PyTorch's `ConvTranspose2d`).
pub struct ConvTranspose2d {
    /// `[Cin, Cout, kh, kw]`
    pub weight: Tensor,
    pub bias: Option<Tensor>,
    pub stride: i64,
    pub padding: i64,
    pub output_padding: i64,
    /// A stride-1 transposed conv is a conv with the kernel flipped: its Winograd or FFT form, in
    /// inference copies that asked for it.
    pub(crate) fast: Option<Box<FastConv>>,
}

impl ConvTranspose2d {
    pub fn new(
        p: &nn::Path,
        cin: i64,
        cout: i64,
        kernel: i64,
        stride: i64,
        padding: i64,
        output_padding: i64,
        bias: bool,
        init: WeightInit,
    ) -> Self {
        // PyTorch takes fan-in from weight.size(1), which for a transposed conv is Cout.
        let fan_in = cout * kernel * kernel;
        let weight = init_weight(p, &[cin, cout, kernel, kernel], fan_in, cin * kernel * kernel, init);
        let bias = bias.then(|| init_bias(p, cout, fan_in, init));
        Self { weight, bias, stride, padding, output_padding, fast: None }
    }

    pub fn forward(&self, x: &Tensor) -> Tensor {
        if let Some(f) = self.fast.as_ref().filter(|_| FastConv::takes(x)) {
            return f.forward(x);
        }
        let (w, b) = (&self.weight, self.bias.as_ref());
        if let Some(y) =
            crate::winograd::conv_up_train(x, w, b, self.stride, self.padding, self.output_padding)
        {
            return y;
        }
        x.conv_transpose2d(
            &self.weight,
            self.bias.as_ref(),
            [self.stride; 2],
            [self.padding; 2],
            [self.output_padding; 2],
            1,
            [1, 1],
        )
    }

    /// Output size and multiply-adds (every input pixel meets every kernel tap once).
    pub fn macs(&self, hw: [i64; 2]) -> ([i64; 2], i64) {
        let s = self.weight.size();
        let axis = |a: usize| (hw[a] - 1) * self.stride - 2 * self.padding + s[2 + a] + self.output_padding;
        ([axis(0), axis(1)], s[0] * s[1] * s[2] * s[3] * hw[0] * hw[1])
    }

    pub(crate) fn convert(&self, cv: &Converter) -> Self {
        self.converted(cv.tensor(&self.weight), cv.opt(&self.bias), cv)
    }

    /// An inference copy of this geometry with converted weights.
    fn converted(&self, weight: Tensor, bias: Option<Tensor>, cv: &Converter) -> Self {
        let k = weight.size()[2];
        let fast = (self.stride == 1 && self.output_padding == 0)
            .then(|| weight.transpose(0, 1).flip([2, 3]))
            .and_then(|w| cv.fast(&w, bias.as_ref(), &ConvGeometry::square(1, k - 1 - self.padding, 1)));
        let (stride, padding, output_padding) = (self.stride, self.padding, self.output_padding);
        Self { weight, bias, stride, padding, output_padding, fast }
    }
}

/// Batch normalisation over `[N, C, H, W]`, PyTorch semantics (eps 1e-5, momentum 0.1, weight 1,
/// bias 0 at the start: tch's own `batch_norm2d` starts its weight uniform in [0, 1)).
pub struct BatchNorm2d {
    pub weight: Tensor,
    pub bias: Tensor,
    pub running_mean: Tensor,
    pub running_var: Tensor,
}

impl BatchNorm2d {
    pub fn new(p: &nn::Path, channels: i64) -> Self {
        Self {
            weight: p.var("weight", &[channels], nn::Init::Const(1.0)),
            bias: p.var("bias", &[channels], nn::Init::Const(0.0)),
            running_mean: p.zeros_no_train("running_mean", &[channels]),
            running_var: p.ones_no_train("running_var", &[channels]),
        }
    }

    /// Batch statistics (and a running-stat update) when `train`, running statistics otherwise.
    pub fn forward_t(&self, x: &Tensor, train: bool) -> Tensor {
        x.batch_norm(
            Some(&self.weight),
            Some(&self.bias),
            Some(&self.running_mean),
            Some(&self.running_var),
            train,
            BN_MOMENTUM,
            BN_EPS,
            true,
        )
    }

    /// Inference BN as `x * scale + shift` per channel, in f64.
    pub fn scale_shift(&self) -> (Tensor, Tensor) {
        let f = |t: &Tensor| t.detach().to_device(Device::Cpu).to_kind(Kind::Double);
        let scale = f(&self.weight) * (f(&self.running_var) + BN_EPS).rsqrt();
        let shift = f(&self.bias) - f(&self.running_mean) * &scale;
        (scale, shift)
    }

    pub(crate) fn convert(&self, cv: &Converter) -> Self {
        Self {
            weight: cv.tensor(&self.weight),
            bias: cv.tensor(&self.bias),
            running_mean: cv.tensor(&self.running_mean),
            running_var: cv.tensor(&self.running_var),
        }
    }
}

/// The convolution in front of a batch norm.
pub enum ConvOp {
    Plain(Conv2d),
    Deform(DeformConv2d),
    Transposed(ConvTranspose2d),
}

impl ConvOp {
    pub fn forward(&self, x: &Tensor) -> Tensor {
        match self {
            ConvOp::Plain(c) => c.forward(x),
            ConvOp::Deform(c) => c.forward(x),
            ConvOp::Transposed(c) => c.forward(x),
        }
    }

    pub fn macs(&self, hw: [i64; 2]) -> ([i64; 2], i64) {
        match self {
            ConvOp::Plain(c) => c.macs(hw),
            ConvOp::Deform(c) => c.macs(hw),
            ConvOp::Transposed(c) => c.macs(hw),
        }
    }

    fn convert(&self, cv: &Converter) -> Self {
        match self {
            ConvOp::Plain(c) => ConvOp::Plain(c.convert(cv)),
            ConvOp::Deform(c) => ConvOp::Deform(c.convert(cv)),
            ConvOp::Transposed(c) => ConvOp::Transposed(c.convert(cv)),
        }
    }

    /// The same op with `bn(op(x)) = op'(x)`: output channel `o` of the weight scaled by
    /// `scale[o]`, bias `b * scale + shift`. Computed in f64, then converted.
    fn folded(&self, scale: &Tensor, shift: &Tensor, cv: &Converter) -> Self {
        let (weight, bias, out_dim) = match self {
            ConvOp::Plain(c) => (&c.weight, &c.bias, 0),
            ConvOp::Deform(c) => (&c.weight, &c.bias, 0),
            ConvOp::Transposed(c) => (&c.weight, &c.bias, 1),
        };
        let w64 = weight.detach().to_device(Device::Cpu).to_kind(Kind::Double);
        let mut shape = vec![1i64; 4];
        shape[out_dim] = -1;
        let w = cv.tensor(&(w64 * scale.view(shape.as_slice())));
        let b64 = match bias {
            Some(b) => b.detach().to_device(Device::Cpu).to_kind(Kind::Double),
            None => scale.zeros_like(),
        };
        let b = Some(cv.tensor(&(b64 * scale + shift)));
        match self {
            ConvOp::Plain(c) => ConvOp::Plain(Conv2d::converted(w, b, c.geometry, cv)),
            ConvOp::Deform(c) => ConvOp::Deform(c.convert_with(cv, w, b)),
            ConvOp::Transposed(c) => ConvOp::Transposed(c.converted(w, b, cv)),
        }
    }
}

/// A convolution, optionally followed by batch norm (activation is the caller's).
pub struct ConvBn {
    pub op: ConvOp,
    pub bn: Option<BatchNorm2d>,
}

impl ConvBn {
    /// A plain conv + BN, the conv under `conv_p` and the BN under `bn_p`.
    pub fn plain(
        conv_p: &nn::Path,
        bn_p: &nn::Path,
        cin: i64,
        cout: i64,
        kernel: i64,
        geometry: ConvGeometry,
        bias: bool,
        init: WeightInit,
    ) -> Self {
        let op = ConvOp::Plain(Conv2d::new(conv_p, cin, cout, kernel, geometry, bias, init));
        Self { op, bn: Some(BatchNorm2d::new(bn_p, cout)) }
    }

    pub fn forward_t(&self, x: &Tensor, train: bool) -> Tensor {
        let y = self.op.forward(x);
        match &self.bn {
            Some(bn) => bn.forward_t(&y, train),
            None => y,
        }
    }

    pub fn macs(&self, hw: [i64; 2]) -> ([i64; 2], i64) {
        self.op.macs(hw)
    }

    /// An inference copy; with `cv.fold_bn` the batch norm is folded into the conv and dropped.
    pub(crate) fn convert(&self, cv: &Converter) -> Self {
        match &self.bn {
            Some(bn) if cv.fold_bn => {
                let (scale, shift) = bn.scale_shift();
                Self { op: self.op.folded(&scale, &shift, cv), bn: None }
            }
            bn => Self { op: self.op.convert(cv), bn: bn.as_ref().map(|b| b.convert(cv)) },
        }
    }
}

/// A fully connected layer (`nn::Linear` with its weights convertible).
pub(crate) fn linear(p: &nn::Path, cin: i64, cout: i64) -> nn::Linear {
    nn::linear(p, cin, cout, Default::default())
}

pub(crate) fn convert_linear(l: &nn::Linear, cv: &Converter) -> nn::Linear {
    nn::Linear { ws: cv.tensor(&l.ws), bs: l.bs.as_ref().map(|b| cv.tensor(b)) }
}

#[cfg(test)]
mod tests;
