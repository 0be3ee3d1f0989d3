//! A trained network with the settings to use it: crop, input channels and decoding. Turns
//! samples (or prepared items) into grasps in the pixels of the original image.
use crate::checkpoint::Checkpoint;
use crate::config::TrainConfig;
use crate::data::{input_tensor, to_vec_f32, Item};
use crate::error::Result;
use grasp_core::Grasp;
use grasp_dataset::{test_crop, write_input, CropConfig, CropTransform, InputMode, Sample};
use grasp_labels::{try_decode, try_decode_cos_sin, DecodeConfig};
use grasp_net::{InferenceModel, ModelKind, NetConfig, NetOutput, Precision};
use ndarray::{Array2, Array3, ArrayView2, ArrayView3};
use tch::{nn::VarStore, Device};

pub struct Predictor {
    model: InferenceModel,
    pub net: NetConfig,
    pub crop: CropConfig,
    pub input: InputMode,
    pub decode: DecodeConfig,
    pub device: Device,
    pub precision: Precision,
}

impl std::fmt::Debug for Predictor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Predictor")
            .field("net", &self.net)
            .field("crop", &self.crop)
            .field("precision", &self.precision)
            .finish()
    }
}

/// One image's result.
#[derive(Clone, Debug)]
pub struct SamplePrediction {
    /// Best first, original image pixels.
    pub grasps: Vec<Grasp>,
    /// Full-scale quality map in crop pixels (`S x S`).
    pub quality: Array2<f32>,
    pub transform: CropTransform,
}

impl Predictor {
    /// The network of a checkpoint (see [`Checkpoint::open`]) on `device` at `precision`.
    pub fn from_checkpoint(ckpt: &Checkpoint, device: Device, precision: Precision) -> Result<Self> {
        let (vs, _net) = ckpt.load_model(device)?;
        let m = &ckpt.meta;
        Self::new(&vs, &m.net, m.crop, m.config.input, m.decode.clone(), device, precision)
    }

    /// The weights of a training var store with the run's settings.
    pub fn from_training(
        vs: &VarStore,
        cfg: &TrainConfig,
        device: Device,
        precision: Precision,
    ) -> Result<Self> {
        Self::new(vs, &cfg.net, cfg.crop_config(), cfg.input, cfg.decode_config(), device, precision)
    }

    pub fn new(
        vs: &VarStore,
        net: &NetConfig,
        crop: CropConfig,
        input: InputMode,
        decode: DecodeConfig,
        device: Device,
        precision: Precision,
    ) -> Result<Self> {
        let model = InferenceModel::from_trained(vs, net, device, precision)?;
        Ok(Self { model, net: net.clone(), crop, input, decode, device, precision })
    }

    pub fn set_top_n(&mut self, n: usize) {
        self.decode.top_n = n.max(1);
    }

    pub fn inference_model(&self) -> &InferenceModel {
        &self.model
    }

    pub fn forward(&self, x: &tch::Tensor) -> NetOutput {
        self.model.forward(x)
    }

    /// Grasps (original pixels) of prepared items, batched as given.
    pub fn predict_items(&self, items: &[Item]) -> Result<Vec<Vec<Grasp>>> {
        let out = self.forward(&input_tensor(items, self.device));
        let maps = OutputMaps::new(&out);
        items
            .iter()
            .enumerate()
            .map(|(b, it)| Ok(to_original(&maps.decode(b, self.net.model, &self.decode)?, &it.transform)))
            .collect()
    }

    /// Grasps of one RGB-D image. Only the test-time crop is used, which never looks at labels
    /// (unless the checkpoint was trained with the label-centred crop and says so).
    pub fn predict_sample(&self, sample: &Sample) -> Result<SamplePrediction> {
        let cropped = test_crop(sample, &self.crop);
        let mut input = Array3::<f32>::zeros((self.input.channels(), self.crop.size, self.crop.size));
        write_input(&cropped, self.input, input.view_mut());
        let x = tch::Tensor::from_slice(input.as_slice().expect("a fresh array is contiguous")).view([
            1,
            self.input.channels() as i64,
            self.crop.size as i64,
            self.crop.size as i64,
        ]);
        let out = self.forward(&x);
        let maps = OutputMaps::new(&out);
        let grasps = to_original(&maps.decode(0, self.net.model, &self.decode)?, &cropped.transform);
        Ok(SamplePrediction { grasps, quality: maps.quality(0).to_owned(), transform: cropped.transform })
    }
}

/// Grasps from crop pixels to original pixels.
pub fn to_original(grasps: &[Grasp], t: &CropTransform) -> Vec<Grasp> {
    grasps.iter().map(|g| Grasp { rect: t.rect_to_original(&g.rect), quality: g.quality }).collect()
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

    /// Grasps of batch element `b` in the pixels of the network crop, best first.
    pub fn decode(&self, b: usize, model: ModelKind, cfg: &DecodeConfig) -> Result<Vec<Grasp>> {
        let q = self.quality(b);
        let w = self.plane(&self.width, b);
        let grasps = match (model, &self.angle, &self.cos2, &self.sin2) {
            (ModelKind::Paper, Some(a), _, _) => {
                let n = self.k * self.h * self.w;
                let angle = ArrayView3::from_shape((self.k, self.h, self.w), &a[b * n..(b + 1) * n])
                    .expect("angle shape");
                try_decode(q, angle, w, cfg)
            }
            (_, _, Some(c), Some(s)) => try_decode_cos_sin(q, self.plane(c, b), self.plane(s, b), w, cfg),
            _ => return Err(crate::TrainError::Config("the network output has no angle maps".into())),
        };
        grasps.map_err(|e| crate::TrainError::Config(format!("decoding the network output: {e}")))
    }
}
