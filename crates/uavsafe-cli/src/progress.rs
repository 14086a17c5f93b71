//! Progress display: indicatif bars on a terminal, plain lines otherwise.

use std::io::IsTerminal;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use uavsafe_nn::{Phase, Progress};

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
}

impl TrainBar {
    /// A display whose lines start with `prefix`.
    pub fn new(prefix: impl Into<String>) -> Self {
        TrainBar {
            bar: None,
            prefix: prefix.into(),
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
                let bar = self.bar.get_or_insert_with(|| bar(*batches as u64, ""));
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
                eprintln!(
                    "{} {} epoch {}: train loss {:.5}{}",
                    self.prefix,
                    phase_name(e.phase),
                    e.epoch + 1,
                    e.train_loss,
                    e.val_loss
                        .map_or(String::new(), |v| format!(", val loss {v:.5}"))
                );
            }
        }
    }
}

fn phase_name(p: Phase) -> &'static str {
    match p {
        Phase::Box => "box",
        Phase::Presence => "presence",
    }
}
