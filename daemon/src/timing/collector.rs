//! The `.hlog` writer thread of a run.
//!
//! The loop hands over full interval batches through a bounded channel and takes back reset
//! ones from a second channel; neither side allocates per interval, and the loop never blocks
//! (`try_send` / `try_recv`). This thread runs at normal priority, serializes each interval
//! histogram (V2, deflate-compressed, as HdrHistogram's Java `HistogramLogWriter` writes them)
//! into an in-memory interval log per metric, and returns the texts when the run ends.

use std::sync::mpsc::{self, Receiver, SyncSender};
use std::thread::JoinHandle;

use hdrhistogram::serialization::interval_log::IntervalLogWriterBuilder;
use hdrhistogram::serialization::V2DeflateSerializer;

use super::{IntervalBatch, Metric};

/// The loop's end of the writer thread.
pub struct Collector {
    full: Option<SyncSender<Box<IntervalBatch>>>,
    spares: Receiver<Box<IntervalBatch>>,
    thread: Option<JoinHandle<Vec<Vec<u8>>>>,
}

impl Collector {
    /// Starts the thread with `spare_count` spare batches made by `make`.
    pub fn start(
        spare_count: usize,
        make: impl Fn() -> Box<IntervalBatch>,
    ) -> std::io::Result<Self> {
        // Capacity for every batch in circulation, so `try_send` of a full batch never fails.
        let capacity = spare_count + 1;
        let (full_tx, full_rx) = mpsc::sync_channel::<Box<IntervalBatch>>(capacity);
        let (spare_tx, spare_rx) = mpsc::sync_channel::<Box<IntervalBatch>>(capacity);
        for _ in 0..spare_count {
            spare_tx
                .send(make())
                .expect("the receiver is alive and the channel has room");
        }
        let thread = std::thread::Builder::new()
            .name("timing-hlog".to_owned())
            .spawn(move || {
                auvms_runtime::rt_setup::demote_current_thread();
                write_interval_logs(full_rx, spare_tx)
            })?;
        Ok(Self {
            full: Some(full_tx),
            spares: spare_rx,
            thread: Some(thread),
        })
    }

    /// A reset batch, if the writer has one back.
    pub fn try_take_spare(&mut self) -> Option<Box<IntervalBatch>> {
        self.spares.try_recv().ok()
    }

    /// Gives a full batch to the writer. The channel holds every batch in circulation, so this
    /// does not block; if the writer thread is gone the batch is dropped (its values are still
    /// in the run totals).
    pub fn hand_over(&mut self, batch: Box<IntervalBatch>) {
        if let Some(tx) = &self.full {
            let _ = tx.try_send(batch);
        }
    }

    /// Closes the channel and returns the `.hlog` text of each metric.
    pub fn finish(mut self) -> Vec<Vec<u8>> {
        self.full = None;
        self.thread
            .take()
            .and_then(|t| t.join().ok())
            .unwrap_or_else(|| vec![Vec::new(); Metric::COUNT])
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

fn write_interval_logs(
    full: Receiver<Box<IntervalBatch>>,
    spares: SyncSender<Box<IntervalBatch>>,
) -> Vec<Vec<u8>> {
    let mut logs: Vec<Vec<u8>> = vec![Vec::new(); Metric::COUNT];
    let mut serializers: Vec<V2DeflateSerializer> = (0..Metric::COUNT)
        .map(|_| V2DeflateSerializer::new())
        .collect();
    let Ok(mut batch) = full.recv() else {
        return logs;
    };
    let base_ns = batch.start_ns;
    let wall_start = batch.run_start_wall;
    {
        let mut writers = Vec::with_capacity(Metric::COUNT);
        for ((log, serializer), metric) in
            logs.iter_mut().zip(serializers.iter_mut()).zip(Metric::ALL)
        {
            let mut builder = IntervalLogWriterBuilder::new();
            builder
                .add_comment("[Histogram log format version 1.3]")
                .add_comment(&format!(
                    "auvms-controller {} (ns); untagged intervals, timestamps in s since BaseTime (the run start)",
                    metric.name()
                ))
                .with_start_time(wall_start)
                .with_base_time(wall_start)
                .with_max_value_divisor(1.0);
            match builder.begin_log_with(log, serializer) {
                Ok(writer) => writers.push(writer),
                Err(_) => return Vec::new(),
            }
        }
        loop {
            let start = std::time::Duration::from_nanos(batch.start_ns.saturating_sub(base_ns));
            let span = std::time::Duration::from_nanos(batch.end_ns.saturating_sub(batch.start_ns));
            for (writer, histogram) in writers.iter_mut().zip(batch.histograms.iter_mut()) {
                let _ = writer.write_histogram(histogram, start, span, None);
                histogram.reset();
            }
            // Fails only when the loop is gone; whatever is still queued is written anyway.
            let _ = spares.send(batch);
            match full.recv() {
                Ok(next) => batch = next,
                Err(_) => break,
            }
        }
    }
    logs
}
