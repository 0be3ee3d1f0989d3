//! Image and depth file reading and atomic writing.
use crate::DatasetError;
use ndarray::{Array2, Array3};
use std::io::{BufReader, BufWriter, Write};
use std::path::{Path, PathBuf};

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

/// A single-channel depth TIFF. float32/float64 are taken as metres; 16-bit integers as
/// millimetres (the usual raw sensor format).
pub fn read_depth_tiff(path: &Path) -> Result<Array2<f32>, DatasetError> {
    use tiff::decoder::{Decoder, DecodingResult, Limits};
    let file = std::fs::File::open(path).map_err(|e| DatasetError::io(path, e))?;
    let err = |e: tiff::TiffError| DatasetError::image(path, e);
    let mut dec = Decoder::new(BufReader::new(file)).map_err(err)?.with_limits(Limits::unlimited());
    let (cols, rows) = dec.dimensions().map_err(err)?;
    let (rows, cols) = (rows as usize, cols as usize);
    let data: Vec<f32> = match dec.read_image().map_err(err)? {
        DecodingResult::F32(v) => v,
        DecodingResult::F64(v) => v.into_iter().map(|x| x as f32).collect(),
        DecodingResult::U16(v) => v.into_iter().map(|x| f32::from(x) / 1000.0).collect(),
        _ => return Err(DatasetError::image(path, "expected a float32, float64 or uint16 depth image")),
    };
    if data.len() != rows * cols {
        return Err(DatasetError::image(
            path,
            format!("{} values for a {rows}x{cols} image: expected one channel", data.len()),
        ));
    }
    Array2::from_shape_vec((rows, cols), data).map_err(|e| DatasetError::image(path, e))
}

/// Writes `path` through a temporary file in the same folder and a rename, so readers never see a
/// half-written file.
pub fn write_atomic(
    path: &Path,
    write: impl FnOnce(&mut BufWriter<std::fs::File>) -> Result<(), String>,
) -> Result<(), DatasetError> {
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    // Unique per process and call, so threads writing the same file never share a temporary.
    static COUNTER: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let n = COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let tmp: PathBuf = dir.join(format!(".{name}.tmp{}-{n}", std::process::id()));
    let result = (|| {
        let file = std::fs::File::create(&tmp).map_err(|e| DatasetError::io(&tmp, e))?;
        let mut w = BufWriter::new(file);
        write(&mut w).map_err(|m| DatasetError::image(path, m))?;
        let file = w.into_inner().map_err(|e| DatasetError::io(&tmp, e.into_error()))?;
        file.sync_all().map_err(|e| DatasetError::io(&tmp, e))?;
        std::fs::rename(&tmp, path).map_err(|e| DatasetError::io(path, e))
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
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
    write_atomic(path, |w| {
        PngEncoder::new_with_quality(w, CompressionType::Fast, FilterType::Adaptive)
            .write_image(data, cols as u32, rows as u32, color)
            .map_err(|e| e.to_string())
    })
}

/// Writes a text file atomically.
pub fn write_text(path: &Path, text: &str) -> Result<(), DatasetError> {
    write_atomic(path, |w| w.write_all(text.as_bytes()).map_err(|e| e.to_string()))
}
