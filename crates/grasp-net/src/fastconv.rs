//! The faster forms of a convolution that CPU fp32 inference copies may take instead of
//! oneDNN's direct one: FFT for the large kernels (`crate::fftconv`), Winograd for the wide 3x3s
//! (and the 9x9s when FFT is off; `crate::winograd`). Which form a layer takes is decided once,
//! when the inference copy is made ([`FastConv::choose`]).
use tch::{Device, Kind, Tensor};

use crate::deform::ConvGeometry;
use crate::fftconv::FftConv;
use crate::winograd::Winograd;

pub(crate) enum FastConv {
    Winograd(Winograd),
    Fft(FftConv),
}

impl FastConv {
    /// The form a `[Cout, Cin, kh, kw]` cross-correlation (already converted) takes, of those
    /// asked for: FFT where it fits, else Winograd where it fits, else none (direct).
    pub fn choose(
        weight: &Tensor,
        bias: Option<&Tensor>,
        g: &ConvGeometry,
        winograd: bool,
        fft: bool,
    ) -> Option<Box<Self>> {
        let size = weight.size();
        if fft && FftConv::fits(&size, g.stride, g.padding, g.dilation) {
            Some(Box::new(Self::Fft(FftConv::new(weight, bias))))
        } else if winograd && Winograd::fits(&size, g.stride, g.padding, g.dilation) {
            Some(Box::new(Self::Winograd(Winograd::new(weight, bias))))
        } else {
            None
        }
    }

    /// Whether `x` can take a fast form (built for CPU fp32 4-D inputs). Not under the JIT tracer
    /// (`grasp export`): the fused Winograd transforms are opaque to it, and a traced module
    /// should hold plain convolutions that any libtorch runs.
    pub fn takes(x: &Tensor) -> bool {
        x.kind() == Kind::Float && x.device() == Device::Cpu && x.dim() == 4 && !crate::deform::tracing()
    }

    /// The output, channels-last.
    pub fn forward(&self, x: &Tensor) -> Tensor {
        match self {
            Self::Winograd(w) => w.forward(x),
            Self::Fft(f) => f.forward(x),
        }
    }
}
