//! A sink run on a thread of its own: the run hands it its logged rows and events
//! in batches and goes on, so writing text or a recording costs the run a copy of
//! each row on a machine with a spare core. Batches go round between the two
//! threads (nothing is allocated per row) and a bounded number are in flight, so
//! memory stays bounded whatever the run's length. The inner sink sees exactly
//! the rows and events, in order, that it would see on the run's thread.

use crate::sim::{Event, Sink, StepRow};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;

/// Rows and events gathered before they are handed over.
const BATCH: usize = 256;
/// Batches in flight: beyond this the run waits for the sink.
const IN_FLIGHT: usize = 8;

// Rows are nearly every message; boxing them would allocate one per row.
#[allow(clippy::large_enum_variant)]
enum Message<const N: usize, const C: usize> {
    Row(StepRow<N, C>),
    Event(Event),
}

/// Runs `S` on its own thread. Only logged rows and events are forwarded (the
/// sinks that need every step, the metrics, stay on the run's thread).
pub struct Background<S, const N: usize, const C: usize> {
    batch: Vec<Message<N, C>>,
    to_worker: Option<SyncSender<Vec<Message<N, C>>>>,
    returned: Receiver<Vec<Message<N, C>>>,
    /// Set by the worker when the sink fails; the run stops at its next row.
    broken: Arc<AtomicBool>,
    error: Arc<Mutex<Option<std::io::Error>>>,
    worker: Option<JoinHandle<S>>,
}

impl<S, const N: usize, const C: usize> Background<S, N, C>
where
    S: Sink<N, C> + Send + 'static,
{
    pub fn new(mut inner: S) -> std::io::Result<Self> {
        let (to_worker, batches) = sync_channel::<Vec<Message<N, C>>>(IN_FLIGHT);
        let (give_back, returned) = sync_channel::<Vec<Message<N, C>>>(IN_FLIGHT + 1);
        for _ in 0..IN_FLIGHT {
            let _ = give_back.try_send(Vec::with_capacity(BATCH));
        }
        let broken = Arc::new(AtomicBool::new(false));
        let error = Arc::new(Mutex::new(None));
        let (b, e) = (broken.clone(), error.clone());
        let worker = std::thread::Builder::new()
            .name("sink".into())
            .spawn(move || {
                for mut batch in batches {
                    if !b.load(Ordering::Relaxed) {
                        for m in &batch {
                            let done = match m {
                                Message::Row(r) => inner.row(r),
                                Message::Event(ev) => inner.event(ev),
                            };
                            if let Err(err) = done {
                                *e.lock().unwrap_or_else(|p| p.into_inner()) = Some(err);
                                b.store(true, Ordering::Relaxed);
                                break;
                            }
                        }
                    }
                    batch.clear();
                    let _ = give_back.try_send(batch);
                }
                inner
            })?;
        Ok(Background {
            batch: Vec::with_capacity(BATCH),
            to_worker: Some(to_worker),
            returned,
            broken,
            error,
            worker: Some(worker),
        })
    }

    fn push(&mut self, m: Message<N, C>) -> std::io::Result<()> {
        if self.broken.load(Ordering::Relaxed) {
            let e = self.error.lock().unwrap_or_else(|p| p.into_inner());
            return Err(match &*e {
                Some(e) => std::io::Error::new(e.kind(), e.to_string()),
                None => std::io::Error::other("the sink failed"),
            });
        }
        self.batch.push(m);
        if self.batch.len() >= BATCH {
            self.send()?;
        }
        Ok(())
    }
}

/// Handing over and finishing need nothing of the sink (so `Drop` can finish).
impl<S, const N: usize, const C: usize> Background<S, N, C> {
    /// Hands the filled batch over and takes an empty one back.
    fn send(&mut self) -> std::io::Result<()> {
        let Some(to) = &self.to_worker else {
            return Ok(());
        };
        let next = self.returned.recv().unwrap_or_default();
        let full = std::mem::replace(&mut self.batch, next);
        to.send(full)
            .map_err(|_| std::io::Error::other("the sink's thread stopped"))
    }

    /// Waits until the sink has taken every row and event, and gives it back (or
    /// the first error it returned).
    pub fn into_inner(mut self) -> std::io::Result<S> {
        self.finish()
    }

    fn finish(&mut self) -> std::io::Result<S> {
        if !self.batch.is_empty() {
            self.send()?;
        }
        self.to_worker = None; // the worker ends when the channel closes
        let inner = self
            .worker
            .take()
            .ok_or_else(|| std::io::Error::other("the sink was already finished"))?
            .join()
            .map_err(|_| std::io::Error::other("the sink's thread panicked"))?;
        match self.error.lock().unwrap_or_else(|p| p.into_inner()).take() {
            Some(e) => Err(e),
            None => Ok(inner),
        }
    }
}

impl<S, const N: usize, const C: usize> Drop for Background<S, N, C> {
    /// Whatever was handed over is taken by the sink, even when dropped unfinished.
    fn drop(&mut self) {
        if self.worker.is_some() {
            let _ = self.finish();
        }
    }
}

impl<S, const N: usize, const C: usize> Sink<N, C> for Background<S, N, C>
where
    S: Sink<N, C> + Send + 'static,
{
    fn row(&mut self, row: &StepRow<N, C>) -> std::io::Result<()> {
        self.push(Message::Row(*row))
    }

    fn event(&mut self, event: &Event) -> std::io::Result<()> {
        self.push(Message::Event(event.clone()))
    }
}
