//! Cornell point clouds `pcdXXXX.txt` (PCD v0.7 ASCII, `FIELDS x y z rgb index`), turned into a
//! depth image the way the anchors' `generate_cornell_depth` does: pixel row = index / cols,
//! col = index % cols, depth = sqrt(x^2 + y^2 + z^2) / 1000 (millimetres to metres). Pixels
//! without a point stay 0 (holes, inpainted by the caller).
use crate::DatasetError;
use ndarray::Array2;
use std::path::Path;

pub fn parse_pcd_depth(
    bytes: &[u8],
    path: &Path,
    rows: usize,
    cols: usize,
) -> Result<Array2<f32>, DatasetError> {
    let mut depth = Array2::<f32>::zeros((rows, cols));
    let malformed = |line: usize, text: &str, expected: &'static str| DatasetError::MalformedLine {
        path: path.to_path_buf(),
        line,
        text: text.to_string(),
        expected,
    };
    let mut in_data = false;
    for (i, raw) in bytes.split(|&b| b == b'\n').enumerate() {
        let line = i + 1;
        let Ok(text) = std::str::from_utf8(raw) else {
            return Err(malformed(line, &String::from_utf8_lossy(raw), "ASCII PCD text"));
        };
        let text = text.trim();
        if text.is_empty() || text.starts_with('#') {
            continue;
        }
        let toks: Vec<&str> = text.split_whitespace().collect();
        if !in_data {
            let first_is_number = toks[0].parse::<f64>().is_ok();
            if !first_is_number {
                match toks[0].to_ascii_uppercase().as_str() {
                    "FIELDS" if toks[1..] != ["x", "y", "z", "rgb", "index"] => {
                        return Err(malformed(line, text, "`FIELDS x y z rgb index`"));
                    }
                    "DATA" if toks.get(1).map(|s| s.to_ascii_lowercase()) != Some("ascii".into()) => {
                        return Err(malformed(line, text, "`DATA ascii` (binary PCD is not supported)"));
                    }
                    "DATA" => in_data = true,
                    _ => {}
                }
                continue;
            }
            // A file without a header: the anchors accept bare data lines too.
            in_data = true;
        }
        const EXPECTED: &str = "a point line `x y z rgb index`";
        if toks.len() != 5 {
            return Err(malformed(line, text, EXPECTED));
        }
        let xyz: Option<Vec<f64>> = toks[..4].iter().map(|t| t.parse::<f64>().ok()).collect();
        let index = toks[4].parse::<u64>().ok().or_else(|| {
            toks[4].parse::<f64>().ok().filter(|v| v.fract() == 0.0 && *v >= 0.0).map(|v| v as u64)
        });
        let (Some(xyz), Some(index)) = (xyz, index) else {
            return Err(malformed(line, text, EXPECTED));
        };
        let index = usize::try_from(index).unwrap_or(usize::MAX);
        if cols == 0 || index >= rows * cols {
            return Err(malformed(line, text, "a point index inside the image (rows * cols)"));
        }
        let range_m = (xyz[0] * xyz[0] + xyz[1] * xyz[1] + xyz[2] * xyz[2]).sqrt() / 1000.0;
        if range_m.is_finite() {
            depth[(index / cols, index % cols)] = range_m as f32;
        }
    }
    Ok(depth)
}

/// A PCD v0.7 ASCII file for `points` (camera-frame millimetres, packed rgb, pixel index), in the
/// layout of the Cornell release. Used by the synthetic generator and tests.
pub fn format_pcd(points: &[([f32; 3], [u8; 3], usize)]) -> String {
    let mut s = String::with_capacity(points.len() * 48 + 256);
    s.push_str("# .PCD v.7 - Point Cloud Data file format\nFIELDS x y z rgb index\nSIZE 4 4 4 4 4\n");
    s.push_str("TYPE F F F F U\nCOUNT 1 1 1 1 1\n");
    s.push_str(&format!("WIDTH {0}\nHEIGHT 1\nPOINTS {0}\nDATA ascii\n", points.len()));
    for (p, c, index) in points {
        let packed = (u32::from(c[0]) << 16) | (u32::from(c[1]) << 8) | u32::from(c[2]);
        s.push_str(&format!("{} {} {} {:e} {}\n", p[0], p[1], p[2], f32::from_bits(packed), index));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn header_and_points() {
        let text = "# .PCD v.7\r\nFIELDS x y z rgb index\r\nDATA ascii\r\n300 400 0 4.2e+06 5\r\n\r\n";
        let d = parse_pcd_depth(text.as_bytes(), Path::new("p.txt"), 2, 4).unwrap();
        assert_relative_eq!(d[(1, 1)], 0.5);
        assert_eq!(d.iter().filter(|v| **v != 0.0).count(), 1);
    }

    #[test]
    fn errors() {
        let p = Path::new("p.txt");
        assert!(parse_pcd_depth(b"FIELDS x y z\nDATA ascii\n", p, 2, 2).is_err());
        assert!(parse_pcd_depth(b"DATA binary\n", p, 2, 2).is_err());
        let e = parse_pcd_depth(b"DATA ascii\n1 2 3 4 99\n", p, 2, 2).unwrap_err();
        assert!(e.to_string().contains("line 2"), "{e}");
        assert!(parse_pcd_depth(b"DATA ascii\n1 2 3 4\n", p, 2, 2).is_err());
    }

    #[test]
    fn format_round_trips() {
        let pts = vec![([100.0, -200.0, 600.0], [10, 20, 30], 3), ([0.0, 0.0, 650.5], [0, 0, 0], 0)];
        let d = parse_pcd_depth(format_pcd(&pts).as_bytes(), Path::new("p.txt"), 2, 2).unwrap();
        assert_relative_eq!(d[(1, 1)], (100f32.powi(2) + 200f32.powi(2) + 600f32.powi(2)).sqrt() / 1000.0);
        assert_relative_eq!(d[(0, 0)], 0.6505);
    }
}
