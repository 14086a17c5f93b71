//! The walk of one acquisition, planned like a subject asked to "walk arbitrarily" near the drone:
//! wandering between waypoints of the scene's walk regions (crossing, coming close, turning) and,
//! every few seconds, an out-of-view episode — walking out of the camera's field of view (to the
//! side, behind the drone, behind an opaque wall), standing there a moment and coming back; in some
//! acquisitions the subject also enters late (nobody in view at the start).
//!
//! So that every acquisition of [`MIN_DURATION_S`] or more holds frames of both classes, a drawn
//! plan is checked against the camera geometry ([`WalkView`]) and redrawn (from the same RNG, so the
//! walk stays a pure function of the seed) until it spends at least [`MIN_HIDDEN_S`] certainly out
//! of view and [`MIN_SEEN_S`] clearly in view.

use std::collections::VecDeque;
use std::f64::consts::{PI, TAU};

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::person::{Subject, WalkState};
use crate::world::{Rect, World};

/// What the walk planner knows of the camera (implemented by [`crate::view::CameraView`]).
pub trait WalkView {
    /// Floor position `(x, y)` and yaw (0 = looking +y, positive turning left) of the drone at `t_s`.
    fn anchor(&self, t_s: f64) -> (f64, f64, f64);
    /// Half the horizontal field of view, radians.
    fn half_fov_rad(&self) -> f64;
    /// `true` when nothing inside the vertical cylinder of radius `radius_m` from the floor up to
    /// `top_m`, standing at `(x, y)`, can be seen by the camera at `t_s` (outside the field of view,
    /// behind the camera or wholly behind one opaque box). Conservative: `false` when unsure.
    fn hidden(&self, t_s: f64, x: f64, y: f64, radius_m: f64, top_m: f64) -> bool;
    /// `true` when a person of height `height_m` standing at `(x, y)` is clearly seen at `t_s`: two of
    /// head, chest and hips inside the image, near enough, with nothing in the way.
    fn seen(&self, t_s: f64, x: f64, y: f64, height_m: f64) -> bool;
}

/// Probability that an acquisition starts with the subject out of view (late entry).
pub const P_LATE_ENTRY: f64 = 0.25;
/// Seconds a late-entering subject stands out of view before walking in (half of them; the
/// others walk in from the start).
pub const LATE_WAIT_S: (f64, f64) = (0.2, 1.0);
/// Seconds in view between two out-of-view episodes (the first one: see `first_exit`).
pub const DWELL_S: (f64, f64) = (3.0, 8.0);
/// Seconds the subject stands still out of view in each episode.
pub const HOLD_S: (f64, f64) = (0.2, 1.5);
/// Acquisitions at least this long are planned to hold both classes.
pub const MIN_DURATION_S: f64 = 5.0;
/// Fewest seconds certainly out of view in a plan (the labels' target is 0.5 s absent).
pub const MIN_HIDDEN_S: f64 = 0.7;
/// Fewest seconds clearly in view in a plan (the labels' target is 1 s present).
pub const MIN_SEEN_S: f64 = 1.2;
/// Plans drawn at most; the best one is kept if none meets both minima.
const MAX_PLANS: usize = 32;
/// Walk samples per second.
pub(crate) const WALK_DT: f64 = 0.02;
/// Largest turn rate, rad/s.
const MAX_TURN_RPS: f64 = 2.5;
/// Largest change of speed, m/s².
const MAX_ACCEL: f64 = 2.0;
/// Distance kept from the walk regions' edges when choosing waypoints, metres.
const EDGE_M: f64 = 0.3;
/// Wandering waypoints and out-of-view spots are chosen at least this far (floor distance) from
/// the drone, metres: a subject within reach of the drone fills the frame (feet and head cut off),
/// and the paper's subjects walk mostly at mid range ahead of it.
const DRONE_CLEARANCE_M: f64 = 2.5;
/// Candidate waypoints drawn per out-of-view or into-view choice.
const CANDIDATES: usize = 64;
/// Radius around the subject of most out-of-view candidates, metres.
const LOCAL_M: f64 = 4.0;
/// A walk back into view heads for any goal in view no more than this much later than the
/// soonest one (so the subject also walks away down the view, not only to its near edge), s.
const GOAL_SLACK_S: f64 = 1.5;
/// The choice is uniform among this many of the nearest candidates (short episodes).
const NEAREST: usize = 4;

/// The 50 Hz floor states of a walk of `duration_s` seconds (plus one second of margin) of
/// `subject` through `world.walk`, seen by `view`.
pub(crate) fn plan(
    subject: &Subject,
    world: &World,
    view: &dyn WalkView,
    duration_s: f64,
    rng: &mut ChaCha8Rng,
) -> Vec<WalkState> {
    let mut best: Option<(f64, Vec<WalkState>)> = None;
    for _ in 0..MAX_PLANS {
        let samples = Walk::new(subject, world, view, duration_s, rng).run(duration_s + 1.0, rng);
        if duration_s < MIN_DURATION_S || world.walk.is_empty() {
            return samples;
        }
        let (hidden, seen) = visibility_time(&samples, subject, view, duration_s);
        let score = (hidden / MIN_HIDDEN_S).min(seen / MIN_SEEN_S);
        if score >= 1.0 {
            return samples;
        }
        if best.as_ref().is_none_or(|b| score > b.0) {
            best = Some((score, samples));
        }
    }
    best.map(|b| b.1).unwrap_or_default()
}

/// Seconds of `samples` (over `[0, duration_s)`) in which the subject is certainly out of view and
/// clearly in view, by `view`'s geometry.
pub fn visibility_time(
    samples: &[WalkState],
    subject: &Subject,
    view: &dyn WalkView,
    duration_s: f64,
) -> (f64, f64) {
    let (radius, top) = subject.envelope();
    let (mut hidden, mut seen) = (0.0, 0.0);
    // Every other sample (25 Hz) is fine enough for times of a second.
    let step = 2;
    for (i, s) in samples.iter().enumerate().step_by(step) {
        let t = i as f64 * WALK_DT;
        if t >= duration_s {
            break;
        }
        if view.hidden(t, s.x, s.y, radius, top) {
            hidden += step as f64 * WALK_DT;
        } else if view.seen(t, s.x, s.y, subject.height_m) {
            seen += step as f64 * WALK_DT;
        }
    }
    (hidden, seen)
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mode {
    /// Wandering in and around the view.
    Wander,
    /// On the way to an out-of-view spot.
    Leave,
    /// Standing out of view (or about to walk in).
    Hide,
    /// On the way back into view.
    Enter,
}

/// The state of one walk being drawn.
struct Walk<'a> {
    subject: &'a Subject,
    view: &'a dyn WalkView,
    world: &'a World,
    regions: &'a [Rect],
    /// The regions overlapping each region (itself included).
    neighbours: Vec<Vec<usize>>,
    /// Route nodes: the centre and corners (5 cm inside) of each overlap of two regions, with the
    /// two regions.
    junctions: Vec<((f64, f64), [usize; 2])>,
    radius: f64,
    top: f64,
    state: WalkState,
    leg_speed: f64,
    region: usize,
    queue: VecDeque<(f64, f64)>,
    pause: f64,
    hold: f64,
    mode: Mode,
    next_exit: f64,
    /// End of the acquisition, seconds.
    end: f64,
}

impl<'a> Walk<'a> {
    fn new(
        subject: &'a Subject,
        world: &'a World,
        view: &'a dyn WalkView,
        duration_s: f64,
        rng: &mut ChaCha8Rng,
    ) -> Self {
        let regions = &world.walk[..];
        let n = regions.len();
        let neighbours = (0..n)
            .map(|i| {
                (0..n)
                    .filter(|&j| regions[i].intersect(&regions[j]).is_some())
                    .collect()
            })
            .collect();
        let mut junctions = Vec::new();
        for i in 0..n {
            for j in i + 1..n {
                if let Some(o) = regions[i].intersect(&regions[j]) {
                    let (x0, x1) = (o.x0 + 0.05, o.x1 - 0.05);
                    let (y0, y1) = (o.y0 + 0.05, o.y1 - 0.05);
                    let c = ((o.x0 + o.x1) / 2.0, (o.y0 + o.y1) / 2.0);
                    for p in [c, (x0, y0), (x1, y0), (x0, y1), (x1, y1)] {
                        junctions.push((p, [i, j]));
                    }
                }
            }
        }
        let (radius, top) = subject.envelope();
        let mut w = Walk {
            subject,
            view,
            world,
            regions,
            neighbours,
            junctions,
            radius,
            top,
            state: WalkState {
                x: 0.0,
                y: 0.0,
                heading: rng.random_range(-PI..PI),
                phase: rng.random_range(0.0..TAU),
                speed: 0.0,
            },
            leg_speed: subject.speed_mps,
            region: 0,
            queue: VecDeque::new(),
            pause: 0.0,
            hold: 0.0,
            mode: Mode::Wander,
            next_exit: f64::INFINITY,
            end: duration_s,
        };
        if regions.is_empty() {
            return w;
        }
        let start = if rng.random_bool(P_LATE_ENTRY) {
            // Half the late entries walk in from the start, half stand out of view a moment.
            let walking = rng.random_bool(0.5);
            let wait = if walking {
                0.0
            } else {
                rng.random_range(LATE_WAIT_S.0..LATE_WAIT_S.1)
            };
            w.hidden_start(wait, rng).map(|(p, route, k, heading)| {
                w.mode = Mode::Enter;
                w.pause = wait;
                w.queue = route.into();
                w.state.heading = heading;
                if walking {
                    w.state.speed = w.leg_speed;
                }
                (p.0, p.1, k)
            })
        } else {
            None
        };
        let (x, y, region) = match start {
            Some(s) => s,
            None => {
                let (x, y) = w.view_point(0.0, rng).unwrap_or_else(|| {
                    let r = w.view_region(0.0).unwrap_or(0);
                    pick_point(&regions[r], view.anchor(0.0), rng, 0.8)
                });
                w.next_exit = first_exit(duration_s, rng);
                (x, y, w.region_of(x, y).unwrap_or(0))
            }
        };
        w.state.x = x;
        w.state.y = y;
        w.region = region;
        w
    }

    /// The region the camera looks into (4 m ahead of the drone) at `t`.
    fn view_region(&self, t: f64) -> Option<usize> {
        let (ax, ay, yaw) = self.view.anchor(t);
        self.region_of(ax - 4.0 * yaw.sin(), ay + 4.0 * yaw.cos())
    }

    fn region_of(&self, x: f64, y: f64) -> Option<usize> {
        self.regions.iter().position(|r| r.contains(x, y))
    }

    /// The shortest route from `from` to `to` (in region `to_region`) through the overlaps of the
    /// walk regions (straight legs, each inside one region): waypoints and length.
    fn route(
        &self,
        from: (f64, f64),
        to: (f64, f64),
        to_region: usize,
    ) -> Option<(Vec<(f64, f64)>, f64)> {
        // Nodes: 0 = start, 1 = goal, then the junctions, with the regions each lies in.
        let start: Vec<usize> = (0..self.regions.len())
            .filter(|&i| self.regions[i].contains(from.0, from.1))
            .collect();
        let goal = [to_region];
        let nodes: Vec<((f64, f64), &[usize])> = [(from, &start[..]), (to, &goal[..])]
            .into_iter()
            .chain(self.junctions.iter().map(|(p, r)| (*p, &r[..])))
            .collect();
        let share = |a: &[usize], b: &[usize]| a.iter().any(|r| b.contains(r));
        let mut dist = vec![f64::INFINITY; nodes.len()];
        let mut prev = vec![usize::MAX; nodes.len()];
        let mut done = vec![false; nodes.len()];
        dist[0] = 0.0;
        loop {
            let u = (0..nodes.len())
                .filter(|&k| !done[k] && dist[k].is_finite())
                .min_by(|&a, &b| dist[a].total_cmp(&dist[b]))?;
            if u == 1 {
                break;
            }
            done[u] = true;
            for v in 0..nodes.len() {
                if !done[v] && share(nodes[u].1, nodes[v].1) {
                    let (p, q) = (nodes[u].0, nodes[v].0);
                    let d = dist[u] + (p.0 - q.0).hypot(p.1 - q.1);
                    if d < dist[v] {
                        dist[v] = d;
                        prev[v] = u;
                    }
                }
            }
        }
        let mut chain = Vec::new();
        let mut k = 1;
        while k != 0 {
            chain.push(nodes[k].0);
            k = prev[k];
        }
        chain.reverse();
        // Pull the string: skip waypoints wherever a straight line stays walkable.
        let mut pts = Vec::with_capacity(chain.len());
        let (mut at, mut len, mut i) = (from, 0.0, 0);
        while i < chain.len() {
            let far = (i..chain.len())
                .rev()
                .find(|&j| self.straight(at, chain[j]))
                .unwrap_or(i);
            len += (chain[far].0 - at.0).hypot(chain[far].1 - at.1);
            at = chain[far];
            pts.push(at);
            i = far + 1;
        }
        Some((pts, len))
    }

    /// `true` when the segment `a`–`b` lies in the walk regions (checked every 5 cm).
    fn straight(&self, a: (f64, f64), b: (f64, f64)) -> bool {
        let n = ((b.0 - a.0).hypot(b.1 - a.1) / 0.05).ceil().max(1.0) as usize;
        (0..=n).all(|k| {
            let f = k as f64 / n as f64;
            self.world
                .walkable(a.0 + f * (b.0 - a.0), a.1 + f * (b.1 - a.1))
        })
    }

    /// Expected walking time over `len` metres (starting, turning, slowing down included).
    fn travel_s(&self, len: f64) -> f64 {
        len / (0.85 * self.leg_speed) + 0.5
    }

    /// A uniform point of a region drawn with probability proportional to its area.
    fn any_point(&self, rng: &mut ChaCha8Rng) -> ((f64, f64), usize) {
        let area =
            |r: &Rect| ((r.x1 - r.x0 - 2.0 * EDGE_M) * (r.y1 - r.y0 - 2.0 * EDGE_M)).max(1e-3);
        let total: f64 = self.regions.iter().map(area).sum();
        let mut u = rng.random_range(0.0..total);
        let mut k = 0;
        for (i, r) in self.regions.iter().enumerate() {
            k = i;
            u -= area(r);
            if u <= 0.0 {
                break;
            }
        }
        (pick_point(&self.regions[k], (0.0, 0.0, 0.0), rng, 0.0), k)
    }

    /// `true` when a subject standing at `p` from `t0` to `t1` is out of view and away from the
    /// drone all along (checked at both ends: the view changes slowly and monotonically).
    fn out_of_view(&self, p: (f64, f64), t0: f64, t1: f64) -> bool {
        [t0, t1].iter().all(|&t| {
            let (ax, ay, _) = self.view.anchor(t);
            (p.0 - ax).hypot(p.1 - ay) >= DRONE_CLEARANCE_M
                && self.view.hidden(t, p.0, p.1, self.radius, self.top)
        })
    }

    /// Picks one of the [`NEAREST`] lowest-scored of `cands` (score, item).
    fn nearest<T>(mut cands: Vec<(f64, T)>, rng: &mut ChaCha8Rng) -> Option<T> {
        if cands.is_empty() {
            return None;
        }
        cands.sort_by(|a, b| a.0.total_cmp(&b.0));
        let k = rng.random_range(0..cands.len().min(NEAREST));
        Some(cands.swap_remove(k).1)
    }

    /// Picks uniformly one of `cands` (score, item) scored within `slack` of the best.
    fn within<T>(mut cands: Vec<(f64, T)>, slack: f64, rng: &mut ChaCha8Rng) -> Option<T> {
        let best = cands.iter().map(|c| c.0).fold(f64::INFINITY, f64::min);
        cands.retain(|c| c.0 <= best + slack);
        if cands.is_empty() {
            return None;
        }
        let k = rng.random_range(0..cands.len());
        Some(cands.swap_remove(k).1)
    }

    /// An out-of-view spot to start from, out of view for the first `wait` seconds: one of those
    /// from which a walk into view then takes least time; with the route into view, the region it
    /// ends in and the heading of its first leg (the subject waits facing where they will walk).
    #[allow(clippy::type_complexity)]
    fn hidden_start(
        &self,
        wait: f64,
        rng: &mut ChaCha8Rng,
    ) -> Option<((f64, f64), Vec<(f64, f64)>, usize, f64)> {
        let h = self.subject.height_m;
        let goal = self.view_point(wait + 1.5, rng)?;
        let gk = self.region_of_inner(goal)?;
        let cands = (0..CANDIDATES)
            .filter_map(|i| {
                // Most just outside the view (a short walk in), some anywhere.
                let (p, _) = match i % 4 {
                    3 => self.any_point(rng),
                    2 => self.point_near(goal, rng)?,
                    _ => self.edge_point(0.0, rng)?,
                };
                if !self.out_of_view(p, 0.0, wait) {
                    return None;
                }
                let (pts, _) = self.route(p, goal, gk)?;
                let soon = self.first_along(p, &pts, wait, |t, x, y| self.view.seen(t, x, y, h))?;
                // Out of view long enough, then in view soon.
                let short = if wait + soon < MIN_HIDDEN_S + 0.3 {
                    1e3
                } else {
                    0.0
                };
                Some((soon + short + self.late(wait + soon, MIN_SEEN_S), (p, pts)))
            })
            .collect();
        let (p, pts) = Self::nearest(cands, rng)?;
        let first = pts.first().copied().unwrap_or(goal);
        Some((p, pts, gk, (first.1 - p.1).atan2(first.0 - p.0)))
    }

    /// A point just outside the field of view at `t`: 2.5–8 m out along one of its side edges, then
    /// 0.1–1.5 m beyond the subject's envelope sideways (where a subject steps out of view), if in a
    /// region.
    fn edge_point(&self, t: f64, rng: &mut ChaCha8Rng) -> Option<((f64, f64), usize)> {
        let (ax, ay, yaw) = self.view.anchor(t);
        let side = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
        let a = yaw + side * self.view.half_fov_rad();
        let d = rng.random_range(2.5..8.0);
        let out = rng.random_range(self.radius + 0.1..self.radius + 1.5);
        // Along the edge ray (−sin a, cos a), then along its outward normal.
        let p = (
            ax - d * a.sin() - side * out * a.cos(),
            ay + d * a.cos() - side * out * a.sin(),
        );
        self.region_of_inner(p).map(|k| (p, k))
    }

    /// A point within [`LOCAL_M`] of `c` inside a region (away from its edges), if one is drawn.
    fn point_near(&self, c: (f64, f64), rng: &mut ChaCha8Rng) -> Option<((f64, f64), usize)> {
        // Radius uniform, not area-uniform: denser near the subject, where the short episodes are.
        let d = rng.random_range(0.3..LOCAL_M);
        let a = rng.random_range(-PI..PI);
        let p = (c.0 + d * a.cos(), c.1 + d * a.sin());
        self.region_of_inner(p).map(|k| (p, k))
    }

    /// A route to an out-of-view spot, reached from `t` and staying out of view for `self.hold`:
    /// one of the best of candidates drawn around the subject (half), just outside the field of view
    /// and anywhere, by the time walked out of view before the spot, a rough time back into view
    /// and a quarter of the whole walk.
    fn route_out(&self, t: f64, rng: &mut ChaCha8Rng) -> Option<(Vec<(f64, f64)>, usize)> {
        let from = (self.state.x, self.state.y);
        let cands = (0..CANDIDATES)
            .filter_map(|i| {
                let (p, k) = match i % 4 {
                    3 => self.any_point(rng),
                    2 => self.edge_point(t + 1.5, rng)?,
                    _ => self.point_near(from, rng)?,
                };
                let (pts, len) = self.route(from, p, k)?;
                let t_arr = t + self.travel_s(len);
                if !self.out_of_view(p, t_arr, t_arr + self.hold) {
                    return None;
                }
                // Prefer spots reached soon after leaving the view (short episodes) and soon.
                let out = self.first_along(from, &pts, t, |t, x, y| {
                    self.view.hidden(t, x, y, self.radius, self.top)
                })?;
                let total = t_arr - t;
                let back = self.return_s(p, t_arr + self.hold);
                Some((
                    (total - out).max(0.0) + back + 0.25 * total + self.late(t + out, MIN_HIDDEN_S),
                    (pts, k),
                ))
            })
            .collect();
        Self::nearest(cands, rng)
    }

    /// A penalty for a change at `t` that leaves less than `need` seconds before the end: such
    /// choices are taken only when there are no others.
    fn late(&self, t: f64, need: f64) -> f64 {
        if t + need > self.end { 1e3 } else { 0.0 }
    }

    /// Rough seconds to walk from `p` back into view at `t`: to a point 2.5 m ahead of the drone,
    /// which moves on at its own speed (a flying drone has to be overtaken).
    fn return_s(&self, p: (f64, f64), t: f64) -> f64 {
        let (ax, ay, yaw) = self.view.anchor(t);
        let (bx, by, _) = self.view.anchor(t + 1.0);
        let fwd = (-yaw.sin(), yaw.cos());
        let drone_v = (bx - ax) * fwd.0 + (by - ay) * fwd.1;
        let (gx, gy) = (ax + 2.5 * fwd.0, ay + 2.5 * fwd.1);
        let d = (gx - p.0).hypot(gy - p.1).max(1e-6);
        let along = ((gx - p.0) * fwd.0 + (gy - p.1) * fwd.1) / d;
        let v = 0.85 * self.leg_speed;
        d / (v - drone_v * along).max(0.3 * v)
    }

    /// A point clearly in view at about `t` (3–7 m ahead of the drone, within ±25° of its axis).
    fn view_point(&self, t: f64, rng: &mut ChaCha8Rng) -> Option<(f64, f64)> {
        let (ax, ay, yaw) = self.view.anchor(t);
        (0..CANDIDATES).find_map(|_| {
            let d = rng.random_range(3.0..7.0);
            let a = yaw + rng.random_range(-0.44..0.44f64);
            let p = (ax - d * a.sin(), ay + d * a.cos());
            (self.inside(p) && self.view.seen(t, p.0, p.1, self.subject.height_m)).then_some(p)
        })
    }

    /// A route from the current spot to a point clearly in view on arrival: one of the candidates
    /// clearly in view on the way within [`GOAL_SLACK_S`] of the soonest.
    fn route_in(&self, t: f64, rng: &mut ChaCha8Rng) -> Option<(Vec<(f64, f64)>, usize)> {
        let from = (self.state.x, self.state.y);
        let h = self.subject.height_m;
        let cands = (0..CANDIDATES / 4)
            .filter_map(|_| {
                let guess = t + self.travel_s(4.0);
                let p = self.view_point(guess, rng)?;
                let k = self.region_of_inner(p)?;
                let (pts, len) = self.route(from, p, k)?;
                let t_arr = t + self.travel_s(len);
                if !self.view.seen(t_arr, p.0, p.1, h) {
                    return None;
                }
                let soon = self.first_along(from, &pts, t, |t, x, y| self.view.seen(t, x, y, h))?;
                Some((soon + self.late(t + soon, MIN_SEEN_S), (pts, k)))
            })
            .collect();
        Self::within(cands, GOAL_SLACK_S, rng)
    }

    /// A region holding `p` at least [`EDGE_M`] from its edges.
    fn region_of_inner(&self, p: (f64, f64)) -> Option<usize> {
        self.regions.iter().position(|r| {
            p.0 > r.x0 + EDGE_M && p.0 < r.x1 - EDGE_M && p.1 > r.y0 + EDGE_M && p.1 < r.y1 - EDGE_M
        })
    }

    fn inside(&self, p: (f64, f64)) -> bool {
        self.region_of_inner(p).is_some()
    }

    /// The next wandering waypoint(s): a point of the same or a neighbouring region (the one in
    /// view preferred), preferably (65 %) in the camera's view and not out of view on arrival (the
    /// out-of-view episodes are planned, not wandered into).
    fn wander(&mut self, t: f64, rng: &mut ChaCha8Rng) {
        let regions = self.regions;
        self.leg_speed = self.subject.speed_mps * rng.random_range(0.75..1.2);
        let from = (self.state.x, self.state.y);
        let mut pick = None;
        for _ in 0..8 {
            let next = if rng.random_bool(0.5) {
                self.region
            } else {
                let nb = &self.neighbours[self.region];
                match self.view_region(t) {
                    Some(v) if nb.contains(&v) && rng.random_bool(0.6) => v,
                    _ => nb[rng.random_range(0..nb.len())],
                }
            };
            let p = pick_point(&regions[next], self.view.anchor(t), rng, 0.65);
            let (pts, len) = self
                .route(from, p, next)
                .unwrap_or_else(|| (vec![p], (p.0 - from.0).hypot(p.1 - from.1)));
            let t_arr = t + self.travel_s(len);
            pick = Some((pts, next));
            let (ax, ay, _) = self.view.anchor(t_arr);
            if !self.view.hidden(t_arr, p.0, p.1, self.radius, self.top)
                && (p.0 - ax).hypot(p.1 - ay) >= DRONE_CLEARANCE_M
            {
                break;
            }
        }
        if let Some((pts, next)) = pick {
            self.queue = pts.into();
            self.region = next;
        }
    }

    /// Seconds from `t` until a walk from `from` along `pts` (at the expected pace, sampled every
    /// 0.2 m) first meets `pred(time, x, y)`; `None` if it never does.
    fn first_along(
        &self,
        from: (f64, f64),
        pts: &[(f64, f64)],
        t: f64,
        pred: impl Fn(f64, f64, f64) -> bool,
    ) -> Option<f64> {
        let v = 0.85 * self.leg_speed;
        let mut at = from;
        let mut s = 0.0;
        if pred(t, at.0, at.1) {
            return Some(0.0);
        }
        for &p in pts {
            let seg = (p.0 - at.0).hypot(p.1 - at.1);
            let n = (seg / 0.2).ceil().max(1.0) as usize;
            for k in 1..=n {
                let f = k as f64 / n as f64;
                let dt = 0.3 + (s + f * seg) / v;
                if pred(t + dt, at.0 + f * (p.0 - at.0), at.1 + f * (p.1 - at.1)) {
                    return Some(dt);
                }
            }
            s += seg;
            at = p;
        }
        None
    }

    /// Follows `route` from now on.
    fn follow(&mut self, route: Vec<(f64, f64)>, region: usize, rng: &mut ChaCha8Rng) {
        self.queue = route.into();
        self.region = region;
        self.leg_speed = self.subject.speed_mps * rng.random_range(0.85..1.15);
    }

    /// Runs the walk for `duration_s` seconds.
    fn run(mut self, duration_s: f64, rng: &mut ChaCha8Rng) -> Vec<WalkState> {
        let n = (duration_s / WALK_DT).ceil() as usize + 2;
        let mut samples = Vec::with_capacity(n);
        let stride = crate::person::stride_length(self.subject);
        for i in 0..n {
            let t = i as f64 * WALK_DT;
            samples.push(self.state);
            if self.regions.is_empty() {
                continue;
            }
            if self.mode == Mode::Wander && t >= self.next_exit {
                self.hold = rng.random_range(HOLD_S.0..HOLD_S.1);
                match self.route_out(t, rng) {
                    Some((route, k)) => {
                        self.follow(route, k, rng);
                        self.pause = 0.0;
                        self.mode = Mode::Leave;
                    }
                    // Nowhere to hide from here now: try again in a second.
                    None => self.next_exit = t + 1.0,
                }
            }
            if self.pause > 0.0 {
                self.pause -= WALK_DT;
                self.state.speed = (self.state.speed - MAX_ACCEL * WALK_DT).max(0.0);
            } else {
                if self.queue.is_empty() {
                    match self.mode {
                        Mode::Leave => {
                            self.mode = Mode::Hide;
                            self.pause = self.hold;
                        }
                        Mode::Hide => match self.route_in(t, rng) {
                            Some((route, k)) => {
                                self.follow(route, k, rng);
                                self.mode = Mode::Enter;
                            }
                            None => {
                                self.mode = Mode::Wander;
                                self.next_exit = t + rng.random_range(DWELL_S.0..DWELL_S.1);
                                self.wander(t, rng);
                            }
                        },
                        Mode::Enter => {
                            self.mode = Mode::Wander;
                            self.next_exit = t + rng.random_range(DWELL_S.0..DWELL_S.1);
                            self.wander(t, rng);
                        }
                        Mode::Wander => self.wander(t, rng),
                    }
                }
                if self.pause <= 0.0
                    && let Some(&target) = self.queue.front()
                {
                    self.step_towards(target, rng);
                }
            }
            let s = &mut self.state;
            s.phase = (s.phase + TAU * s.speed / stride * WALK_DT).rem_euclid(TAU);
        }
        samples
    }

    /// One 20 ms step towards `target` within the speed and turn limits.
    fn step_towards(&mut self, (tx, ty): (f64, f64), rng: &mut ChaCha8Rng) {
        let s = &mut self.state;
        let (dx, dy) = (tx - s.x, ty - s.y);
        let dist = dx.hypot(dy);
        if dist < 0.15 {
            self.queue.pop_front();
            if self.queue.is_empty() && self.mode == Mode::Wander && rng.random_bool(0.3) {
                self.pause = rng.random_range(0.5..2.0);
            }
            return;
        }
        let want = dy.atan2(dx);
        let err = wrap(want - s.heading);
        let max_turn = MAX_TURN_RPS * WALK_DT;
        s.heading = wrap(s.heading + err.clamp(-max_turn, max_turn));
        // Slow down to turn on the spot when the target is behind.
        let target_speed = if err.abs() > 1.0 {
            0.3 * self.leg_speed
        } else {
            self.leg_speed
        };
        s.speed += (target_speed - s.speed).clamp(-MAX_ACCEL * WALK_DT, MAX_ACCEL * WALK_DT);
        let step = (s.speed * WALK_DT).min(dist);
        // Along the heading; where that leaves the walk regions (a corner cut short), straight
        // for the target, else along one of the axes (along a region's edge), else not at all.
        let (ux, uy) = (dx / dist, dy / dist);
        let (hx, hy) = (s.heading.cos(), s.heading.sin());
        let moves = [(hx, hy), (ux, uy), (ux.signum(), 0.0), (0.0, uy.signum())];
        if let Some((mx, my)) = moves
            .into_iter()
            .find(|(mx, my)| self.world.walkable(s.x + step * mx, s.y + step * my))
        {
            s.x += step * mx;
            s.y += step * my;
        }
    }
}

/// When the first out-of-view episode starts if the subject is in view at the start: uniform from
/// 40 % of the shortest dwell to the longest, but at the latest 1.5 s before the end, so that a
/// short acquisition still sees the subject leave.
fn first_exit(duration_s: f64, rng: &mut ChaCha8Rng) -> f64 {
    let lo = 0.4 * DWELL_S.0;
    let hi = DWELL_S.1.min(duration_s - 1.5).max(lo + 0.1);
    rng.random_range(lo..hi)
}

/// `a` wrapped into [-π, π).
pub(crate) fn wrap(a: f64) -> f64 {
    (a + PI).rem_euclid(TAU) - PI
}

/// A point in `r` at least [`EDGE_M`] from its edges, with probability `p_view` inside the drone's
/// view wedge (±25°, 2.5–7 m ahead of `anchor` = (x, y, yaw)).
fn pick_point(r: &Rect, anchor: (f64, f64, f64), rng: &mut ChaCha8Rng, p_view: f64) -> (f64, f64) {
    let m = EDGE_M;
    let uniform = |rng: &mut ChaCha8Rng| {
        (
            rng.random_range(r.x0 + m..(r.x1 - m).max(r.x0 + m + 1e-6)),
            rng.random_range(r.y0 + m..(r.y1 - m).max(r.y0 + m + 1e-6)),
        )
    };
    if p_view > 0.0 && rng.random_bool(p_view) {
        let (ax, ay, yaw) = anchor;
        for _ in 0..30 {
            let d = rng.random_range(DRONE_CLEARANCE_M..7.0);
            let a = yaw + rng.random_range(-0.44..0.44f64);
            let (x, y) = (ax - d * a.sin(), ay + d * a.cos());
            if x > r.x0 + m && x < r.x1 - m && y > r.y0 + m && y < r.y1 - m {
                return (x, y);
            }
        }
    }
    uniform(rng)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::drone::{DroneTrajectory, FlightMode};
    use crate::scene::{self, Background};
    use crate::view::CameraView;
    use rand::SeedableRng;

    fn walks() -> Vec<(Background, FlightMode, Subject, Vec<WalkState>, World)> {
        let mut out = Vec::new();
        for (i, (bg, mode)) in [
            (Background::Aisles, FlightMode::Fly),
            (Background::AislesWall, FlightMode::Fly),
            (Background::ShelvesBenches, FlightMode::Fly),
            (Background::Benches, FlightMode::Hover),
            (Background::Gate, FlightMode::Hover),
        ]
        .into_iter()
        .enumerate()
        {
            for seed in 0..3u64 {
                let world = scene::build(bg, seed);
                let mut rng = ChaCha8Rng::seed_from_u64(seed * 10 + i as u64);
                let drone = DroneTrajectory::random(mode, &mut rng);
                let view = CameraView::new(&drone, &world, Default::default(), Default::default());
                let subject = Subject::varied(seed as u8 + 1, &mut rng);
                let duration = 5.0 + 3.0 * seed as f64;
                let samples = plan(&subject, &world, &view, duration, &mut rng);
                let (hidden, seen) = visibility_time(&samples, &subject, &view, duration);
                assert!(
                    hidden >= MIN_HIDDEN_S && seen >= MIN_SEEN_S,
                    "{bg:?} {mode:?} seed {seed}: {hidden} s out of view, {seen} s in view"
                );
                out.push((bg, mode, subject, samples, world));
            }
        }
        out
    }

    #[test]
    fn plans_leave_the_view_and_stay_a_physically_plausible_walk() {
        for (bg, mode, subject, s, world) in walks() {
            let max_v = subject.speed_mps * 1.2;
            assert!(
                s.iter().all(|p| world.walkable(p.x, p.y)),
                "{bg:?}: left the regions"
            );
            for p in s.windows(2) {
                let v = (p[1].x - p[0].x).hypot(p[1].y - p[0].y) / WALK_DT;
                // Speed within the leg's pace, speed changes within 2 m/s², turns within 2.5 rad/s.
                assert!(v <= max_v + 1e-9, "{bg:?} {mode:?}: {v} m/s");
                assert!((p[1].speed - p[0].speed).abs() <= MAX_ACCEL * WALK_DT + 1e-9);
                let turn = wrap(p[1].heading - p[0].heading).abs();
                assert!(turn <= MAX_TURN_RPS * WALK_DT + 1e-9, "{bg:?}: turn {turn}");
            }
        }
    }

    #[test]
    fn routes_run_inside_the_walk_regions() {
        let world = scene::build(Background::AislesGate, 2);
        let drone = DroneTrajectory::steady([0.0, 0.0, 1.5], 0.0, 0.0);
        let view = CameraView::new(&drone, &world, Default::default(), Default::default());
        let subject = Subject::get(1);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut w = Walk::new(&subject, &world, &view, 10.0, &mut rng);
        for _ in 0..200 {
            let ((x, y), _) = w.any_point(&mut rng);
            let (to, k) = w.any_point(&mut rng);
            w.state.x = x;
            w.state.y = y;
            let (pts, len) = w.route((x, y), to, k).expect("the regions are connected");
            assert_eq!(*pts.last().unwrap(), to);
            let mut at = (x, y);
            let mut sum = 0.0;
            for p in &pts {
                assert!(w.straight(at, *p), "leg {at:?} -> {p:?} leaves the regions");
                sum += (p.0 - at.0).hypot(p.1 - at.1);
                at = *p;
            }
            // No shorter than the straight line, and the length adds up.
            assert!((sum - len).abs() < 1e-9 && len + 1e-9 >= (to.0 - x).hypot(to.1 - y));
        }
    }
}
