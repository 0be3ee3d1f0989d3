//! Random table-top scenes: a slightly tilted table and 1 to 4 objects of several shapes resting
//! on it, each with its ground-truth grasps computed from the geometry (antipodal across the
//! narrow side, at several positions along the object, several jaw sizes, every angle for round
//! objects) and a few negatives (along the long side, too narrow, beside the object).
use super::geom::{Prim, Shape, V3};
use rand::Rng;
use std::f64::consts::{FRAC_PI_2, PI};

/// Widest opening the annotations allow (Cornell's rectangles reach about 15 cm).
pub const MAX_OPENING_M: f64 = 0.15;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Table {
    pub origin: V3,
    pub e1: V3,
    pub e2: V3,
    /// Unit normal towards the camera.
    pub up: V3,
}

impl Table {
    /// A table whose point under the image centre is `distance_m` away, seen with the camera
    /// pitched by `pitch_rad` (0 = looking straight down; Cornell's camera is at about 50 degrees,
    /// so the far side of the table is at the top of the image) and rolled by up to `max_roll_rad`.
    pub fn random(
        rng: &mut impl Rng,
        distance_m: (f64, f64),
        pitch_rad: (f64, f64),
        max_roll_rad: f64,
    ) -> Self {
        let d = rng.random_range(distance_m.0..=distance_m.1);
        let pitch = rng.random_range(pitch_rad.0..=pitch_rad.1);
        let (ax, ay) = (-pitch, rng.random_range(-max_roll_rad..=max_roll_rad));
        let rot = |v: V3| {
            // Rx(ax) then Ry(ay).
            let (s, c) = ax.sin_cos();
            let v = V3(v.0, c * v.1 - s * v.2, s * v.1 + c * v.2);
            let (s, c) = ay.sin_cos();
            V3(c * v.0 + s * v.2, v.1, -s * v.0 + c * v.2)
        };
        Self {
            origin: V3(0.0, 0.0, d),
            e1: rot(V3(1.0, 0.0, 0.0)),
            e2: rot(V3(0.0, 1.0, 0.0)),
            up: rot(V3(0.0, 0.0, -1.0)),
        }
    }

    pub fn point(&self, u: f64, v: f64, h: f64) -> V3 {
        self.origin + self.e1 * u + self.e2 * v + self.up * h
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ObjectKind {
    Box,
    LyingCylinder,
    StandingCylinder,
    Ellipsoid,
    LShape,
    Tool,
}

impl ObjectKind {
    pub const ALL: [ObjectKind; 6] =
        [Self::Box, Self::LyingCylinder, Self::StandingCylinder, Self::Ellipsoid, Self::LShape, Self::Tool];
}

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

/// A grasp in the camera frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WorldGrasp {
    pub centre: V3,
    pub dir: V3,
    pub perp: V3,
    pub open_m: f64,
    pub jaw_m: f64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct LocalPrim {
    centre: [f64; 3],
    /// Local axes of the primitive in object coordinates (x, y, up).
    axes: [[f64; 3]; 3],
    shape: Shape,
}

const IDENTITY: [[f64; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
/// A cylinder lying along the object's x axis (the primitive's z is its axis).
const ALONG_X: [[f64; 3]; 3] = [[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]];

#[derive(Debug, Clone)]
pub struct SceneObject {
    pub id: u16,
    pub kind: ObjectKind,
    pub prims: Vec<Prim>,
    pub grasps: Vec<WorldGrasp>,
    pub negatives: Vec<WorldGrasp>,
    /// Placement on the table (table coordinates, metres) and the footprint radius.
    pub table_uv: (f64, f64),
    pub footprint_m: f64,
}

struct Design {
    prims: Vec<LocalPrim>,
    grasps: Vec<LocalGrasp>,
    negatives: Vec<LocalGrasp>,
    footprint_m: f64,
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

fn design(kind: ObjectKind, rng: &mut impl Rng) -> Design {
    let a = Annotator::random(rng);
    let m = a.margin();
    let mut grasps = Vec::new();
    let mut negatives = Vec::new();
    let spacing = 0.018;
    match kind {
        ObjectKind::Box => {
            let l: f64 = rng.random_range(0.06..0.22);
            let w = rng.random_range(0.02..l.min(0.09));
            let h = rng.random_range(0.012..0.07);
            for x in positions(-l / 2.0 + m, l / 2.0 - m, spacing, 6) {
                a.add(&mut grasps, x, 0.0, h, FRAC_PI_2, w);
            }
            if l + 2.0 * a.clear <= MAX_OPENING_M {
                for y in positions(-w / 2.0 + m, w / 2.0 - m, spacing, 3) {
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
        ObjectKind::LyingCylinder => {
            let r = rng.random_range(0.015..0.045);
            let l = rng.random_range(0.08..0.22);
            for x in positions(-l / 2.0 + m, l / 2.0 - m, spacing, 6) {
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
        ObjectKind::StandingCylinder => {
            let r = rng.random_range(0.025..0.055);
            let h = rng.random_range(0.03..0.12);
            for k in 0..12 {
                a.add(&mut grasps, 0.0, 0.0, h, k as f64 * PI / 12.0, 2.0 * r);
            }
            negatives.push(a.negative(0.0, 0.0, h, rng.random_range(0.0..PI), r));
            let prims = vec![LocalPrim {
                centre: [0.0, 0.0, h / 2.0],
                axes: IDENTITY,
                shape: Shape::Cylinder { radius: r, half_len: h / 2.0 },
            }];
            Design { prims, grasps, negatives, footprint_m: r }
        }
        ObjectKind::Ellipsoid => {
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
                for x in positions(-0.6 * ra, 0.6 * ra, spacing, 5) {
                    let k = (1.0 - (x / ra).powi(2)).max(0.0).sqrt();
                    a.add(&mut grasps, x, 0.0, rc + rc * k, FRAC_PI_2, 2.0 * rb * k);
                }
                negatives.push(a.negative(0.0, 0.0, 2.0 * rc, 0.0, 1.2 * ra));
            }
            negatives.push(a.negative(0.0, 0.0, 2.0 * rc, FRAC_PI_2, rb));
            let prims = vec![LocalPrim {
                centre: [0.0, 0.0, rc],
                axes: IDENTITY,
                shape: Shape::Ellipsoid([ra, rb, rc]),
            }];
            Design { prims, grasps, negatives, footprint_m: ra }
        }
        ObjectKind::LShape => {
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
            for x in positions(keep_clear, l1 - m, spacing, 4) {
                a.add(&mut grasps, x - cx, w / 2.0 - cy, h, FRAC_PI_2, w);
            }
            for y in positions(keep_clear, l2 - m, spacing, 4) {
                a.add(&mut grasps, w / 2.0 - cx, y - cy, h, 0.0, w);
            }
            negatives.push(a.negative(w / 2.0 - cx, w / 2.0 - cy, h, PI / 4.0, w));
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
        ObjectKind::Tool => {
            // A thin handle (cylinder along x from 0 to lh) and a head (box) at its end.
            let rh = rng.random_range(0.006..0.012);
            let lh = rng.random_range(0.11..0.2);
            let hx = rng.random_range(0.02..0.04);
            let hy = rng.random_range(0.03..0.09);
            let hz = rng.random_range(0.012..0.03);
            let shift = (lh + hx) / 2.0;
            for x in positions(m, lh - m - a.clear - 0.004, spacing, 6) {
                a.add(&mut grasps, x - shift, 0.0, 2.0 * rh, FRAC_PI_2, 2.0 * rh);
            }
            a.add(&mut grasps, lh + hx / 2.0 - shift, 0.0, hz, FRAC_PI_2, hy);
            negatives.push(a.negative(lh / 2.0 - shift, 0.0, 2.0 * rh, 0.0, 0.5 * lh));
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
    }
}

/// A saturated or neutral object colour that stands out from `table` (linear RGB in [0, 1]).
fn object_color(rng: &mut impl Rng, table: [f64; 3]) -> [f64; 3] {
    for _ in 0..20 {
        let c = if rng.random_bool(0.2) {
            let v = rng.random_range(0.05..0.95);
            [v, v, v * rng.random_range(0.9..1.1)]
        } else {
            hsv(rng.random_range(0.0..1.0), rng.random_range(0.35..0.95), rng.random_range(0.3..0.95))
        };
        let d: f64 = (0..3).map(|k| (c[k] - table[k]).powi(2)).sum::<f64>().sqrt();
        if d > 0.3 {
            return c.map(|v: f64| v.clamp(0.0, 1.0));
        }
    }
    [0.8, 0.1, 0.1]
}

pub fn hsv(h: f64, s: f64, v: f64) -> [f64; 3] {
    let i = (h * 6.0).floor();
    let f = h * 6.0 - i;
    let (p, q, t) = (v * (1.0 - s), v * (1.0 - f * s), v * (1.0 - (1.0 - f) * s));
    match (i as i64).rem_euclid(6) {
        0 => [v, t, p],
        1 => [q, v, p],
        2 => [p, v, t],
        3 => [p, q, v],
        4 => [t, p, v],
        _ => [v, p, q],
    }
}

/// Places up to `count` objects without overlap: the first near the table point under the
/// optical axis (the image centre), the others around it within `spread_m`.
pub fn place_objects(
    rng: &mut impl Rng,
    table: &Table,
    count: usize,
    spread_m: f64,
    table_rgb: [f64; 3],
) -> Vec<SceneObject> {
    let mut placed: Vec<(f64, f64, f64)> = Vec::new();
    let mut out = Vec::new();
    for _ in 0..count {
        let kind = ObjectKind::ALL[rng.random_range(0..ObjectKind::ALL.len())];
        let d = design(kind, rng);
        let mut spot = None;
        for _ in 0..60 {
            let radius = if placed.is_empty() { 0.35 * spread_m } else { spread_m };
            let (r, a) = (radius * rng.random_range(0.0f64..1.0).sqrt(), rng.random_range(0.0..2.0 * PI));
            let (u, v) = (r * a.cos(), r * a.sin());
            if placed.iter().all(|&(pu, pv, pr)| (u - pu).hypot(v - pv) > pr + d.footprint_m + 0.012) {
                spot = Some((u, v));
                break;
            }
        }
        let Some((u, v)) = spot else { continue };
        placed.push((u, v, d.footprint_m));
        let yaw = rng.random_range(0.0..2.0 * PI);
        let id = out.len() as u16 + 1;
        let color = object_color(rng, table_rgb);
        let gloss = if rng.random_bool(0.4) { rng.random_range(0.1..0.5) } else { 0.0 };
        out.push(build(table, &d, kind, id, u, v, yaw, color, gloss, rng));
    }
    out
}

fn build(
    table: &Table,
    d: &Design,
    kind: ObjectKind,
    id: u16,
    u: f64,
    v: f64,
    yaw: f64,
    color: [f64; 3],
    gloss: f64,
    rng: &mut impl Rng,
) -> SceneObject {
    let (s, c) = yaw.sin_cos();
    let ax = table.e1 * c + table.e2 * s;
    let ay = table.e1 * (-s) + table.e2 * c;
    let az = table.up;
    let vec = |l: [f64; 3]| ax * l[0] + ay * l[1] + az * l[2];
    let origin = table.point(u, v, 0.0);
    let prims = d
        .prims
        .iter()
        .map(|p| {
            // Composite objects get slightly different tints per part (a handle and its head).
            let tint = rng.random_range(0.85..1.15);
            Prim {
                centre: origin + vec(p.centre),
                axes: [vec(p.axes[0]), vec(p.axes[1]), vec(p.axes[2])],
                shape: p.shape,
                object: id,
                color: color.map(|k| (k * tint).clamp(0.0, 1.0)),
                gloss,
            }
        })
        .collect();
    let world = |g: &LocalGrasp| {
        let (sp, cp) = g.phi.sin_cos();
        WorldGrasp {
            centre: origin + vec([g.x, g.y, g.h]),
            dir: vec([cp, sp, 0.0]),
            perp: vec([-sp, cp, 0.0]),
            open_m: g.open_m,
            jaw_m: g.jaw_m,
        }
    };
    SceneObject {
        id,
        kind,
        prims,
        grasps: d.grasps.iter().map(world).collect(),
        negatives: d.negatives.iter().map(world).collect(),
        table_uv: (u, v),
        footprint_m: d.footprint_m,
    }
}
