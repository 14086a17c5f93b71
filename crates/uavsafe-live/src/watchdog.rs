//! The live watchdog: the replay's clock, the timing checks of every sensor stream, and the
//! deadline of the next output, so that the detector answers once per expected APS frame period
//! whether or not an APS frame arrives.
//!
//! The clock is driven by [`LiveItem::Tick`](crate::replay::LiveItem::Tick) (a live system's wall
//! clock on the sensors' time base, or the replay's own ticks, one per APS frame period, that
//! [`LiveStream`](crate::replay::LiveStream) interleaves) and by every accepted sensor item. Rules
//! (thresholds in [`HealthConfig`]):
//!
//! | rule | threshold | why |
//! |---|---|---|
//! | time runs backwards | an item older than the previous item of its own stream (equal is fine) | each sensor stamps its items from one monotonic counter; an older stamp is a clock reset or a corrupted item. The item is dropped (fed to neither the tensor nor the silence timers) and a [`FaultKind::Backwards`] flag goes out with the next output |
//! | sensor ahead | an item more than [`HealthConfig::max_lead_periods`] = 1.5 APS periods (50 ms) ahead of the clock | the replay's clock ticks every APS period, so an in-order item is less than one period ahead of it; a live sensor never stamps a time the wall clock has not reached. Dropped and flagged [`FaultKind::Ahead`]; a gap is only ever measured from an accepted, not-future stamp, so a sensor ahead cannot hide its silence |
//! | output deadline | no APS frame for [`HealthConfig::aps_max_gap_periods`] = 1.5 APS periods after the last one (from the clock's start before the first one), then every period | DESIGN §6: one output per RGB frame at 30 FPS; 1.5 periods is the radar's staleness rule applied to the APS. At each missed deadline the replay emits a degraded output (RGB zeroed), so a stopped APS stream gives reports and faults, not silence |
//!
//! Without ticks (a source that gives none) the clock is the latest accepted item. An item
//! beyond the lead is then held as a candidate; when a second *device* (the DAVIS for frames,
//! events and sync pulses; the radar's UART; the altimeter) also jumps to within the lead of it,
//! every sensor jumped together (an outage of all of them) and the clock follows; one device alone
//! stays flagged as ahead.

use std::collections::BTreeMap;

use uavsafe_sensors::Event;

use crate::health::{Fault, FaultKind, HealthConfig, Modality};

/// A timestamped sensor stream, as the watchdog tracks it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Stream {
    /// APS frames.
    Frames,
    /// DVS events.
    Events,
    /// The radar's frame-start pulses on the camera's sync input (DAVIS clock).
    RadarSync,
    /// Radar detections (the radar's UART log).
    Detections,
    /// Altimeter readings.
    Altimeter,
}

impl Stream {
    const ALL: [Stream; 5] = [
        Stream::Frames,
        Stream::Events,
        Stream::RadarSync,
        Stream::Detections,
        Stream::Altimeter,
    ];

    /// The modality whose health the stream's timing tells.
    pub fn modality(self) -> Modality {
        match self {
            Stream::Frames => Modality::Rgb,
            Stream::Events => Modality::Dvs,
            Stream::RadarSync | Stream::Detections => Modality::Radar,
            Stream::Altimeter => Modality::Altimeter,
        }
    }

    /// The device whose clock stamps the stream (0: DAVIS, 1: radar UART, 2: altimeter).
    fn device(self) -> u8 {
        match self {
            Stream::Frames | Stream::Events | Stream::RadarSync => 0,
            Stream::Detections => 1,
            Stream::Altimeter => 2,
        }
    }

    fn name(self) -> &'static str {
        match self {
            Stream::Frames => "APS frame",
            Stream::Events => "DVS event",
            Stream::RadarSync => "radar frame-start pulse",
            Stream::Detections => "radar detection",
            Stream::Altimeter => "altimeter reading",
        }
    }
}

/// What the watchdog says about one item's timestamp.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// In order and not in the future: use it.
    Accept,
    /// Older than its stream's previous item: dropped.
    Backwards,
    /// Too far ahead of the clock: dropped.
    Ahead,
}

/// The watchdog's state: clock, last accepted stamp per stream, the output deadline and the
/// timing flags not yet reported.
#[derive(Debug, Clone)]
pub struct Watchdog {
    period_us: f64,
    gap_us: i64,
    lead_us: i64,
    start_us: Option<i64>,
    now_us: Option<i64>,
    ticked: bool,
    last: [Option<i64>; 5],
    /// Tick-less mode: the latest rejected-as-ahead stamp per stream (re-sync candidates).
    ahead: [Option<i64>; 5],
    last_frame_us: Option<i64>,
    missed: u32,
    pending: BTreeMap<(Modality, FaultKind), Fault>,
    rejected: u64,
}

impl Watchdog {
    /// A watchdog with `cfg`'s APS rate, gap and lead.
    pub fn new(cfg: &HealthConfig) -> Self {
        let period_us = 1e6 / cfg.aps_rate_hz;
        Watchdog {
            period_us,
            gap_us: (cfg.aps_max_gap_periods * period_us).round() as i64,
            lead_us: (cfg.max_lead_periods * period_us).round() as i64,
            start_us: None,
            now_us: None,
            ticked: false,
            last: [None; 5],
            ahead: [None; 5],
            last_frame_us: None,
            missed: 0,
            pending: BTreeMap::new(),
            rejected: 0,
        }
    }

    /// The expected APS frame period, µs.
    pub fn period_us(&self) -> f64 {
        self.period_us
    }

    /// The clock's first reading (start-up), if any.
    pub fn start_us(&self) -> Option<i64> {
        self.start_us
    }

    /// The clock, if it has started.
    pub fn now_us(&self) -> Option<i64> {
        self.now_us
    }

    /// Items dropped so far for their timing (backwards or ahead).
    pub fn rejected(&self) -> u64 {
        self.rejected
    }

    /// The time of the last accepted APS frame.
    pub fn last_frame_us(&self) -> Option<i64> {
        self.last_frame_us
    }

    fn advance(&mut self, t: i64) {
        if self.start_us.is_none() {
            self.start_us = Some(t);
        }
        self.now_us = Some(self.now_us.map_or(t, |n| n.max(t)));
    }

    /// The clock reads `t_us` (a tick). A tick older than the clock is ignored: the clock never
    /// runs backwards, and the items themselves are checked against their own streams.
    pub fn tick(&mut self, t_us: i64) {
        self.ticked = true;
        self.advance(t_us);
    }

    /// Checks an item of `stream` stamped `t_us`; an accepted item moves the clock and its
    /// stream's last stamp, a rejected one leaves a flag for the next output.
    pub fn check(&mut self, stream: Stream, t_us: i64) -> Verdict {
        let v = self.verdict(stream, t_us);
        match v {
            Verdict::Accept => {
                self.last[stream as usize] = Some(t_us);
                self.advance(t_us);
            }
            Verdict::Backwards => {
                let last = self.last[stream as usize].unwrap_or(t_us);
                self.flag(
                    stream,
                    FaultKind::Backwards,
                    format!(
                        "{} stamped t_us = {t_us}, {:.1} ms before the previous one ({last}): its \
                         clock ran backwards; dropped",
                        stream.name(),
                        (last - t_us) as f64 * 1e-3
                    ),
                );
            }
            Verdict::Ahead => {
                let now = self.now_us.unwrap_or(t_us);
                self.flag(
                    stream,
                    FaultKind::Ahead,
                    format!(
                        "{} stamped t_us = {t_us}, {:.1} ms ahead of the clock ({now}; at most \
                         {:.1} ms expected): dropped",
                        stream.name(),
                        (t_us - now) as f64 * 1e-3,
                        self.lead_us as f64 * 1e-3
                    ),
                );
            }
        }
        v
    }

    fn verdict(&mut self, stream: Stream, t: i64) -> Verdict {
        if self.last[stream as usize].is_some_and(|l| t < l) {
            return Verdict::Backwards;
        }
        let Some(now) = self.now_us else {
            return Verdict::Accept;
        };
        if t.saturating_sub(now) <= self.lead_us {
            return Verdict::Accept;
        }
        if !self.ticked {
            // Tick-less: a jump that another device confirms is the clock's, not one sensor's.
            let lead = self.lead_us;
            let confirmed = Stream::ALL
                .iter()
                .filter(|s| s.device() != stream.device())
                .filter_map(|s| self.ahead[*s as usize])
                .filter(|&o| o.abs_diff(t) <= lead as u64)
                .min();
            if let Some(o) = confirmed {
                self.now_us = Some(o.min(t));
                self.ahead = [None; 5];
                self.pending.retain(|(_, k), _| *k != FaultKind::Ahead);
                return Verdict::Accept;
            }
            self.ahead[stream as usize] = Some(t);
        }
        Verdict::Ahead
    }

    /// Keeps the events of `events` that are in order and not ahead of the clock (flagging the
    /// rest); the kept ones move the clock and the stream's last stamp.
    pub fn filter_events(&mut self, events: &mut Vec<Event>) {
        if self.accepts_all(events) {
            if let (Some(first), Some(last)) = (events.first(), events.last()) {
                self.last[Stream::Events as usize] = Some(last.t_us);
                self.advance(first.t_us);
                self.advance(last.t_us);
            }
            return;
        }
        self.filter_events_one_by_one(events);
    }

    /// Whether [`Watchdog::filter_events`] would keep every event of `events`: in order, none
    /// before the stream's last stamp, the first within the lead of the clock and each within
    /// the lead of the one before it, which the clock has reached by then. A DVS packet almost
    /// always is, and then no event needs a verdict of its own.
    fn accepts_all(&self, events: &[Event]) -> bool {
        let Some(first) = events.first() else {
            return true;
        };
        let lead = self.lead_us;
        self.last[Stream::Events as usize].is_none_or(|l| first.t_us >= l)
            && self
                .now_us
                .is_none_or(|n| first.t_us.saturating_sub(n) <= lead)
            && events
                .windows(2)
                .all(|w| w[1].t_us >= w[0].t_us && w[1].t_us.saturating_sub(w[0].t_us) <= lead)
    }

    /// [`Watchdog::filter_events`], a verdict per event.
    fn filter_events_one_by_one(&mut self, events: &mut Vec<Event>) {
        let mut back = 0usize;
        let mut ahead = 0usize;
        events.retain(|e| match self.verdict(Stream::Events, e.t_us) {
            Verdict::Accept => {
                self.last[Stream::Events as usize] = Some(e.t_us);
                self.advance(e.t_us);
                true
            }
            Verdict::Backwards => {
                back += 1;
                false
            }
            Verdict::Ahead => {
                ahead += 1;
                false
            }
        });
        let now = self.now_us.unwrap_or(0);
        let last = self.last[Stream::Events as usize].unwrap_or(now);
        if back > 0 {
            self.flag(
                Stream::Events,
                FaultKind::Backwards,
                format!(
                    "{back} DVS event(s) stamped before the previous event ({last}): the clock ran \
                     backwards; dropped"
                ),
            );
        }
        if ahead > 0 {
            self.flag(
                Stream::Events,
                FaultKind::Ahead,
                format!(
                    "{ahead} DVS event(s) more than {:.1} ms ahead of the clock ({now}): dropped",
                    self.lead_us as f64 * 1e-3
                ),
            );
        }
    }

    fn flag(&mut self, stream: Stream, kind: FaultKind, reason: String) {
        self.rejected += 1;
        let modality = stream.modality();
        self.pending.insert(
            (modality, kind),
            Fault {
                modality,
                kind,
                reason,
            },
        );
    }

    /// When the next output is due if no APS frame comes first: 1.5 periods after the last
    /// frame (or after start-up), then one period later for each output already missed.
    pub fn due_us(&self) -> Option<i64> {
        let base = self.last_frame_us.or(self.start_us)?;
        Some(base + self.gap_us + (self.missed as f64 * self.period_us).round() as i64)
    }

    /// An APS frame at `t_us` was output: the deadline restarts from it.
    pub fn frame_output(&mut self, t_us: i64) {
        self.last_frame_us = Some(t_us);
        self.missed = 0;
    }

    /// A degraded output stood in for a missing APS frame: the next one is a period later.
    pub fn missing_output(&mut self) {
        self.missed += 1;
    }

    /// The timing flags raised since the last output (each kind of each sensor once).
    pub fn take_faults(&mut self) -> Vec<Fault> {
        std::mem::take(&mut self.pending).into_values().collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ev(t_us: i64) -> Event {
        Event {
            t_us,
            x: 0,
            y: 0,
            on: true,
        }
    }

    #[test]
    fn backwards_and_ahead_items_are_dropped_and_flagged_once() {
        let mut w = Watchdog::new(&HealthConfig::default());
        w.tick(0);
        assert_eq!(w.check(Stream::Altimeter, 10_000), Verdict::Accept);
        assert_eq!(w.check(Stream::Altimeter, 9_999), Verdict::Backwards);
        // 50 ms lead (1.5 × 33.3 ms): 60 ms ahead of the clock (10 ms) is 50 ms: accepted;
        // one microsecond more is not.
        assert_eq!(w.check(Stream::Detections, 60_000), Verdict::Accept);
        assert_eq!(w.check(Stream::Frames, 110_001), Verdict::Ahead);
        let f = w.take_faults();
        let k: Vec<_> = f.iter().map(|f| (f.modality, f.kind)).collect();
        assert_eq!(
            k,
            [
                (Modality::Rgb, FaultKind::Ahead),
                (Modality::Altimeter, FaultKind::Backwards)
            ]
        );
        assert!(w.take_faults().is_empty());
        let mut e = vec![ev(60_000), ev(59_000), ev(70_000), ev(500_000)];
        w.filter_events(&mut e);
        assert_eq!(e, [ev(60_000), ev(70_000)]);
        assert_eq!(w.take_faults().len(), 2);
        assert_eq!(w.rejected(), 4);
    }

    #[test]
    fn without_ticks_two_devices_that_jump_together_move_the_clock() {
        let mut w = Watchdog::new(&HealthConfig::default());
        assert_eq!(w.check(Stream::Frames, 0), Verdict::Accept);
        assert_eq!(w.check(Stream::Events, 1_000_000), Verdict::Ahead);
        // The DAVIS again (its frames): the same device, no confirmation.
        assert_eq!(w.check(Stream::Frames, 1_000_100), Verdict::Ahead);
        // The altimeter agrees: everything resumed after an outage.
        assert_eq!(w.check(Stream::Altimeter, 1_000_200), Verdict::Accept);
        assert_eq!(w.now_us(), Some(1_000_200));
        assert!(w.take_faults().is_empty());
        assert_eq!(w.check(Stream::Frames, 1_010_000), Verdict::Accept);
    }

    #[test]
    fn a_packet_kept_whole_leaves_the_state_of_one_verdict_per_event() {
        // Packets in order, with steps up to the 50 ms lead, and packets with one event
        // backwards, one past the lead, one ahead of the clock; with and without ticks, from a
        // clock that has not started. Both paths keep the same events and leave the same state.
        let mut s = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = move |m: i64| {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 33) as i64 % m
        };
        // Packets the fast path refused, took.
        let mut paths = [0; 2];
        for ticked in [false, true] {
            let mut w = Watchdog::new(&HealthConfig::default());
            if ticked {
                w.tick(0);
            }
            let mut t = 0i64;
            for k in 0..400 {
                let mut e: Vec<Event> = (0..next(20))
                    .map(|_| {
                        t += next(3_000);
                        ev(t)
                    })
                    .collect();
                match (k % 8, e.len()) {
                    (1, n) if n > 2 => e[n / 2].t_us -= 5_000,
                    (3, n) if n > 2 => e[n / 2].t_us += 50_001,
                    (5, n) if n > 0 => e[0].t_us += 200_000,
                    (6, n) if n > 0 => e[n - 1].t_us = e[0].t_us + 50_000,
                    _ => {}
                }
                paths[w.accepts_all(&e) as usize] += 1;
                let (mut fast, mut slow) = (w.clone(), w.clone());
                let (mut kept, mut one_by_one) = (e.clone(), e.clone());
                fast.filter_events(&mut kept);
                slow.filter_events_one_by_one(&mut one_by_one);
                assert_eq!(kept, one_by_one, "packet {k}");
                assert_eq!(format!("{fast:?}"), format!("{slow:?}"), "packet {k}");
                w = fast;
                if ticked && k % 4 == 0 {
                    w.tick(t);
                }
            }
        }
        assert!(paths.iter().all(|&n| n > 100), "{paths:?}");
    }

    #[test]
    fn deadline_follows_the_last_frame_then_each_period() {
        let mut w = Watchdog::new(&HealthConfig::default());
        assert_eq!(w.due_us(), None);
        w.tick(0);
        assert_eq!(w.due_us(), Some(50_000));
        w.frame_output(1_000_000);
        assert_eq!(w.due_us(), Some(1_050_000));
        w.missing_output();
        assert_eq!(w.due_us(), Some(1_083_333));
        w.missing_output();
        assert_eq!(w.due_us(), Some(1_116_667));
    }
}
