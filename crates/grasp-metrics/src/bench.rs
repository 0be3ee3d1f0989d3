//! `grasp bench-metric`: accuracy against reference pairs and single-thread throughput of the
//! exact metric and of the anchors' rasterised one, measured on the same pairs in one run.

use crate::iou::{angle_diff, iou_above, polygon_iou, rect_iou};
use crate::{raster, MetricsError};
use grasp_core::{GraspRect, Point};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::hint::black_box;
use std::path::Path;
use std::time::{Duration, Instant};

/// Two rectangles by their corners (Cornell order), with reference values when known.
#[derive(Debug, Clone, PartialEq)]
pub struct PairCase {
    pub a: [Point; 4],
    pub b: [Point; 4],
    pub iou: Option<f64>,
    pub angle_diff_deg: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FixtureFile {
    cases: Vec<RawCase>,
}

#[derive(Deserialize)]
struct RawCase {
    a: [[f64; 2]; 4],
    b: [[f64; 2]; 4],
    #[serde(default)]
    iou: Option<f64>,
    #[serde(default)]
    angle_diff_deg: Option<f64>,
}

fn corners(c: &[[f64; 2]; 4]) -> [Point; 4] {
    c.map(|[x, y]| Point::new(x, y))
}

/// Parses the fixture format of `fixtures/README.md` (`rect_iou.json`); `origin` names the
/// source in errors.
pub fn parse_fixture(text: &str, origin: &str) -> Result<Vec<PairCase>, MetricsError> {
    let file: FixtureFile = serde_json::from_str(text).map_err(|e| MetricsError::from_json(origin, &e))?;
    Ok(file
        .cases
        .into_iter()
        .map(|c| PairCase {
            a: corners(&c.a),
            b: corners(&c.b),
            iou: c.iou,
            angle_diff_deg: c.angle_diff_deg,
        })
        .collect())
}

pub fn load_fixture(path: &Path) -> Result<Vec<PairCase>, MetricsError> {
    let text = std::fs::read_to_string(path)
        .map_err(|error| MetricsError::Io { path: path.to_path_buf(), error })?;
    parse_fixture(&text, &path.display().to_string())
}

/// `n` pairs like those an evaluation meets: rectangles of Cornell sizes anywhere in a
/// 640 x 480 image (so some reach negative coordinates), each with a second one nearby at a
/// random angle and scale. No reference values: the exact method is the reference.
pub fn random_pairs(seed: u64, n: usize) -> Vec<PairCase> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            let a = GraspRect::new(
                rng.random_range(0.0..640.0),
                rng.random_range(0.0..480.0),
                rng.random_range(-std::f64::consts::FRAC_PI_2..std::f64::consts::FRAC_PI_2),
                rng.random_range(10.0..120.0),
                rng.random_range(5.0..60.0),
            );
            let reach = rng.random_range(0.0..1.0) * a.length_px;
            let dir = rng.random_range(0.0..std::f64::consts::TAU);
            let b = GraspRect::new(
                a.x + reach * dir.cos(),
                a.y + reach * dir.sin(),
                a.theta + rng.random_range(-0.8..0.8),
                a.length_px * rng.random_range(0.5..1.5),
                a.jaw_px * rng.random_range(0.5..1.5),
            );
            PairCase { a: a.corners(), b: b.corners(), iou: None, angle_diff_deg: None }
        })
        .collect()
}

/// What `grasp bench-metric --json` prints.
///
/// Errors are against the pairs' reference values (`reference` = `"fixture"`); for generated
/// pairs (`"exact"`) our own errors are `null` and the raster error is against our exact IoU.
/// Throughputs are single-thread pairs per second, each pass over all pairs repeated until at
/// least `min_seconds` elapsed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BenchReport {
    pub pairs: usize,
    pub reference: String,
    /// `rect_iou` on rectangles made from the corners, the path the evaluator uses.
    pub max_abs_iou_error: Option<f64>,
    /// `polygon_iou` on the corners as given.
    pub polygon_max_abs_iou_error: Option<f64>,
    pub max_abs_angle_error_deg: Option<f64>,
    /// `rect_iou` + `angle_diff` per pair.
    pub pairs_per_second: f64,
    /// `polygon_iou` + `angle_diff` per pair (corner input; includes the corner ordering).
    pub polygon_pairs_per_second: f64,
    /// The anchors' rasterised IoU (integer corners) + `angle_diff` per pair.
    pub raster_pairs_per_second: f64,
    pub raster_max_abs_iou_error: f64,
    /// The raster method on the float corners as given (as GR-ConvNet treats predictions, and
    /// as the Python measurement of 0.093 and 9% was made).
    pub raster_float_corners_max_abs_iou_error: f64,
    pub speedup_vs_raster: f64,
    /// Pairs whose `IoU > 0.25` decision differs from the reference's, every value compared
    /// with [`crate::iou_above`] (a reference within 1e-12 of 0.25 is a tie: no match).
    pub decision_flips_at_0_25: usize,
    pub raster_decision_flips_at_0_25: usize,
    pub raster_float_corners_decision_flips_at_0_25: usize,
    pub min_seconds: f64,
}

fn max_abs(values: impl Iterator<Item = f64>) -> Option<f64> {
    values.fold(None, |m, v| Some(m.map_or(v.abs(), |m: f64| m.max(v.abs()))))
}

/// Pairs per second of `f` over `pairs`, whole passes repeated until `min` elapsed.
fn throughput<T>(pairs: &[T], min: Duration, mut f: impl FnMut(&T) -> f64) -> f64 {
    if pairs.is_empty() {
        return 0.0;
    }
    let start = Instant::now();
    let mut passes = 0u64;
    let mut sink = 0.0;
    loop {
        for p in black_box(pairs) {
            sink += f(p);
        }
        passes += 1;
        if start.elapsed() >= min {
            break;
        }
    }
    black_box(sink);
    (passes as f64 * pairs.len() as f64) / start.elapsed().as_secs_f64()
}

/// Measures accuracy and speed on `cases` (see [`BenchReport`]).
pub fn run(cases: &[PairCase], min_duration: Duration) -> BenchReport {
    let rects: Vec<(GraspRect, GraspRect)> =
        cases.iter().map(|c| (GraspRect::from_corners(&c.a), GraspRect::from_corners(&c.b))).collect();
    let ours: Vec<f64> = rects.iter().map(|(a, b)| rect_iou(a, b)).collect();
    let poly: Vec<f64> = cases.iter().map(|c| polygon_iou(&c.a, &c.b)).collect();
    let rast: Vec<f64> = rects.iter().map(|(a, b)| raster::iou(a, b)).collect();
    let as_given = raster::Corners::AsGiven;
    let rast_float: Vec<f64> =
        cases.iter().map(|c| raster::iou_corners(&c.a, &c.b, as_given, as_given)).collect();
    let with_ref = cases.iter().all(|c| c.iou.is_some());
    let refs: Vec<f64> = if with_ref { cases.iter().filter_map(|c| c.iou).collect() } else { ours.clone() };
    let err = |v: &[f64]| max_abs(v.iter().zip(&refs).map(|(x, r)| x - r));
    let flips =
        |v: &[f64]| v.iter().zip(&refs).filter(|(x, r)| iou_above(**x, 0.25) != iou_above(**r, 0.25)).count();
    let angle_err = max_abs(
        cases
            .iter()
            .zip(&rects)
            .filter_map(|(c, (a, b))| c.angle_diff_deg.map(|r| angle_diff(a, b).to_degrees() - r)),
    );
    let pps = throughput(&rects, min_duration, |(a, b)| rect_iou(a, b) + angle_diff(a, b));
    let poly_pps = throughput(cases, min_duration, |c| {
        polygon_iou(&c.a, &c.b) + angle_diff(&GraspRect::from_corners(&c.a), &GraspRect::from_corners(&c.b))
    });
    let raster_pps = throughput(&rects, min_duration, |(a, b)| raster::iou(a, b) + angle_diff(a, b));
    BenchReport {
        pairs: cases.len(),
        reference: if with_ref { "fixture" } else { "exact" }.to_string(),
        max_abs_iou_error: if with_ref { err(&ours) } else { None },
        polygon_max_abs_iou_error: if with_ref { err(&poly) } else { None },
        max_abs_angle_error_deg: angle_err,
        pairs_per_second: pps,
        polygon_pairs_per_second: poly_pps,
        raster_pairs_per_second: raster_pps,
        raster_max_abs_iou_error: err(&rast).unwrap_or(0.0),
        raster_float_corners_max_abs_iou_error: err(&rast_float).unwrap_or(0.0),
        speedup_vs_raster: pps / raster_pps,
        decision_flips_at_0_25: flips(&ours),
        raster_decision_flips_at_0_25: flips(&rast),
        raster_float_corners_decision_flips_at_0_25: flips(&rast_float),
        min_seconds: min_duration.as_secs_f64(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_errors_name_origin_and_line() {
        let e = parse_fixture("{\"cases\": [\n{\"a\": [[0, 0]], \"b\": []}]}", "f.json").unwrap_err();
        let msg = e.to_string();
        assert!(msg.starts_with("f.json: "), "{msg}");
        assert!(msg.contains("line 2"), "{msg}");
        match e {
            MetricsError::Parse { line, .. } => assert_eq!(line, Some(2)),
            other => panic!("unexpected {other:?}"),
        }
    }

    #[test]
    fn random_pairs_are_seeded_and_overlap_sometimes() {
        let p = random_pairs(7, 200);
        assert_eq!(p, random_pairs(7, 200));
        assert_ne!(p, random_pairs(8, 200));
        let overlapping = p.iter().filter(|c| polygon_iou(&c.a, &c.b) > 0.25).count();
        assert!(overlapping > 20 && overlapping < 190, "{overlapping}");
    }

    #[test]
    fn report_without_reference() {
        let cases = random_pairs(1, 50);
        let r = run(&cases, Duration::from_millis(1));
        assert_eq!(r.reference, "exact");
        assert_eq!(r.max_abs_iou_error, None);
        assert_eq!(r.decision_flips_at_0_25, 0);
        assert!(r.raster_max_abs_iou_error > 0.0);
        assert!(r.pairs_per_second > 0.0 && r.raster_pairs_per_second > 0.0);
    }
}
