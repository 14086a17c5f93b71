//! The walking person: six subjects (clothing colour, height, build, pace), an articulated body of
//! capsules (head, torso, upper/lower arms and legs) swinging with the gait phase, and a random walk
//! between waypoints in the scene's walk regions (crossing, coming close, turning, leaving the view and
//! coming back).

use std::collections::VecDeque;
use std::f64::consts::{PI, TAU};

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::geom::{V3, add, dot, norm, scale, sub};
use crate::world::{Rect, World};

/// One walking subject (1–6).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Subject {
    /// Subject number, 1–6.
    pub id: u8,
    /// Standing height, metres.
    pub height_m: f64,
    /// Width factor of the body (1 = average).
    pub build: f64,
    /// Preferred walking speed, m/s.
    pub speed_mps: f64,
    /// Linear reflectance of the shirt.
    pub shirt: [f32; 3],
    /// Linear reflectance of the trousers.
    pub trousers: [f32; 3],
    /// Linear reflectance of the skin.
    pub skin: [f32; 3],
}

impl Subject {
    /// The subject `id` (1–6; other values wrap around).
    pub fn get(id: u8) -> Subject {
        let table = [
            (
                1.80,
                1.00,
                1.20,
                [0.08, 0.15, 0.55],
                [0.06, 0.06, 0.08],
                [0.60, 0.42, 0.33],
            ),
            (
                1.65,
                0.90,
                1.00,
                [0.60, 0.08, 0.08],
                [0.12, 0.17, 0.35],
                [0.45, 0.30, 0.22],
            ),
            (
                1.75,
                1.15,
                1.10,
                [0.40, 0.40, 0.40],
                [0.04, 0.04, 0.04],
                [0.65, 0.48, 0.38],
            ),
            (
                1.90,
                1.05,
                1.30,
                [0.78, 0.78, 0.74],
                [0.40, 0.34, 0.20],
                [0.30, 0.20, 0.14],
            ),
            (
                1.60,
                0.85,
                0.90,
                [0.12, 0.40, 0.12],
                [0.05, 0.06, 0.20],
                [0.55, 0.40, 0.30],
            ),
            (
                1.70,
                1.00,
                1.15,
                [0.85, 0.35, 0.02],
                [0.30, 0.30, 0.30],
                [0.50, 0.35, 0.25],
            ),
        ];
        let i = (id.max(1) as usize - 1) % 6;
        let (h, b, v, shirt, trousers, skin) = table[i];
        Subject {
            id: i as u8 + 1,
            height_m: h,
            build: b,
            speed_mps: v,
            shirt,
            trousers,
            skin,
        }
    }
}

/// The kind of a body part (sets its radar cross-section).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BodyPart {
    /// Head.
    Head,
    /// One half of the torso.
    Torso,
    /// Upper arm.
    UpperArm,
    /// Forearm with hand.
    LowerArm,
    /// Thigh.
    UpperLeg,
    /// Shin with foot.
    LowerLeg,
}

impl BodyPart {
    /// Radar cross-section at 79 GHz, m²; the eleven parts sum to about 0.9 m², within the 0.1–1 m²
    /// reported for a walking adult.
    pub fn rcs_m2(self) -> f64 {
        match self {
            BodyPart::Head => 0.05,
            BodyPart::Torso => 0.25,
            BodyPart::UpperArm => 0.03,
            BodyPart::LowerArm => 0.02,
            BodyPart::UpperLeg => 0.08,
            BodyPart::LowerLeg => 0.05,
        }
    }
}

/// A capsule (segment `a`–`b` swept by radius `r`), world coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Capsule {
    /// First end of the axis.
    pub a: V3,
    /// Second end of the axis.
    pub b: V3,
    /// Radius, metres.
    pub r: f64,
    /// Linear reflectance.
    pub colour: [f32; 3],
    /// Which part of the body.
    pub part: BodyPart,
}

impl Capsule {
    /// Distance along the unit ray `o + t d` to the first intersection, if any with `t > 0`.
    #[inline]
    pub fn hit(&self, o: V3, d: V3) -> Option<f64> {
        let ba = sub(self.b, self.a);
        let oa = sub(o, self.a);
        let baba = dot(ba, ba);
        let bard = dot(ba, d);
        let baoa = dot(ba, oa);
        let rdoa = dot(d, oa);
        let oaoa = dot(oa, oa);
        let a = baba - bard * bard;
        let b = baba * rdoa - baoa * bard;
        let c = baba * oaoa - baoa * baoa - self.r * self.r * baba;
        let h = b * b - a * c;
        if h < 0.0 {
            return None;
        }
        let t = (-b - h.sqrt()) / a;
        let y = baoa + t * bard;
        if y > 0.0 && y < baba && t > 0.0 {
            return Some(t);
        }
        // Hemispherical caps.
        let oc = if y <= 0.0 { oa } else { sub(o, self.b) };
        let b = dot(d, oc);
        let c = dot(oc, oc) - self.r * self.r;
        let h = b * b - c;
        if h > 0.0 {
            let t = -b - h.sqrt();
            if t > 0.0 {
                return Some(t);
            }
        }
        None
    }

    /// Outward unit normal at surface point `p`.
    pub fn normal(&self, p: V3) -> V3 {
        let ba = sub(self.b, self.a);
        let s = (dot(sub(p, self.a), ba) / dot(ba, ba)).clamp(0.0, 1.0);
        let q = add(self.a, scale(ba, s));
        let n = sub(p, q);
        scale(n, 1.0 / norm(n).max(1e-12))
    }

    /// Centre of the capsule.
    pub fn centre(&self) -> V3 {
        scale(add(self.a, self.b), 0.5)
    }

    /// World-aligned bounding box `(min, max)`.
    pub fn bounds(&self) -> (V3, V3) {
        let mut lo = [0.0; 3];
        let mut hi = [0.0; 3];
        for i in 0..3 {
            lo[i] = self.a[i].min(self.b[i]) - self.r;
            hi[i] = self.a[i].max(self.b[i]) + self.r;
        }
        (lo, hi)
    }
}

/// Number of capsules of a body.
pub const BODY_PARTS: usize = 11;

/// The walker's state on the floor at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WalkState {
    /// Floor position x, metres.
    pub x: f64,
    /// Floor position y, metres.
    pub y: f64,
    /// Heading: forward = (cos h, sin h).
    pub heading: f64,
    /// Gait phase, radians (one cycle = two steps).
    pub phase: f64,
    /// Walking speed, m/s.
    pub speed: f64,
}

/// A subject walking through the scene; the walk is precomputed at 50 Hz and interpolated.
#[derive(Debug, Clone, PartialEq)]
pub struct Walker {
    /// Who walks.
    pub subject: Subject,
    dt: f64,
    samples: Vec<WalkState>,
}

const WALK_DT: f64 = 0.02;

/// Where the drone is, seen from the walker's planner: floor position and yaw (0 = looking +y).
pub type ViewAnchor<'a> = &'a dyn Fn(f64) -> (f64, f64, f64);

impl Walker {
    /// A walker standing still at `(x, y)` facing `heading` (for tests and calibration).
    pub fn standing(subject: Subject, x: f64, y: f64, heading: f64) -> Self {
        Walker {
            subject,
            dt: WALK_DT,
            samples: vec![WalkState {
                x,
                y,
                heading,
                phase: 0.0,
                speed: 0.0,
            }],
        }
    }

    /// A walker moving from `(x, y)` with constant velocity `(vx, vy)` (for tests).
    pub fn straight(subject: Subject, x: f64, y: f64, vx: f64, vy: f64, duration_s: f64) -> Self {
        let speed = vx.hypot(vy);
        let n = (duration_s / WALK_DT).ceil() as usize + 2;
        let stride = stride_length(&subject);
        let samples = (0..n)
            .map(|i| {
                let t = i as f64 * WALK_DT;
                WalkState {
                    x: x + vx * t,
                    y: y + vy * t,
                    heading: vy.atan2(vx),
                    phase: TAU * speed / stride * t,
                    speed,
                }
            })
            .collect();
        Walker {
            subject,
            dt: WALK_DT,
            samples,
        }
    }

    /// A random walk of `duration_s` seconds through `world.walk`; waypoints are drawn preferably
    /// (65 %) inside the camera's view 1.5–7 m ahead of the drone (`anchor`), otherwise anywhere
    /// in a region, so the person crosses, comes close, turns, leaves the view and comes back.
    pub fn random(
        subject: Subject,
        world: &World,
        anchor: ViewAnchor<'_>,
        duration_s: f64,
        rng: &mut ChaCha8Rng,
    ) -> Self {
        let regions = &world.walk;
        let n = (duration_s / WALK_DT).ceil() as usize + 2;
        let mut samples = Vec::with_capacity(n);
        // The region the camera looks into (4 m ahead of the drone), preferred when choosing regions.
        let view_region = |t: f64| {
            let (ax, ay, yaw) = anchor(t);
            regions
                .iter()
                .position(|r| r.contains(ax - 4.0 * yaw.sin(), ay + 4.0 * yaw.cos()))
        };
        let mut region =
            view_region(0.0).unwrap_or_else(|| rng.random_range(0..regions.len().max(1)));
        let (mut x, mut y) = pick_point(&regions[region], anchor(0.0), rng, 0.8);
        let mut heading = rng.random_range(-PI..PI);
        let mut phase = rng.random_range(0.0..TAU);
        let mut speed = 0.0f64;
        let mut leg_speed = subject.speed_mps;
        let mut queue: VecDeque<(f64, f64)> = VecDeque::new();
        let mut pause = 0.0f64;
        let stride = stride_length(&subject);
        for i in 0..n {
            let t = i as f64 * WALK_DT;
            samples.push(WalkState {
                x,
                y,
                heading,
                phase,
                speed,
            });
            if pause > 0.0 {
                pause -= WALK_DT;
                speed = (speed - 2.0 * WALK_DT).max(0.0);
            } else {
                if queue.is_empty() {
                    let next = if rng.random_bool(0.5) {
                        region
                    } else {
                        let nb: Vec<usize> = (0..regions.len())
                            .filter(|&j| regions[region].intersect(&regions[j]).is_some())
                            .collect();
                        match view_region(t) {
                            Some(v) if nb.contains(&v) && rng.random_bool(0.6) => v,
                            _ => nb[rng.random_range(0..nb.len())],
                        }
                    };
                    if next != region
                        && let Some(o) = regions[region].intersect(&regions[next])
                    {
                        queue.push_back(((o.x0 + o.x1) / 2.0, (o.y0 + o.y1) / 2.0));
                    }
                    queue.push_back(pick_point(&regions[next], anchor(t), rng, 0.65));
                    region = next;
                    leg_speed = subject.speed_mps * rng.random_range(0.75..1.2);
                }
                let (tx, ty) = queue[0];
                let (dx, dy) = (tx - x, ty - y);
                let dist = dx.hypot(dy);
                if dist < 0.15 {
                    queue.pop_front();
                    if queue.is_empty() && rng.random_bool(0.3) {
                        pause = rng.random_range(0.5..2.0);
                    }
                } else {
                    let want = dy.atan2(dx);
                    let err = wrap(want - heading);
                    let max_turn = 2.5 * WALK_DT;
                    heading = wrap(heading + err.clamp(-max_turn, max_turn));
                    // Slow down to turn on the spot when the target is behind.
                    let target_speed = if err.abs() > 1.0 {
                        0.3 * leg_speed
                    } else {
                        leg_speed
                    };
                    speed += (target_speed - speed).clamp(-2.0 * WALK_DT, 2.0 * WALK_DT);
                    let step = (speed * WALK_DT).min(dist);
                    let (nx, ny) = (x + step * heading.cos(), y + step * heading.sin());
                    if world.walkable(nx, ny) {
                        x = nx;
                        y = ny;
                    } else {
                        // Leave the curve and head straight for the target (inside a region).
                        x += step * dx / dist;
                        y += step * dy / dist;
                    }
                }
            }
            phase = (phase + TAU * speed / stride * WALK_DT).rem_euclid(TAU);
        }
        Walker {
            subject,
            dt: WALK_DT,
            samples,
        }
    }

    /// The floor state at time `t_s` (linear interpolation of the 50 Hz samples).
    pub fn state(&self, t_s: f64) -> WalkState {
        let f = (t_s / self.dt).max(0.0);
        let i = (f.floor() as usize).min(self.samples.len() - 1);
        let j = (i + 1).min(self.samples.len() - 1);
        let w = (f - i as f64).clamp(0.0, 1.0);
        let (a, b) = (self.samples[i], self.samples[j]);
        WalkState {
            x: a.x + (b.x - a.x) * w,
            y: a.y + (b.y - a.y) * w,
            heading: a.heading + wrap(b.heading - a.heading) * w,
            phase: a.phase + wrap(b.phase - a.phase) * w,
            speed: a.speed + (b.speed - a.speed) * w,
        }
    }

    /// The eleven capsules of the body at time `t_s`.
    pub fn body(&self, t_s: f64) -> [Capsule; BODY_PARTS] {
        body_at(&self.subject, self.state(t_s))
    }

    /// Velocity (m/s) of each capsule's centre at `t_s`, by central differences over 1 ms.
    pub fn part_velocities(&self, t_s: f64) -> [V3; BODY_PARTS] {
        let h = 5e-4;
        let a = self.body(t_s - h);
        let b = self.body(t_s + h);
        std::array::from_fn(|i| scale(sub(b[i].centre(), a[i].centre()), 0.5 / h))
    }
}

fn stride_length(s: &Subject) -> f64 {
    0.8 * s.height_m
}

fn wrap(a: f64) -> f64 {
    (a + PI).rem_euclid(TAU) - PI
}

/// A point in `r`, with probability `p_view` inside the drone's view wedge (±25°, 1.5–7 m ahead).
fn pick_point(r: &Rect, anchor: (f64, f64, f64), rng: &mut ChaCha8Rng, p_view: f64) -> (f64, f64) {
    let m = 0.3;
    let uniform = |rng: &mut ChaCha8Rng| {
        (
            rng.random_range(r.x0 + m..(r.x1 - m).max(r.x0 + m + 1e-6)),
            rng.random_range(r.y0 + m..(r.y1 - m).max(r.y0 + m + 1e-6)),
        )
    };
    if rng.random_bool(p_view) {
        let (ax, ay, yaw) = anchor;
        for _ in 0..30 {
            let d = rng.random_range(1.5..7.0);
            let a = yaw + rng.random_range(-0.44..0.44f64);
            let (x, y) = (ax - d * a.sin(), ay + d * a.cos());
            if x > r.x0 + m && x < r.x1 - m && y > r.y0 + m && y < r.y1 - m {
                return (x, y);
            }
        }
    }
    uniform(rng)
}

/// The body of `s` in floor state `w`.
pub fn body_at(s: &Subject, w: WalkState) -> [Capsule; BODY_PARTS] {
    let h = s.height_m;
    let b = s.build;
    let amp = (w.speed / 1.2).min(1.0);
    let f = [w.heading.cos(), w.heading.sin(), 0.0];
    let right = [w.heading.sin(), -w.heading.cos(), 0.0];
    let up = [0.0, 0.0, 1.0];
    let hip_z = 0.53 * h + 0.015 * amp * (2.0 * w.phase).cos();
    let base = [w.x, w.y, hip_z];
    let at = |p: V3, side: f64, lateral: f64, dz: f64| {
        add(add(p, scale(right, side * lateral)), scale(up, dz))
    };
    // Direction in the sagittal plane, `angle` forward of straight down.
    let dir = |angle: f64| add(scale(up, -angle.cos()), scale(f, angle.sin()));
    let cap = |a: V3, bb: V3, r: f64, colour, part| Capsule {
        a,
        b: bb,
        r,
        colour,
        part,
    };
    let shoulder_z = 0.29 * h;
    let torso_r = 0.06 * h * b;
    let mut parts = Vec::with_capacity(BODY_PARTS);
    parts.push(cap(
        at(base, 0.0, 0.0, 0.355 * h),
        at(base, 0.0, 0.0, 0.40 * h),
        0.065 * h,
        s.skin,
        BodyPart::Head,
    ));
    for side in [-1.0, 1.0] {
        parts.push(cap(
            at(base, side, 0.055 * h * b, 0.05 * h),
            at(base, side, 0.055 * h * b, shoulder_z - 0.03 * h),
            torso_r,
            s.shirt,
            BodyPart::Torso,
        ));
    }
    for side in [-1.0f64, 1.0] {
        let ph = w.phase + if side > 0.0 { PI } else { 0.0 };
        let swing = -amp * 0.35 * ph.sin();
        let flex = 0.3 + 0.2 * amp;
        let shoulder = at(base, side, 0.14 * h * b, shoulder_z - 0.01 * h);
        let elbow = add(shoulder, scale(dir(swing), 0.17 * h));
        let wrist = add(elbow, scale(dir(swing + flex), 0.18 * h));
        parts.push(cap(
            shoulder,
            elbow,
            0.026 * h * b,
            s.shirt,
            BodyPart::UpperArm,
        ));
        parts.push(cap(elbow, wrist, 0.022 * h * b, s.skin, BodyPart::LowerArm));
    }
    for side in [-1.0f64, 1.0] {
        let ph = w.phase + if side > 0.0 { PI } else { 0.0 };
        let hip_a = amp * 0.45 * ph.sin();
        let knee_a = amp * (0.1 + 0.6 * (ph + 1.2).sin().max(0.0));
        let hip = at(base, side, 0.05 * h * b, 0.0);
        let knee = add(hip, scale(dir(hip_a), 0.245 * h));
        let ankle = add(knee, scale(dir(hip_a - knee_a), 0.25 * h));
        parts.push(cap(
            hip,
            knee,
            0.042 * h * b,
            s.trousers,
            BodyPart::UpperLeg,
        ));
        parts.push(cap(
            knee,
            ankle,
            0.032 * h * b,
            s.trousers,
            BodyPart::LowerLeg,
        ));
    }
    std::array::from_fn(|i| parts[i])
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn capsule_hit_distance_matches_geometry() {
        let c = Capsule {
            a: [0.0, 5.0, 0.0],
            b: [0.0, 5.0, 2.0],
            r: 0.5,
            colour: [1.0; 3],
            part: BodyPart::Torso,
        };
        let t = c.hit([0.0, 0.0, 1.0], [0.0, 1.0, 0.0]).unwrap();
        assert!((t - 4.5).abs() < 1e-9);
        // Top cap: the sphere of radius 0.5 around (0, 5, 2).
        let t = c.hit([0.0, 5.0, 10.0], [0.0, 0.0, -1.0]).unwrap();
        assert!((t - 7.5).abs() < 1e-9);
        assert!(c.hit([0.6, 0.0, 1.0], [0.0, 1.0, 0.0]).is_none());
    }

    #[test]
    fn body_has_the_subjects_height_and_stands_on_the_floor() {
        for id in 1..=6 {
            let s = Subject::get(id);
            let w = Walker::standing(s, 0.0, 3.0, 0.0);
            let body = w.body(0.0);
            let top = body
                .iter()
                .map(|c| c.bounds().1[2])
                .fold(f64::MIN, f64::max);
            let bottom = body
                .iter()
                .map(|c| c.bounds().0[2])
                .fold(f64::MAX, f64::min);
            assert!(
                (top - s.height_m).abs() < 0.03 * s.height_m,
                "subject {id}: top {top}"
            );
            assert!(bottom.abs() < 0.03, "subject {id}: bottom {bottom}");
            let rcs: f64 = body.iter().map(|c| c.part.rcs_m2()).sum();
            assert!((0.1..=1.0).contains(&rcs));
        }
    }

    #[test]
    fn legs_swing_with_the_gait_and_feet_move_faster_than_the_body() {
        let s = Subject::get(1);
        let w = Walker::straight(s, 0.0, 2.0, 0.0, 1.2, 3.0);
        let mut max_shin = 0.0f64;
        for k in 0..50 {
            let v = w.part_velocities(0.5 + k as f64 * 0.02);
            max_shin = max_shin.max(norm(v[8]));
            // The torso moves with the body: 1.2 m/s forward, no sideways motion.
            assert!(
                (v[1][1] - 1.2).abs() < 0.15 && v[1][0].abs() < 1e-6,
                "{:?}",
                v[1]
            );
        }
        assert!(max_shin > 2.0, "shin peak speed {max_shin}");
    }

    #[test]
    fn random_walk_stays_in_the_walk_regions() {
        let world = crate::scene::build(crate::scene::Background::Aisles, 5);
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let anchor = |_t: f64| (0.0, 0.0, 0.0);
        let w = Walker::random(Subject::get(2), &world, &anchor, 30.0, &mut rng);
        let mut moved = 0.0;
        let mut last = w.state(0.0);
        for k in 0..1500 {
            let st = w.state(k as f64 * 0.02);
            assert!(
                world.walkable(st.x, st.y),
                "left the regions at {k}: {st:?}"
            );
            moved += (st.x - last.x).hypot(st.y - last.y);
            last = st;
        }
        assert!(moved > 10.0, "walked only {moved} m in 30 s");
    }
}
