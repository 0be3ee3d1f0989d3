//! Which network, and its ablation switches.
use std::str::FromStr;

use crate::error::NetError;

/// The network family.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ModelKind {
    /// The paper's net (section IV): deformable conv, GFAB + LFEB fusion, multi-scale heads.
    Paper,
    /// GR-ConvNet3 (Kumra et al.), the baseline: cos/sin angle heads, one output scale.
    GrConvNet,
}

impl ModelKind {
    pub fn name(self) -> &'static str {
        match self {
            ModelKind::Paper => "paper",
            ModelKind::GrConvNet => "grconvnet",
        }
    }
}

impl std::fmt::Display for ModelKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for ModelKind {
    type Err = NetError;
    fn from_str(s: &str) -> Result<Self, NetError> {
        match s.to_ascii_lowercase().as_str() {
            "paper" => Ok(ModelKind::Paper),
            "grconvnet" => Ok(ModelKind::GrConvNet),
            _ => Err(NetError::UnknownName { what: "model", got: s.into(), expected: "paper, grconvnet" }),
        }
    }
}

/// How a net outputs the gripper angle.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum AngleHead {
    /// K class maps over [0, pi) (the paper's, section III-B).
    Classes,
    /// cos(2 theta) and sin(2 theta) maps (GR-ConvNet's, GG-CNN's).
    CosSin,
}

impl FromStr for AngleHead {
    type Err = NetError;
    fn from_str(s: &str) -> Result<Self, NetError> {
        match s.to_ascii_lowercase().as_str() {
            "classes" => Ok(AngleHead::Classes),
            "cossin" => Ok(AngleHead::CosSin),
            _ => {
                Err(NetError::UnknownName { what: "angle head", got: s.into(), expected: "classes, cossin" })
            }
        }
    }
}

/// Network configuration. The switches `deformable`, `modulated`, `glff`, `multi_scale` and
/// `tail` only apply to [`ModelKind::Paper`]; GR-ConvNet ignores them. `angle_bins` applies to
/// either net when its angle head is [`AngleHead::Classes`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct NetConfig {
    pub model: ModelKind,
    /// 4 = RGB-D, 1 = depth only, 3 = RGB only (the channel order is the data pipeline's).
    pub input_channels: i64,
    /// Channels at full size S; S/2 has twice, S/4 four times as many (32 -> 128 at S/4).
    pub base_channels: i64,
    /// K, the number of angle classes over [0, pi).
    pub angle_bins: i64,
    /// Deformable last 3x3 conv of the last residual block (a plain 3x3 conv when off).
    pub deformable: bool,
    /// DCNv2 modulation mask on the deformable conv.
    pub modulated: bool,
    /// GFAB + LFEB in each reconstruction stage (nothing in their place when off).
    pub glff: bool,
    /// Heads at S/4, S/2 and S (only the S head when off).
    pub multi_scale: bool,
    /// The angle output; `None` is the model's own ([`NetConfig::angle_head`]). Not written when
    /// `None`, so configurations (and the reproduction's fingerprints) from before it read the same.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub angle_head_override: Option<AngleHead>,
    /// Paper net: GR-ConvNet's full-size 9x9 conv (no activation) between the last stage and its
    /// head, so that the full-size maps are read from a 9x9 neighbourhood and not one pixel.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub tail: bool,
}

impl NetConfig {
    /// The paper's net: base 32, K = 18, DCNv1, GLFF, three scales.
    pub fn paper(input_channels: i64) -> Self {
        Self {
            model: ModelKind::Paper,
            input_channels,
            base_channels: 32,
            angle_bins: 18,
            deformable: true,
            modulated: false,
            glff: true,
            multi_scale: true,
            angle_head_override: None,
            tail: false,
        }
    }

    /// GR-ConvNet3 with the official `channel_size = 32`.
    pub fn grconvnet(input_channels: i64) -> Self {
        Self {
            model: ModelKind::GrConvNet,
            input_channels,
            base_channels: 32,
            angle_bins: 18,
            deformable: false,
            modulated: false,
            glff: false,
            multi_scale: false,
            angle_head_override: None,
            tail: false,
        }
    }

    /// The angle output: the override, else the paper net's classes or GR-ConvNet's cos/sin.
    pub fn angle_head(&self) -> AngleHead {
        self.angle_head_override.unwrap_or(match self.model {
            ModelKind::Paper => AngleHead::Classes,
            ModelKind::GrConvNet => AngleHead::CosSin,
        })
    }

    /// The default configuration of `model`.
    pub fn for_model(model: ModelKind, input_channels: i64) -> Self {
        match model {
            ModelKind::Paper => Self::paper(input_channels),
            ModelKind::GrConvNet => Self::grconvnet(input_channels),
        }
    }

    /// Number of output scales (1 or 3).
    pub fn num_scales(&self) -> usize {
        if self.model == ModelKind::Paper && self.multi_scale {
            3
        } else {
            1
        }
    }

    pub fn validate(&self) -> Result<(), NetError> {
        // Upper bounds far above any real net: an edited sidecar asking for 8008 base channels
        // would otherwise allocate tens of gigabytes and abort instead of failing.
        if !(1..=16).contains(&self.input_channels) {
            return Err(NetError::Config(format!(
                "input_channels must be 1 to 16, got {}",
                self.input_channels
            )));
        }
        // GFAB's bottleneck is C / 4 and LFEB's growth C / 2 at full size.
        if !(4..=512).contains(&self.base_channels) || self.base_channels % 4 != 0 {
            return Err(NetError::Config(format!(
                "base_channels must be a multiple of 4 from 4 to 512, got {}",
                self.base_channels
            )));
        }
        if self.angle_head() == AngleHead::Classes && !(1..=360).contains(&self.angle_bins) {
            return Err(NetError::Config(format!("angle_bins must be 1 to 360, got {}", self.angle_bins)));
        }
        if self.modulated && !self.deformable {
            return Err(NetError::Config("modulated needs deformable".into()));
        }
        Ok(())
    }

    /// Whether the net maps an `size x size` input to outputs of the same size: both nets halve
    /// the size twice, so it has to be a multiple of 4.
    pub fn check_input_size(&self, size: i64) -> Result<(), NetError> {
        if size < 8 || size % 4 != 0 {
            return Err(NetError::Config(format!("input size must be a multiple of 4 and >= 8, got {size}")));
        }
        Ok(())
    }
}
