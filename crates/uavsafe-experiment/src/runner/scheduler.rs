//! The worker scheduler of the training stage: independent tasks taken in order by a fixed
//! number of worker threads, each task inside the worker's own rayon pool, while the calling
//! thread alone hears their progress (so that the event callback needs neither `Send` nor a
//! lock). A `Break` from the caller, or a failed task, stops the workers from taking new tasks;
//! the tasks already running hear it through their progress callback and stop at their next
//! step.

use std::ops::ControlFlow;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;

use uavsafe_nn::BackendKind;

use crate::error::ExperimentError;

/// How many tasks run at once and with how many threads each: on the CPU backends one task per
/// core, capped by `jobs` when set; on a GPU one at a time. A run of this small network keeps
/// about 1.3 of 2 cores busy on flex; on tch two one-thread runs trained 317 samples/s together
/// where one two-thread run trained 276 (`uavsafe bench train --batch 16 --height 65 --width
/// 86`, 2 cores).
pub(crate) fn concurrency(
    jobs: Option<usize>,
    backend: BackendKind,
    tasks: usize,
    cores: usize,
) -> (usize, usize) {
    let workers = match (jobs, backend) {
        (Some(j), _) => j.max(1),
        (None, BackendKind::Flex | BackendKind::Tch) => cores,
        (None, _) => 1,
    }
    .min(tasks.max(1));
    (workers, (cores / workers).max(1))
}

/// What the scheduler tells its caller, from the calling thread.
#[derive(Debug)]
pub(crate) enum Message<'a, P> {
    /// Task `i` starts.
    Started(usize),
    /// Task `i` reports progress.
    Progress(usize, &'a P),
}

/// A task: `task(i, progress)` runs task `i`, reporting through `progress`, which answers
/// `Break` once the run is stopping.
pub(crate) type Task<'a, T, P> =
    dyn Fn(usize, &mut dyn FnMut(&P) -> ControlFlow<()>) -> Result<T, ExperimentError> + Sync + 'a;

/// What a worker sends the calling thread.
enum WorkerMessage<T, P> {
    Started(usize),
    Progress(usize, P),
    Finished(usize, Result<T, ExperimentError>),
}

/// Runs `task(i, progress)` once for every `i` in `0..tasks`, on `workers` threads taking tasks
/// in index order, each worker inside a rayon pool of `threads` threads (`on_worker` runs first
/// on each worker thread, e.g. to size a foreign thread pool). Returns the results in index
/// order, or the first failed task's error (in index order), or [`ExperimentError::Stopped`]
/// when a `Break` left tasks undone.
///
/// `progress` forwards a task's progress to `on_message` and answers `Break` once the run is
/// stopping.
pub(crate) fn run_tasks<T, P>(
    tasks: usize,
    (workers, threads): (usize, usize),
    on_worker: &(dyn Fn() + Sync),
    task: &Task<'_, T, P>,
    on_message: &mut dyn FnMut(Message<'_, P>) -> ControlFlow<()>,
) -> Result<Vec<T>, ExperimentError>
where
    T: Send,
    P: Clone + Send,
{
    let next = AtomicUsize::new(0);
    let stop = AtomicBool::new(false);
    let (tx, rx) = mpsc::channel::<WorkerMessage<T, P>>();
    let mut results: Vec<Option<Result<T, ExperimentError>>> = (0..tasks).map(|_| None).collect();
    std::thread::scope(|scope| {
        for _ in 0..workers.max(1) {
            let tx = tx.clone();
            let (next, stop) = (&next, &stop);
            scope.spawn(move || {
                let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build();
                on_worker();
                loop {
                    let i = next.fetch_add(1, Ordering::SeqCst);
                    if i >= tasks || stop.load(Ordering::SeqCst) {
                        break;
                    }
                    let _ = tx.send(WorkerMessage::Started(i));
                    let run = || {
                        let mut progress = |p: &P| {
                            let _ = tx.send(WorkerMessage::Progress(i, p.clone()));
                            if stop.load(Ordering::SeqCst) {
                                ControlFlow::Break(())
                            } else {
                                ControlFlow::Continue(())
                            }
                        };
                        task(i, &mut progress)
                    };
                    let r = match &pool {
                        Ok(pool) => pool.install(run),
                        Err(e) => Err(ExperimentError::Plan(format!(
                            "cannot start a training thread pool: {e}"
                        ))),
                    };
                    let _ = tx.send(WorkerMessage::Finished(i, r));
                }
            });
        }
        // Only the workers hold senders now: the loop ends when the last one is done.
        drop(tx);
        for msg in rx {
            let flow = match msg {
                WorkerMessage::Started(i) => on_message(Message::Started(i)),
                WorkerMessage::Progress(i, p) => on_message(Message::Progress(i, &p)),
                WorkerMessage::Finished(i, r) => {
                    let failed = r.is_err();
                    results[i] = Some(r);
                    if failed {
                        ControlFlow::Break(())
                    } else {
                        ControlFlow::Continue(())
                    }
                }
            };
            if flow.is_break() {
                stop.store(true, Ordering::SeqCst);
            }
        }
    });
    let mut out = Vec::with_capacity(tasks);
    for r in results {
        match r {
            Some(Ok(v)) => out.push(v),
            Some(Err(e)) => return Err(e),
            None => return Err(ExperimentError::Stopped),
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Mutex;

    /// A task that records when it ran and reports `steps` progress values.
    struct Log {
        runs: Mutex<Vec<usize>>,
        running: AtomicUsize,
        most_at_once: AtomicUsize,
    }

    impl Log {
        fn new() -> Self {
            Self {
                runs: Mutex::new(Vec::new()),
                running: AtomicUsize::new(0),
                most_at_once: AtomicUsize::new(0),
            }
        }

        fn enter(&self, i: usize) {
            self.runs.lock().unwrap().push(i);
            let now = self.running.fetch_add(1, Ordering::SeqCst) + 1;
            self.most_at_once.fetch_max(now, Ordering::SeqCst);
        }

        fn leave(&self) {
            self.running.fetch_sub(1, Ordering::SeqCst);
        }
    }

    fn quiet(_: Message<'_, usize>) -> ControlFlow<()> {
        ControlFlow::Continue(())
    }

    #[test]
    fn every_task_runs_once_and_results_keep_index_order() {
        for workers in [1, 2, 3, 8] {
            let log = Log::new();
            let task = |i: usize, _: &mut dyn FnMut(&usize) -> ControlFlow<()>| {
                log.enter(i);
                std::thread::sleep(std::time::Duration::from_millis((7 - i as u64 % 7) * 2));
                log.leave();
                Ok(i * 10)
            };
            let out = run_tasks(20, (workers, 1), &|| {}, &task, &mut quiet).unwrap();
            assert_eq!(out, (0..20).map(|i| i * 10).collect::<Vec<_>>());
            let mut runs = log.runs.into_inner().unwrap();
            runs.sort();
            assert_eq!(runs, (0..20).collect::<Vec<_>>(), "{workers} workers");
            assert!(log.most_at_once.load(Ordering::SeqCst) <= workers);
        }
    }

    #[test]
    fn a_task_starts_before_its_progress_and_every_task_starts_once() {
        let task = |i: usize, p: &mut dyn FnMut(&usize) -> ControlFlow<()>| {
            for step in 0..3 {
                let _ = p(&(i * 100 + step));
            }
            Ok(())
        };
        let mut started = Vec::new();
        let mut progress = Vec::new();
        let mut on = |m: Message<'_, usize>| {
            match m {
                Message::Started(i) => started.push(i),
                Message::Progress(i, &v) => {
                    assert!(started.contains(&i), "progress of {i} before its start");
                    assert_eq!(v / 100, i);
                    progress.push(v);
                }
            }
            ControlFlow::Continue(())
        };
        run_tasks(6, (2, 1), &|| {}, &task, &mut on).unwrap();
        // Every task starts once (two workers may announce their starts in either order).
        let mut sorted = started.clone();
        sorted.sort();
        assert_eq!(sorted, (0..6).collect::<Vec<_>>());
        progress.sort();
        let want: Vec<usize> = (0..6)
            .flat_map(|i| (0..3).map(move |s| i * 100 + s))
            .collect();
        assert_eq!(progress, want);
    }

    #[test]
    fn a_break_stops_new_tasks_and_reports_stopped() {
        let log = Log::new();
        let task = |i: usize, p: &mut dyn FnMut(&usize) -> ControlFlow<()>| {
            log.enter(i);
            // The running task hears the stop through its progress callback: it runs until
            // then, so that the stop comes before any other task could be taken.
            while p(&i).is_continue() {
                std::thread::sleep(std::time::Duration::from_millis(1));
            }
            log.leave();
            Ok(i)
        };
        // Break on the first start: one worker takes nothing after the task it has.
        let mut on = |m: Message<'_, usize>| match m {
            Message::Started(_) => ControlFlow::Break(()),
            Message::Progress(..) => ControlFlow::Continue(()),
        };
        let r = run_tasks(10, (1, 1), &|| {}, &task, &mut on);
        assert!(matches!(r, Err(ExperimentError::Stopped)));
        assert_eq!(log.runs.into_inner().unwrap(), vec![0]);
    }

    #[test]
    fn the_first_failure_is_returned() {
        let task = |i: usize, _: &mut dyn FnMut(&usize) -> ControlFlow<()>| {
            if i == 2 {
                Err(ExperimentError::Plan(format!("task {i} failed")))
            } else {
                Ok(i)
            }
        };
        let r = run_tasks(3, (1, 1), &|| {}, &task, &mut quiet);
        assert!(matches!(r, Err(ExperimentError::Plan(m)) if m == "task 2 failed"));
    }

    #[test]
    fn workers_run_inside_a_pool_of_the_given_size() {
        let task = |_: usize, _: &mut dyn FnMut(&usize) -> ControlFlow<()>| {
            Ok(rayon::current_num_threads())
        };
        let out = run_tasks(4, (2, 3), &|| {}, &task, &mut quiet).unwrap();
        assert_eq!(out, vec![3; 4]);
    }

    #[test]
    fn concurrency_is_one_task_per_core_on_the_cpu_and_one_on_a_gpu() {
        assert_eq!(concurrency(None, BackendKind::Flex, 10, 4), (4, 1));
        assert_eq!(concurrency(None, BackendKind::Flex, 2, 4), (2, 2));
        assert_eq!(concurrency(Some(3), BackendKind::Flex, 10, 8), (3, 2));
        assert_eq!(concurrency(Some(0), BackendKind::Flex, 10, 8), (1, 8));
        assert_eq!(concurrency(None, BackendKind::Cuda, 10, 8), (1, 8));
        assert_eq!(concurrency(None, BackendKind::Flex, 0, 4), (1, 4));
    }
}
