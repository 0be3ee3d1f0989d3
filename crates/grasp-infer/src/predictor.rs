//! A trained network with the settings to use it: crop, input channels and decoding. Turns
//! samples (or prepared items) into grasps in the pixels of the original image.
use crate::checkpoint::ModelCheckpoint;
use crate::error::{InferError, Result};
use crate::maps::OutputMaps;
use grasp_core::Grasp;
use grasp_dataset::{test_crop, write_input, CropConfig, CropTransform, InputMode, Sample};
use grasp_labels::DecodeConfig;
use grasp_net::{AngleHead, InferenceModel, NetConfig, NetOutput, Precision};
use ndarray::{Array2, Array3};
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

/// The test-time crop window a user asked for (`--window PX|auto`, `--window-m`, `--focal-px`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum WindowChoice {
    /// The checkpoint's pixel window.
    #[default]
    Checkpoint,
    /// For a known camera (`predict` and `serve` with a camera_info): [`WindowChoice::Metric`]
    /// with the checkpoint's metres where it records them, else the checkpoint's pixel window.
    /// A camera other than the training one sees objects at the training scale only this way.
    ForCamera,
    /// A side in original pixels ([`Predictor::set_window`]).
    Px(f64),
    /// Each image's window from its depth ([`Predictor::set_metric_window`]): `window_m` metres
    /// on the table (`None`: the checkpoint's) at the focal length `focal_px` (`None`: the
    /// camera's, where the command has one).
    Metric { window_m: Option<f64>, focal_px: Option<f64> },
}

impl Predictor {
    /// Applies `choice`; `camera_focal_px` is the focal length of the camera the command knows
    /// (a camera_info file, a synthetic set's settings), used when the choice names none.
    pub fn choose_window(&mut self, choice: WindowChoice, camera_focal_px: Option<f64>) -> Result<()> {
        match choice {
            WindowChoice::Checkpoint => Ok(()),
            WindowChoice::ForCamera => match (self.crop.window_m, camera_focal_px) {
                (Some(_), Some(f)) => self.set_metric_window(None, f),
                _ => Ok(()),
            },
            WindowChoice::Px(w) => self.set_window(w),
            WindowChoice::Metric { window_m, focal_px } => {
                let focal_px = focal_px.or(camera_focal_px).ok_or_else(|| {
                    InferError::Config(
                        "--window auto needs the camera's focal length in pixels: --focal-px F (or \
                         --camera-info CAM.yaml where the command takes one)"
                            .into(),
                    )
                })?;
                self.set_metric_window(window_m, focal_px)
            }
        }
    }

    /// The network of a checkpoint (see [`ModelCheckpoint::open`]) on `device` at `precision`.
    pub fn from_checkpoint(ckpt: &ModelCheckpoint, device: Device, precision: Precision) -> Result<Self> {
        let (vs, _net) = ckpt.load_model(device)?;
        let m = &ckpt.meta;
        Self::new(&vs, &m.net, m.crop, m.config.input, m.decode.clone(), device, precision)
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

    /// Uses a test-time crop window of `window_px` original pixels (resampled to the network's
    /// input side) instead of the checkpoint's: objects then look `window / window_px` times as
    /// large to the net. For a camera that sees objects at another scale than the training
    /// images did (`grasp calibrate-window` picks it from a few labelled images).
    pub fn set_window(&mut self, window_px: f64) -> Result<()> {
        let crop = CropConfig { window_px: Some(window_px), focal_px: None, ..self.crop };
        crop.validate()?;
        self.crop = crop;
        Ok(())
    }

    /// Sizes each image's window in metres instead of pixels: `window_m * focal_px / depth_m`
    /// ([`CropConfig::window_for`]), so a camera with another focal length or at another distance
    /// shows the net objects at its training scale without labelled images. `window_m`: the
    /// checkpoint's (recorded when it was trained on scenes of a known camera) unless given.
    pub fn set_metric_window(&mut self, window_m: Option<f64>, focal_px: f64) -> Result<()> {
        let Some(window_m) = window_m.or(self.crop.window_m) else {
            return Err(InferError::Config(
                "the checkpoint does not record its crop window in metres (it was trained on images \
                 of an unknown camera): give the window's side on the table, e.g. --window-m 0.45"
                    .into(),
            ));
        };
        let crop = CropConfig { window_m: Some(window_m), focal_px: Some(focal_px), ..self.crop };
        crop.validate()?;
        self.crop = crop;
        Ok(())
    }

    pub fn inference_model(&self) -> &InferenceModel {
        &self.model
    }

    pub fn forward(&self, x: &tch::Tensor) -> NetOutput {
        self.model.forward(x)
    }

    /// The forward pass and the maps on the CPU, a libtorch error returned as
    /// [`InferError::Inference`] (no C++ stack on screen).
    pub fn output_maps(&self, x: &tch::Tensor) -> Result<OutputMaps> {
        crate::guard::catch_torch(|| OutputMaps::new(&self.forward(x))).map_err(InferError::Inference)
    }

    /// Grasps (original pixels) of a batch `x` of prepared inputs (`N x C x S x S`, see
    /// [`crate::maps::input_tensor`]), one crop transform per image.
    pub fn predict_batch(&self, x: &tch::Tensor, transforms: &[&CropTransform]) -> Result<Vec<Vec<Grasp>>> {
        let maps = self.output_maps(&x.to_device(self.device))?;
        transforms
            .iter()
            .enumerate()
            .map(|(b, t)| Ok(to_original(&maps.decode(b, &self.decode)?, t)))
            .collect()
    }

    /// Grasps of one RGB-D image. Only the test-time crop is used, which never looks at labels
    /// (unless the checkpoint was trained with the label-centred crop and says so).
    pub fn predict_sample(&self, sample: &Sample) -> Result<SamplePrediction> {
        let cropped = test_crop(sample, &self.crop);
        let mut input = Array3::<f32>::zeros((self.input.channels(), self.crop.size_px, self.crop.size_px));
        write_input(&cropped, self.input, input.view_mut());
        let maps = self.output_maps(&crate::maps::input_tensor(std::iter::once(&input), self.device))?;
        let grasps = to_original(&maps.decode(0, &self.decode)?, &cropped.transform);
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
    let bad = |m: String| Err(InferError::Config(m));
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
    if net.angle_head() == AngleHead::Classes && decode.angle_bins as i64 != net.angle_bins {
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
        assert!(matches!(e, InferError::Inference(_)), "{e}");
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

    /// `--window`: the crop covers the new window (its scale is window / size) and a window that
    /// cannot be meant is refused, leaving the predictor as it was.
    #[test]
    fn another_window_changes_the_scale_of_the_crop_and_nonsense_is_refused() {
        let mut p = predictor(InputMode::Rgbd, 32, 18).unwrap();
        let sample = Sample {
            id: "s".into(),
            object_id: "o".into(),
            rgb: ndarray::Array3::from_elem((120, 160, 3), 128),
            depth: ndarray::Array2::from_elem((120, 160), 1.0),
            positives: Vec::new(),
            negatives: Vec::new(),
            mask: None,
        };
        assert_eq!(p.predict_sample(&sample).unwrap().transform.scale(), 1.0);
        p.set_window(80.0).unwrap();
        assert_eq!(p.crop.window_px, Some(80.0));
        assert!((p.predict_sample(&sample).unwrap().transform.scale() - 2.5).abs() < 1e-12);
        for bad in [0.0, -3.0, f64::NAN, 1e9] {
            let e = p.set_window(bad).expect_err("refused").to_string();
            assert!(e.contains("window"), "{e}");
            assert_eq!(p.crop.window_px, Some(80.0));
        }
        // A metric window: 0.05 m at 640 px focal length and 1 m is 32 px of this image.
        let e = p.set_metric_window(None, 640.0).expect_err("no window in metres").to_string();
        assert!(e.contains("--window-m"), "{e}");
        p.choose_window(WindowChoice::ForCamera, Some(640.0)).unwrap();
        assert_eq!(p.crop.focal_px, None, "no metres recorded: the pixel window stays");
        p.crop.window_m = Some(0.05);
        p.choose_window(WindowChoice::ForCamera, None).unwrap();
        assert_eq!(p.crop.focal_px, None, "no camera: the pixel window stays");
        p.choose_window(WindowChoice::ForCamera, Some(640.0)).unwrap();
        assert_eq!(p.crop.focal_px, Some(640.0), "metres and a camera: the metric window");
        p.set_window(80.0).unwrap();
        p.set_metric_window(None, 640.0).unwrap();
        assert!((p.predict_sample(&sample).unwrap().transform.scale() - 1.0).abs() < 1e-12);
        let near = Sample { depth: ndarray::Array2::from_elem((120, 160), 0.5), ..sample.clone() };
        assert!((p.predict_sample(&near).unwrap().transform.scale() - 2.0).abs() < 1e-12);
        p.set_metric_window(Some(0.1), 640.0).unwrap();
        assert!((p.predict_sample(&sample).unwrap().transform.scale() - 2.0).abs() < 1e-12);
        assert!(p.set_metric_window(Some(0.1), -1.0).is_err());
        assert_eq!(p.crop.focal_px, Some(640.0), "a refused setting leaves the predictor as it was");
        // A pixel window again ends the metric one.
        p.set_window(80.0).unwrap();
        assert!((p.predict_sample(&near).unwrap().transform.scale() - 2.5).abs() < 1e-12);
    }
}
