//! The timing writer thread of a run.
//!
//! The loop hands over full interval sets through a bounded channel and takes back reset ones
//! from a second channel; neither side allocates per interval, and the loop never blocks
//! (`try_send` / `try_recv` on channels sized for every set in circulation). This thread runs
//! at normal priority: it adds each interval into the run totals it keeps, appends the interval
//! to the run's `.hlog` files and rewrites the run's summaries ([`super::files`]), then resets
//! the set and gives it back. When the run ends it returns the totals.

use std::path::PathBuf;
use std::sync::mpsc::{self, Receiver, SyncSender};
use std::thread::JoinHandle;

use super::files::OpenRun;
use super::{new_histogram_set, HistogramSet, IntervalBatch, RunFiles, RunStart};

/// What the loop sends the writer.
enum ToWriter {
    /// The run has started: create its folder and files.
    Start(RunStart),
    /// A finished interval, to be written and given back.
    Interval(Box<IntervalBatch>),
}

/// What the writer leaves when the run ends.
pub struct Written {
    /// The sum of every interval received, per metric.
    pub totals: HistogramSet,
    /// The run's folder, if it could be created.
    pub run_dir: Option<PathBuf>,
    /// Intervals received.
    pub intervals: u64,
}

/// The loop's end of the writer thread.
pub struct Collector {
    full: Option<SyncSender<ToWriter>>,
    spares: Receiver<Box<IntervalBatch>>,
    thread: Option<JoinHandle<Written>>,
}

impl Collector {
    /// Starts the thread with `spare_count` spare sets made by `make`; the run's files go
    /// where `files` says (none without it).
    pub fn start(
        spare_count: usize,
        make: impl Fn() -> Box<IntervalBatch>,
        files: Option<RunFiles>,
    ) -> std::io::Result<Self> {
        // Room for every set in circulation and the start message, so `try_send` never fails
        // while the writer lives.
        let capacity = spare_count + 2;
        let (full_tx, full_rx) = mpsc::sync_channel::<ToWriter>(capacity);
        let (spare_tx, spare_rx) = mpsc::sync_channel::<Box<IntervalBatch>>(capacity);
        for _ in 0..spare_count {
            spare_tx
                .send(make())
                .expect("the receiver is alive and the channel has room");
        }
        // The totals are allocated here, before the run, not when the first interval comes.
        let totals = new_histogram_set();
        let thread = std::thread::Builder::new()
            .name("timing-files".to_owned())
            .spawn(move || {
                auvms_runtime::rt_setup::demote_current_thread();
                write_run(full_rx, spare_tx, files, totals)
            })?;
        Ok(Self {
            full: Some(full_tx),
            spares: spare_rx,
            thread: Some(thread),
        })
    }

    /// Tells the writer the run has started. Never blocks; sent once per run.
    pub fn announce(&mut self, start: RunStart) {
        if let Some(tx) = &self.full {
            let _ = tx.try_send(ToWriter::Start(start));
        }
    }

    /// A reset set, if the writer has one back.
    pub fn try_take_spare(&mut self) -> Option<Box<IntervalBatch>> {
        self.spares.try_recv().ok()
    }

    /// Gives a full set to the writer. The channel holds every set in circulation, so this
    /// does not block; if the writer thread is gone the set is dropped.
    pub fn hand_over(&mut self, batch: Box<IntervalBatch>) {
        if let Some(tx) = &self.full {
            let _ = tx.try_send(ToWriter::Interval(batch));
        }
    }

    /// Closes the channel, waits until everything sent is written, and returns the totals.
    pub fn finish(mut self) -> Written {
        self.full = None;
        self.thread
            .take()
            .and_then(|t| t.join().ok())
            .unwrap_or_else(|| Written {
                totals: new_histogram_set(),
                run_dir: None,
                intervals: 0,
            })
    }
}

impl Drop for Collector {
    fn drop(&mut self) {
        self.full = None;
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

fn write_run(
    full: Receiver<ToWriter>,
    spares: SyncSender<Box<IntervalBatch>>,
    files: Option<RunFiles>,
    mut totals: HistogramSet,
) -> Written {
    let mut open: Option<OpenRun> = None;
    let mut intervals = 0;
    while let Ok(message) = full.recv() {
        match message {
            ToWriter::Start(start) => {
                let Some(files) = &files else { continue };
                open = OpenRun::create(files, start)
                    .map_err(|e| {
                        tracing::error!(
                            "run {}: cannot create its timing files in {}: {e}",
                            start.run_id,
                            files.output_dir.display()
                        );
                    })
                    .ok();
            }
            ToWriter::Interval(mut batch) => {
                intervals += 1;
                for (total, interval) in totals.iter_mut().zip(batch.histograms.iter()) {
                    // Same bounds on both sides: adding never resizes and cannot fail.
                    let _ = total.add(interval);
                }
                if let Some(run) = open.as_mut() {
                    run.append_interval(&batch);
                    run.rewrite_summaries(&totals, batch.counters);
                }
                for histogram in batch.histograms.iter_mut() {
                    histogram.reset();
                }
                // Fails only when the loop is gone; whatever is still queued is written anyway.
                let _ = spares.send(batch);
            }
        }
    }
    Written {
        totals,
        run_dir: open.map(|run| run.dir().to_owned()),
        intervals,
    }
}
