//! The camera's view as the walk planner sees it: from the drone's trajectory, the camera model and
//! the scene, whether a person standing at a floor point is certainly out of the image (outside the
//! field of view, behind the camera, or wholly behind one opaque box such as a wall) or clearly in
//! it — geometry only, no rendering.

use uavsafe_sensors::camera::{Intrinsics, Mount};

use crate::drone::{DronePose, DroneTrajectory};
use crate::geom::{V3, norm, scale, sub};
use crate::walk::WalkView;
use crate::world::{Aabb, World};

/// Boxes at least this tall (and this wide along x or y) count as opaque walls that can hide a
/// whole person; racks, benches and boxes on shelves have gaps and do not.
const WALL_MIN_M: (f64, f64) = (2.5, 1.0);
/// Farthest distance at which a person counts as clearly seen (about 50 px tall at 8 m).
const SEEN_MAX_M: f64 = 8.0;
/// Margin from the image border for "clearly seen", pixels (a body part around a point this far
/// inside covers well over the labels' 50 pixels at 8 m).
const SEEN_MARGIN_PX: f64 = 8.0;

/// The camera of one acquisition for [`WalkView`].
#[derive(Debug, Clone)]
pub struct CameraView<'a> {
    drone: &'a DroneTrajectory,
    world: &'a World,
    intrinsics: Intrinsics,
    mount: Mount,
    walls: Vec<Aabb>,
}

impl<'a> CameraView<'a> {
    /// The camera `intrinsics`, mounted as `mount` on the drone flying `drone` through `world`.
    pub fn new(
        drone: &'a DroneTrajectory,
        world: &'a World,
        intrinsics: Intrinsics,
        mount: Mount,
    ) -> Self {
        let walls = world
            .boxes
            .iter()
            .map(|b| b.aabb)
            .filter(|a| {
                a.max[2] - a.min[2] >= WALL_MIN_M.0
                    && (a.max[0] - a.min[0]).max(a.max[1] - a.min[1]) >= WALL_MIN_M.1
            })
            .collect();
        CameraView {
            drone,
            world,
            intrinsics,
            mount,
            walls,
        }
    }

    fn to_camera(&self, pose: &DronePose, p: V3) -> V3 {
        self.mount.body_to_camera(pose.world_to_body(p))
    }
}

/// `true` when every segment from `c` to a point of the convex hull of `pts` crosses a vertical face
/// of `b` facing `c`: all points lie beyond the face's plane and their central projections from `c`
/// onto it fall inside the face (the projection of a convex set beyond the plane is the hull of its
/// vertices' projections, and the face is convex).
fn behind_box(c: V3, pts: &[V3], b: &Aabb) -> bool {
    (0..2).any(|a| {
        let (f, side) = if c[a] < b.min[a] {
            (b.min[a], 1.0)
        } else if c[a] > b.max[a] {
            (b.max[a], -1.0)
        } else {
            return false;
        };
        let o = 1 - a;
        pts.iter().all(|p| {
            if (p[a] - f) * side <= 0.0 {
                return false;
            }
            let s = (f - c[a]) / (p[a] - c[a]);
            let q = [c[o] + s * (p[o] - c[o]), c[2] + s * (p[2] - c[2])];
            q[0] >= b.min[o] && q[0] <= b.max[o] && q[1] >= b.min[2] && q[1] <= b.max[2]
        })
    })
}

/// `true` when the camera point `q` lies on the outer side of frustum plane `side` (0 behind the
/// camera, 1 left, 2 right, 3 top, 4 bottom of the image), or on it.
fn beyond(k: &Intrinsics, side: usize, q: &V3) -> bool {
    let (w, h) = (k.width as f64, k.height as f64);
    match side {
        0 => q[2] <= 0.0,
        1 => -k.fx * q[0] - k.cx * q[2] >= 0.0,
        2 => k.fx * q[0] - (w - k.cx) * q[2] >= 0.0,
        3 => -k.fy * q[1] - k.cy * q[2] >= 0.0,
        _ => k.fy * q[1] - (h - k.cy) * q[2] >= 0.0,
    }
}

impl WalkView for CameraView<'_> {
    fn anchor(&self, t_s: f64) -> (f64, f64, f64) {
        let p = self.drone.pose(t_s);
        (p.pos[0], p.pos[1], p.yaw())
    }

    fn half_fov_rad(&self) -> f64 {
        let k = &self.intrinsics;
        (k.cx.max(k.width as f64 - k.cx) / k.fx).atan()
    }

    fn hidden(&self, t_s: f64, x: f64, y: f64, radius_m: f64, top_m: f64) -> bool {
        let pose = self.drone.pose(t_s);
        // An octagonal prism around the cylinder holds the body; it is hidden when all its corners
        // lie beyond one side of the view frustum (its planes pass through the camera centre), or
        // behind one wall.
        let r = radius_m / (std::f64::consts::PI / 8.0).cos();
        let pts: [V3; 16] = std::array::from_fn(|i| {
            let a = (i % 8) as f64 * std::f64::consts::FRAC_PI_4;
            let z = if i < 8 { -0.05 } else { top_m + 0.05 };
            [x + r * a.cos(), y + r * a.sin(), z]
        });
        let q: [V3; 16] = std::array::from_fn(|i| self.to_camera(&pose, pts[i]));
        if (0..5).any(|side| q.iter().all(|q| beyond(&self.intrinsics, side, q))) {
            return true;
        }
        self.walls.iter().any(|b| behind_box(pose.pos, &pts, b))
    }

    fn seen(&self, t_s: f64, x: f64, y: f64, height_m: f64) -> bool {
        let pose = self.drone.pose(t_s);
        let k = &self.intrinsics;
        let o = pose.pos;
        let clear = [0.9, 0.7, 0.5].iter().filter(|&&f| {
            let p = [x, y, f * height_m];
            let dist = norm(sub(p, o));
            if dist > SEEN_MAX_M {
                return false;
            }
            let Some(uv) = k.project(self.to_camera(&pose, p)) else {
                return false;
            };
            let m = SEEN_MARGIN_PX;
            if uv[0] < m || uv[1] < m || uv[0] > k.width as f64 - m || uv[1] > k.height as f64 - m {
                return false;
            }
            let d = scale(sub(p, o), 1.0 / dist);
            let inv = [1.0 / d[0], 1.0 / d[1], 1.0 / d[2]];
            self.world
                .boxes
                .iter()
                .all(|b| b.aabb.hit(o, inv, 1e-4, dist).is_none())
        });
        clear.count() >= 2
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::drone::FlightMode;
    use crate::person::{Subject, WalkState, body_at};
    use crate::render::Renderer;
    use crate::scene::{self, Background};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Rendered person pixels of `s` standing (mid-stride) at `(x, y)` at `t`.
    fn pixels(
        view: &CameraView,
        r: &Renderer,
        s: &Subject,
        t: f64,
        x: f64,
        y: f64,
        ph: f64,
    ) -> usize {
        let body = body_at(
            s,
            WalkState {
                x,
                y,
                heading: ph,
                phase: ph,
                speed: 1.2,
            },
        );
        let mut mask = Vec::new();
        r.person_mask(view.world, &view.drone.pose(t), &body, &mut mask);
        mask.iter().filter(|&&m| m != 0).count()
    }

    #[test]
    fn hidden_is_never_claimed_for_a_person_the_renderer_shows() {
        // The renderer is the oracle: wherever the view claims "hidden", not one pixel of the
        // person may be visible. Gate (an opaque wall with a person-sized opening) and aisles
        // (racks with gaps), hovering and flying.
        let (k, m) = (Intrinsics::default(), Mount::default());
        let r = Renderer::new(k, m);
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let (mut claimed, mut by_wall, mut seen_ok, mut seen_n) = (0, 0, 0, 0);
        for (bg, mode) in [
            (Background::Gate, FlightMode::Hover),
            (Background::Gate, FlightMode::Fly),
            (Background::Aisles, FlightMode::Fly),
            (Background::Wall, FlightMode::Hover),
        ] {
            let world = scene::build(bg, 11);
            let drone = DroneTrajectory::random(mode, &mut rng);
            let view = CameraView::new(&drone, &world, k, m);
            for _ in 0..250 {
                let s = Subject::varied(rng.random_range(1..=6), &mut rng);
                let (radius, top) = s.envelope();
                let reg = world.walk[rng.random_range(0..world.walk.len())];
                let x = rng.random_range(reg.x0..reg.x1);
                let y = rng.random_range(reg.y0..reg.y1);
                let t = rng.random_range(0.0..15.0);
                let ph = rng.random_range(0.0..std::f64::consts::TAU);
                let n = pixels(&view, &r, &s, t, x, y, ph);
                if view.hidden(t, x, y, radius, top) {
                    claimed += 1;
                    assert_eq!(
                        n, 0,
                        "{bg:?} {mode:?}: hidden claimed with {n} px at ({x}, {y}), t {t}"
                    );
                    let pose = drone.pose(t);
                    let rr = radius / (std::f64::consts::PI / 8.0).cos();
                    let pts: Vec<V3> = (0..16)
                        .map(|i| {
                            let a = (i % 8) as f64 * std::f64::consts::FRAC_PI_4;
                            let z = if i < 8 { -0.05 } else { top + 0.05 };
                            [x + rr * a.cos(), y + rr * a.sin(), z]
                        })
                        .collect();
                    by_wall += view.walls.iter().any(|b| behind_box(pose.pos, &pts, b)) as usize;
                }
                if view.seen(t, x, y, s.height_m) {
                    seen_n += 1;
                    seen_ok += (n >= crate::labels::MIN_VISIBLE_PIXELS) as usize;
                }
            }
        }
        // Not vacuous: many claims, some of them by the gate's wall.
        assert!(
            claimed > 60 && by_wall > 3,
            "claimed {claimed}, by a wall {by_wall}"
        );
        // "Clearly seen" means a labelled person (racks' gaps may rarely fool the three rays).
        assert!(
            seen_n > 50 && seen_ok * 100 >= seen_n * 97,
            "{seen_ok}/{seen_n}"
        );
    }

    #[test]
    fn a_wall_hides_what_is_wholly_behind_it_only() {
        let c = [0.0, 0.0, 1.5];
        let wall = Aabb::new([-2.0, 5.0, 0.0], [2.0, 5.3, 3.0]);
        let person = |x: f64, y: f64| -> Vec<V3> {
            (0..16)
                .map(|i| {
                    let a = (i % 8) as f64 * std::f64::consts::FRAC_PI_4;
                    [
                        x + 0.4 * a.cos(),
                        y + 0.4 * a.sin(),
                        if i < 8 { 0.0 } else { 1.8 },
                    ]
                })
                .collect()
        };
        // Straight behind: every ray from the camera through the person crosses the wall's face.
        assert!(behind_box(c, &person(0.0, 7.0), &wall));
        // Far behind, still wholly in the wall's shadow (the camera is below its top).
        assert!(behind_box(c, &person(0.0, 20.0), &wall));
        // Behind a low wall (a bench's height) the head shows above it.
        let low = Aabb::new([-2.0, 5.0, 0.0], [2.0, 5.3, 1.0]);
        assert!(!behind_box(c, &person(0.0, 7.0), &low));
        // Past the wall's side edge: part of the body shows.
        assert!(!behind_box(c, &person(3.0, 7.0), &wall));
        // In front of the wall.
        assert!(!behind_box(c, &person(0.0, 4.0), &wall));
    }
}
