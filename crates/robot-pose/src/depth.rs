//! Depth images and a robust depth at a grasp centre.
use std::io::BufReader;
use std::path::Path;

use crate::PoseError;

/// A depth image in metres, row-major (`depth_m[row * width_px + col]`). Holes are whatever is
/// not a positive finite number (RealSense 0, Jacquard stereo -1, NaN).
#[derive(Debug, Clone, PartialEq)]
pub struct DepthImage {
    width_px: u32,
    height_px: u32,
    depth_m: Vec<f32>,
}

impl DepthImage {
    pub fn from_metres(width_px: u32, height_px: u32, depth_m: Vec<f32>) -> Result<Self, PoseError> {
        check_len(depth_m.len(), width_px as usize, height_px as usize, "in-memory depth")?;
        Ok(DepthImage { width_px, height_px, depth_m })
    }

    /// From integer depth units (e.g. RealSense `z16`): metres = raw * `depth_scale_m`.
    pub fn from_raw_u16(
        width_px: u32,
        height_px: u32,
        raw: &[u16],
        depth_scale_m: f64,
    ) -> Result<Self, PoseError> {
        check_scale(depth_scale_m, "in-memory depth")?;
        let depth_m = raw.iter().map(|&d| (f64::from(d) * depth_scale_m) as f32).collect();
        Self::from_metres(width_px, height_px, depth_m)
    }

    /// Reads a float32 TIFF (metres; a `depth_scale_m` with it is an error) or an integer
    /// image: uint16 PNG or uint16/uint32 TIFF, which need `depth_scale_m` (metres per unit:
    /// 0.001 for RealSense D400 millimetres; the camera reports its own as `depth_scale`).
    pub fn load(path: &Path, depth_scale_m: Option<f64>) -> Result<Self, PoseError> {
        let file = DepthFile::read(path)?;
        if let (false, Some(s)) = (file.integer, depth_scale_m) {
            // A float image is already in metres: scaling it too turned 1.45 m into 1.45 mm.
            return Err(PoseError::DepthImage {
                origin: path.display().to_string(),
                message: format!(
                    "a depth scale ({s}) applies to integer depth only; this image holds floats, read as \
                     metres: leave the scale out"
                ),
            });
        }
        file.into_metres(depth_scale_m)
    }

    pub fn width_px(&self) -> u32 {
        self.width_px
    }

    pub fn height_px(&self) -> u32 {
        self.height_px
    }

    pub fn depth_m(&self) -> &[f32] {
        &self.depth_m
    }

    /// Median depth (metres) of the valid pixels in the `window_px` x `window_px` window
    /// centred on the pixel nearest `(u, v)`; see [`depth_at`].
    pub fn depth_at(&self, u: f64, v: f64, window_px: usize) -> Result<f64, PoseError> {
        depth_at(&self.depth_m, self.width_px as usize, self.height_px as usize, u, v, window_px, 1.0)
    }
}

/// Median of the valid depths (`value * depth_scale` positive and finite) in the square window
/// of side `window_px` (even sizes grow by one so it stays centred, 0 means 1) around the pixel
/// nearest `(u, v)`, clipped to the image. A median, not a mean: a window on an object's edge
/// mixes object and background, and the median still lands on one of them.
pub fn depth_at(
    values: &[f32],
    width_px: usize,
    height_px: usize,
    u: f64,
    v: f64,
    window_px: usize,
    depth_scale: f64,
) -> Result<f64, PoseError> {
    check_len(values.len(), width_px, height_px, "depth buffer")?;
    let (col, row) = (u.round(), v.round());
    let outside = !(col >= 0.0 && row >= 0.0 && col < width_px as f64 && row < height_px as f64);
    if outside {
        return Err(PoseError::OutsideImage { u, v, width_px: width_px as u32, height_px: height_px as u32 });
    }
    let (col, row) = (col as usize, row as usize);
    let half = window_px / 2;
    let mut valid: Vec<f64> = Vec::with_capacity((2 * half + 1).pow(2));
    for r in row.saturating_sub(half)..=(row + half).min(height_px - 1) {
        for c in col.saturating_sub(half)..=(col + half).min(width_px - 1) {
            let d = f64::from(values[r * width_px + c]) * depth_scale;
            if d.is_finite() && d > 0.0 {
                valid.push(d);
            }
        }
    }
    if valid.is_empty() {
        return Err(PoseError::NoValidDepth { u, v, window_px: 2 * half + 1 });
    }
    valid.sort_by(f64::total_cmp);
    let n = valid.len();
    Ok(if n % 2 == 1 { valid[n / 2] } else { 0.5 * (valid[n / 2 - 1] + valid[n / 2]) })
}

enum Values {
    Float(Vec<f32>),
    Integer(Vec<f32>),
}

/// A depth file's values as stored: the one reader of depth images for every command (float32/
/// float64 TIFF, uint16/uint32 TIFF, uint16 PNG), so that all accept the same files.
#[derive(Debug, Clone)]
pub struct DepthFile {
    pub origin: String,
    pub width_px: u32,
    pub height_px: u32,
    /// Row-major; metres when `integer` is false, sensor units when true.
    pub values: Vec<f32>,
    pub integer: bool,
}

impl DepthFile {
    /// Reads `path` by its extension (`.tif`/`.tiff`, `.png`); the error names the file.
    pub fn read(path: &Path) -> Result<Self, PoseError> {
        let origin = path.display().to_string();
        let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
        let (w, h, values) = match ext.as_str() {
            "tif" | "tiff" => read_tiff(path, &origin)?,
            "png" => read_png(path, &origin)?,
            _ => {
                return Err(PoseError::DepthImage {
                    origin,
                    message: "unknown file type: expected .tif/.tiff (float32 or uint16) or .png (uint16)"
                        .into(),
                })
            }
        };
        let (values, integer) = match values {
            Values::Float(v) => (v, false),
            Values::Integer(v) => (v, true),
        };
        check_len(values.len(), w as usize, h as usize, &origin)?;
        Ok(Self { origin, width_px: w, height_px: h, values, integer })
    }

    /// The image in metres: float values as they are, integer values times `integer_scale_m`
    /// (metres per unit), which an integer image must have.
    pub fn into_metres(self, integer_scale_m: Option<f64>) -> Result<DepthImage, PoseError> {
        let depth_m = match (self.integer, integer_scale_m) {
            (false, _) => self.values,
            (true, Some(s)) => {
                check_scale(s, &self.origin)?;
                self.values.into_iter().map(|d| (f64::from(d) * s) as f32).collect()
            }
            (true, None) => {
                return Err(PoseError::DepthImage {
                    origin: self.origin,
                    message: "an integer depth image needs a depth scale in metres per unit (e.g. 0.001 for \
                              RealSense millimetres)"
                        .into(),
                })
            }
        };
        DepthImage::from_metres(self.width_px, self.height_px, depth_m)
    }
}

fn read_tiff(path: &Path, origin: &str) -> Result<(u32, u32, Values), PoseError> {
    use tiff::decoder::{Decoder, DecodingResult, Limits};
    let bad =
        |e: tiff::TiffError| PoseError::DepthImage { origin: origin.to_string(), message: e.to_string() };
    let file = std::fs::File::open(path).map_err(|e| PoseError::io(path, e))?;
    // The default limits (256 MiB of pixels) are far above any depth camera and stop a corrupt or
    // hostile header from asking for more memory than the machine has (an abort, not an error).
    let mut dec = Decoder::new(BufReader::new(file)).map_err(bad)?.with_limits(Limits::default());
    let (w, h) = dec.dimensions().map_err(bad)?;
    let values = match dec.read_image().map_err(bad)? {
        DecodingResult::F32(v) => Values::Float(v),
        DecodingResult::F64(v) => Values::Float(v.into_iter().map(|d| d as f32).collect()),
        DecodingResult::U16(v) => Values::Integer(v.into_iter().map(f32::from).collect()),
        DecodingResult::U32(v) => Values::Integer(v.into_iter().map(|d| d as f32).collect()),
        _ => {
            return Err(PoseError::DepthImage {
                origin: origin.to_string(),
                message: "unsupported TIFF sample type: expected float32, float64, uint16 or uint32".into(),
            })
        }
    };
    let channels = match &values {
        Values::Float(v) | Values::Integer(v) => v.len() / (w as usize * h as usize).max(1),
    };
    if channels != 1 {
        return Err(PoseError::DepthImage {
            origin: origin.to_string(),
            message: format!("expected one channel, found {channels}"),
        });
    }
    Ok((w, h, values))
}

fn read_png(path: &Path, origin: &str) -> Result<(u32, u32, Values), PoseError> {
    let img = image::ImageReader::open(path)
        .map_err(|e| PoseError::io(path, e))?
        .with_guessed_format()
        .map_err(|e| PoseError::io(path, e))?
        .decode()
        .map_err(|e| PoseError::DepthImage { origin: origin.to_string(), message: e.to_string() })?;
    match img {
        image::DynamicImage::ImageLuma16(buf) => {
            let (w, h) = buf.dimensions();
            Ok((w, h, Values::Integer(buf.into_raw().into_iter().map(f32::from).collect())))
        }
        other => Err(PoseError::DepthImage {
            origin: origin.to_string(),
            message: format!("expected a single-channel 16-bit PNG, found {:?}", other.color()),
        }),
    }
}

fn check_len(len: usize, width_px: usize, height_px: usize, origin: &str) -> Result<(), PoseError> {
    if len != width_px * height_px || len == 0 {
        return Err(PoseError::DepthImage {
            origin: origin.to_string(),
            message: format!("{len} values do not make a non-empty {width_px}x{height_px} image"),
        });
    }
    Ok(())
}

fn check_scale(depth_scale_m: f64, origin: &str) -> Result<(), PoseError> {
    if !(depth_scale_m.is_finite() && depth_scale_m > 0.0) {
        return Err(PoseError::DepthImage {
            origin: origin.to_string(),
            message: format!(
                "depth scale must be a positive number of metres per unit, found {depth_scale_m}"
            ),
        });
    }
    Ok(())
}
