//! Synthetic table-top RGB-D scenes, the built-in default data set. Seeded: image `i` of seed `s`
//! is the same on every machine and with any number of threads. Written in the Cornell layout
//! (`ROOT/NN/pcdXXXX{r.png, d.tiff, cpos.txt, cneg.txt}` plus `pcdXXXXmask.png`), so the Cornell
//! loader reads it back; `d.tiff` keeps the sensor holes (0), which the loader inpaints.
mod backdrop;
mod dataset;
mod geom;
mod render;
mod scene;
mod shapes;

pub use dataset::{generate, read_config, SynthDataset, SynthSummary, SUMMARY_FILE};
pub use render::Camera;
pub use scene::{ObjectKind, MAX_OPENING_M};

use crate::{inpaint, pcd, DatasetError, Sample};

use grasp_core::{GraspRect, Point};
use ndarray::{Array2, Array3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use render::{Look, SensorModel};
use scene::{SceneObject, Table};

#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SynthConfig {
    pub count: usize,
    pub seed: u64,
    /// Image width in pixels.
    pub size_px: usize,
    /// Image height; `None` = 3/4 of the width (640 x 480 like Cornell).
    pub height_px: Option<usize>,
    pub min_objects: usize,
    pub max_objects: usize,
    /// Focal length for a 640 px wide image (scaled with the width, so a scene covers the same
    /// field of view at any size).
    pub focal_px_at_640: f64,
    /// Range from the camera to the table point under the image centre.
    pub table_distance_m: (f64, f64),
    /// Camera pitch: 0 looks straight down at the table; Cornell's camera looks at it obliquely
    /// (about 50 degrees: its depth runs from 0.85 m at the bottom of the image to 1.4 m near the
    /// top, 1.14 m at the centre).
    pub camera_pitch_deg: (f64, f64),
    pub max_roll_deg: f64,
    /// Objects are placed within this radius (metres) of the table point under the image centre.
    pub spread_m: f64,
    pub depth_noise_m: f64,
    pub holes: bool,
    /// Also write the point cloud `pcdXXXX.txt` (PCD ASCII, as the Cornell release).
    pub write_pcd: bool,
    /// Write `pcdXXXXmask.png` (the exact object mask).
    pub write_mask: bool,
    /// Leave `d.tiff` out (then the loader builds depth from the point cloud).
    pub write_depth_tiff: bool,
    /// A finite table with the floor beyond its edges and sometimes a wall behind it
    /// (`synth/backdrop.rs`), instead of an endless table. Drawn from a generator of its own, so scene
    /// `i` keeps its objects, camera and look whichever way this is set.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub backdrop: bool,
}

impl Default for SynthConfig {
    fn default() -> Self {
        Self {
            count: 200,
            seed: 0,
            size_px: 640,
            height_px: None,
            min_objects: 1,
            max_objects: 4,
            focal_px_at_640: 560.0,
            table_distance_m: (1.0, 1.25),
            camera_pitch_deg: (40.0, 55.0),
            max_roll_deg: 5.0,
            spread_m: 0.13,
            depth_noise_m: 0.0008,
            holes: true,
            write_pcd: false,
            write_mask: true,
            write_depth_tiff: true,
            backdrop: false,
        }
    }
}

impl SynthConfig {
    /// A camera 0.55-0.68 m above the table looking almost straight down (GG-CNN's robot setup),
    /// instead of Cornell's oblique view.
    pub fn top_down() -> Self {
        Self {
            table_distance_m: (0.55, 0.68),
            camera_pitch_deg: (0.0, 5.0),
            spread_m: 0.085,
            ..Self::default()
        }
    }

    pub fn rows(&self) -> usize {
        self.height_px.unwrap_or((self.size_px * 3).div_ceil(4))
    }

    pub fn camera(&self) -> Camera {
        let (cols, rows) = (self.size_px, self.rows());
        Camera {
            cols,
            rows,
            f_px: self.focal_px_at_640 * cols as f64 / 640.0,
            cx: (cols as f64 - 1.0) / 2.0,
            cy: (rows as f64 - 1.0) / 2.0,
        }
    }

    /// The side in metres, on the table under the image centre at the mean table distance, of a
    /// window of `window_px` pixels: what a net trained on these scenes with that window sees
    /// ([`crate::CropConfig::window_m`]).
    pub fn window_m(&self, window_px: f64) -> f64 {
        let (d0, d1) = self.table_distance_m;
        window_px * 0.5 * (d0 + d1) / self.camera().f_px
    }

    fn validate(&self) -> Result<(), DatasetError> {
        let bad = |m: String| Err(DatasetError::InvalidArgument(m));
        if self.size_px < 16 || self.rows() < 16 {
            return bad(format!(
                "synthetic images must be at least 16x16 pixels, got {}x{}",
                self.size_px,
                self.rows()
            ));
        }
        if self.min_objects == 0 || self.min_objects > self.max_objects || self.max_objects > 8 {
            return bad(format!(
                "objects per scene must satisfy 1 <= min <= max <= 8, got {}..{}",
                self.min_objects, self.max_objects
            ));
        }
        if !(self.table_distance_m.0 > 0.1 && self.table_distance_m.0 <= self.table_distance_m.1) {
            return bad(format!("table distance range {:?} m is not valid", self.table_distance_m));
        }
        let (p0, p1) = self.camera_pitch_deg;
        if !(0.0..70.0).contains(&p0)
            || !(p0..70.0).contains(&p1)
            || !(0.0..30.0).contains(&self.max_roll_deg)
        {
            return bad(format!(
                "camera pitch {:?} deg must lie in [0, 70) and roll {} deg in [0, 30)",
                self.camera_pitch_deg, self.max_roll_deg
            ));
        }
        Ok(())
    }
}

/// Cornell id of synthetic image `index`: `pcd0100`, `pcd0101`, ... (folder `01`, `02`, ...).
pub fn sample_id(index: usize) -> String {
    format!("pcd{:04}", 100 + index)
}

fn folder(index: usize) -> String {
    format!("{:02}", (100 + index) / 100)
}

/// One rendered scene.
#[derive(Debug, Clone)]
pub struct SynthScene {
    pub id: String,
    pub rgb: Array3<u8>,
    /// Range in metres with sensor holes as 0 (what `d.tiff` holds).
    pub depth_raw: Array2<f32>,
    pub mask: Array2<bool>,
    pub positives: Vec<GraspRect>,
    pub negatives: Vec<GraspRect>,
    pub kinds: Vec<ObjectKind>,
    /// Camera-frame points (millimetres), colour and pixel index for the point cloud.
    camera: Camera,
}

impl SynthScene {
    /// The scene as a loader would return it (holes inpainted).
    pub fn to_sample(&self) -> Sample {
        let mut depth = self.depth_raw.clone();
        inpaint::inpaint_depth(&mut depth);
        Sample {
            id: self.id.clone(),
            object_id: self.id.clone(),
            rgb: self.rgb.clone(),
            depth,
            mask: Some(self.mask.clone()),
            positives: self.positives.clone(),
            negatives: self.negatives.clone(),
        }
    }

    fn point_cloud(&self) -> String {
        let (rows, cols) = self.depth_raw.dim();
        let mut pts = Vec::with_capacity(rows * cols);
        for i in 0..rows {
            for j in 0..cols {
                let range_m = f64::from(self.depth_raw[(i, j)]);
                if range_m > 0.0 {
                    let d = self.camera.ray(j as f64, i as f64) * (range_m * 1000.0);
                    let c = [self.rgb[(i, j, 0)], self.rgb[(i, j, 1)], self.rgb[(i, j, 2)]];
                    pts.push(([d.0 as f32, d.1 as f32, d.2 as f32], c, i * cols + j));
                }
            }
        }
        pcd::format_pcd(&pts)
    }
}

/// Salt of the backdrop's generator (`scene_rng(seed ^ BACKDROP_STREAM, index)`).
const BACKDROP_STREAM: u64 = 0xBAC4_D60F_0000_0001;

fn scene_rng(seed: u64, index: usize) -> ChaCha8Rng {
    let mut z = seed.wrapping_add((index as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)) ^ 0x5EED_5EED;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    ChaCha8Rng::seed_from_u64(z ^ (z >> 31))
}

/// Renders synthetic image `index` of `cfg.seed` (deterministic).
pub fn render_scene(cfg: &SynthConfig, index: usize) -> Result<SynthScene, DatasetError> {
    cfg.validate()?;
    let mut rng = scene_rng(cfg.seed, index);
    let cam = cfg.camera();
    let pitch = (cfg.camera_pitch_deg.0.to_radians(), cfg.camera_pitch_deg.1.to_radians());
    let table = Table::random(&mut rng, cfg.table_distance_m, pitch, cfg.max_roll_deg.to_radians());
    // Cornell's white foam board reads a grey level of about 200 and Jacquard's background 183
    // (`grasp scene-stats`): 7 tables in 10 are light.
    let table_rgb = match rng.random_range(0..10) {
        0..=6 => {
            let v = rng.random_range(0.72..0.92);
            [v, v * rng.random_range(0.96..1.0), v * rng.random_range(0.88..0.98)]
        }
        7..=8 => {
            scene::hsv(rng.random_range(0.06..0.11), rng.random_range(0.35..0.6), rng.random_range(0.45..0.7))
        }
        _ => {
            let v = rng.random_range(0.22..0.5);
            [v, v, v * rng.random_range(0.95..1.1)]
        }
    };
    let weights = [0.4, 0.25, 0.2, 0.15, 0.1, 0.1, 0.1, 0.1];
    let choices: Vec<usize> = (cfg.min_objects..=cfg.max_objects).collect();
    let total: f64 = choices.iter().map(|&n| weights[n - 1]).sum();
    let mut pick = rng.random_range(0.0..total);
    let mut count = cfg.min_objects;
    for &n in &choices {
        count = n;
        pick -= weights[n - 1];
        if pick < 0.0 {
            break;
        }
    }
    let objects = scene::place_objects(&mut rng, &table, count, cfg.spread_m, table_rgb);
    let light =
        (table.up * 1.0 + table.e1 * rng.random_range(-0.6..0.6) + table.e2 * rng.random_range(-0.6..0.6))
            .unit();
    let look = Look {
        table_rgb,
        light_dir: light,
        ambient: rng.random_range(0.35..0.55),
        gain: rng.random_range(0.85..1.1),
        texture: rng.random_range(0.02..0.08),
        seed: rng.random(),
    };
    let sensor = SensorModel {
        depth_noise_m: cfg.depth_noise_m,
        depth_step_m: 0.001,
        holes: cfg.holes,
        projector_baseline_m: 0.075,
        rgb_noise: 2.0,
    };
    let backdrop = cfg.backdrop.then(|| {
        let mut own = scene_rng(cfg.seed ^ BACKDROP_STREAM, index);
        backdrop::Backdrop::random(&mut own, &table, &objects, table_rgb, look.texture)
    });
    let r = render::render(&cam, &table, backdrop.as_ref(), &objects, &look, &sensor, &mut rng);
    let (positives, negatives) = annotate(&cam, &table, &objects, &r.ids, &mut rng);
    Ok(SynthScene {
        id: sample_id(index),
        mask: r.ids.mapv(|v| v > 0),
        rgb: r.rgb,
        depth_raw: r.depth,
        positives,
        negatives,
        kinds: objects.iter().map(|o| o.kind).collect(),
        camera: cam,
    })
}

/// Image rectangles of the objects' grasps that the picture allows: centre on the object, all
/// corners in the image, jaws not landing on another object.
fn annotate(
    cam: &Camera,
    table: &Table,
    objects: &[SceneObject],
    ids: &Array2<u16>,
    rng: &mut impl Rng,
) -> (Vec<GraspRect>, Vec<GraspRect>) {
    let (rows, cols) = ids.dim();
    let id_at = |p: Point| -> Option<u16> {
        let (x, y) = (p.x.round(), p.y.round());
        (x >= 0.0 && y >= 0.0 && (x as usize) < cols && (y as usize) < rows)
            .then(|| ids[(y as usize, x as usize)])
    };
    let inside = |r: &GraspRect| r.corners().iter().all(|c| id_at(*c).is_some());
    let jaws_free = |r: &GraspRect, own: u16| {
        let c = r.corners();
        [(c[1], c[2]), (c[3], c[0])].iter().all(|(a, b)| {
            (0..=8).all(|k| {
                let t = k as f64 / 8.0;
                id_at(Point::new(a.x + t * (b.x - a.x), a.y + t * (b.y - a.y)))
                    .is_none_or(|v| v == 0 || v == own)
            })
        })
    };
    let mut pos = Vec::new();
    let mut neg = Vec::new();
    for o in objects {
        for g in &o.grasps {
            let r = cam.grasp_rect(g);
            if inside(&r) && id_at(r.center()) == Some(o.id) && jaws_free(&r, o.id) {
                pos.push(r);
            }
        }
        for g in &o.negatives {
            let r = cam.grasp_rect(g);
            if inside(&r) {
                neg.push(r);
            }
        }
        // A grasp on the empty table beside the object.
        let a = rng.random_range(0.0..std::f64::consts::TAU);
        let dist = o.footprint_m + 0.025;
        let (u, v) = (o.table_uv.0 + dist * a.cos(), o.table_uv.1 + dist * a.sin());
        let phi = rng.random_range(0.0..std::f64::consts::PI);
        let dir = table.e1 * phi.cos() + table.e2 * phi.sin();
        let perp = table.e1 * (-phi.sin()) + table.e2 * phi.cos();
        let g = scene::WorldGrasp { centre: table.point(u, v, 0.0), dir, perp, open_m: 0.04, jaw_m: 0.015 };
        let r = cam.grasp_rect(&g);
        if inside(&r) && id_at(r.center()) == Some(0) {
            neg.push(r);
        }
    }
    (pos, neg)
}
