//! iceoryx2's log lines without blocking the thread that logs them.
//!
//! iceoryx2 logs from inside its calls, on whatever thread makes them: for
//! the controller that is mostly the loop thread (a `receive` or `loan` that
//! finds a peer connected or gone updates its connections, and may log). Its
//! default logger writes to stderr, which takes a lock and blocks on the
//! pipe. [`QueueLogger`] instead formats each line into a fixed buffer on the
//! caller's stack and pushes it into a bounded lock-free queue (allocated once,
//! at install); the main thread prints what is queued. Nothing in [`Log::log`]
//! allocates, locks or does I/O; a full queue drops the line and counts it.

use std::fmt::Write as _;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::OnceLock;

use crossbeam_queue::ArrayQueue;
use iceoryx2_log::{Log, LogLevel};

/// Longest line kept; longer ones are cut (and marked with `...`).
pub const LINE_BYTES: usize = 240;
/// Lines the queue holds before it drops.
pub const CAPACITY: usize = 256;

/// One formatted log line.
#[derive(Clone, Copy)]
pub struct Line {
    pub level: LogLevel,
    len: u16,
    bytes: [u8; LINE_BYTES],
}

impl Line {
    pub fn text(&self) -> &str {
        // `Cut` only ever stops at a char boundary.
        std::str::from_utf8(&self.bytes[..self.len as usize]).unwrap_or("<not utf-8>")
    }
}

/// A `fmt::Write` into a fixed buffer that stops, on a char boundary, when full.
struct Cut<'a> {
    buf: &'a mut [u8; LINE_BYTES],
    len: usize,
    cut: bool,
}

impl std::fmt::Write for Cut<'_> {
    fn write_str(&mut self, s: &str) -> std::fmt::Result {
        // Keep room for the "..." that marks a cut line.
        let room = LINE_BYTES - 3 - self.len;
        let mut take = s.len().min(room);
        while !s.is_char_boundary(take) {
            take -= 1;
        }
        self.buf[self.len..self.len + take].copy_from_slice(&s.as_bytes()[..take]);
        self.len += take;
        if take < s.len() {
            self.cut = true;
            return Err(std::fmt::Error);
        }
        Ok(())
    }
}

/// Formats `origin: message` into a [`Line`] without allocating.
pub fn format_line(
    level: LogLevel,
    origin: std::fmt::Arguments,
    message: std::fmt::Arguments,
) -> Line {
    let mut bytes = [0u8; LINE_BYTES];
    let mut w = Cut {
        buf: &mut bytes,
        len: 0,
        cut: false,
    };
    let _ = write!(w, "{origin}");
    if w.len > 0 && !w.cut {
        let _ = w.write_str(": ");
    }
    if !w.cut {
        let _ = write!(w, "{message}");
    }
    let (mut len, cut) = (w.len, w.cut);
    if cut {
        bytes[len..len + 3].copy_from_slice(b"...");
        len += 3;
    }
    Line {
        level,
        len: len as u16,
        bytes,
    }
}

/// The logger: a queue of lines and a count of the ones dropped.
pub struct QueueLogger {
    queue: ArrayQueue<Line>,
    dropped: AtomicU64,
}

impl QueueLogger {
    pub fn new(capacity: usize) -> QueueLogger {
        QueueLogger {
            queue: ArrayQueue::new(capacity),
            dropped: AtomicU64::new(0),
        }
    }

    /// The oldest queued line.
    pub fn pop(&self) -> Option<Line> {
        self.queue.pop()
    }

    /// Lines dropped because the queue was full, since start.
    pub fn dropped(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }
}

impl Log for QueueLogger {
    fn log(&self, level: LogLevel, origin: std::fmt::Arguments, message: std::fmt::Arguments) {
        if self
            .queue
            .push(format_line(level, origin, message))
            .is_err()
        {
            self.dropped.fetch_add(1, Ordering::Relaxed);
        }
    }
}

static LOGGER: OnceLock<QueueLogger> = OnceLock::new();

/// Makes [`QueueLogger`] iceoryx2's logger for this process (once, before
/// any iceoryx2 call); false if iceoryx2 already had one.
pub fn install() -> bool {
    let logger = LOGGER.get_or_init(|| QueueLogger::new(CAPACITY));
    iceoryx2::prelude::set_logger(logger)
}

/// What iceoryx2 logged, as [`take_pending`] hands it on.
pub enum Pending<'a> {
    /// A line, `[level] origin: message`.
    Line(&'a str),
    /// Lines dropped in all (the queue was full), when more than last time.
    Dropped(u64),
}

/// Hands on what iceoryx2 logged since the last call, and how many lines
/// were dropped in all, if more than last time. For the main thread.
pub fn take_pending(mut each: impl FnMut(Pending<'_>)) {
    let Some(logger) = LOGGER.get() else { return };
    static REPORTED_DROPS: AtomicU64 = AtomicU64::new(0);
    while let Some(line) = logger.pop() {
        let text = format!("[{:?}] {}", line.level, line.text());
        each(Pending::Line(&text));
    }
    let dropped = logger.dropped();
    if dropped > REPORTED_DROPS.swap(dropped, Ordering::Relaxed) {
        each(Pending::Dropped(dropped));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(level: LogLevel, origin: &str, message: &str) -> Line {
        format_line(level, format_args!("{origin}"), format_args!("{message}"))
    }

    #[test]
    fn lines_read_origin_then_message() {
        assert_eq!(
            line(LogLevel::Error, "Publisher", "gone").text(),
            "Publisher: gone"
        );
        assert_eq!(
            format_line(LogLevel::Warn, format_args!(""), format_args!("plain")).text(),
            "plain"
        );
    }

    #[test]
    fn long_lines_are_cut_on_a_char_boundary_and_marked() {
        let long = "ä".repeat(400);
        let l = line(LogLevel::Info, "x", &long);
        assert!(l.text().ends_with("..."), "{}", l.text());
        assert!(l.text().len() <= LINE_BYTES);
        assert!(l.text().starts_with("x: ää"));
    }

    #[test]
    fn a_full_queue_drops_and_counts() {
        let q = QueueLogger::new(2);
        for i in 0..5 {
            q.log(LogLevel::Error, format_args!("t"), format_args!("line {i}"));
        }
        assert_eq!(q.dropped(), 3);
        assert_eq!(q.pop().unwrap().text(), "t: line 0");
        assert_eq!(q.pop().unwrap().text(), "t: line 1");
        assert!(q.pop().is_none());
    }
}
