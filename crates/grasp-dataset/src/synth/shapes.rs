//! One object of each kind: its random size, its primitives in the object frame, and the grasps
//! an annotator would draw on it (antipodal across the narrow side at several positions, three
//! jaw sizes, every angle for round objects) with a few negatives. `scene` places the designs on
//! the table. Every shape draws its random numbers in a fixed order: scenes are cached by content.
use super::geom::Shape;
use super::scene::{ObjectKind, MAX_OPENING_M};
use rand::Rng;
use std::f64::consts::{FRAC_PI_2, PI};

/// A grasp in the object frame: centre `(x, y)` on the table at the height `h` of the visible top,
/// opening direction `phi` (radians in the table plane), opening and jaw size in metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalGrasp {
    pub x: f64,
    pub y: f64,
    pub h: f64,
    pub phi: f64,
    pub open_m: f64,
    pub jaw_m: f64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct LocalPrim {
    pub(super) centre: [f64; 3],
    /// Local axes of the primitive in object coordinates (x, y, up).
    pub(super) axes: [[f64; 3]; 3],
    pub(super) shape: Shape,
}

const IDENTITY: [[f64; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
/// A cylinder lying along the object's x axis (the primitive's z is its axis).
const ALONG_X: [[f64; 3]; 3] = [[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]];

/// About one grasp position per this many metres along an object.
const SPACING_M: f64 = 0.018;

pub(super) struct Design {
    pub(super) prims: Vec<LocalPrim>,
    pub(super) grasps: Vec<LocalGrasp>,
    pub(super) negatives: Vec<LocalGrasp>,
    pub(super) footprint_m: f64,
}

/// Evenly spread positions in `[lo, hi]`, about one per `spacing`, at most `max`.
fn positions(lo: f64, hi: f64, spacing: f64, max: usize) -> Vec<f64> {
    if hi <= lo {
        return vec![(lo + hi) / 2.0];
    }
    let n = (((hi - lo) / spacing).floor() as usize + 1).clamp(1, max);
    if n == 1 {
        return vec![(lo + hi) / 2.0];
    }
    (0..n).map(|i| lo + (hi - lo) * i as f64 / (n - 1) as f64).collect()
}

struct Annotator {
    jaws: [f64; 3],
    clear: f64,
}

impl Annotator {
    fn random(rng: &mut impl Rng) -> Self {
        // Matched to the shared Cornell labels (`grasp scene-stats`, docs/training.md): jaws of
        // 14-34 px (5-95 %, median 22 px, about 4.5 cm at 1.14 m), and 0.5-2 cm left beside
        // the object. The first generator's 1.5-6 cm jaws gave a median of 14 px.
        let j0 = rng.random_range(0.035..0.055);
        Self { jaws: [0.75 * j0, j0, 1.25 * j0], clear: rng.random_range(0.005..0.02) }
    }

    fn margin(&self) -> f64 {
        self.jaws[2] / 2.0
    }

    /// One grasp per jaw size, opening `width + 2 clear` (skipped above the gripper's reach).
    fn add(&self, out: &mut Vec<LocalGrasp>, x: f64, y: f64, h: f64, phi: f64, width: f64) {
        let open_m = width + 2.0 * self.clear;
        if open_m > MAX_OPENING_M {
            return;
        }
        for &jaw_m in &self.jaws {
            out.push(LocalGrasp { x, y, h, phi, open_m, jaw_m });
        }
    }

    fn negative(&self, x: f64, y: f64, h: f64, phi: f64, open_m: f64) -> LocalGrasp {
        LocalGrasp { x, y, h, phi, open_m, jaw_m: self.jaws[1] }
    }
}

/// The annotator's habits are drawn first, then the shape's size and grasps.
pub(super) fn design(kind: ObjectKind, rng: &mut impl Rng) -> Design {
    let a = Annotator::random(rng);
    match kind {
        ObjectKind::Box => box_design(&a, rng),
        ObjectKind::LyingCylinder => lying_cylinder(&a, rng),
        ObjectKind::StandingCylinder => standing_cylinder(&a, rng),
        ObjectKind::Ellipsoid => ellipsoid(&a, rng),
        ObjectKind::LShape => l_shape(&a, rng),
        ObjectKind::Tool => tool(&a, rng),
    }
}

/// Across the width along the length; across the length too when the gripper opens that far.
fn box_design(a: &Annotator, rng: &mut impl Rng) -> Design {
    let (m, mut grasps, mut negatives) = (a.margin(), Vec::new(), Vec::new());
    let l: f64 = rng.random_range(0.06..0.22);
    let w = rng.random_range(0.02..l.min(0.09));
    let h = rng.random_range(0.012..0.07);
    for x in positions(-l / 2.0 + m, l / 2.0 - m, SPACING_M, 6) {
        a.add(&mut grasps, x, 0.0, h, FRAC_PI_2, w);
    }
    if l + 2.0 * a.clear <= MAX_OPENING_M {
        for y in positions(-w / 2.0 + m, w / 2.0 - m, SPACING_M, 3) {
            a.add(&mut grasps, 0.0, y, h, 0.0, l);
        }
    } else {
        negatives.push(a.negative(0.0, 0.0, h, 0.0, 0.6 * l));
    }
    negatives.push(a.negative(0.0, 0.0, h, FRAC_PI_2, 0.5 * w));
    let prims = vec![LocalPrim {
        centre: [0.0, 0.0, h / 2.0],
        axes: IDENTITY,
        shape: Shape::Cuboid([l / 2.0, w / 2.0, h / 2.0]),
    }];
    Design { prims, grasps, negatives, footprint_m: l.hypot(w) / 2.0 }
}

fn lying_cylinder(a: &Annotator, rng: &mut impl Rng) -> Design {
    let (m, mut grasps, mut negatives) = (a.margin(), Vec::new(), Vec::new());
    let r = rng.random_range(0.015..0.045);
    let l = rng.random_range(0.08..0.22);
    for x in positions(-l / 2.0 + m, l / 2.0 - m, SPACING_M, 6) {
        a.add(&mut grasps, x, 0.0, 2.0 * r, FRAC_PI_2, 2.0 * r);
    }
    negatives.push(a.negative(0.0, 0.0, 2.0 * r, 0.0, 0.6 * l));
    negatives.push(a.negative(0.0, 0.0, 2.0 * r, FRAC_PI_2, r));
    let prims = vec![LocalPrim {
        centre: [0.0, 0.0, r],
        axes: ALONG_X,
        shape: Shape::Cylinder { radius: r, half_len: l / 2.0 },
    }];
    Design { prims, grasps, negatives, footprint_m: l.hypot(2.0 * r) / 2.0 }
}

/// Round from above: grasps at every 15 degrees.
fn standing_cylinder(a: &Annotator, rng: &mut impl Rng) -> Design {
    let mut grasps = Vec::new();
    let r = rng.random_range(0.025..0.055);
    let h = rng.random_range(0.03..0.12);
    for k in 0..12 {
        a.add(&mut grasps, 0.0, 0.0, h, k as f64 * PI / 12.0, 2.0 * r);
    }
    let negatives = vec![a.negative(0.0, 0.0, h, rng.random_range(0.0..PI), r)];
    let prims = vec![LocalPrim {
        centre: [0.0, 0.0, h / 2.0],
        axes: IDENTITY,
        shape: Shape::Cylinder { radius: r, half_len: h / 2.0 },
    }];
    Design { prims, grasps, negatives, footprint_m: r }
}

/// Nearly round ones are grasped at every angle, elongated ones across along the long axis.
fn ellipsoid(a: &Annotator, rng: &mut impl Rng) -> Design {
    let (mut grasps, mut negatives) = (Vec::new(), Vec::new());
    let ra: f64 = rng.random_range(0.035..0.1);
    let rb: f64 = rng.random_range(0.018..ra.min(0.05));
    let rc = rng.random_range(0.015..rb.min(0.035));
    if ra / rb < 1.2 {
        for k in 0..12 {
            let phi = k as f64 * PI / 12.0;
            let radius = ra * rb / ((rb * phi.cos()).powi(2) + (ra * phi.sin()).powi(2)).sqrt();
            a.add(&mut grasps, 0.0, 0.0, 2.0 * rc, phi, 2.0 * radius);
        }
    } else {
        for x in positions(-0.6 * ra, 0.6 * ra, SPACING_M, 5) {
            let k = (1.0 - (x / ra).powi(2)).max(0.0).sqrt();
            a.add(&mut grasps, x, 0.0, rc + rc * k, FRAC_PI_2, 2.0 * rb * k);
        }
        negatives.push(a.negative(0.0, 0.0, 2.0 * rc, 0.0, 1.2 * ra));
    }
    negatives.push(a.negative(0.0, 0.0, 2.0 * rc, FRAC_PI_2, rb));
    let prims =
        vec![LocalPrim { centre: [0.0, 0.0, rc], axes: IDENTITY, shape: Shape::Ellipsoid([ra, rb, rc]) }];
    Design { prims, grasps, negatives, footprint_m: ra }
}

/// Two arms, each grasped across away from the corner.
fn l_shape(a: &Annotator, rng: &mut impl Rng) -> Design {
    let (m, mut grasps) = (a.margin(), Vec::new());
    let l1 = rng.random_range(0.09..0.18);
    let l2 = rng.random_range(0.07..0.14);
    let w = rng.random_range(0.02..0.04);
    let h = rng.random_range(0.012..0.035);
    // Corner at the origin: arm A covers x in [0, l1], y in [0, w]; arm B x in [0, w],
    // y in [0, l2]. Shift so the area centroid sits at the object origin.
    let (area_a, area_b) = (l1 * w, (l2 - w) * w);
    let cx = (area_a * l1 / 2.0 + area_b * w / 2.0) / (area_a + area_b);
    let cy = (area_a * w / 2.0 + area_b * (w + l2) / 2.0) / (area_a + area_b);
    let keep_clear = w + m + a.clear + 0.004;
    for x in positions(keep_clear, l1 - m, SPACING_M, 4) {
        a.add(&mut grasps, x - cx, w / 2.0 - cy, h, FRAC_PI_2, w);
    }
    for y in positions(keep_clear, l2 - m, SPACING_M, 4) {
        a.add(&mut grasps, w / 2.0 - cx, y - cy, h, 0.0, w);
    }
    let negatives = vec![a.negative(w / 2.0 - cx, w / 2.0 - cy, h, PI / 4.0, w)];
    let prims = vec![
        LocalPrim {
            centre: [l1 / 2.0 - cx, w / 2.0 - cy, h / 2.0],
            axes: IDENTITY,
            shape: Shape::Cuboid([l1 / 2.0, w / 2.0, h / 2.0]),
        },
        LocalPrim {
            centre: [w / 2.0 - cx, l2 / 2.0 - cy, h / 2.0],
            axes: IDENTITY,
            shape: Shape::Cuboid([w / 2.0, l2 / 2.0, h / 2.0]),
        },
    ];
    Design { prims, grasps, negatives, footprint_m: (l1.max(l2)) * 0.8 }
}

/// A thin handle (cylinder along x from 0 to lh) and a head (box) at its end.
fn tool(a: &Annotator, rng: &mut impl Rng) -> Design {
    let (m, mut grasps) = (a.margin(), Vec::new());
    let rh = rng.random_range(0.006..0.012);
    let lh = rng.random_range(0.11..0.2);
    let hx = rng.random_range(0.02..0.04);
    let hy = rng.random_range(0.03..0.09);
    let hz = rng.random_range(0.012..0.03);
    let shift = (lh + hx) / 2.0;
    for x in positions(m, lh - m - a.clear - 0.004, SPACING_M, 6) {
        a.add(&mut grasps, x - shift, 0.0, 2.0 * rh, FRAC_PI_2, 2.0 * rh);
    }
    a.add(&mut grasps, lh + hx / 2.0 - shift, 0.0, hz, FRAC_PI_2, hy);
    let negatives = vec![a.negative(lh / 2.0 - shift, 0.0, 2.0 * rh, 0.0, 0.5 * lh)];
    let prims = vec![
        LocalPrim {
            centre: [lh / 2.0 - shift, 0.0, rh],
            axes: ALONG_X,
            shape: Shape::Cylinder { radius: rh, half_len: lh / 2.0 },
        },
        LocalPrim {
            centre: [lh + hx / 2.0 - shift, 0.0, hz / 2.0],
            axes: IDENTITY,
            shape: Shape::Cuboid([hx / 2.0, hy / 2.0, hz / 2.0]),
        },
    ];
    Design { prims, grasps, negatives, footprint_m: ((lh + hx) / 2.0).hypot(hy / 2.0) }
}
