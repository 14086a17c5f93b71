//! The indoor industrial scenes of the paper's Table II backgrounds (wall, benches, shelves, aisles,
//! shelves-benches, gate, aisles-gate, aisles-wall), built from racks with boxes, work benches, a gate
//! and the hall walls. The drone starts at the origin looking north (+y); scenes extend north.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::texture::{Material, Pattern};
use crate::world::{Aabb, Rect, Reflector, World};

/// Background of an acquisition (paper Table II).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Background {
    /// A plain wall in front of the drone.
    Wall,
    /// Work benches.
    Benches,
    /// A row of shelving racks across the view.
    Shelves,
    /// Aisles between rows of racks.
    Aisles,
    /// A row of racks on one side, benches on the other.
    ShelvesBenches,
    /// A wall with a gate.
    Gate,
    /// Aisles ending at a gate.
    AislesGate,
    /// Aisles ending at a wall.
    AislesWall,
}

impl Background {
    /// The name used in acquisition names (`aisles-gate`, ...).
    pub fn name(self) -> &'static str {
        match self {
            Background::Wall => "wall",
            Background::Benches => "benches",
            Background::Shelves => "shelves",
            Background::Aisles => "aisles",
            Background::ShelvesBenches => "shelves-benches",
            Background::Gate => "gate",
            Background::AislesGate => "aisles-gate",
            Background::AislesWall => "aisles-wall",
        }
    }
}

struct Mats {
    post: usize,
    beam: usize,
    board: usize,
    cardboard: [usize; 3],
    bench_top: usize,
    bench_leg: usize,
    gate_frame: usize,
    gate_wall: usize,
}

fn materials(w: &mut World, seed: u32) -> Mats {
    let noise = |albedo: [f32; 3], size_m: f64, contrast: f32, s: u32| Material {
        albedo,
        pattern: Pattern::Noise { size_m },
        contrast,
        seed: seed ^ s,
    };
    let card = |albedo: [f32; 3], s: u32| Material {
        albedo,
        pattern: Pattern::Cardboard,
        contrast: 0.6,
        seed: seed ^ s,
    };
    Mats {
        post: w.add_material(noise([0.05, 0.12, 0.45], 0.3, 0.2, 11)),
        beam: w.add_material(noise([0.75, 0.30, 0.04], 0.3, 0.2, 12)),
        board: w.add_material(noise([0.45, 0.36, 0.25], 0.15, 0.4, 13)),
        cardboard: [
            w.add_material(card([0.55, 0.42, 0.27], 14)),
            w.add_material(card([0.62, 0.55, 0.42], 15)),
            w.add_material(card([0.75, 0.74, 0.70], 16)),
        ],
        bench_top: w.add_material(noise([0.50, 0.45, 0.38], 0.2, 0.5, 17)),
        bench_leg: w.add_material(Material::plain([0.15, 0.15, 0.16])),
        gate_frame: w.add_material(Material {
            albedo: [0.8, 0.7, 0.05],
            pattern: Pattern::Panels { width_m: 0.25 },
            contrast: 0.7,
            seed: seed ^ 18,
        }),
        gate_wall: w.add_material(Material {
            albedo: [0.45, 0.47, 0.5],
            pattern: Pattern::Panels { width_m: 0.9 },
            contrast: 0.4,
            seed: seed ^ 19,
        }),
    }
}

/// A shelving rack on the footprint `[x0, x1] × [y0, y1]`, 2.4 m high with four levels of boxes; one
/// radar reflector of 1 m² per 1.2 m of length.
fn rack(w: &mut World, m: &Mats, rng: &mut ChaCha8Rng, x0: f64, y0: f64, x1: f64, y1: f64) {
    let along_y = y1 - y0 > x1 - x0;
    let len = if along_y { y1 - y0 } else { x1 - x0 };
    let height = 2.4;
    let bays = (len / 2.0).ceil().max(1.0) as usize;
    let bay = len / bays as f64;
    let p = 0.08;
    // Map (s along the rack, d across it) to world x, y.
    let xy = |s: f64, d: f64| {
        if along_y {
            [x0 + d, y0 + s]
        } else {
            [x0 + s, y0 + d]
        }
    };
    let depth = if along_y { x1 - x0 } else { y1 - y0 };
    let add = |w: &mut World, s0: f64, d0: f64, z0: f64, s1: f64, d1: f64, z1: f64, mat| {
        let a = xy(s0, d0);
        let b = xy(s1, d1);
        w.add_box(
            [a[0].min(b[0]), a[1].min(b[1]), z0],
            [a[0].max(b[0]), a[1].max(b[1]), z1],
            mat,
        );
    };
    for i in 0..=bays {
        let s = (i as f64 * bay).min(len - p);
        add(w, s, 0.0, 0.0, s + p, p, height, m.post);
        add(w, s, depth - p, 0.0, s + p, depth, height, m.post);
    }
    for level in 0..4 {
        let z = 0.12 + level as f64 * 0.62;
        add(w, 0.0, 0.0, z, len, depth, z + 0.04, m.board);
        add(w, 0.0, 0.0, z - 0.08, len, 0.05, z, m.beam);
        add(w, 0.0, depth - 0.05, z - 0.08, len, depth, z, m.beam);
        // Boxes of random size, leaving gaps to see through.
        let mut s = p + 0.02;
        while s < len - 0.3 {
            let bl = rng.random_range(0.25..0.6f64).min(len - p - s);
            if rng.random_bool(0.75) && bl > 0.15 {
                let bh = rng.random_range(0.2..0.5f64);
                let bd = rng.random_range(0.3..1.0f64) * (depth - 0.1);
                let d0 = rng.random_range(0.05..(depth - bd).max(0.06));
                let mat = m.cardboard[rng.random_range(0..3)];
                add(w, s, d0, z + 0.04, s + bl, d0 + bd, z + 0.04 + bh, mat);
            }
            s += bl + rng.random_range(0.02..0.15);
        }
    }
    let n = (len / 1.2).ceil() as usize;
    for i in 0..n {
        let s0 = i as f64 * len / n as f64;
        let s1 = (i + 1) as f64 * len / n as f64;
        let a = xy(s0, 0.0);
        let b = xy(s1, depth);
        w.reflectors.push(Reflector {
            aabb: Aabb::new(
                [a[0].min(b[0]), a[1].min(b[1]), 0.0],
                [a[0].max(b[0]), a[1].max(b[1]), height],
            ),
            rcs_m2: 1.0,
        });
    }
}

/// A work bench (table 0.9 m high) centred at `(x, y)`, `lx` × `ly` metres.
fn bench(w: &mut World, m: &Mats, x: f64, y: f64, lx: f64, ly: f64) {
    let (x0, y0, x1, y1) = (x - lx / 2.0, y - ly / 2.0, x + lx / 2.0, y + ly / 2.0);
    w.add_box([x0, y0, 0.85], [x1, y1, 0.9], m.bench_top);
    w.add_box([x0, y0, 0.25], [x1, y1, 0.28], m.bench_top);
    let l = 0.06;
    for (a, b) in [(x0, y0), (x1 - l, y0), (x0, y1 - l), (x1 - l, y1 - l)] {
        w.add_box([a, b, 0.0], [a + l, b + l, 0.85], m.bench_leg);
    }
    w.reflectors.push(Reflector {
        aabb: Aabb::new([x0, y0, 0.0], [x1, y1, 0.9]),
        rcs_m2: 0.5,
    });
}

/// A wall across the hall at `y` (0.3 m thick) with a 3 m wide, 3 m high gate centred on x = 0.
fn gate(w: &mut World, m: &Mats, y: f64) {
    let (x0, x1) = (w.room.min[0], w.room.max[0]);
    let top = w.room.max[2];
    let t = 0.3;
    w.add_box([x0, y, 0.0], [-1.5, y + t, top], m.gate_wall);
    w.add_box([1.5, y, 0.0], [x1, y + t, top], m.gate_wall);
    w.add_box([-1.5, y, 3.0], [1.5, y + t, top], m.gate_wall);
    // Striped frame, slightly proud of the wall.
    w.add_box(
        [-1.75, y - 0.05, 0.0],
        [-1.5, y + t + 0.05, 3.25],
        m.gate_frame,
    );
    w.add_box(
        [1.5, y - 0.05, 0.0],
        [1.75, y + t + 0.05, 3.25],
        m.gate_frame,
    );
    w.add_box(
        [-1.75, y - 0.05, 3.0],
        [1.75, y + t + 0.05, 3.25],
        m.gate_frame,
    );
    for (a, b) in [(-6.0, -1.5), (1.5, 6.0)] {
        w.reflectors.push(Reflector {
            aabb: Aabb::new([a, y, 0.0], [b, y + t, 3.0]),
            rcs_m2: 2.0,
        });
    }
}

/// Radar reflectors for the hall's walls: 2 m wall sections of 0.3 m² each.
fn wall_reflectors(w: &mut World) {
    let r = w.room;
    let mut x = r.min[0];
    while x < r.max[0] {
        w.reflectors.push(Reflector {
            aabb: Aabb::new([x, r.max[1] - 0.01, 0.0], [x + 2.0, r.max[1], 3.0]),
            rcs_m2: 0.3,
        });
        x += 2.0;
    }
    let mut y = r.min[1];
    while y < r.max[1] {
        for (a, b) in [(r.min[0], r.min[0] + 0.01), (r.max[0] - 0.01, r.max[0])] {
            w.reflectors.push(Reflector {
                aabb: Aabb::new([a, y, 0.0], [b, y + 2.0, 3.0]),
                rcs_m2: 0.3,
            });
        }
        y += 2.0;
    }
}

fn rect(x0: f64, y0: f64, x1: f64, y1: f64) -> Rect {
    Rect { x0, y0, x1, y1 }
}

/// Two rows of racks along y on each side of the main aisle (|x| ≥ 1.8), from y = 2 to `y_end`, with a
/// cross aisle at `cross` (y range); walk regions: the main aisle, the cross aisle and the aisles behind
/// the first rows (where the person is partly hidden).
fn aisles(w: &mut World, m: &Mats, rng: &mut ChaCha8Rng, y_end: f64, cross: (f64, f64)) {
    for (xa, xb) in [(-2.4, -1.8), (1.8, 2.4), (-5.4, -4.8), (4.8, 5.4)] {
        rack(w, m, rng, xa, 2.0, xb, cross.0);
        rack(w, m, rng, xa, cross.1, xb, y_end);
    }
    w.walk.extend([
        rect(-1.4, 1.5, 1.4, y_end),
        rect(-4.4, cross.0 + 0.3, 4.4, cross.1 - 0.3),
        rect(-4.4, 1.5, -2.8, y_end),
        rect(2.8, 1.5, 4.4, y_end),
    ]);
}

/// Builds the world of background `bg`; `seed` varies the box layout and textures.
pub fn build(bg: Background, seed: u64) -> World {
    let mut rng = <ChaCha8Rng as rand::SeedableRng>::seed_from_u64(seed ^ 0x5ce_e5ce);
    let s32 = (seed as u32) ^ ((seed >> 32) as u32);
    let far = match bg {
        Background::Wall => 16.0,
        Background::Benches | Background::Shelves => 14.0,
        Background::Gate => 20.0,
        Background::Aisles | Background::ShelvesBenches => 28.0,
        Background::AislesGate | Background::AislesWall => 24.0,
    };
    let mut w = World::hall(-10.0, -6.0, 10.0, far, 6.0, s32);
    let m = materials(&mut w, s32);
    match bg {
        Background::Wall => {
            w.walk.push(rect(-4.0, 1.5, 4.0, far - 0.6));
        }
        Background::Benches => {
            for (x, y) in [
                (-3.2, 4.0),
                (3.2, 4.0),
                (-3.2, 8.0),
                (3.2, 8.0),
                (0.0, 12.0),
            ] {
                bench(&mut w, &m, x, y, 1.6, 2.0);
            }
            w.walk.extend([
                rect(-2.1, 1.5, 2.1, 10.8),
                rect(-6.0, 5.4, 6.0, 6.6),
                rect(-6.0, 9.4, 6.0, 10.8),
            ]);
        }
        Background::Shelves => {
            rack(&mut w, &m, &mut rng, -6.0, 7.0, 1.6, 7.6);
            w.walk.extend([
                rect(-5.0, 1.5, 5.0, 6.5),
                rect(2.3, 1.5, 5.0, 10.0),
                rect(-5.0, 8.2, 5.0, 10.0),
            ]);
        }
        Background::Aisles => aisles(&mut w, &m, &mut rng, 24.0, (10.0, 12.0)),
        Background::ShelvesBenches => {
            rack(&mut w, &m, &mut rng, -2.6, 2.0, -2.0, 22.0);
            for y in [3.5, 7.5, 11.5, 15.5, 19.5] {
                bench(&mut w, &m, 2.7, y, 1.4, 2.2);
            }
            w.walk.push(rect(-1.6, 1.5, 1.5, 22.0));
        }
        Background::Gate => {
            gate(&mut w, &m, 12.0);
            w.walk.extend([
                rect(-4.0, 1.5, 4.0, 11.5),
                rect(-1.2, 11.0, 1.2, 13.0),
                rect(-4.0, 12.8, 4.0, 16.0),
            ]);
        }
        Background::AislesGate => {
            aisles(&mut w, &m, &mut rng, 13.0, (7.0, 8.5));
            gate(&mut w, &m, 16.0);
            w.walk.extend([
                rect(-4.4, 12.8, 4.4, 15.5),
                rect(-1.2, 15.0, 1.2, 17.0),
                rect(-4.0, 16.8, 4.0, 19.0),
            ]);
        }
        Background::AislesWall => {
            aisles(&mut w, &m, &mut rng, 13.0, (7.0, 8.5));
            gate_free_wall(&mut w, &m, 16.0);
            w.walk.push(rect(-4.4, 12.8, 4.4, 15.5));
        }
    }
    // Side pockets beside the drone's start, free of furniture in every scene (all of it stands
    // 2 m ahead or more): where a subject steps out of the camera's view. They touch the regions
    // ahead at y = 1.5–1.7 and do not meet under the drone.
    w.walk
        .extend([rect(-4.4, -1.5, -1.2, 1.7), rect(1.2, -1.5, 4.4, 1.7)]);
    wall_reflectors(&mut w);
    w
}

/// A plain wall across the hall at `y`.
fn gate_free_wall(w: &mut World, m: &Mats, y: f64) {
    let (x0, x1) = (w.room.min[0], w.room.max[0]);
    w.add_box([x0, y, 0.0], [x1, y + 0.3, w.room.max[2]], m.gate_wall);
    w.reflectors.push(Reflector {
        aabb: Aabb::new([-6.0, y, 0.0], [6.0, y + 0.3, 3.0]),
        rcs_m2: 2.0,
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn walk_regions_are_free_of_furniture() {
        for bg in [
            Background::Wall,
            Background::Benches,
            Background::Shelves,
            Background::Aisles,
            Background::ShelvesBenches,
            Background::Gate,
            Background::AislesGate,
            Background::AislesWall,
        ] {
            let w = build(bg, 3);
            assert!(!w.walk.is_empty());
            for r in &w.walk {
                // Shrink by a person's half-width: the walker keeps 0.25 m from obstacles.
                let foot = Aabb::new(
                    [r.x0 + 0.25, r.y0 + 0.25, 0.0],
                    [r.x1 - 0.25, r.y1 - 0.25, 2.0],
                );
                for b in w.boxes.iter().filter(|b| b.aabb.min[2] < 2.0) {
                    assert!(
                        !foot.overlaps_xy(&b.aabb),
                        "{bg:?}: walk region {r:?} overlaps {:?}",
                        b.aabb
                    );
                }
                assert!(r.x0 > w.room.min[0] && r.x1 < w.room.max[0] && r.y1 < w.room.max[1]);
            }
        }
    }
}
