//! What a camera sees around the objects besides an endless table top: the table as a finite box
//! (Cornell's foam board lying on a carpet, or a real table standing over a floor), the floor
//! beyond its edges and, in half the scenes, an upright board or wall behind its far edge (as
//! Cornell's upright foam board). Off by default (`SynthConfig::backdrop`): the default scenes show
//! an endless table, so a net trained on them has never seen an edge of its table.
use super::geom::{Prim, Shape, V3};
use super::scene::{hsv, SceneObject, Table};
use rand::Rng;

/// Surface ids in the renderer's surface map, for the sensor's holes at depth edges: objects count
/// from 1 and the table is 0, as in the object map.
const FLOOR_ID: u16 = u16::MAX;
const WALL_ID: u16 = u16::MAX - 1;

/// Structured-light sensors return nothing beyond a few metres (Kinect v1: about 3.5 m).
pub const MAX_RANGE_M: f64 = 3.5;

/// One textured solid of the backdrop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Surface {
    pub solid: Prim,
    /// The id written to the surface map (0: the table, part of "no object").
    pub id: u16,
    pub rgb: [f64; 3],
    /// Relative amplitude of the value-noise texture.
    pub texture: f64,
    /// Texture cell sizes, coarse and fine (carpet: millimetres, a board: centimetres).
    pub cells_m: (f64, f64),
}

#[derive(Debug, Clone, PartialEq)]
pub struct Backdrop {
    pub surfaces: Vec<Surface>,
}

/// A box in the table frame: `u`, `v`, `h` ranges (metres, `h` up from the table top).
fn table_box(table: &Table, u: (f64, f64), v: (f64, f64), h: (f64, f64)) -> Prim {
    let c = table.point((u.0 + u.1) / 2.0, (v.0 + v.1) / 2.0, (h.0 + h.1) / 2.0);
    Prim {
        centre: c,
        axes: [table.e1, table.e2, table.up],
        shape: Shape::Cuboid([(u.1 - u.0) / 2.0, (v.1 - v.0) / 2.0, (h.1 - h.0) / 2.0]),
        object: 0,
        color: [0.0; 3],
        gloss: 0.0,
    }
}

impl Backdrop {
    /// A table top that holds every object of `objects` with a random margin, the floor below
    /// it and sometimes a wall behind it. `table_rgb` and `texture` are the table top's look.
    pub fn random(
        rng: &mut impl Rng,
        table: &Table,
        objects: &[SceneObject],
        table_rgb: [f64; 3],
        texture: f64,
    ) -> Self {
        let reach = |sign: f64, axis: usize| {
            objects
                .iter()
                .map(|o| sign * if axis == 0 { o.table_uv.0 } else { o.table_uv.1 } + o.footprint_m)
                .fold(0.0f64, f64::max)
                + 0.01
        };
        // The margin beyond the objects: a 224 px window at Cornell's range spans about 0.45 m,
        // so about half of the crops see an edge.
        let mut margin = || rng.random_range(0.02..0.6);
        let u = (-reach(-1.0, 0) - margin(), reach(1.0, 0) + margin());
        let v = (-reach(-1.0, 1) - margin(), reach(1.0, 1) + margin());
        // A board on the floor or a table over it.
        let drop_m =
            if rng.random_bool(0.5) { rng.random_range(0.005..0.03) } else { rng.random_range(0.3..0.8) };
        let top = Surface {
            solid: table_box(table, u, v, (-drop_m, 0.0)),
            id: 0,
            rgb: table_rgb,
            texture,
            cells_m: (0.05, 0.011),
        };
        let floor_rgb = if rng.random_bool(0.6) {
            hsv(rng.random_range(0.05..0.13), rng.random_range(0.1..0.35), rng.random_range(0.3..0.6))
        } else {
            let g = rng.random_range(0.15..0.8);
            [g, g * rng.random_range(0.95..1.05), g * rng.random_range(0.9..1.1)]
        };
        let far = 30.0;
        let floor = Surface {
            solid: table_box(table, (-far, far), (-far, far), (-drop_m - 0.02, -drop_m)),
            id: FLOOR_ID,
            rgb: floor_rgb,
            texture: rng.random_range(0.1..0.3),
            cells_m: {
                let fine = rng.random_range(0.003..0.02);
                (4.5 * fine, fine)
            },
        };
        let mut surfaces = vec![top, floor];
        // The far edge of the table is at -v (the top of the image, `Table::random`).
        if rng.random_bool(0.5) {
            let gap = rng.random_range(0.0..0.08);
            let height = rng.random_range(0.25..1.0);
            let wall_rgb = if rng.random_bool(0.6) {
                let g = rng.random_range(0.75..0.95);
                [g, g * rng.random_range(0.97..1.0), g * rng.random_range(0.9..1.0)]
            } else {
                hsv(rng.random_range(0.0..1.0), rng.random_range(0.05..0.5), rng.random_range(0.3..0.9))
            };
            let (v0, v1) = (v.0 - gap - 0.02, v.0 - gap);
            surfaces.push(Surface {
                solid: table_box(table, (u.0 - 0.5, u.1 + 0.5), (v0, v1), (-drop_m, height)),
                id: WALL_ID,
                rgb: wall_rgb,
                texture: rng.random_range(0.02..0.06),
                cells_m: (0.05, 0.011),
            });
        }
        Self { surfaces }
    }

    /// The nearest backdrop hit along the camera ray `dir`: range, normal, surface index.
    pub fn hit(&self, dir: V3) -> Option<(f64, V3, usize)> {
        let mut best: Option<(f64, V3, usize)> = None;
        for (k, s) in self.surfaces.iter().enumerate() {
            if let Some((t, n)) = s.solid.intersect(V3::default(), dir, 1e-6) {
                if best.is_none_or(|(bt, _, _)| t < bt) {
                    best = Some((t, n, k));
                }
            }
        }
        best
    }

    /// Texture coordinates of `p` on surface `k` with normal `n`: the two box axes least along it.
    pub fn texture_uv(&self, k: usize, p: V3, n: V3) -> (f64, f64) {
        let s = &self.surfaces[k].solid;
        let rel = p - s.centre;
        let along = |a: usize| s.axes[a].dot(n).abs();
        let normal_axis = (0..3).max_by(|&a, &b| along(a).total_cmp(&along(b))).unwrap_or(2);
        let mut uv = (0..3).filter(|&a| a != normal_axis).map(|a| rel.dot(s.axes[a]));
        (uv.next().unwrap_or(0.0), uv.next().unwrap_or(0.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn the_table_top_holds_the_objects_and_the_floor_lies_beyond_it() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let table = Table::random(&mut rng, (1.0, 1.0), (0.0, 0.0), 0.0);
        let objects = super::super::scene::place_objects(&mut rng, &table, 2, 0.13, [0.8; 3]);
        for seed in 0..20 {
            let b = Backdrop::random(&mut ChaCha8Rng::seed_from_u64(seed), &table, &objects, [0.8; 3], 0.05);
            for o in &objects {
                let p = table.point(o.table_uv.0, o.table_uv.1, 0.0);
                let (t, n, k) = b.hit(p.unit()).expect("the ray to an object's spot hits the table");
                assert_eq!(b.surfaces[k].id, 0, "seed {seed}: the table top is under every object");
                assert!((t - p.norm()).abs() < 1e-9 && (n.dot(table.up) - 1.0).abs() < 1e-9);
            }
            // Far off to the side, only the floor (or a wall) is left.
            let (t, _, k) = b.hit(table.point(8.0, 0.0, 0.0).unit()).expect("the floor is wide");
            assert_ne!(b.surfaces[k].id, 0, "seed {seed}");
            assert!(t > table.point(8.0, 0.0, 0.0).norm() - 1e-9, "the floor is below the table top");
        }
    }
}
