//! The network output as host arrays and its decoding into grasps, and the batch tensors going
//! in and out of libtorch.
use crate::error::{InferError, Result};
use grasp_core::Grasp;
use grasp_labels::{try_decode, try_decode_cos_sin, DecodeConfig};
use grasp_net::NetOutput;
use ndarray::{Array3, ArrayView2, ArrayView3};
use tch::{Device, Kind, Tensor};

/// Prepared inputs (`C x S x S` each, all the same shape) stacked into one `N x C x S x S` batch
/// on `device`. At least one input.
pub fn input_tensor<'a>(inputs: impl ExactSizeIterator<Item = &'a Array3<f32>>, device: Device) -> Tensor {
    let n = inputs.len();
    let mut flat = Vec::new();
    let mut dim = (0, 0, 0);
    for a in inputs {
        dim = a.dim();
        flat.extend(a.iter().copied());
    }
    let (c, h, w) = dim;
    Tensor::from_slice(&flat).view([n as i64, c as i64, h as i64, w as i64]).to_device(device)
}

/// A tensor's values as `f32` in host memory (empty when libtorch cannot convert it).
pub fn to_vec_f32(t: &Tensor) -> Vec<f32> {
    let t = t.detach().to_device(Device::Cpu).to_kind(Kind::Float).contiguous().view([-1]);
    Vec::<f32>::try_from(&t).unwrap_or_default()
}

/// The full-scale maps of a batch output, copied to host memory once.
pub struct OutputMaps {
    batch: usize,
    h: usize,
    w: usize,
    k: usize,
    quality: Vec<f32>,
    angle: Option<Vec<f32>>,
    cos2: Option<Vec<f32>>,
    sin2: Option<Vec<f32>>,
    width: Vec<f32>,
}

impl OutputMaps {
    pub fn new(out: &NetOutput) -> Self {
        let full = out.full();
        let size = full.quality.size();
        let (batch, h, w) = (size[0] as usize, size[2] as usize, size[3] as usize);
        let k = full.angle.as_ref().map_or(0, |a| a.size()[1] as usize);
        Self {
            batch,
            h,
            w,
            k,
            quality: to_vec_f32(&full.quality),
            angle: full.angle.as_ref().map(to_vec_f32),
            cos2: full.cos2.as_ref().map(to_vec_f32),
            sin2: full.sin2.as_ref().map(to_vec_f32),
            width: to_vec_f32(&full.width),
        }
    }

    pub fn len(&self) -> usize {
        self.batch
    }

    pub fn is_empty(&self) -> bool {
        self.batch == 0
    }

    fn plane<'a>(&self, v: &'a [f32], b: usize) -> ArrayView2<'a, f32> {
        let n = self.h * self.w;
        ArrayView2::from_shape((self.h, self.w), &v[b * n..(b + 1) * n]).expect("map shape")
    }

    pub fn quality(&self, b: usize) -> ArrayView2<'_, f32> {
        self.plane(&self.quality, b)
    }

    /// Grasps of batch element `b` in the pixels of the network crop, best first, read from the
    /// angle maps the output has (K classes, or cos/sin), whichever net made them.
    pub fn decode(&self, b: usize, cfg: &DecodeConfig) -> Result<Vec<Grasp>> {
        let q = self.quality(b);
        let w = self.plane(&self.width, b);
        let grasps = match (&self.angle, &self.cos2, &self.sin2) {
            (Some(a), _, _) => {
                let n = self.k * self.h * self.w;
                let angle = ArrayView3::from_shape((self.k, self.h, self.w), &a[b * n..(b + 1) * n])
                    .expect("angle shape");
                try_decode(q, angle, w, cfg)
            }
            (_, Some(c), Some(s)) => try_decode_cos_sin(q, self.plane(c, b), self.plane(s, b), w, cfg),
            _ => return Err(InferError::Config("the network output has no angle maps".into())),
        };
        grasps.map_err(|e| InferError::Config(format!("decoding the network output: {e}")))
    }
}
