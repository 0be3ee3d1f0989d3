//! Minimal 3-D vectors and ray/primitive intersection for the synthetic renderer. Camera frame:
//! x right, y down, z forward, metres.
use std::ops::{Add, Mul, Neg, Sub};

#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct V3(pub f64, pub f64, pub f64);

impl V3 {
    pub fn dot(self, o: Self) -> f64 {
        self.0 * o.0 + self.1 * o.1 + self.2 * o.2
    }
    pub fn cross(self, o: Self) -> Self {
        V3(self.1 * o.2 - self.2 * o.1, self.2 * o.0 - self.0 * o.2, self.0 * o.1 - self.1 * o.0)
    }
    pub fn norm(self) -> f64 {
        self.dot(self).sqrt()
    }
    pub fn unit(self) -> Self {
        self * (1.0 / self.norm())
    }
}

impl Add for V3 {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        V3(self.0 + o.0, self.1 + o.1, self.2 + o.2)
    }
}
impl Sub for V3 {
    type Output = Self;
    fn sub(self, o: Self) -> Self {
        V3(self.0 - o.0, self.1 - o.1, self.2 - o.2)
    }
}
impl Mul<f64> for V3 {
    type Output = Self;
    fn mul(self, k: f64) -> Self {
        V3(self.0 * k, self.1 * k, self.2 * k)
    }
}
impl Neg for V3 {
    type Output = Self;
    fn neg(self) -> Self {
        V3(-self.0, -self.1, -self.2)
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// Half extents along the three local axes.
    Cuboid([f64; 3]),
    /// Axis along local z.
    Cylinder {
        radius: f64,
        half_len: f64,
    },
    Ellipsoid([f64; 3]),
}

/// A solid with a pose: `axes` are orthonormal world directions of its local x, y, z.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prim {
    pub centre: V3,
    pub axes: [V3; 3],
    pub shape: Shape,
    /// 1-based object id.
    pub object: u16,
    pub color: [f64; 3],
    pub gloss: f64,
}

impl Prim {
    pub fn half_extents(&self) -> [f64; 3] {
        match self.shape {
            Shape::Cuboid(h) | Shape::Ellipsoid(h) => h,
            Shape::Cylinder { radius, half_len } => [radius, radius, half_len],
        }
    }

    pub fn bounding_radius(&self) -> f64 {
        let h = self.half_extents();
        (h[0] * h[0] + h[1] * h[1] + h[2] * h[2]).sqrt()
    }

    /// The 8 corners of the local bounding box, in world coordinates.
    pub fn box_corners(&self) -> [V3; 8] {
        let h = self.half_extents();
        let mut out = [V3::default(); 8];
        for (k, o) in out.iter_mut().enumerate() {
            let s = |bit: usize, v: f64| if k & bit == 0 { -v } else { v };
            *o = self.centre
                + self.axes[0] * s(1, h[0])
                + self.axes[1] * s(2, h[1])
                + self.axes[2] * s(4, h[2]);
        }
        out
    }

    fn local_of(&self, v: V3) -> V3 {
        V3(v.dot(self.axes[0]), v.dot(self.axes[1]), v.dot(self.axes[2]))
    }

    fn world_of(&self, v: V3) -> V3 {
        self.axes[0] * v.0 + self.axes[1] * v.1 + self.axes[2] * v.2
    }

    /// Nearest hit `t > t_min` of the ray `origin + t * dir` and the world normal there.
    pub fn intersect(&self, origin: V3, dir: V3, t_min: f64) -> Option<(f64, V3)> {
        // Cheap rejection by the bounding sphere first.
        let oc = origin - self.centre;
        let b = oc.dot(dir);
        let r = self.bounding_radius();
        let dd = dir.dot(dir);
        if oc.dot(oc) * dd - b * b > r * r * dd * 1.0001 && oc.dot(oc) > r * r {
            return None;
        }
        let o = self.local_of(oc);
        let d = self.local_of(dir);
        let (t, n) = match self.shape {
            Shape::Cuboid(h) => slab(o, d, h, t_min)?,
            Shape::Cylinder { radius, half_len } => cylinder(o, d, radius, half_len, t_min)?,
            Shape::Ellipsoid(h) => {
                let os = V3(o.0 / h[0], o.1 / h[1], o.2 / h[2]);
                let ds = V3(d.0 / h[0], d.1 / h[1], d.2 / h[2]);
                let t = sphere_hit(os, ds, t_min)?;
                let p = o + d * t;
                (t, V3(p.0 / (h[0] * h[0]), p.1 / (h[1] * h[1]), p.2 / (h[2] * h[2])).unit())
            }
        };
        Some((t, self.world_of(n)))
    }
}

fn slab(o: V3, d: V3, h: [f64; 3], t_min: f64) -> Option<(f64, V3)> {
    let (o, d) = ([o.0, o.1, o.2], [d.0, d.1, d.2]);
    let (mut t0, mut t1) = (f64::NEG_INFINITY, f64::INFINITY);
    let (mut n0, mut n1) = (0usize, 0usize);
    for a in 0..3 {
        if d[a].abs() < 1e-15 {
            if o[a].abs() > h[a] {
                return None;
            }
            continue;
        }
        let (mut ta, mut tb) = ((-h[a] - o[a]) / d[a], (h[a] - o[a]) / d[a]);
        if ta > tb {
            std::mem::swap(&mut ta, &mut tb);
        }
        if ta > t0 {
            t0 = ta;
            n0 = a;
        }
        if tb < t1 {
            t1 = tb;
            n1 = a;
        }
    }
    if t0 > t1 {
        return None;
    }
    let normal = |a: usize, t: f64| {
        let mut n = [0.0; 3];
        n[a] = (o[a] + d[a] * t).signum();
        V3(n[0], n[1], n[2])
    };
    if t0 > t_min {
        Some((t0, normal(n0, t0)))
    } else if t1 > t_min {
        Some((t1, normal(n1, t1)))
    } else {
        None
    }
}

fn sphere_hit(o: V3, d: V3, t_min: f64) -> Option<f64> {
    let a = d.dot(d);
    let b = o.dot(d);
    let c = o.dot(o) - 1.0;
    let disc = b * b - a * c;
    if disc < 0.0 {
        return None;
    }
    let s = disc.sqrt();
    [(-b - s) / a, (-b + s) / a].into_iter().find(|&t| t > t_min)
}

fn cylinder(o: V3, d: V3, r: f64, hl: f64, t_min: f64) -> Option<(f64, V3)> {
    let mut best: Option<(f64, V3)> = None;
    let mut consider = |t: f64, n: V3| {
        if t > t_min && best.is_none_or(|(bt, _)| t < bt) {
            best = Some((t, n));
        }
    };
    let a = d.0 * d.0 + d.1 * d.1;
    if a > 1e-15 {
        let b = o.0 * d.0 + o.1 * d.1;
        let c = o.0 * o.0 + o.1 * o.1 - r * r;
        let disc = b * b - a * c;
        if disc >= 0.0 {
            let s = disc.sqrt();
            for t in [(-b - s) / a, (-b + s) / a] {
                let z = o.2 + t * d.2;
                if z.abs() <= hl {
                    let p = o + d * t;
                    consider(t, V3(p.0, p.1, 0.0).unit());
                }
            }
        }
    }
    if d.2.abs() > 1e-15 {
        for zc in [-hl, hl] {
            let t = (zc - o.2) / d.2;
            let p = o + d * t;
            if p.0 * p.0 + p.1 * p.1 <= r * r {
                consider(t, V3(0.0, 0.0, zc.signum()));
            }
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    fn prim(shape: Shape) -> Prim {
        Prim {
            centre: V3(0.0, 0.0, 1.0),
            axes: [V3(1.0, 0.0, 0.0), V3(0.0, 1.0, 0.0), V3(0.0, 0.0, 1.0)],
            shape,
            object: 1,
            color: [0.5; 3],
            gloss: 0.0,
        }
    }

    #[test]
    fn hits_front_faces() {
        let d = V3(0.0, 0.0, 1.0);
        let (t, n) = prim(Shape::Cuboid([0.1, 0.1, 0.2])).intersect(V3::default(), d, 1e-9).unwrap();
        assert!((t - 0.8).abs() < 1e-12 && n == V3(0.0, 0.0, -1.0));
        let (t, _) = prim(Shape::Ellipsoid([0.1, 0.1, 0.3])).intersect(V3::default(), d, 1e-9).unwrap();
        assert!((t - 0.7).abs() < 1e-12);
        let (t, _) =
            prim(Shape::Cylinder { radius: 0.1, half_len: 0.25 }).intersect(V3::default(), d, 1e-9).unwrap();
        assert!((t - 0.75).abs() < 1e-12);
        let (t, n) = prim(Shape::Cylinder { radius: 0.1, half_len: 0.25 })
            .intersect(V3(0.5, 0.0, 1.0), V3(-1.0, 0.0, 0.0), 1e-9)
            .unwrap();
        assert!((t - 0.4).abs() < 1e-12 && (n.0 - 1.0).abs() < 1e-12, "{t} {n:?}");
        assert!(prim(Shape::Cuboid([0.1; 3])).intersect(V3(1.0, 0.0, 0.0), d, 1e-9).is_none());
    }
}
