//! Wall-clock and CPU time (user + system, all threads of this process) of the experiment's
//! stages, so that a timing taken on a loaded machine can still be read as the work it cost.

use std::collections::BTreeMap;
use std::time::Instant;

use uavsafe_eval::StageTime;

/// CPU seconds (user + system) this process has used so far, all threads; `None` where the
/// platform does not say.
pub fn process_cpu_s() -> Option<f64> {
    #[cfg(unix)]
    {
        let mut u = std::mem::MaybeUninit::<libc::rusage>::zeroed();
        // SAFETY: getrusage writes a `rusage` into the pointer it is given and reads nothing.
        let rc = unsafe { libc::getrusage(libc::RUSAGE_SELF, u.as_mut_ptr()) };
        if rc != 0 {
            return None;
        }
        // SAFETY: rc == 0, so getrusage filled the struct.
        let u = unsafe { u.assume_init() };
        let s = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
        Some(s(u.ru_utime) + s(u.ru_stime))
    }
    #[cfg(not(unix))]
    {
        None
    }
}

/// A running stage clock.
#[derive(Debug, Clone, Copy)]
pub struct Clock {
    wall: Instant,
    cpu: Option<f64>,
}

impl Clock {
    /// Starts now.
    pub fn start() -> Self {
        Clock {
            wall: Instant::now(),
            cpu: process_cpu_s(),
        }
    }

    /// Time since [`Clock::start`].
    pub fn elapsed(&self) -> StageTime {
        let cpu_s = match (self.cpu, process_cpu_s()) {
            (Some(a), Some(b)) => b - a,
            _ => f64::NAN,
        };
        StageTime {
            wall_s: self.wall.elapsed().as_secs_f64(),
            cpu_s,
        }
    }
}

/// Adds `t` to the stage `name` of `stages`.
pub fn add(stages: &mut BTreeMap<String, StageTime>, name: &str, t: StageTime) {
    let e = stages.entry(name.to_string()).or_insert(StageTime {
        wall_s: 0.0,
        cpu_s: 0.0,
    });
    e.wall_s += t.wall_s;
    e.cpu_s += t.cpu_s;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cpu_time_grows_with_work_and_wall_time_is_not_negative() {
        let c = Clock::start();
        // Busy work the optimiser cannot drop: 5·10⁷ dependent steps.
        let mut x = 1u64;
        for i in 0..50_000_000u64 {
            x = x.wrapping_mul(6364136223846793005).wrapping_add(i);
        }
        std::hint::black_box(x);
        let t = c.elapsed();
        assert!(t.wall_s >= 0.0);
        if cfg!(unix) {
            assert!(t.cpu_s > 0.0, "{t:?}");
        }
    }
}
