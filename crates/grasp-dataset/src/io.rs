//! Image and depth file reading and atomic writing.
use crate::DatasetError;
use ndarray::{Array2, Array3};
use std::io::{BufWriter, Write};
use std::path::Path;

/// An RGB PNG (or any 8-bit image the `image` crate reads) as `(rows, cols, 3)`.
pub fn read_rgb(path: &Path) -> Result<Array3<u8>, DatasetError> {
    if !path.is_file() {
        return Err(DatasetError::MissingFile { path: path.to_path_buf(), what: "RGB image" });
    }
    let img = image::open(path).map_err(|e| DatasetError::image(path, e))?.into_rgb8();
    let (cols, rows) = img.dimensions();
    Array3::from_shape_vec((rows as usize, cols as usize, 3), img.into_raw())
        .map_err(|e| DatasetError::image(path, e))
}

/// A mask PNG: any non-zero grey value is object.
pub fn read_mask(path: &Path) -> Result<Array2<bool>, DatasetError> {
    let img = image::open(path).map_err(|e| DatasetError::image(path, e))?.into_luma8();
    let (cols, rows) = img.dimensions();
    let data: Vec<bool> = img.into_raw().into_iter().map(|v| v > 0).collect();
    Array2::from_shape_vec((rows as usize, cols as usize), data).map_err(|e| DatasetError::image(path, e))
}

/// Metres per unit of integer depth files that say nothing else: millimetres, the usual raw
/// sensor format (RealSense, Kinect).
pub const INTEGER_DEPTH_SCALE_M: f64 = 0.001;

/// A single-channel depth image (float32/float64 TIFF in metres; uint16/uint32 TIFF or uint16
/// PNG in millimetres), read by [`robot_pose::DepthFile`], the one depth reader of every command.
pub fn read_depth_tiff(path: &Path) -> Result<Array2<f32>, DatasetError> {
    let img = robot_pose::DepthFile::read(path)
        .and_then(|f| f.into_metres(Some(INTEGER_DEPTH_SCALE_M)))
        .map_err(|e| DatasetError::image(path, e))?;
    let (rows, cols) = (img.height_px() as usize, img.width_px() as usize);
    Array2::from_shape_vec((rows, cols), img.depth_m().to_vec()).map_err(|e| DatasetError::image(path, e))
}

/// Writes `path` through a temporary file in the same folder and a rename, so readers never see a
/// half-written file ([`grasp_core::atomic`]); `write`'s message becomes the error of `path`.
pub fn write_atomic(
    path: &Path,
    write: impl FnOnce(&mut BufWriter<std::fs::File>) -> Result<(), String>,
) -> Result<(), DatasetError> {
    grasp_core::atomic::write_buffered(path, |w| write(w).map_err(|m| DatasetError::image(path, m)))
}

/// A float32 single-channel TIFF in metres (the layout of Cornell's generated `d.tiff`).
pub fn write_depth_tiff(path: &Path, depth: &Array2<f32>) -> Result<(), DatasetError> {
    let (rows, cols) = depth.dim();
    let data: Vec<f32> = depth.iter().copied().collect();
    write_atomic(path, |w| {
        let mut enc = tiff::encoder::TiffEncoder::new(w).map_err(|e| e.to_string())?;
        enc.write_image::<tiff::encoder::colortype::Gray32Float>(cols as u32, rows as u32, &data)
            .map_err(|e| e.to_string())
    })
}

pub fn write_rgb_png(path: &Path, rgb: &Array3<u8>) -> Result<(), DatasetError> {
    let (rows, cols, _) = rgb.dim();
    let data: Vec<u8> = rgb.iter().copied().collect();
    write_png(path, &data, cols, rows, image::ExtendedColorType::Rgb8)
}

pub fn write_mask_png(path: &Path, mask: &Array2<bool>) -> Result<(), DatasetError> {
    let (rows, cols) = mask.dim();
    let data: Vec<u8> = mask.iter().map(|&m| if m { 255 } else { 0 }).collect();
    write_png(path, &data, cols, rows, image::ExtendedColorType::L8)
}

fn write_png(
    path: &Path,
    data: &[u8],
    cols: usize,
    rows: usize,
    color: image::ExtendedColorType,
) -> Result<(), DatasetError> {
    use image::codecs::png::{CompressionType, FilterType, PngEncoder};
    use image::ImageEncoder;
    check_png_name(path)?;
    write_atomic(path, |w| {
        PngEncoder::new_with_quality(w, CompressionType::Fast, FilterType::Adaptive)
            .write_image(data, cols as u32, rows as u32, color)
            .map_err(|e| e.to_string())
    })
}

/// Image writers write PNG only: a name ending otherwise (`x.jpg`) would hold PNG bytes under a
/// lying extension, so it is refused.
pub fn check_png_name(path: &Path) -> Result<(), DatasetError> {
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    if ext != "png" {
        return Err(DatasetError::image(
            path,
            format!("images are written as PNG: name the file .png (got {:?})", ext),
        ));
    }
    Ok(())
}

/// Writes a text file atomically.
pub fn write_text(path: &Path, text: &str) -> Result<(), DatasetError> {
    write_atomic(path, |w| w.write_all(text.as_bytes()).map_err(|e| e.to_string()))
}
