//! Ray-cast RGB-D rendering of a scene as a Kinect-like sensor at 0.5-0.7 m sees it: range depth
//! (as Cornell's `d.tiff`), sensor noise and quantisation, holes where the projector is occluded,
//! at depth edges and in small random blobs; RGB with Lambert and specular shading, cast shadows,
//! a textured table (endless, or a finite one with floor and wall: [`Backdrop`]) and pixel noise.
use super::backdrop::{Backdrop, MAX_RANGE_M};
use super::geom::{Prim, V3};
use super::scene::{SceneObject, Table, WorldGrasp};
use grasp_core::{GraspRect, Point};
use ndarray::{Array2, Array3};
use rand::Rng;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    pub cols: usize,
    pub rows: usize,
    pub f_px: f64,
    pub cx: f64,
    pub cy: f64,
}

impl Camera {
    pub fn ray(&self, col: f64, row: f64) -> V3 {
        V3((col - self.cx) / self.f_px, (row - self.cy) / self.f_px, 1.0).unit()
    }

    pub fn project(&self, p: V3) -> Point {
        Point::new(self.f_px * p.0 / p.2 + self.cx, self.f_px * p.1 / p.2 + self.cy)
    }

    /// The image rectangle of a camera-frame grasp: ends of the opening and of the jaw projected.
    pub fn grasp_rect(&self, g: &WorldGrasp) -> GraspRect {
        let c = self.project(g.centre);
        let p0 = self.project(g.centre - g.dir * (g.open_m / 2.0));
        let p1 = self.project(g.centre + g.dir * (g.open_m / 2.0));
        let q0 = self.project(g.centre - g.perp * (g.jaw_m / 2.0));
        let q1 = self.project(g.centre + g.perp * (g.jaw_m / 2.0));
        let theta = (-(p1.y - p0.y)).atan2(p1.x - p0.x);
        GraspRect::new(c.x, c.y, theta, (p1.x - p0.x).hypot(p1.y - p0.y), (q1.x - q0.x).hypot(q1.y - q0.y))
    }
}

/// What the renderer produces, before files are written.
#[derive(Debug, Clone)]
pub struct Rendered {
    pub rgb: Array3<u8>,
    /// Range in metres, 0 at holes.
    pub depth: Array2<f32>,
    /// Object id per pixel (0 = table).
    pub ids: Array2<u16>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Look {
    pub table_rgb: [f64; 3],
    pub light_dir: V3,
    pub ambient: f64,
    pub gain: f64,
    pub texture: f64,
    pub seed: u64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorModel {
    /// Depth noise standard deviation at 0.6 m (grows with the square of range).
    pub depth_noise_m: f64,
    /// Depth quantisation step at 0.6 m (grows with the square of range).
    pub depth_step_m: f64,
    pub holes: bool,
    /// Projector offset along x from the camera (Kinect: 7.5 cm).
    pub projector_baseline_m: f64,
    pub rgb_noise: f64,
}

fn hash(ix: i64, iy: i64, seed: u64) -> f64 {
    let mut z = seed
        ^ (ix as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (iy as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
}

/// Smooth value noise in [0, 1] at `(u, v) / cell`.
fn value_noise(u: f64, v: f64, cell: f64, seed: u64) -> f64 {
    let (x, y) = (u / cell, v / cell);
    let (ix, iy) = (x.floor() as i64, y.floor() as i64);
    let (fx, fy) = (x - ix as f64, y - iy as f64);
    let s = |t: f64| t * t * (3.0 - 2.0 * t);
    let (sx, sy) = (s(fx), s(fy));
    let a = hash(ix, iy, seed) * (1.0 - sx) + hash(ix + 1, iy, seed) * sx;
    let b = hash(ix, iy + 1, seed) * (1.0 - sx) + hash(ix + 1, iy + 1, seed) * sx;
    a * (1.0 - sy) + b * sy
}

pub fn gaussian(rng: &mut impl Rng) -> f64 {
    let u1: f64 = rng.random_range(f64::EPSILON..1.0);
    let u2: f64 = rng.random_range(0.0..1.0);
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

/// Per-pixel sensor noise: standard normal values drawn once from the scene's generator and
/// picked by a xorshift stream, about 20 times cheaper than a Box-Muller draw per pixel channel.
struct NoiseTable {
    vals: Vec<f64>,
    state: u64,
}

impl NoiseTable {
    fn new(rng: &mut impl Rng) -> Self {
        Self { vals: (0..8192).map(|_| gaussian(rng)).collect(), state: rng.random::<u64>() | 1 }
    }

    fn next(&mut self) -> f64 {
        self.state ^= self.state << 13;
        self.state ^= self.state >> 7;
        self.state ^= self.state << 17;
        self.vals[(self.state >> 40) as usize & 8191]
    }
}

fn blocked(prims: &[Prim], origin: V3, dir: V3, max_t: f64) -> bool {
    prims.iter().any(|p| p.intersect(origin, dir, 1e-6).is_some_and(|(t, _)| t < max_t))
}

pub fn render(
    cam: &Camera,
    table: &Table,
    backdrop: Option<&Backdrop>,
    objects: &[SceneObject],
    look: &Look,
    sensor: &SensorModel,
    rng: &mut impl Rng,
) -> Rendered {
    let (rows, cols) = (cam.rows, cam.cols);
    let prims: Vec<Prim> = objects.iter().flat_map(|o| o.prims.iter().copied()).collect();
    let (mut t_buf, mut n_buf, mut prim_buf) = background(cam, table, backdrop);
    // Objects: test only the pixels inside each primitive's projected bounding box.
    for (k, p) in prims.iter().enumerate() {
        let pts: Vec<Point> = p.box_corners().iter().map(|&c| cam.project(c)).collect();
        let lo_x = pts.iter().map(|q| q.x).fold(f64::INFINITY, f64::min).floor().max(0.0) as usize;
        let hi_x = (pts.iter().map(|q| q.x).fold(f64::NEG_INFINITY, f64::max).ceil() + 1.0).min(cols as f64)
            as usize;
        let lo_y = pts.iter().map(|q| q.y).fold(f64::INFINITY, f64::min).floor().max(0.0) as usize;
        let hi_y = (pts.iter().map(|q| q.y).fold(f64::NEG_INFINITY, f64::max).ceil() + 1.0).min(rows as f64)
            as usize;
        for i in lo_y..hi_y {
            for j in lo_x..hi_x {
                let d = cam.ray(j as f64, i as f64);
                if let Some((t, n)) = p.intersect(V3::default(), d, 1e-6) {
                    if t < t_buf[(i, j)] {
                        t_buf[(i, j)] = t;
                        n_buf[(i, j)] = if n.dot(d) > 0.0 { -n } else { n };
                        prim_buf[(i, j)] = k as i32;
                    }
                }
            }
        }
    }
    let mut ids = Array2::<u16>::zeros((rows, cols));
    // The object map with the backdrop's surfaces told apart, for the holes at depth edges.
    let mut surface_ids = Array2::<u16>::zeros((rows, cols));
    let mut rgb = Array3::<u8>::zeros((rows, cols, 3));
    let mut depth = Array2::<f32>::zeros((rows, cols));
    let projector = V3(sensor.projector_baseline_m, 0.0, 0.0);
    let mut noise = NoiseTable::new(rng);
    let l = look.light_dir;
    for i in 0..rows {
        for j in 0..cols {
            let d = cam.ray(j as f64, i as f64);
            let t = t_buf[(i, j)];
            let n = n_buf[(i, j)];
            let p = d * t;
            let lift = p + n * 1e-5;
            let k = prim_buf[(i, j)];
            let (base, gloss) = if k >= 0 {
                let pr = &prims[k as usize];
                ids[(i, j)] = pr.object;
                surface_ids[(i, j)] = pr.object;
                (pr.color, pr.gloss)
            } else if k == TABLE {
                let rel = p - table.origin;
                let (u, v) = (rel.dot(table.e1), rel.dot(table.e2));
                (textured(look.table_rgb, look.texture, u, v, (0.05, 0.011), look.seed), 0.05)
            } else if let Some(b) = backdrop.filter(|_| k != NOTHING) {
                let s = (-2 - k) as usize;
                let (u, v) = b.texture_uv(s, p, n);
                let surface = &b.surfaces[s];
                surface_ids[(i, j)] = surface.id;
                let seed = look.seed ^ (s as u64 + 2);
                (textured(surface.rgb, surface.texture, u, v, surface.cells_m, seed), 0.05)
            } else {
                // Nothing at all (`NOTHING`): a dark far room.
                ([0.08; 3], 0.0)
            };
            let ndl = n.dot(l).max(0.0);
            let lit = if ndl > 0.0 && blocked(&prims, lift, l, f64::INFINITY) { 0.0 } else { ndl };
            let view = -d;
            let half = (l + view).unit();
            let spec = gloss * n.dot(half).max(0.0).powi(40) * if lit > 0.0 { 1.0 } else { 0.0 };
            for c in 0..3 {
                let v = look.gain * (base[c] * (look.ambient + (1.0 - look.ambient) * lit) + spec);
                let v = 255.0 * v + sensor.rgb_noise * noise.next();
                rgb[(i, j, c)] = v.round().clamp(0.0, 255.0) as u8;
            }
            // The projector must see the point too, or the sensor returns a hole.
            let to_proj = projector - lift;
            let occluded = sensor.holes && blocked(&prims, lift, to_proj.unit(), to_proj.norm());
            let in_range = backdrop.is_none() || t <= MAX_RANGE_M;
            if !occluded && in_range {
                let sigma = sensor.depth_noise_m * (t / 0.6).powi(2);
                let mut z = t + sigma * noise.next();
                // Structured-light depth comes in disparity steps, which grow with range squared.
                let step = sensor.depth_step_m * (t / 0.6).powi(2);
                if step > 0.0 {
                    z = (z / step).round() * step;
                }
                depth[(i, j)] = z as f32;
            }
        }
    }
    if sensor.holes {
        punch_holes(&mut depth, &surface_ids, rng);
    }
    Rendered { rgb, depth, ids }
}

/// `prim_buf` code of a pixel on the endless table; backdrop surface `s` is `-2 - s`.
const TABLE: i32 = -1;
/// `prim_buf` code of a pixel that sees nothing (no backdrop surface within reach).
const NOTHING: i32 = i32::MIN;

/// Range, normal and `prim_buf` code of what each pixel sees before the objects: the endless
/// table plane, or the backdrop's nearest surface.
fn background(
    cam: &Camera,
    table: &Table,
    backdrop: Option<&Backdrop>,
) -> (Array2<f64>, Array2<V3>, Array2<i32>) {
    let shape = (cam.rows, cam.cols);
    let mut t_buf = Array2::<f64>::zeros(shape);
    let mut n_buf = Array2::<V3>::from_elem(shape, table.up);
    let mut prim_buf = Array2::<i32>::from_elem(shape, TABLE);
    for ((i, j), t) in t_buf.indexed_iter_mut() {
        let d = cam.ray(j as f64, i as f64);
        match backdrop {
            None => *t = table.origin.dot(table.up) / d.dot(table.up),
            Some(b) => match b.hit(d) {
                Some((range_m, n, s)) => {
                    *t = range_m;
                    n_buf[(i, j)] = if n.dot(d) > 0.0 { -n } else { n };
                    prim_buf[(i, j)] = -2 - s as i32;
                }
                None => {
                    // Beyond the sensor's range, facing the camera: a hole in the depth.
                    *t = 10.0 * MAX_RANGE_M;
                    n_buf[(i, j)] = -d;
                    prim_buf[(i, j)] = NOTHING;
                }
            },
        }
    }
    (t_buf, n_buf, prim_buf)
}

/// `rgb` under two octaves of value noise of relative amplitude `texture`, cell sizes
/// `(coarse, fine)` in metres.
fn textured(rgb: [f64; 3], texture: f64, u: f64, v: f64, cells_m: (f64, f64), seed: u64) -> [f64; 3] {
    let tex = 0.6 * value_noise(u, v, cells_m.0, seed) + 0.4 * value_noise(u, v, cells_m.1, seed ^ 1);
    let f = 1.0 + texture * (tex - 0.5) * 2.0;
    rgb.map(|c| c * f)
}

/// Holes at the outlines of objects (mixed pixels at depth edges, which the sensor drops) and a
/// few small random blobs.
fn punch_holes(depth: &mut Array2<f32>, surface: &Array2<u16>, rng: &mut impl Rng) {
    let (rows, cols) = depth.dim();
    for i in 0..rows {
        for j in 0..cols {
            let here = surface[(i, j)];
            let edge = [(0i64, 1i64), (1, 0), (0, -1), (-1, 0)].iter().any(|&(di, dj)| {
                let (a, b) = (i as i64 + di, j as i64 + dj);
                a >= 0
                    && b >= 0
                    && (a as usize) < rows
                    && (b as usize) < cols
                    && surface[(a as usize, b as usize)] != here
            });
            if edge && rng.random_bool(0.35) {
                depth[(i, j)] = 0.0;
            }
        }
    }
    for _ in 0..rng.random_range(0..5) {
        let (ci, cj) = (rng.random_range(0..rows) as i64, rng.random_range(0..cols) as i64);
        let r = rng.random_range(1..4i64);
        for di in -r..=r {
            for dj in -r..=r {
                let (a, b) = (ci + di, cj + dj);
                if di * di + dj * dj <= r * r
                    && a >= 0
                    && b >= 0
                    && (a as usize) < rows
                    && (b as usize) < cols
                {
                    depth[(a as usize, b as usize)] = 0.0;
                }
            }
        }
    }
}
