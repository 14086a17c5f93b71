//! The DVS pixel model, in the style of ESIM / v2e: each pixel compares its log intensity with the
//! level memorised at its last event and fires ON/OFF events when the difference crosses its own
//! threshold (nominal ± C with per-pixel Gaussian mismatch), with a refractory period, plus shot-noise
//! and leak events. Between two rendered images the log intensity is linearly interpolated in time,
//! so crossing times fall between render steps; events are emitted in time order.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal, Poisson};
use serde::{Deserialize, Serialize};
use uavsafe_sensors::Event;

use crate::lanes::{ln, with_avx2};

/// Parameters of the DVS model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DvsConfig {
    /// Nominal ON threshold, log-intensity units.
    pub threshold_on: f64,
    /// Nominal OFF threshold (positive number), log-intensity units.
    pub threshold_off: f64,
    /// Standard deviation of the per-pixel threshold mismatch, log units.
    pub threshold_sigma: f64,
    /// Refractory period after an event, microseconds; crossings inside it are lost.
    pub refractory_us: i64,
    /// Shot-noise event rate per pixel (both polarities together), Hz. The defaults (with the leak
    /// rate) put the isolated-event rate near the 0.012 ev/px/s of the real DAVIS346 capture in
    /// `shared/data/dvs` (see the `dvs_vs_real` example).
    pub shot_noise_hz: f64,
    /// Leak (spurious ON) event rate per pixel, Hz.
    pub leak_hz: f64,
    /// Offset added to the linear intensity before the logarithm (dark-current floor).
    pub log_eps: f64,
}

impl Default for DvsConfig {
    fn default() -> Self {
        DvsConfig {
            threshold_on: 0.2,
            threshold_off: 0.2,
            threshold_sigma: 0.03,
            refractory_us: 100,
            shot_noise_hz: 0.01,
            leak_hz: 0.003,
            log_eps: 0.005,
        }
    }
}

/// The state of a DVS pixel array.
#[derive(Debug, Clone)]
pub struct DvsSimulator {
    cfg: DvsConfig,
    width: usize,
    height: usize,
    c_on: Vec<f32>,
    c_off: Vec<f32>,
    reference: Vec<f32>,
    last_log: Vec<f32>,
    /// The log intensity of the image before the last, once [`DvsSimulator::step`] has swapped
    /// it with `last_log`'s new values.
    next_log: Vec<f32>,
    last_event_us: Vec<i64>,
    last_t_us: i64,
    started: bool,
    rng: ChaCha8Rng,
    /// The events of one step as sort keys: µs since the step's begin (high 32 bits), then the
    /// pixel and the polarity, so that one integer sort orders them by time, row, column.
    scratch: Vec<u64>,
}

/// Pixels looked at together for a threshold crossing.
const CHUNK: usize = 16;

/// The sort key of an event `dt_us` after a step's begin at pixel `i`.
#[inline]
fn event_key(dt_us: i64, i: u32, on: bool) -> u64 {
    ((dt_us as u64) << 32) | ((i as u64) << 1) | on as u64
}

impl DvsSimulator {
    /// A `width` × `height` array; `rng` draws the threshold mismatch now and the noise later.
    pub fn new(width: usize, height: usize, cfg: DvsConfig, mut rng: ChaCha8Rng) -> Self {
        let n = width * height;
        let sigma = cfg.threshold_sigma.max(0.0);
        let draw = |c: f64, rng: &mut ChaCha8Rng| -> Vec<f32> {
            match Normal::new(c, sigma) {
                Ok(d) if sigma > 0.0 => {
                    (0..n).map(|_| d.sample(rng).max(0.25 * c) as f32).collect()
                }
                _ => vec![c as f32; n],
            }
        };
        let c_on = draw(cfg.threshold_on, &mut rng);
        let c_off = draw(cfg.threshold_off, &mut rng);
        DvsSimulator {
            cfg,
            width,
            height,
            c_on,
            c_off,
            reference: vec![0.0; n],
            last_log: vec![0.0; n],
            next_log: vec![0.0; n],
            last_event_us: vec![i64::MIN / 2; n],
            last_t_us: 0,
            started: false,
            rng,
            scratch: Vec::new(),
        }
    }

    /// The configuration.
    pub fn config(&self) -> &DvsConfig {
        &self.cfg
    }

    /// Feeds the linear intensity image `intensity` (row-major, `width × height`) seen at `t_us` and
    /// appends the events since the previous image to `out`, sorted by time (then row, column). The
    /// first call only initialises the memorised levels. Steps are shorter than 2³² µs (71 minutes).
    pub fn step(&mut self, t_us: i64, intensity: &[f32], out: &mut Vec<Event>) {
        assert_eq!(intensity.len(), self.width * self.height, "image size");
        let eps = self.cfg.log_eps as f32;
        if !self.started {
            log_intensity_into(intensity, eps, &mut self.reference);
            self.last_log.copy_from_slice(&self.reference);
            self.last_t_us = t_us;
            self.started = true;
            return;
        }
        let t0 = self.last_t_us;
        let dt = (t_us - t0) as f32;
        if dt <= 0.0 {
            return;
        }
        assert!(
            t_us - t0 <= u32::MAX as i64,
            "a DVS step of 71 minutes or more"
        );
        let refr = self.cfg.refractory_us;
        let ev = &mut self.scratch;
        ev.clear();
        // The new log intensities in lanes, then the pixels whose level crossed a threshold,
        // looked for in lanes too: most of an image's pixels have not.
        log_intensity_into(intensity, eps, &mut self.next_log);
        std::mem::swap(&mut self.last_log, &mut self.next_log);
        let levels = Levels {
            before: &self.next_log,
            now: &self.last_log,
            c_on: &self.c_on,
            c_off: &self.c_off,
        };
        let step = Step {
            t0,
            dt,
            refractory_us: refr,
        };
        crossings(
            levels,
            &mut self.reference,
            &mut self.last_event_us,
            step,
            ev,
        );
        // Noise: Poisson numbers of shot-noise (either polarity) and leak (ON) events over the
        // whole array, at uniformly drawn pixels and times. They do not move the memorised level.
        let n = (self.width * self.height) as f64;
        let span = (t_us - t0) as f64 * 1e-6;
        for (rate, leak) in [(self.cfg.shot_noise_hz, false), (self.cfg.leak_hz, true)] {
            let mean = rate * n * span;
            if mean <= 0.0 {
                continue;
            }
            let k = Poisson::new(mean)
                .map(|p| p.sample(&mut self.rng) as u64)
                .unwrap_or(0);
            for _ in 0..k {
                let i = self.rng.random_range(0..self.width * self.height);
                let t = self.rng.random_range(t0 + 1..=t_us);
                let on = leak || self.rng.random_bool(0.5);
                if t - self.last_event_us[i] >= refr {
                    self.last_event_us[i] = self.last_event_us[i].max(t);
                    ev.push(event_key(t - t0, i as u32, on));
                }
            }
        }
        ev.sort_unstable();
        let w = self.width as u32;
        out.extend(ev.iter().map(|&k| {
            let i = (k as u32) >> 1;
            Event {
                t_us: t0 + (k >> 32) as i64,
                x: (i % w) as u16,
                y: (i / w) as u16,
                on: k & 1 != 0,
            }
        }));
        self.last_t_us = t_us;
    }
}

/// One step's begin (µs), length (µs) and the refractory period (µs).
#[derive(Clone, Copy)]
struct Step {
    t0: i64,
    dt: f32,
    refractory_us: i64,
}

/// One step's log intensities per pixel, before and now, and the pixels' ON and OFF thresholds.
struct Levels<'a> {
    before: &'a [f32],
    now: &'a [f32],
    c_on: &'a [f32],
    c_off: &'a [f32],
}

with_avx2! {
    /// The threshold crossings of one `step` (see [`DvsSimulator::step`]) as sort keys into
    /// `ev`, moving each pixel's `reference` level and `last_event_us`.
    fn crossings(
        lv: Levels<'_>,
        reference: &mut [f32],
        last_event_us: &mut [i64],
        step: Step,
        ev: &mut Vec<u64>,
    ) = crossings_generic;
}

/// See [`crossings`].
#[inline(always)]
fn crossings_generic(
    lv: Levels<'_>,
    reference: &mut [f32],
    last_event_us: &mut [i64],
    step: Step,
    ev: &mut Vec<u64>,
) {
    let (t0, dt, refr) = (step.t0, step.dt, step.refractory_us);
    let quiet = |l1: f32, r: f32, on: f32, off: f32| (l1 - r < on) & (r - l1 < off);
    let n = lv.now.len();
    for chunk in (0..n).step_by(CHUNK) {
        let pixels = chunk..(chunk + CHUNK).min(n);
        let lanes = lv.now[pixels.clone()]
            .iter()
            .zip(&reference[pixels.clone()])
            .zip(
                lv.c_on[pixels.clone()]
                    .iter()
                    .zip(&lv.c_off[pixels.clone()]),
            );
        if lanes.fold(true, |q, ((&l1, &r), (&on, &off))| {
            q & quiet(l1, r, on, off)
        }) {
            continue;
        }
        for i in pixels {
            let (l0, l1) = (lv.before[i], lv.now[i]);
            let mut r = reference[i];
            if quiet(l1, r, lv.c_on[i], lv.c_off[i]) {
                continue;
            }
            let slope = l1 - l0;
            if slope > 0.0 {
                let c = lv.c_on[i];
                while l1 - r >= c {
                    r += c;
                    let t = t0 + (((r - l0) / slope).clamp(0.0, 1.0) * dt).round() as i64;
                    if t - last_event_us[i] >= refr {
                        last_event_us[i] = t;
                        ev.push(event_key(t - t0, i as u32, true));
                    }
                }
            } else if slope < 0.0 {
                let c = lv.c_off[i];
                while r - l1 >= c {
                    r -= c;
                    let t = t0 + (((r - l0) / slope).clamp(0.0, 1.0) * dt).round() as i64;
                    if t - last_event_us[i] >= refr {
                        last_event_us[i] = t;
                        ev.push(event_key(t - t0, i as u32, false));
                    }
                }
            }
            reference[i] = r;
        }
    }
}

with_avx2! {
    /// `ln(max(v, 0) + eps)` of every pixel into `out`, in lanes ([`crate::lanes::ln`]), the same
    /// on every CPU.
    fn log_intensity_into(intensity: &[f32], eps: f32, out: &mut [f32]) = log_intensity_generic;
}

#[inline(always)]
fn log_intensity_generic(intensity: &[f32], eps: f32, out: &mut [f32]) {
    for (o, &v) in out.iter_mut().zip(intensity) {
        *o = ln(v.max(0.0) + eps);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn quiet() -> DvsConfig {
        DvsConfig {
            threshold_sigma: 0.0,
            shot_noise_hz: 0.0,
            leak_hz: 0.0,
            refractory_us: 0,
            ..DvsConfig::default()
        }
    }

    #[test]
    fn log_intensities_in_lanes_are_those_of_one_pixel() {
        // The lanes and one pixel at a time agree to the bit.
        let v: Vec<f32> = (0..1000).map(|i| i as f32 * 0.0013 - 0.1).collect();
        let mut a = vec![0.0; v.len()];
        log_intensity_into(&v, 0.005, &mut a);
        for (a, &v) in a.iter().zip(&v) {
            assert_eq!(a.to_bits(), ln(v.max(0.0) + 0.005).to_bits());
        }
    }

    #[test]
    fn the_avx2_crossings_are_those_of_the_generic_build() {
        // 1 001 pixels of random levels and thresholds, some quiet, some crossing several
        // times up or down, with a refractory period: the dispatched build (AVX2 where the CPU
        // has it) and the generic one give the same events, levels and times to the bit.
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let n = 1001;
        let mut draw =
            |lo: f32, hi: f32| -> Vec<f32> { (0..n).map(|_| rng.random_range(lo..hi)).collect() };
        let (before, now) = (draw(-5.0, 0.0), draw(-5.0, 0.0));
        let (c_on, c_off) = (draw(0.1, 0.4), draw(0.1, 0.4));
        let reference: Vec<f32> = before
            .iter()
            .zip(draw(-0.05, 0.05))
            .map(|(b, d)| b + d)
            .collect();
        let last: Vec<i64> = (0..n as i64).map(|i| 990 + i % 30).collect();
        type Crossings = fn(Levels<'_>, &mut [f32], &mut [i64], Step, &mut Vec<u64>);
        let run = |f: Crossings| {
            let (mut r, mut l, mut ev) = (reference.clone(), last.clone(), Vec::new());
            let lv = Levels {
                before: &before,
                now: &now,
                c_on: &c_on,
                c_off: &c_off,
            };
            let step = Step {
                t0: 1000,
                dt: 833.0,
                refractory_us: 20,
            };
            f(lv, &mut r, &mut l, step, &mut ev);
            (r.iter().map(|x| x.to_bits()).collect::<Vec<_>>(), l, ev)
        };
        let (a, b) = (run(crossings), run(crossings_generic));
        assert!(a.2.len() > 2 * n, "{} events", a.2.len());
        assert_eq!(a, b);
    }

    #[test]
    fn a_ramp_fires_delta_log_over_c_events_at_the_interpolated_times() {
        let mut d = DvsSimulator::new(1, 1, quiet(), ChaCha8Rng::seed_from_u64(1));
        let mut ev = Vec::new();
        d.step(0, &[0.1 - 0.005], &mut ev);
        // ln(I + eps) rises by 1.02 over 1000 µs: 5 ON events, one per 0.2 / 1.02 ms.
        let i1 = 0.1 * 1.02f32.exp() - 0.005;
        d.step(1000, &[i1], &mut ev);
        assert_eq!(ev.len(), 5);
        for (k, e) in ev.iter().enumerate() {
            assert!(e.on);
            let expected = 200.0 / 1.02 * (k as f64 + 1.0);
            assert!((e.t_us as f64 - expected).abs() <= 1.0, "{ev:?}");
        }
        // Going back down fires 5 OFF events.
        ev.clear();
        d.step(2000, &[0.1 - 0.005], &mut ev);
        assert_eq!(ev.iter().filter(|e| !e.on).count(), 5);
    }

    #[test]
    fn every_pixel_that_crosses_fires_wherever_it_sits_among_quiet_ones() {
        // 37 × 3 pixels (not a whole number of the lanes' chunks), a few brightened by e^0.5 or
        // dimmed by e^-0.7 in one step, at a chunk's first and last pixel and in the last, short
        // chunk: each fires floor(|Δ ln| / 0.2) events of its sign, the rest none, in time order
        // (then row, column).
        let (w, h) = (37, 3);
        let mut d = DvsSimulator::new(w, h, quiet(), ChaCha8Rng::seed_from_u64(2));
        let base = vec![0.2f32; w * h];
        let mut ev = Vec::new();
        d.step(0, &base, &mut ev);
        let up = [0, 15, 16, 47, 108];
        let down = [31, 64, 110];
        let mut next = base.clone();
        for &i in &up {
            next[i] = (0.2 + 0.005) * 0.5f32.exp() - 0.005;
        }
        for &i in &down {
            next[i] = (0.2 + 0.005) * (-0.7f32).exp() - 0.005;
        }
        d.step(1000, &next, &mut ev);
        for i in 0..w * h {
            let (x, y) = ((i % w) as u16, (i / w) as u16);
            let mine: Vec<_> = ev.iter().filter(|e| (e.x, e.y) == (x, y)).collect();
            let (n, on) = match (up.contains(&i), down.contains(&i)) {
                (true, _) => (2, true),
                (_, true) => (3, false),
                _ => (0, true),
            };
            assert_eq!(mine.len(), n, "pixel {i}: {mine:?}");
            assert!(mine.iter().all(|e| e.on == on), "pixel {i}: {mine:?}");
        }
        assert!(
            ev.windows(2)
                .all(|p| (p[0].t_us, p[0].y, p[0].x) <= (p[1].t_us, p[1].y, p[1].x))
        );
    }

    #[test]
    fn refractory_period_drops_events_that_come_too_fast() {
        let cfg = DvsConfig {
            refractory_us: 500,
            ..quiet()
        };
        let mut d = DvsSimulator::new(1, 1, cfg, ChaCha8Rng::seed_from_u64(1));
        let mut ev = Vec::new();
        d.step(0, &[0.1], &mut ev);
        d.step(1000, &[0.1 * 2.0f32.exp()], &mut ev);
        // 10 crossings at 100 µs spacing, one every 500 µs passes.
        assert!(ev.len() == 2 || ev.len() == 3, "{}", ev.len());
    }
}
