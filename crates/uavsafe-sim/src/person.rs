//! The walking person: six subjects (clothing colour, height, build, pace), varied per acquisition
//! (that day's clothes, shoes, pace), an articulated body of capsules (head, torso, upper/lower arms
//! and legs) swinging with the gait phase, and a walk through the scene's walk regions planned by
//! [`crate::walk`] (crossing, coming close, turning, leaving the view and coming back).

use std::f64::consts::{PI, TAU};

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::geom::{V3, add, dot, norm, scale, sub};
use crate::walk::{WALK_DT, WalkView, wrap};
use crate::world::World;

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

    /// Subject `id` (1–6) as they came to one acquisition: the same person (skin; height, build and
    /// pace near their own) in that day's shoes, clothes and mood. Height ± 5 cm (shoes, posture)
    /// within 1.50–1.98 m; build × 0.92–1.08 (clothing) within 0.80–1.25; pace × 0.85–1.15 within
    /// 0.75–1.5 m/s; shirt and trousers the subject's own colours with each channel × e^U(−0.2, 0.2)
    /// and the whole × e^U(−0.35, 0.35) (fading, a similar garment), or with probability 0.3 (shirt:
    /// a jacket or high-visibility vest) and 0.2 (trousers) a colour of [`JACKETS`] / [`TROUSERS`],
    /// jittered the same way; reflectances kept within 0.02–0.9 (a brighter draw scaled back to 0.9
    /// at its brightest channel).
    pub fn varied(id: u8, rng: &mut ChaCha8Rng) -> Subject {
        let base = Subject::get(id);
        let height_m = (base.height_m + rng.random_range(-0.05..0.05)).clamp(1.50, 1.98);
        let build = (base.build * rng.random_range(0.92..1.08)).clamp(0.80, 1.25);
        let speed_mps = (base.speed_mps * rng.random_range(0.85..1.15)).clamp(0.75, 1.5);
        let mut garment = |own: [f32; 3], others: &[[f32; 3]], p_other: f64| {
            let c = if rng.random_bool(p_other) {
                others[rng.random_range(0..others.len())]
            } else {
                own
            };
            let all = rng.random_range(-0.35..0.35f32).exp();
            let c = c.map(|v| v * all * rng.random_range(-0.2..0.2f32).exp());
            // Brighter than white cloth is scaled back (keeping the hue), darker than black clamped.
            let top = c.iter().fold(0.0f32, |a, &b| a.max(b));
            let k = if top > 0.9 { 0.9 / top } else { 1.0 };
            c.map(|v| (v * k).clamp(0.02, 0.9))
        };
        let shirt = garment(base.shirt, &JACKETS, 0.3);
        let trousers = garment(base.trousers, &TROUSERS, 0.2);
        Subject {
            height_m,
            build,
            speed_mps,
            shirt,
            trousers,
            ..base
        }
    }

    /// The vertical cylinder `(radius, top)` in metres, centred on the walker's floor position,
    /// that holds the whole body at every gait phase and speed (the bounding boxes of its capsules),
    /// for the walk planner's visibility checks.
    pub fn envelope(&self) -> (f64, f64) {
        let (mut r, mut top) = (0.0f64, 0.0f64);
        for k in 0..32 {
            for speed in [0.0, 0.6, 1.2] {
                let w = WalkState {
                    x: 0.0,
                    y: 0.0,
                    heading: 0.0,
                    phase: k as f64 * TAU / 32.0,
                    speed,
                };
                for c in body_at(self, w) {
                    let (lo, hi) = c.bounds();
                    let x = lo[0].abs().max(hi[0].abs());
                    let y = lo[1].abs().max(hi[1].abs());
                    r = r.max(x.hypot(y));
                    top = top.max(hi[2]);
                }
            }
        }
        // Margin for the phases between the samples.
        (r + 0.03, top + 0.03)
    }
}

/// Garments worn over a subject's own shirt in some acquisitions (linear reflectance): high-
/// visibility yellow and orange, navy, white, black, beige, grey, dark green, maroon, light blue.
pub const JACKETS: [[f32; 3]; 10] = [
    [0.70, 0.72, 0.06],
    [0.85, 0.30, 0.03],
    [0.04, 0.06, 0.20],
    [0.80, 0.80, 0.78],
    [0.04, 0.04, 0.04],
    [0.50, 0.42, 0.30],
    [0.30, 0.30, 0.30],
    [0.06, 0.20, 0.08],
    [0.30, 0.04, 0.06],
    [0.35, 0.50, 0.70],
];

/// Other trousers (linear reflectance): black, denim, grey, khaki.
pub const TROUSERS: [[f32; 3]; 4] = [
    [0.04, 0.04, 0.04],
    [0.08, 0.12, 0.25],
    [0.25, 0.25, 0.25],
    [0.40, 0.36, 0.24],
];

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

    /// A walk of `duration_s` seconds (states kept one second beyond) through `world.walk`, seen by
    /// the camera `view`: wandering between waypoints (crossing, coming close, turning) with
    /// out-of-view episodes and, in some acquisitions, a late entry; an acquisition of
    /// [`crate::walk::MIN_DURATION_S`] or more is planned to hold both classes (see [`crate::walk`]).
    pub fn random(
        subject: Subject,
        world: &World,
        view: &dyn WalkView,
        duration_s: f64,
        rng: &mut ChaCha8Rng,
    ) -> Self {
        let samples = crate::walk::plan(&subject, world, view, duration_s, rng);
        if samples.is_empty() {
            return Walker::standing(subject, 0.0, 0.0, 0.0);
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

/// Length of one gait cycle (two steps), metres.
pub(crate) fn stride_length(s: &Subject) -> f64 {
    0.8 * s.height_m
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
        let drone = crate::drone::DroneTrajectory::steady([0.0, 0.0, 1.5], 0.0, 0.0);
        let view =
            crate::view::CameraView::new(&drone, &world, Default::default(), Default::default());
        let w = Walker::random(Subject::get(2), &world, &view, 30.0, &mut rng);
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

    #[test]
    fn varied_subjects_stay_themselves_within_human_ranges() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for id in 1..=6u8 {
            let base = Subject::get(id);
            let draws: Vec<Subject> = (0..200).map(|_| Subject::varied(id, &mut rng)).collect();
            for s in &draws {
                assert_eq!((s.id, s.skin), (base.id, base.skin));
                // Adult heights; shoes and posture change a subject by a few centimetres only.
                assert!((1.50..=1.98).contains(&s.height_m));
                assert!((s.height_m - base.height_m).abs() <= 0.05 + 1e-12);
                assert!((0.8..=1.25).contains(&s.build));
                // Indoor walking speeds, 0.75–1.5 m/s.
                assert!((0.75..=1.5).contains(&s.speed_mps));
                for c in s.shirt.iter().chain(&s.trousers) {
                    assert!((0.02..=0.9).contains(c), "reflectance {c}");
                }
            }
            // Different clothes on different days: no two shirts alike, and most keep the
            // subject's own hue (a channel ratio near the base's), some are other garments.
            let hue = |c: [f32; 3]| [c[0] / c[1].max(1e-3), c[2] / c[1].max(1e-3)];
            let own = draws
                .iter()
                .filter(|s| {
                    let (a, b) = (hue(s.shirt), hue(base.shirt));
                    (0..2).all(|i| (a[i] / b[i]).ln().abs() <= 0.41)
                })
                .count();
            assert!(
                (110..=190).contains(&own),
                "subject {id}: {own} of 200 in own colours"
            );
            for (i, a) in draws.iter().enumerate() {
                for b in &draws[i + 1..] {
                    assert_ne!(a.shirt, b.shirt);
                }
            }
        }
    }

    #[test]
    fn envelope_holds_the_body_at_any_phase_and_speed() {
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        for _ in 0..300 {
            let s = Subject::varied(rng.random_range(1..=6), &mut rng);
            let (r, top) = s.envelope();
            let w = WalkState {
                x: 2.0,
                y: -1.0,
                heading: rng.random_range(-PI..PI),
                phase: rng.random_range(0.0..TAU),
                speed: rng.random_range(0.0..2.0),
            };
            for c in body_at(&s, w) {
                // Every point of a capsule lies within r of its axis ends' hull.
                for p in [c.a, c.b] {
                    assert!((p[0] - 2.0).hypot(p[1] + 1.0) + c.r <= r, "{s:?}");
                    assert!(p[2] + c.r <= top && p[2] - c.r >= -0.05);
                }
            }
        }
    }
}
