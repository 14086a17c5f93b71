//! burn's terminal training dashboard (burn-train's TUI renderer) fed from our training loop.

use std::ops::ControlFlow;
use std::sync::Arc;

use burn_train::Interrupter;
use burn_train::logger::TrainingProgressLogger;
use burn_train::metric::{
    MetricAttributes, MetricDefinition, MetricEntry, MetricId, NumericAttributes, NumericEntry,
    SerializedEntry,
};
use burn_train::renderer::tui::TuiMetricsRendererWrapper;
use burn_train::renderer::{MetricState, MetricsRenderer, MetricsRendererTraining};
use uavsafe_nn::{Phase, Progress};

use crate::progress::epoch_line;

/// The dashboard of one training run: a loss plot per phase, epoch and batch progress, and burn's
/// `q` menu, whose "stop" ends the run after the current epoch (checkpointed, resumable).
pub struct Dashboard {
    renderer: TuiMetricsRendererWrapper,
    interrupter: Interrupter,
    current: Option<(Phase, usize)>,
    epoch_sum: f64,
    epoch_batches: usize,
    /// Plain lines kept for the terminal once the dashboard has closed.
    log: Vec<String>,
}

impl Dashboard {
    /// Takes over the terminal (alternate screen) until dropped.
    pub fn new() -> Self {
        let interrupter = Interrupter::new();
        let mut renderer = TuiMetricsRendererWrapper::new(interrupter.clone(), None);
        for phase in [Phase::Box, Phase::Presence] {
            renderer.register_metric(MetricDefinition {
                metric_id: metric_id(phase),
                name: Arc::new(metric_name(phase).to_string()),
                description: Some(
                    match phase {
                        Phase::Box => "berHu box loss over present frames (phase 1)",
                        Phase::Presence => "presence cross-entropy (phase 2)",
                    }
                    .to_string(),
                ),
                attributes: MetricAttributes::Numeric(NumericAttributes {
                    unit: None,
                    higher_is_better: false,
                }),
            });
            renderer.register_metric(MetricDefinition {
                metric_id: selection_id(phase),
                name: Arc::new(selection_name(phase).to_string()),
                description: Some(
                    match phase {
                        Phase::Box => {
                            "validation person frames boxed at IoU >= 0.5 (picks the box epoch)"
                        }
                        Phase::Presence => {
                            "validation peak F1 at IoU 0.5 (picks the presence epoch)"
                        }
                    }
                    .to_string(),
                ),
                attributes: MetricAttributes::Numeric(NumericAttributes {
                    unit: None,
                    higher_is_better: true,
                }),
            });
        }
        Dashboard {
            renderer,
            interrupter,
            current: None,
            epoch_sum: 0.0,
            epoch_batches: 0,
            log: Vec::new(),
        }
    }

    /// Takes one training event; `Break` once the user asked (`q`, stop) to end the run.
    pub fn update(&mut self, p: &Progress) -> ControlFlow<()> {
        match p {
            Progress::Batch {
                phase,
                epoch,
                epochs,
                batch,
                batches,
                loss,
            } => {
                if self.current.map(|(ph, _)| ph) != Some(*phase) {
                    self.renderer
                        .start(*epochs, *epoch, Some(*batches), Some(phase_label(*phase)));
                }
                if self.current != Some((*phase, *epoch)) {
                    self.current = Some((*phase, *epoch));
                    self.renderer.update_epoch(*epoch);
                    self.renderer.start_split("train", *batches);
                    self.epoch_sum = 0.0;
                    self.epoch_batches = 0;
                }
                self.epoch_sum += loss;
                self.epoch_batches += 1;
                let mean = self.epoch_sum / self.epoch_batches as f64;
                self.renderer.update_split(*batch);
                self.renderer.update_train(MetricState::Numeric(
                    MetricEntry::new(
                        metric_id(*phase),
                        SerializedEntry::new(
                            format!("epoch {mean:.5} - batch {loss:.5}"),
                            loss.to_string(),
                        ),
                    ),
                    Some(NumericEntry::Value(*loss)),
                ));
            }
            Progress::Epoch(e) => {
                self.renderer.end_split();
                if e.val_loss.is_some() {
                    self.renderer.start_split("valid", 1);
                    self.renderer.update_split(1);
                    let selection = match e.phase {
                        Phase::Box => e.val_box_hits,
                        Phase::Presence => e.val_peak_f1,
                    };
                    for (id, v) in [
                        (metric_id(e.phase), e.val_loss),
                        (selection_id(e.phase), selection),
                    ] {
                        let Some(v) = v.map(f64::from) else { continue };
                        self.renderer.update_valid(MetricState::Numeric(
                            MetricEntry::new(
                                id,
                                SerializedEntry::new(format!("epoch {v:.5}"), v.to_string()),
                            ),
                            Some(NumericEntry::Final(v)),
                        ));
                    }
                    self.renderer.end_split();
                }
                self.log.push(epoch_line(e));
            }
        }
        if self.interrupter.should_stop() {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    }

    /// Closes the dashboard, gives the terminal back, and prints one line per finished epoch.
    pub fn close(self) {
        let Dashboard { renderer, log, .. } = self;
        drop(renderer);
        for l in log {
            eprintln!("{l}");
        }
    }
}

fn metric_id(phase: Phase) -> MetricId {
    MetricId::new(Arc::new(metric_name(phase).to_string()))
}

fn selection_id(phase: Phase) -> MetricId {
    MetricId::new(Arc::new(selection_name(phase).to_string()))
}

fn selection_name(phase: Phase) -> &'static str {
    match phase {
        Phase::Box => "Val boxed (IoU >= 0.5)",
        Phase::Presence => "Val peak F1",
    }
}

fn metric_name(phase: Phase) -> &'static str {
    match phase {
        Phase::Box => "Box loss (berHu)",
        Phase::Presence => "Presence loss (CE)",
    }
}

fn phase_label(phase: Phase) -> &'static str {
    match phase {
        Phase::Box => "phase 1: box",
        Phase::Presence => "phase 2: presence",
    }
}
