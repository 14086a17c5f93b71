//! Progress display: indicatif bars on a terminal, plain lines otherwise.

use std::io::IsTerminal;

use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use uavsafe_nn::{EpochLoss, Phase, Progress};

/// Whether stderr is a terminal (bars) or not (plain lines).
pub fn interactive() -> bool {
    std::io::stderr().is_terminal()
}

/// A bar over `len` items with `msg`, hidden when stderr is not a terminal.
pub fn bar(len: u64, msg: impl Into<String>) -> ProgressBar {
    let pb = if interactive() {
        ProgressBar::new(len)
    } else {
        ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::hidden())
    };
    pb.set_style(
        ProgressStyle::with_template("{msg:40} [{bar:30}] {pos}/{len} {elapsed_precise} eta {eta}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    pb.set_message(msg.into());
    pb
}

/// Shows training progress on a bar over the batches of an epoch; one plain line per epoch.
pub struct TrainBar {
    bar: Option<ProgressBar>,
    prefix: String,
    multi: Option<MultiProgress>,
}

/// Prints `s` on its own line above the bars of `multi` (plain `eprintln` when not a terminal).
pub fn line(multi: &MultiProgress, s: &str) {
    if interactive() {
        let _ = multi.println(s);
    } else {
        eprintln!("{s}");
    }
}

impl TrainBar {
    /// A display whose lines start with `prefix`.
    pub fn new(prefix: impl Into<String>) -> Self {
        TrainBar {
            bar: None,
            prefix: prefix.into(),
            multi: None,
        }
    }

    /// As [`TrainBar::new`], its bar one of `multi`'s (several runs training at once).
    pub fn in_multi(prefix: impl Into<String>, multi: &MultiProgress) -> Self {
        TrainBar {
            bar: None,
            prefix: prefix.into(),
            multi: Some(multi.clone()),
        }
    }

    /// Takes one training event.
    pub fn update(&mut self, p: &Progress) {
        match p {
            Progress::Batch {
                phase,
                epoch,
                epochs,
                batch,
                batches,
                loss,
            } => {
                let multi = &self.multi;
                let bar = self.bar.get_or_insert_with(|| {
                    let b = bar(*batches as u64, "");
                    match multi {
                        Some(m) if interactive() => m.add(b),
                        _ => b,
                    }
                });
                bar.set_length(*batches as u64);
                bar.set_position(*batch as u64);
                bar.set_message(format!(
                    "{} {} {}/{} loss {loss:.4}",
                    self.prefix,
                    phase_name(*phase),
                    epoch + 1,
                    epochs
                ));
            }
            Progress::Epoch(e) => {
                if let Some(b) = self.bar.take() {
                    b.finish_and_clear();
                }
                let text = format!("{} {}", self.prefix, epoch_line(e));
                match &self.multi {
                    Some(m) => line(m, &text),
                    None => eprintln!("{text}"),
                }
            }
        }
    }
}

/// `box epoch 3: train loss 0.12345[, val loss 0.23456][, val boxed 0.812][, val peak F1 0.790][, RGB fault 0.5]`,
/// the line printed for a finished epoch.
pub fn epoch_line(e: &EpochLoss) -> String {
    let opt = |label: &str, v: Option<f32>, digits: usize| {
        v.map_or(String::new(), |v| format!(", {label} {v:.digits$}"))
    };
    format!(
        "{} epoch {}: train loss {:.5}{}{}{}{}",
        phase_name(e.phase),
        e.epoch + 1,
        e.train_loss,
        opt("val loss", e.val_loss, 5),
        opt("val boxed", e.val_box_hits, 3),
        opt("val peak F1", e.val_peak_f1, 3),
        opt("RGB fault", e.val_rgb_fault, 3),
    )
}

fn phase_name(p: Phase) -> &'static str {
    match p {
        Phase::Box => "box",
        Phase::Presence => "presence",
    }
}
