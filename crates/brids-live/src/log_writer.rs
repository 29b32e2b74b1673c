//! The live log's writer thread: the control loop hands it whole lines through a
//! bounded queue and never waits for a disk. The thread writes each batch of lines and
//! flushes it to the operating system as soon as the queue is empty, so a record the
//! loop handed over reaches the file within milliseconds and survives the process
//! crashing or being killed (it is in the kernel's page cache); for a file it also
//! `fdatasync`s every [`SYNC_EVERY`] and after every `stop` or `halt` record, which keeps
//! what was written before a power loss too. A file whose path no longer leads to it
//! (the file or its directory removed) is an error, as a write that fails is
//! (a full disk): the next record the loop hands over fails with it, and that error
//! halts the robots like any other way out of the control path.

use crate::LiveError;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, SyncSender, TrySendError, sync_channel};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// Lines the queue holds (about a minute of a two-robot run at 10 Hz).
pub const QUEUE_LINES: usize = 8192;

/// How often a file is synced to the disk while lines keep coming.
pub const SYNC_EVERY: Duration = Duration::from_secs(1);

/// How often a file's path is checked to still lead to it.
const CHECK_PATH_EVERY: Duration = Duration::from_millis(250);

/// How long a full queue is waited on before the record fails, and how long closing
/// the log waits for the thread to write what it holds.
const QUEUE_WAIT: Duration = Duration::from_millis(50);
const CLOSE_WAIT: Duration = Duration::from_secs(2);

/// Lines handed over and lines written, from any thread.
#[derive(Clone)]
pub(crate) struct Progress {
    sent: Arc<AtomicU64>,
    written: Arc<AtomicU64>,
}

impl Progress {
    /// Waits (at most `limit`) until every line handed over so far is written (or
    /// dropped after the thread's failure); whether they all were.
    pub fn drain(&self, limit: Duration) -> bool {
        let end = Instant::now() + limit;
        let target = self.sent.load(Ordering::SeqCst);
        while self.written.load(Ordering::SeqCst) < target {
            if Instant::now() >= end {
                return false;
            }
            std::thread::sleep(Duration::from_micros(200));
        }
        true
    }
}

/// One line for the thread, and whether it must reach the disk now.
struct Line {
    bytes: Vec<u8>,
    sync: bool,
}

/// A file the thread writes: synced, its path checked.
pub(crate) struct FileTarget {
    pub file: File,
    pub path: PathBuf,
}

/// The thread's first error and when it came (a write failed, the path was found
/// gone), shared with the log's handle.
type Flag = Arc<Mutex<Option<(String, Instant)>>>;

/// The handle the log holds.
pub(crate) struct Writer {
    tx: Option<SyncSender<Line>>,
    /// Lines handed over, and lines the thread has written and flushed (or dropped
    /// after its failure).
    sent: Arc<AtomicU64>,
    written: Arc<AtomicU64>,
    failed: Flag,
    thread: Option<JoinHandle<Box<dyn Write + Send>>>,
    done: Option<Receiver<()>>,
}

impl Writer {
    /// A thread writing to `out` (a `file` too: synced and its path checked).
    pub fn spawn(
        name: &str,
        out: Box<dyn Write + Send>,
        file: Option<FileTarget>,
    ) -> Result<Self, LiveError> {
        let (tx, rx) = sync_channel::<Line>(QUEUE_LINES);
        let (done_tx, done) = sync_channel(1);
        let failed = Arc::new(Mutex::new(None));
        let flag = failed.clone();
        let written = Arc::new(AtomicU64::new(0));
        let count = written.clone();
        let thread = std::thread::Builder::new()
            .name(format!("brids log {name}"))
            .spawn(move || {
                let out = write_lines(rx, out, file, &flag, &count);
                let _ = done_tx.send(());
                out
            })
            .map_err(|e| LiveError::io(format!("{name}: its writer thread"), e))?;
        Ok(Self {
            tx: Some(tx),
            sent: Arc::new(AtomicU64::new(0)),
            written,
            failed,
            thread: Some(thread),
            done: Some(done),
        })
    }

    /// The thread's first error, if any.
    pub fn failure(&self) -> Option<String> {
        self.failed_at().map(|(e, _)| e)
    }

    /// The thread's first error and the instant it found it, if any.
    pub fn failed_at(&self) -> Option<(String, Instant)> {
        self.failed
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .clone()
    }

    /// Hands a line over; fails with the thread's error, or when the queue stays full.
    pub fn send(&mut self, bytes: Vec<u8>, sync: bool) -> Result<(), String> {
        if let Some(e) = self.failure() {
            return Err(e);
        }
        let tx = self.tx.as_ref().ok_or("the log is closed")?;
        let mut line = Line { bytes, sync };
        let deadline = Instant::now() + QUEUE_WAIT;
        loop {
            match tx.try_send(line) {
                Ok(()) => {
                    self.sent.fetch_add(1, Ordering::SeqCst);
                    return Ok(());
                }
                Err(TrySendError::Disconnected(_)) => {
                    return Err(self.failure().unwrap_or("the writer thread ended".into()));
                }
                Err(TrySendError::Full(l)) if Instant::now() < deadline => {
                    line = l;
                    std::thread::sleep(Duration::from_millis(1));
                }
                Err(TrySendError::Full(_)) => {
                    return Err(format!(
                        "the disk cannot keep up ({QUEUE_LINES} lines waiting)"
                    ));
                }
            }
        }
    }

    /// Waits (at most `limit`) until every line handed over is written and flushed;
    /// whether they all were.
    pub fn drain(&self, limit: Duration) -> bool {
        let end = Instant::now() + limit;
        while self.written.load(Ordering::SeqCst) < self.sent.load(Ordering::SeqCst) {
            if Instant::now() >= end || self.thread.as_ref().is_none_or(|t| t.is_finished()) {
                return false;
            }
            std::thread::sleep(Duration::from_micros(200));
        }
        true
    }

    /// How far the thread is, readable from any thread (a signal handler's).
    pub fn progress(&self) -> Progress {
        Progress {
            sent: self.sent.clone(),
            written: self.written.clone(),
        }
    }

    /// Closes the queue and waits (at most [`CLOSE_WAIT`]) for the thread to write
    /// what it holds; the writer back when it did.
    pub fn close(&mut self) -> Option<Box<dyn Write + Send>> {
        drop(self.tx.take());
        let done = self.done.take()?.recv_timeout(CLOSE_WAIT).is_ok();
        let thread = self.thread.take()?;
        if done { thread.join().ok() } else { None }
    }
}

impl Drop for Writer {
    fn drop(&mut self) {
        self.close();
    }
}

fn fail(flag: &Mutex<Option<(String, Instant)>>, e: String) {
    let mut f = flag.lock().unwrap_or_else(|p| p.into_inner());
    f.get_or_insert((e, Instant::now()));
}

/// Where the thread writes, and how far its file holds whole lines.
struct Sink {
    out: BufWriter<Box<dyn Write + Send>>,
    file: Option<FileTarget>,
    /// The file's length after the last batch written whole (it ends a line), bytes.
    whole_len: u64,
    last_sync: Instant,
}

impl Sink {
    /// Writes and flushes `batch`, synced by the policy; a failed write (a full disk)
    /// leaves the file cut back to its last whole line.
    fn write_batch(&mut self, batch: &[Line]) -> Result<(), String> {
        let written = batch
            .iter()
            .try_for_each(|l| self.out.write_all(&l.bytes))
            .and_then(|()| self.out.flush());
        if let Err(e) = written {
            self.trim_torn_line(batch);
            return Err(e.to_string());
        }
        self.whole_len += batch.iter().map(|l| l.bytes.len() as u64).sum::<u64>();
        let sync_now = batch.iter().any(|l| l.sync);
        if let Some(f) = &self.file
            && (sync_now || self.last_sync.elapsed() >= SYNC_EVERY)
        {
            let _ = f.file.sync_data();
            self.last_sync = Instant::now();
        }
        Ok(())
    }

    /// Cuts the file back to the end of the last line of `batch` it holds whole:
    /// its length is `whole_len` plus the part of the batch that reached it.
    fn trim_torn_line(&self, batch: &[Line]) {
        let Some(f) = &self.file else { return };
        let Ok(len) = f.file.metadata().map(|m| m.len()) else {
            return;
        };
        let mut end = self.whole_len;
        for l in batch {
            let next = end + l.bytes.len() as u64;
            if next > len {
                break;
            }
            end = next;
        }
        if end < len {
            let _ = f.file.set_len(end);
        }
    }
}

/// The thread: lines written as they come in batches, each batch flushed, synced by
/// the policy; the first error is kept and ends the writing (later lines are dropped,
/// and what the buffer still holds is never written: the file ends on a whole line).
fn write_lines(
    rx: Receiver<Line>,
    out: Box<dyn Write + Send>,
    file: Option<FileTarget>,
    flag: &Mutex<Option<(String, Instant)>>,
    written: &AtomicU64,
) -> Box<dyn Write + Send> {
    let whole_len = file
        .as_ref()
        .and_then(|f| f.file.metadata().ok())
        .map_or(0, |m| m.len());
    let mut sink = Sink {
        out: BufWriter::new(out),
        file,
        whole_len,
        last_sync: Instant::now(),
    };
    let mut last_check = Instant::now();
    let mut ok = true;
    let mut open = true;
    while open {
        let mut batch = Vec::new();
        match rx.recv_timeout(CHECK_PATH_EVERY) {
            Ok(l) => batch.push(l),
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => open = false,
        }
        while batch.len() < 256
            && let Ok(l) = rx.try_recv()
        {
            batch.push(l);
        }
        if ok
            && !batch.is_empty()
            && let Err(e) = sink.write_batch(&batch)
        {
            ok = false;
            fail(flag, e);
        }
        written.fetch_add(batch.len() as u64, Ordering::SeqCst);
        if ok
            && let Some(f) = &sink.file
            && last_check.elapsed() >= CHECK_PATH_EVERY
        {
            last_check = Instant::now();
            if let Err(e) = still_there(f) {
                ok = false;
                fail(flag, e);
            }
        }
    }
    if ok && let Some(f) = &sink.file {
        let _ = f.file.sync_data();
    }
    // Not `into_inner`: after a failure it would write the buffer's rest.
    sink.out.into_parts().0
}

/// Whether the file's path still leads to the file the log writes.
fn still_there(f: &FileTarget) -> Result<(), String> {
    use std::os::unix::fs::MetadataExt;
    let removed = || format!("{} was removed (or its directory)", f.path.display());
    let on_disk = std::fs::metadata(&f.path).map_err(|_| removed())?;
    let open = f.file.metadata().map_err(|e| e.to_string())?;
    if on_disk.ino() != open.ino() || on_disk.dev() != open.dev() || open.nlink() == 0 {
        return Err(removed());
    }
    Ok(())
}
