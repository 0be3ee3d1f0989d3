//! Random table-top scenes: a slightly tilted table and 1 to 4 objects of several shapes resting
//! on it, each with its ground-truth grasps computed from the geometry ([`super::shapes`]: the
//! object frame) and a few negatives, here placed, turned and coloured on the table.
use super::geom::{Prim, V3};
use super::shapes::{design, Design, LocalGrasp};
use rand::Rng;
use std::f64::consts::PI;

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

/// A grasp in the camera frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WorldGrasp {
    pub centre: V3,
    pub dir: V3,
    pub perp: V3,
    pub open_m: f64,
    pub jaw_m: f64,
}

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
