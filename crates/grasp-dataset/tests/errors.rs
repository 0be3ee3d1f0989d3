//! Malformed data sets give clear errors naming the file, never panics.
mod common;

use common::TempDir;
use grasp_dataset::io::{write_depth_tiff, write_rgb_png};
use grasp_dataset::{open, stats, DatasetError, DatasetFormat};
use ndarray::{Array2, Array3};
use std::path::Path;

fn cornell_sample(dir: &Path, id: &str, rows: usize, cols: usize) {
    std::fs::create_dir_all(dir).unwrap();
    write_rgb_png(&dir.join(format!("{id}r.png")), &Array3::from_elem((rows, cols, 3), 128u8)).unwrap();
    write_depth_tiff(&dir.join(format!("{id}d.tiff")), &Array2::from_elem((rows, cols), 0.6f32)).unwrap();
    std::fs::write(dir.join(format!("{id}cpos.txt")), "1 1\n9 1\n9 5\n1 5\n").unwrap();
    std::fs::write(dir.join(format!("{id}cneg.txt")), "").unwrap();
}

#[test]
fn missing_and_empty_folders() {
    let tmp = TempDir::new("errors-empty");
    let e = open(DatasetFormat::Cornell, &tmp.path().join("nope")).err().unwrap();
    assert!(matches!(e, DatasetError::MissingFile { .. }), "{e}");
    let e = open(DatasetFormat::Cornell, tmp.path()).err().unwrap();
    assert!(matches!(e, DatasetError::Empty { .. }) && e.to_string().contains("pcdXXXXr.png"), "{e}");
    let e = open(DatasetFormat::Jacquard, tmp.path()).err().unwrap();
    assert!(matches!(e, DatasetError::Empty { .. }), "{e}");
    assert!("coco".parse::<DatasetFormat>().is_err());
}

#[test]
fn cornell_label_errors_name_file_and_line() {
    let tmp = TempDir::new("errors-labels");
    let dir = tmp.path().join("01");
    cornell_sample(&dir, "pcd0100", 20, 30);
    let ds = open(DatasetFormat::Cornell, tmp.path()).unwrap();
    assert_eq!(ds.get(0).unwrap().positives.len(), 1);
    std::fs::write(dir.join("pcd0100cpos.txt"), "1 1\n9 1\n9 5\n").unwrap();
    let e = ds.get(0).unwrap_err();
    assert!(
        matches!(e, DatasetError::OddCornerLines { lines: 3, .. })
            && e.to_string().contains("pcd0100cpos.txt"),
        "{e}"
    );
    std::fs::write(dir.join("pcd0100cpos.txt"), "1 1\n9 1\n9 five\n1 5\n").unwrap();
    let e = stats(DatasetFormat::Cornell, tmp.path()).unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains("pcd0100cpos.txt") && msg.contains("line 3") && msg.contains("9 five"), "{msg}");
    std::fs::remove_file(dir.join("pcd0100cpos.txt")).unwrap();
    let e = ds.get(0).unwrap_err();
    assert!(matches!(e, DatasetError::MissingFile { .. }) && e.to_string().contains("cpos.txt"), "{e}");
}

#[test]
fn cornell_image_errors() {
    let tmp = TempDir::new("errors-images");
    let dir = tmp.path().join("01");
    cornell_sample(&dir, "pcd0100", 20, 30);
    let ds = open(DatasetFormat::Cornell, tmp.path()).unwrap();
    write_depth_tiff(&dir.join("pcd0100d.tiff"), &Array2::from_elem((21, 30), 0.6f32)).unwrap();
    let e = ds.get(0).unwrap_err();
    assert!(matches!(e, DatasetError::SizeMismatch { depth_rows: 21, rgb_rows: 20, .. }), "{e}");
    std::fs::remove_file(dir.join("pcd0100d.tiff")).unwrap();
    let e = ds.get(0).unwrap_err();
    assert!(matches!(e, DatasetError::MissingFile { .. }) && e.to_string().contains("d.tiff"), "{e}");
    std::fs::write(dir.join("pcd0100.txt"), "FIELDS x y z rgb index\nDATA ascii\n1 2 3 4 5 6\n").unwrap();
    let e = ds.get(0).unwrap_err();
    assert!(e.to_string().contains("pcd0100.txt") && e.to_string().contains("line 3"), "{e}");
    std::fs::write(dir.join("pcd0100d.tiff"), b"not a tiff").unwrap();
    let e = ds.get(0).unwrap_err();
    assert!(matches!(e, DatasetError::Image { .. }) && e.to_string().contains("pcd0100d.tiff"), "{e}");
    std::fs::write(dir.join("pcd0100r.png"), b"\x89PNG broken").unwrap();
    let e = ds.get(0).unwrap_err();
    assert!(matches!(e, DatasetError::Image { .. }) && e.to_string().contains("pcd0100r.png"), "{e}");
    let e = ds.get(5).unwrap_err();
    assert!(matches!(e, DatasetError::IndexOutOfRange { index: 5, len: 1 }), "{e}");
}

#[test]
fn jacquard_malformed_grasps() {
    let tmp = TempDir::new("errors-jacquard");
    let dir = tmp.path().join("abc");
    std::fs::create_dir_all(&dir).unwrap();
    write_rgb_png(&dir.join("0_abc_RGB.png"), &Array3::from_elem((8, 8, 3), 1u8)).unwrap();
    write_depth_tiff(&dir.join("0_abc_perfect_depth.tiff"), &Array2::from_elem((8, 8), 1.5f32)).unwrap();
    std::fs::write(dir.join("0_abc_grasps.txt"), "1;2;3;4;5\r\n1;2;3;4\r\n").unwrap();
    let ds = open(DatasetFormat::Jacquard, tmp.path()).unwrap();
    assert_eq!(ds.object_id(0), "abc");
    let e = ds.get(0).unwrap_err();
    assert!(e.to_string().contains("0_abc_grasps.txt") && e.to_string().contains("line 2"), "{e}");
    std::fs::write(dir.join("0_abc_grasps.txt"), "1;2;3;4;5\r\nNaN;2;3;4;5\r\n").unwrap();
    let s = ds.get(0).unwrap();
    assert_eq!(s.positives.len(), 1);
    assert!(s.mask.is_none());
    assert_eq!(stats(DatasetFormat::Jacquard, tmp.path()).unwrap().dropped_nan_grasps, 1);
}

/// Issue 14, case 3: images 1 to 3 rows (or columns) high went through the table estimate's
/// half-resolution pass with a single row and panicked in every command.
#[test]
fn images_of_two_rows_or_columns_crop_without_a_panic() {
    for (rows, cols) in [(2, 40), (40, 2), (2, 2), (3, 3), (1, 9), (2, 640)] {
        let tmp = TempDir::new(&format!("errors-thin-{rows}x{cols}"));
        let dir = tmp.path().join("01");
        cornell_sample(&dir, "pcd0100", rows, cols);
        let ds = open(DatasetFormat::Cornell, tmp.path()).unwrap();
        let sample = ds.get(0).unwrap();
        let mask = sample.object_mask();
        assert_eq!(mask.dim(), (rows, cols));
        let h = grasp_dataset::height_above_table(&Array2::from_elem((rows, cols), 0.7f32));
        assert!(h.iter().all(|v| v.is_finite()), "{rows}x{cols}");
        let crop = grasp_dataset::test_crop(&sample, &grasp_dataset::CropConfig::default());
        assert!(crop.depth.iter().all(|v| v.is_finite()), "{rows}x{cols}");
    }
}

/// Issue 14, case 12: `predict --depth` refused a 16-bit PNG that `pose` accepts. The data sets,
/// predict and pose read depth with one reader (`robot_pose::DepthFile`): the same files work.
#[test]
fn depth_is_read_from_float_tiff_and_16_bit_png_alike() {
    let tmp = TempDir::new("errors-depth-formats");
    let png = tmp.path().join("d.png");
    let raw: Vec<u16> = vec![700, 0, 1450, 800, 900, 1000];
    image::ImageBuffer::<image::Luma<u16>, _>::from_raw(3, 2, raw).unwrap().save(&png).unwrap();
    let d = grasp_dataset::io::read_depth_tiff(&png).unwrap();
    assert_eq!(d.dim(), (2, 3));
    assert!((d[(0, 2)] - 1.45).abs() < 1e-6, "{d:?}");
    let tiff = tmp.path().join("d.tiff");
    write_depth_tiff(&tiff, &Array2::from_elem((2, 3), 1.4465f32)).unwrap();
    assert_eq!(grasp_dataset::io::read_depth_tiff(&tiff).unwrap()[(1, 1)], 1.4465);
    let e = grasp_dataset::io::read_depth_tiff(&tmp.path().join("d.jpg")).unwrap_err().to_string();
    assert!(e.contains("d.jpg") && e.contains("unknown file type"), "{e}");
}

/// Issue 14, case 14: an image without depth or without a grasp is flagged, not used silently.
#[test]
fn images_without_depth_or_grasps_are_flagged() {
    use grasp_dataset::{depth_warning, labels_warning};
    for bad in [f32::NAN, -1.0, 0.0] {
        let w = depth_warning(&Array2::from_elem((3, 4), bad)).expect("no depth must be flagged");
        assert!(w.contains("no depth"), "{w}");
    }
    let mut one_valid = Array2::from_elem((3, 4), -1.0f32);
    one_valid[(1, 1)] = 0.8;
    assert_eq!(depth_warning(&one_valid), None);
    assert!(labels_warning(0).unwrap().contains("no grasp"));
    assert_eq!(labels_warning(2), None);
}
