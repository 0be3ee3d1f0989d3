//! Label file parsers: Cornell corner files and Jacquard `grasps.txt`. They take raw bytes, so any
//! input (CRLF, trailing spaces, invalid UTF-8) gives rectangles or a clear error, never a panic.
use crate::DatasetError;
use grasp_core::{GraspRect, Point};
use std::path::Path;

/// Rectangles read from one label file.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ParsedRects {
    pub rects: Vec<GraspRect>,
    /// Rectangles dropped because a value was NaN or infinite (the real Cornell files have
    /// `NaN NaN` corner lines).
    pub dropped_nan: usize,
}

/// Non-blank lines with their 1-based line numbers, line ends (`\n`, `\r\n`) and surrounding
/// whitespace removed.
fn lines<'a>(
    bytes: &'a [u8],
    path: &'a Path,
    expected: &'static str,
) -> impl Iterator<Item = Result<(usize, &'a str), DatasetError>> + 'a {
    bytes.split(|&b| b == b'\n').enumerate().filter_map(move |(i, raw)| match std::str::from_utf8(raw) {
        Ok(s) => {
            let t = s.trim();
            (!t.is_empty()).then_some(Ok((i + 1, t)))
        }
        Err(_) => Some(Err(DatasetError::MalformedLine {
            path: path.to_path_buf(),
            line: i + 1,
            text: String::from_utf8_lossy(raw).trim().to_string(),
            expected,
        })),
    })
}

/// Parses a float the way the real files write them; `NaN`, `nan` and `inf` parse (and are dropped
/// later with their rectangle).
fn number(tok: &str) -> Option<f64> {
    tok.parse::<f64>().ok()
}

/// A Cornell `pcdXXXXcpos.txt` / `cneg.txt`: 4 lines `x y` per rectangle, corner0 -> corner1
/// along the opening axis. A rectangle with any non-finite corner is dropped and counted.
pub fn parse_cornell_rects(bytes: &[u8], path: &Path) -> Result<ParsedRects, DatasetError> {
    const EXPECTED: &str = "two numbers `x y`";
    let mut corners: Vec<Point> = Vec::new();
    for item in lines(bytes, path, EXPECTED) {
        let (line, text) = item?;
        let mut toks = text.split_whitespace();
        let parsed = match (toks.next(), toks.next(), toks.next()) {
            (Some(a), Some(b), None) => number(a).zip(number(b)),
            _ => None,
        };
        let Some((x, y)) = parsed else {
            return Err(DatasetError::MalformedLine {
                path: path.to_path_buf(),
                line,
                text: text.to_string(),
                expected: EXPECTED,
            });
        };
        corners.push(Point::new(x, y));
    }
    if corners.len() % 4 != 0 {
        return Err(DatasetError::OddCornerLines { path: path.to_path_buf(), lines: corners.len() });
    }
    let mut out = ParsedRects::default();
    for c in corners.chunks_exact(4) {
        let c = [c[0], c[1], c[2], c[3]];
        if c.iter().all(|p| p.x.is_finite() && p.y.is_finite()) {
            let r = GraspRect::from_corners(&c);
            if r.is_finite() {
                out.rects.push(r);
                continue;
            }
        }
        out.dropped_nan += 1;
    }
    Ok(out)
}

/// Cornell corner lines for `rects` (CRLF like the real files), the inverse of
/// [`parse_cornell_rects`]. Written with enough digits to round-trip f64 exactly.
pub fn format_cornell_rects(rects: &[GraspRect]) -> String {
    let mut s = String::new();
    for r in rects {
        for p in r.corners() {
            s.push_str(&format!("{:?} {:?}\r\n", p.x, p.y));
        }
    }
    s
}

/// A Jacquard `grasps.txt`: lines `x;y;theta;w;h` (pixels, degrees, opening axis along
/// `(cos t, sin t)` with `y` down), so `theta = -t * pi / 180` in our convention (SPEC.md).
/// `w` is the opening length, `h` the jaw size.
pub fn parse_jacquard_grasps(bytes: &[u8], path: &Path) -> Result<ParsedRects, DatasetError> {
    const EXPECTED: &str = "five numbers `x;y;theta;w;h`";
    let mut out = ParsedRects::default();
    for item in lines(bytes, path, EXPECTED) {
        let (line, text) = item?;
        let vals: Vec<Option<f64>> = text.split(';').map(|t| number(t.trim())).collect();
        let vals: Option<Vec<f64>> = if vals.len() == 5 { vals.into_iter().collect() } else { None };
        let Some(v) = vals else {
            return Err(DatasetError::MalformedLine {
                path: path.to_path_buf(),
                line,
                text: text.to_string(),
                expected: EXPECTED,
            });
        };
        let r = GraspRect::new(v[0], v[1], -v[2].to_radians(), v[3], v[4]);
        if r.is_finite() {
            out.rects.push(r);
        } else {
            out.dropped_nan += 1;
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;
    use std::f64::consts::FRAC_PI_4;

    fn p() -> &'static Path {
        Path::new("labels.txt")
    }

    #[test]
    fn cornell_crlf_trailing_spaces_and_nan() {
        let text = b"0 10 \r\n10 0\r\n12 2 \r\n2 12\r\nNaN NaN \r\n1 1\r\n2 2 \r\nNaN NaN\r\n";
        let got = parse_cornell_rects(text, p()).unwrap();
        assert_eq!(got.rects.len(), 1);
        assert_eq!(got.dropped_nan, 1);
        assert_relative_eq!(got.rects[0].theta, FRAC_PI_4, epsilon = 1e-12);
    }

    #[test]
    fn cornell_errors_name_line_and_text() {
        let e = parse_cornell_rects(b"1 2\n3 x\n", p()).unwrap_err();
        let msg = e.to_string();
        assert!(matches!(e, DatasetError::MalformedLine { line: 2, .. }), "{msg}");
        assert!(msg.contains("labels.txt") && msg.contains("line 2") && msg.contains("3 x"), "{msg}");
        let e = parse_cornell_rects(b"1 2\n3 4\n5 6\n", p()).unwrap_err();
        assert!(matches!(e, DatasetError::OddCornerLines { lines: 3, .. }));
        assert!(parse_cornell_rects(b"1 2 3\n", p()).is_err());
        assert_eq!(parse_cornell_rects(b"", p()).unwrap(), ParsedRects::default());
    }

    #[test]
    fn cornell_format_round_trips_exactly() {
        let rects =
            vec![GraspRect::new(100.25, 200.5, 0.3, 40.0, 20.0), GraspRect::new(1.0, 2.0, -1.2, 3.0, 4.0)];
        let back = parse_cornell_rects(format_cornell_rects(&rects).as_bytes(), p()).unwrap();
        assert_eq!(back.rects.len(), 2);
        for (a, b) in rects.iter().zip(&back.rects) {
            assert_relative_eq!(a.x, b.x, epsilon = 1e-9);
            assert_relative_eq!(a.theta, b.theta, epsilon = 1e-9);
            assert_relative_eq!(a.length_px, b.length_px, epsilon = 1e-9);
        }
    }

    #[test]
    fn jacquard_angle_is_negated_degrees() {
        let got = parse_jacquard_grasps(b"774.5;782.9;52.1;22.5;27.4\r\n\r\n1;2;-90;3;4\r\n", p()).unwrap();
        assert_eq!(got.rects.len(), 2);
        let r = got.rects[0];
        assert_relative_eq!(r.theta, -52.1f64.to_radians(), epsilon = 1e-12);
        assert_relative_eq!(r.length_px, 22.5);
        assert_relative_eq!(r.jaw_px, 27.4);
        // Opening direction (cos t, sin t) in y-down pixels equals our (cos theta, -sin theta).
        let t = 52.1f64.to_radians();
        assert_relative_eq!(r.opening_dir().x, t.cos(), epsilon = 1e-12);
        assert_relative_eq!(r.opening_dir().y, t.sin(), epsilon = 1e-12);
        let e = parse_jacquard_grasps(b"1;2;3;4\n", p()).unwrap_err();
        assert!(matches!(e, DatasetError::MalformedLine { line: 1, .. }));
        assert_eq!(parse_jacquard_grasps(b"nan;1;2;3;4\n", p()).unwrap().dropped_nan, 1);
    }

    proptest! {
        #[test]
        fn parsers_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
            let _ = parse_cornell_rects(&bytes, p());
            let _ = parse_jacquard_grasps(&bytes, p());
            let _ = crate::pcd::parse_pcd_depth(&bytes, p(), 8, 8);
        }

        #[test]
        fn parsers_never_panic_on_numeric_text(s in "[0-9 .;eENaninf\\-+\r\n]{0,300}") {
            let _ = parse_cornell_rects(s.as_bytes(), p());
            let _ = parse_jacquard_grasps(s.as_bytes(), p());
            let _ = crate::pcd::parse_pcd_depth(s.as_bytes(), p(), 8, 8);
        }
    }
}
