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
        check_settings(net, &crop, input, &decode)?;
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

    /// The forward pass and the maps on the CPU, a libtorch error returned as
    /// [`crate::TrainError::Inference`] (no C++ stack on screen).
    pub(crate) fn output_maps(&self, x: &tch::Tensor) -> Result<OutputMaps> {
        crate::guard::catch_torch(|| OutputMaps::new(&self.forward(x))).map_err(crate::TrainError::Inference)
    }

    /// Grasps (original pixels) of prepared items, batched as given.
    pub fn predict_items(&self, items: &[Item]) -> Result<Vec<Vec<Grasp>>> {
        let maps = self.output_maps(&input_tensor(items, self.device))?;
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
        let mut input = Array3::<f32>::zeros((self.input.channels(), self.crop.size_px, self.crop.size_px));
        write_input(&cropped, self.input, input.view_mut());
        let x = tch::Tensor::from_slice(input.as_slice().expect("a fresh array is contiguous")).view([
            1,
            self.input.channels() as i64,
            self.crop.size_px as i64,
            self.crop.size_px as i64,
        ]);
        let maps = self.output_maps(&x)?;
        let grasps = to_original(&maps.decode(0, self.net.model, &self.decode)?, &cropped.transform);
        Ok(SamplePrediction { grasps, quality: maps.quality(0).to_owned(), transform: cropped.transform })
    }
}

/// The settings a network is used with must agree with it before the first forward pass; a
/// hand-edited sidecar (another input mode, crop size 0, 9 angle bins for an 18-bin net) would
/// otherwise fail inside libtorch or decode nonsense.
pub fn check_settings(
    net: &NetConfig,
    crop: &CropConfig,
    input: InputMode,
    decode: &DecodeConfig,
) -> Result<()> {
    let bad = |m: String| Err(crate::error::TrainError::Config(m));
    net.validate()?;
    crop.validate()?;
    net.check_input_size(crop.size_px as i64)?;
    if net.input_channels != input.channels() as i64 {
        return bad(format!(
            "the network takes {} input channels but input mode {input} gives {}",
            net.input_channels,
            input.channels()
        ));
    }
    if net.model == ModelKind::Paper && decode.angle_bins as i64 != net.angle_bins {
        return bad(format!(
            "the decoder expects {} angle bins but the network has {}",
            decode.angle_bins, net.angle_bins
        ));
    }
    if !(decode.width_max_px.is_finite() && decode.width_max_px > 0.0) {
        return bad(format!("width_max_px must be a positive number, got {}", decode.width_max_px));
    }
    if decode.top_n == 0 {
        return bad("top_n must be at least 1".into());
    }
    Ok(())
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

#[cfg(test)]
mod tests {
    use super::*;

    fn predictor(input: InputMode, size: usize, bins: usize) -> Result<Predictor> {
        let vs = VarStore::new(Device::Cpu);
        let mut net = NetConfig::paper(4);
        net.base_channels = 8;
        let _model = grasp_net::try_build(&vs.root(), &net)?;
        let crop = CropConfig { size_px: size, ..CropConfig::default() };
        let decode = DecodeConfig { angle_bins: bins, ..DecodeConfig::new(size) };
        Predictor::new(&vs, &net, crop, input, decode, Device::Cpu, Precision::Fp32)
    }

    /// Issue 14, case 7: a libtorch failure in inference is an error, not a panic with a C++ stack.
    #[test]
    fn a_libtorch_failure_in_the_forward_pass_is_an_error() {
        let p = predictor(InputMode::Rgbd, 32, 18).unwrap();
        let x = tch::Tensor::zeros([1, 3, 32, 32], (tch::Kind::Float, Device::Cpu));
        let e = p.output_maps(&x).err().expect("3 channels into a 4-channel net must fail");
        assert!(matches!(e, crate::TrainError::Inference(_)), "{e}");
        assert!(!e.to_string().contains('\n'), "{e}");
    }

    /// Issue 14, cases 5 and 11: settings that do not fit the network are refused up front.
    #[test]
    fn settings_that_do_not_fit_the_network_are_refused() {
        for (input, size, bins, want) in [
            (InputMode::Rgb, 32, 18, "input channels"),
            (InputMode::Rgbd, 0, 18, "crop size 0"),
            (InputMode::Rgbd, 100_000, 18, "out of range"),
            (InputMode::Rgbd, 32, 9, "angle bins"),
        ] {
            let e = predictor(input, size, bins).expect_err(want).to_string();
            assert!(e.contains(want), "{e}");
        }
    }
}
