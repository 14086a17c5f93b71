//! The static indoor world: a hall (floor, ceiling, walls), axis-aligned boxes with procedural
//! materials, ceiling lights that can be dimmed, the floor regions a person may walk in and the
//! radar reflectors of the furniture.

use crate::geom::{V3, dot, norm, scale, sub};
use crate::lanes::with_avx2;
use crate::texture::Material;

/// An axis-aligned box in world coordinates (x east, y north, z up, floor at z = 0), metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    /// Lower corner.
    pub min: V3,
    /// Upper corner.
    pub max: V3,
}

impl Aabb {
    /// The box spanning `min`..`max`.
    pub fn new(min: V3, max: V3) -> Self {
        Aabb { min, max }
    }

    /// Ray–box intersection (slab test) for a ray `o + t d` with `inv_d = 1 / d`: the entry distance
    /// and the axis of the entry face, when the ray enters in front of `t_min` and before `t_max`.
    #[inline]
    pub fn hit(&self, o: V3, inv_d: V3, t_min: f64, t_max: f64) -> Option<(f64, usize)> {
        let mut t0 = t_min;
        let mut t1 = t_max;
        let mut axis = 3;
        for a in 0..3 {
            let mut ta = (self.min[a] - o[a]) * inv_d[a];
            let mut tb = (self.max[a] - o[a]) * inv_d[a];
            if ta > tb {
                std::mem::swap(&mut ta, &mut tb);
            }
            if ta > t0 {
                t0 = ta;
                axis = a;
            }
            if tb < t1 {
                t1 = tb;
            }
            if t0 > t1 {
                return None;
            }
        }
        if axis == 3 { None } else { Some((t0, axis)) }
    }

    /// The point of the box nearest to `p`.
    pub fn closest_point(&self, p: V3) -> V3 {
        [
            p[0].clamp(self.min[0], self.max[0]),
            p[1].clamp(self.min[1], self.max[1]),
            p[2].clamp(self.min[2], self.max[2]),
        ]
    }

    /// The eight corners.
    pub fn corners(&self) -> [V3; 8] {
        let (a, b) = (self.min, self.max);
        [
            [a[0], a[1], a[2]],
            [b[0], a[1], a[2]],
            [a[0], b[1], a[2]],
            [b[0], b[1], a[2]],
            [a[0], a[1], b[2]],
            [b[0], a[1], b[2]],
            [a[0], b[1], b[2]],
            [b[0], b[1], b[2]],
        ]
    }

    /// `true` when the ground rectangles (x, y) of the two boxes overlap.
    pub fn overlaps_xy(&self, other: &Aabb) -> bool {
        self.min[0] < other.max[0]
            && other.min[0] < self.max[0]
            && self.min[1] < other.max[1]
            && other.min[1] < self.max[1]
    }
}

/// One solid box of furniture, with the index of its material in [`World::materials`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SceneBox {
    /// Extent.
    pub aabb: Aabb,
    /// Index into [`World::materials`].
    pub material: usize,
}

/// A point light under the ceiling.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Light {
    /// Position, metres.
    pub pos: V3,
    /// Radiant intensity in units of "reflected level of a white Lambertian surface 1 m below".
    pub power: f32,
}

/// A floor rectangle `[x0, x1] × [y0, y1]` a person may walk in (free of obstacles).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rect {
    /// West edge.
    pub x0: f64,
    /// South edge.
    pub y0: f64,
    /// East edge.
    pub x1: f64,
    /// North edge.
    pub y1: f64,
}

impl Rect {
    /// `true` when `(x, y)` lies inside.
    pub fn contains(&self, x: f64, y: f64) -> bool {
        x >= self.x0 && x <= self.x1 && y >= self.y0 && y <= self.y1
    }

    /// The overlap of two rectangles, if any.
    pub fn intersect(&self, o: &Rect) -> Option<Rect> {
        let r = Rect {
            x0: self.x0.max(o.x0),
            y0: self.y0.max(o.y0),
            x1: self.x1.min(o.x1),
            y1: self.y1.min(o.y1),
        };
        (r.x0 < r.x1 && r.y0 < r.y1).then_some(r)
    }
}

/// A static radar reflector: a piece of furniture (or wall section) seen by the radar as one
/// scatterer at its point nearest to the radar, with the given radar cross-section.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reflector {
    /// Extent of the reflecting object.
    pub aabb: Aabb,
    /// Radar cross-section, m².
    pub rcs_m2: f64,
}

/// The complete static scene.
#[derive(Debug, Clone, PartialEq)]
pub struct World {
    /// Interior of the hall: floor at `min[2] = 0`, ceiling at `max[2]`, four walls.
    pub room: Aabb,
    /// Materials of floor, ceiling and walls (indices into `materials`).
    pub room_materials: [usize; 3],
    /// Furniture.
    pub boxes: Vec<SceneBox>,
    /// Material table.
    pub materials: Vec<Material>,
    /// Ceiling lights.
    pub lights: Vec<Light>,
    /// Ambient (diffuse inter-reflection) level.
    pub ambient: f32,
    /// Global illumination factor (1 = normal, < 1 dimmed).
    pub light_level: f32,
    /// Where a person may walk.
    pub walk: Vec<Rect>,
    /// Radar reflectors of the furniture and walls.
    pub reflectors: Vec<Reflector>,
}

impl World {
    /// An empty hall `[x0, x1] × [y0, y1] × [0, height]` with concrete floor, grey ceiling and
    /// panelled walls, lit by a grid of ceiling lights.
    pub fn hall(x0: f64, y0: f64, x1: f64, y1: f64, height: f64, seed: u32) -> Self {
        use crate::texture::Pattern;
        let materials = vec![
            Material {
                albedo: [0.32, 0.31, 0.29],
                pattern: Pattern::Tiles { size_m: 1.0 },
                contrast: 0.45,
                seed,
            },
            Material::plain([0.25, 0.25, 0.27]),
            Material {
                albedo: [0.55, 0.56, 0.52],
                pattern: Pattern::Panels { width_m: 1.2 },
                contrast: 0.35,
                seed: seed ^ 0x77,
            },
        ];
        let mut lights = Vec::new();
        let mut y = y0 + 2.0;
        while y < y1 {
            let mut x = x0 + 2.0;
            while x < x1 {
                lights.push(Light {
                    pos: [x, y, height - 0.3],
                    power: 6.0,
                });
                x += 5.0;
            }
            y += 5.0;
        }
        World {
            room: Aabb::new([x0, y0, 0.0], [x1, y1, height]),
            room_materials: [0, 1, 2],
            boxes: Vec::new(),
            materials,
            lights,
            ambient: 0.18,
            light_level: 1.0,
            walk: Vec::new(),
            reflectors: Vec::new(),
        }
    }

    /// Adds a material and returns its index.
    pub fn add_material(&mut self, m: Material) -> usize {
        self.materials.push(m);
        self.materials.len() - 1
    }

    /// Adds a box of material `material`.
    pub fn add_box(&mut self, min: V3, max: V3, material: usize) {
        self.boxes.push(SceneBox {
            aabb: Aabb::new(min, max),
            material,
        });
    }

    /// Irradiance factor at point `p` with unit normal `n` (no shadows): ambient plus the Lambertian
    /// contribution of each light with inverse-square fall-off, times the global light level.
    pub fn irradiance(&self, p: V3, n: V3) -> f32 {
        let mut e = self.ambient;
        for l in &self.lights {
            let d = sub(l.pos, p);
            let r = norm(d);
            let c = dot(scale(d, 1.0 / r), n);
            if c > 0.0 {
                e += l.power * c as f32 / (r * r) as f32;
            }
        }
        e * self.light_level
    }

    /// The distance along the ray `o + t d` (`|d| = 1`, `o` inside the hall) to the hall's
    /// boundary, with the surface index 0 floor, 1 ceiling, 2 wall and the axis hit.
    #[inline]
    pub fn exit_room(&self, o: V3, inv_d: V3) -> (f64, usize, usize) {
        let mut best = (f64::INFINITY, 2, 0);
        for a in 0..3 {
            let t = if inv_d[a] > 0.0 {
                (self.room.max[a] - o[a]) * inv_d[a]
            } else if inv_d[a] < 0.0 {
                (self.room.min[a] - o[a]) * inv_d[a]
            } else {
                f64::INFINITY
            };
            if t < best.0 {
                let surface = if a < 2 {
                    2
                } else if inv_d[a] < 0.0 {
                    0
                } else {
                    1
                };
                best = (t, surface, a);
            }
        }
        best
    }

    /// `true` when the floor point `(x, y)` lies in one of the walk regions.
    pub fn walkable(&self, x: f64, y: f64) -> bool {
        self.walk.iter().any(|r| r.contains(x, y))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ray_hits_box_face_at_the_right_distance() {
        let b = Aabb::new([-1.0, 4.0, 0.0], [1.0, 5.0, 2.0]);
        let d = [0.0, 1.0, 0.0];
        let inv = [f64::INFINITY, 1.0, f64::INFINITY];
        let (t, axis) = b.hit([0.0, 0.0, 1.0], inv, 0.0, 100.0).unwrap();
        assert!((t - 4.0).abs() < 1e-12 && axis == 1);
        assert!(b.hit([3.0, 0.0, 1.0], inv, 0.0, 100.0).is_none());
        let _ = d;
    }

    #[test]
    fn room_exit_finds_floor_below() {
        let w = World::hall(-10.0, -10.0, 10.0, 10.0, 5.0, 1);
        let d = crate::geom::normalize([0.0, 1.0, -1.0]);
        let inv = [1.0 / d[0], 1.0 / d[1], 1.0 / d[2]];
        let (t, surface, _) = w.exit_room([0.0, 0.0, 2.0], inv);
        assert_eq!(surface, 0);
        assert!((t - 2.0 * 2f64.sqrt()).abs() < 1e-9);
    }

    #[test]
    fn the_avx2_build_lights_alike() {
        // Points all over a hall, facing every axis, lit by all its lights: the dispatched lanes
        // (AVX2 where the CPU has it) and the generic build agree to the bit, and each point is
        // the f64 sum of `World::irradiance` to f32 precision.
        let w = World::hall(-10.0, -10.0, 10.0, 20.0, 6.0, 1);
        let lit = w.lighting_near([0.0, 3.0, 1.5], w.lights.len());
        let n = 999;
        let p: [Vec<f32>; 3] = std::array::from_fn(|c| {
            (0..n)
                .map(|i| ((i * (c + 3)) % 37) as f32 * 0.5 - 9.0)
                .collect()
        });
        let nrm: [Vec<f32>; 3] = std::array::from_fn(|c| {
            (0..n)
                .map(|i| if i % 3 == c { [1.0, -1.0][i % 2] } else { 0.0 })
                .collect()
        });
        let (ps, ns) = ([&p[0][..], &p[1], &p[2]], [&nrm[0][..], &nrm[1], &nrm[2]]);
        let (mut a, mut b) = (vec![0.0; n], vec![0.0; n]);
        lit.irradiance_into(ps, ns, &mut a);
        irradiance_generic(&lit, ps, ns, &mut b);
        for i in 0..n {
            assert_eq!(a[i].to_bits(), b[i].to_bits(), "point {i}");
            let at = |v: &[Vec<f32>; 3]| [v[0][i] as f64, v[1][i] as f64, v[2][i] as f64];
            let e = w.irradiance(at(&p), at(&nrm));
            assert!((e - a[i]).abs() <= 1e-5 * e, "point {i}: {e} vs {}", a[i]);
        }
        assert!(a.iter().any(|&e| e > 2.0 * lit.ambient));
    }

    #[test]
    fn light_falls_off_with_the_square_of_distance() {
        let mut w = World::hall(-10.0, -10.0, 10.0, 10.0, 5.0, 1);
        w.lights = vec![Light {
            pos: [0.0, 0.0, 4.0],
            power: 1.0,
        }];
        w.ambient = 0.0;
        let e1 = w.irradiance([0.0, 0.0, 3.0], [0.0, 0.0, 1.0]);
        let e2 = w.irradiance([0.0, 0.0, 2.0], [0.0, 0.0, 1.0]);
        assert!((e1 / e2 - 4.0).abs() < 1e-5);
    }
}

impl World {
    /// The lighting for shading near `p`: the `n` lights nearest to it (inverse-square fall-off
    /// makes the others negligible), ambient and level.
    pub fn lighting_near(&self, p: V3, n: usize) -> Lighting {
        let mut lights = self.lights.clone();
        lights.sort_by(|a, b| norm(sub(a.pos, p)).total_cmp(&norm(sub(b.pos, p))));
        lights.truncate(n.max(1));
        Lighting {
            lights,
            ambient: self.ambient,
            light_level: self.light_level,
        }
    }
}

/// The lights that shade one image.
#[derive(Debug, Clone, PartialEq)]
pub struct Lighting {
    /// Lights.
    pub lights: Vec<Light>,
    /// Ambient level.
    pub ambient: f32,
    /// Global illumination factor.
    pub light_level: f32,
}

impl Lighting {
    /// Irradiance factor at `p` with unit normal `n`, as [`World::irradiance`]: one point of
    /// [`Lighting::irradiance_into`].
    pub fn irradiance(&self, p: V3, n: V3) -> f32 {
        let f = |v: V3| [[v[0] as f32], [v[1] as f32], [v[2] as f32]];
        let (p, n) = (f(p), f(n));
        let mut e = [0.0];
        self.irradiance_into([&p[0], &p[1], &p[2]], [&n[0], &n[1], &n[2]], &mut e);
        e[0]
    }

    /// The irradiance factor at every point `(p[0][i], p[1][i], p[2][i])` with unit normal
    /// `(n[0][i], n[1][i], n[2][i])`, into `e[i]`: in f32 lanes, 8 wide where the CPU has AVX2,
    /// with the same values on every CPU.
    ///
    /// # Panics
    /// When the slices' lengths differ.
    pub fn irradiance_into(&self, p: [&[f32]; 3], n: [&[f32]; 3], e: &mut [f32]) {
        let len = e.len();
        assert!(
            p.iter().chain(&n).all(|s| s.len() == len),
            "irradiance_into: slices of different lengths"
        );
        irradiance_lanes(self, p, n, e);
    }
}

with_avx2! {
    fn irradiance_lanes(l: &Lighting, p: [&[f32]; 3], n: [&[f32]; 3], e: &mut [f32]) =
        irradiance_generic;
}

/// Ambient plus each light's Lambertian term with inverse-square fall-off, `power·cos θ / r²` =
/// `power·(d·n) / r³`, light by light over all points, so that the compiler vectorises the points.
#[inline(always)]
fn irradiance_generic(l: &Lighting, p: [&[f32]; 3], n: [&[f32]; 3], e: &mut [f32]) {
    e.fill(l.ambient);
    for light in &l.lights {
        let (lx, ly, lz) = (
            light.pos[0] as f32,
            light.pos[1] as f32,
            light.pos[2] as f32,
        );
        let points = p[0].iter().zip(p[1]).zip(p[2]);
        let normals = n[0].iter().zip(n[1]).zip(n[2]);
        for ((((&x, &y), &z), ((&nx, &ny), &nz)), e) in points.zip(normals).zip(e.iter_mut()) {
            let (dx, dy, dz) = (lx - x, ly - y, lz - z);
            let r2 = dx * dx + dy * dy + dz * dz;
            let c = (dx * nx + dy * ny + dz * nz).max(0.0);
            *e += light.power * (c / (r2 * r2.sqrt()));
        }
    }
    for e in e.iter_mut() {
        *e *= l.light_level;
    }
}
