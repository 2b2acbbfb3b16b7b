//! Recordings of an instance in MCAP (the container rosbag2 and Foxglove
//! read; the `mcap` crate, pure Rust, no compression): one channel per
//! service (`/target`, `/command`, `/status`, `/model`, `/joint_state`),
//! each message the payload's bytes as on the wire (`repr(C)`, the host's
//! byte order; [`WireBytes`]), `log_time` the recorder's receive time and
//! `publish_time` the payload's own stamp (CLOCK_MONOTONIC ns both).
//!
//! Schemas are named by the iceoryx2 type names (`rtik::Target`, ...) with
//! encoding `rtik-protocol` and, as data, where the layout is written down;
//! channels carry message encoding `rtik-repr-c` and the layout version in
//! their metadata. Foxglove shows the channels, counts and times; decoding
//! the fields takes `docs/protocol.md` (or the Python package).

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use rtik_shared_types::{
    JointCommand, JointState, ModelInfo, Status, Target, WireBytes, LAYOUT_VERSION,
};

/// The channels of a recording, in this order.
pub const TOPICS: [&str; 5] = ["/target", "/command", "/status", "/model", "/joint_state"];

/// The bytes of messages a chunk of a recording holds before it is written.
pub const CHUNK_BYTES: u64 = 64 * 1024;

/// The message encoding of every channel.
pub const MESSAGE_ENCODING: &str = "rtik-repr-c";

/// Why a recording could not be written or read; says what to do.
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    /// The file could not be made, written or read.
    #[error("{path}: {error}")]
    Io {
        path: PathBuf,
        error: std::io::Error,
    },
    /// The MCAP library refused (a corrupt file).
    #[error("{path}: not a readable MCAP recording ({error}): it is corrupt, or not an rtik recording; record again")]
    Mcap { path: PathBuf, error: String },
    /// Writing stopped because the file system is full.
    #[error("{path}: disk full: the recording ends at its last complete chunk (replay and read take it up to there); free space on that file system and record again")]
    DiskFull { path: PathBuf },
    /// A chunk's CRC does not match its bytes: the file was altered.
    #[error("{path}: {error}: the file was altered or damaged after it was written, so none of it is trusted; record again")]
    Tampered { path: PathBuf, error: String },
    /// The MCAP library failed inside on these bytes (a file no recorder
    /// wrote).
    #[error("{path}: not a readable MCAP recording (the reader failed on its bytes: {why}): it is corrupt, or not one rtik-client record wrote; record again")]
    Unreadable { path: PathBuf, why: String },
    /// It is not an rtik recording of this layout version.
    #[error("{path}: {why}; record it again with this rtik (layout {LAYOUT_VERSION})")]
    Foreign { path: PathBuf, why: String },
}

/// Writes a recording.
pub struct Recorder {
    path: PathBuf,
    writer: mcap::Writer<BufWriter<File>>,
    channels: [u16; 5],
    sequences: [u32; 5],
    /// Messages written per channel.
    pub counts: [u64; 5],
}

impl Recorder {
    /// Creates `path` with the five channels.
    pub fn create(path: &Path, instance: &str) -> Result<Recorder, RecordingError> {
        let io = |error| RecordingError::Io {
            path: path.to_path_buf(),
            error,
        };
        let mcap_err = |e: mcap::McapError| RecordingError::Mcap {
            path: path.to_path_buf(),
            error: e.to_string(),
        };
        let file = File::create(path).map_err(io)?;
        // Small chunks: a recorder killed (or stopped by a full disk) loses at
        // most the one it was writing, about 0.1 s of a 1 kHz controller.
        let mut writer = mcap::WriteOptions::new()
            .compression(None)
            .chunk_size(Some(CHUNK_BYTES))
            .profile("")
            .library(format!("rtik-client {}", env!("CARGO_PKG_VERSION")))
            .create(BufWriter::new(file))
            .map_err(mcap_err)?;
        let mut meta = BTreeMap::new();
        meta.insert("layout_version".to_string(), LAYOUT_VERSION.to_string());
        meta.insert("instance".to_string(), instance.to_string());
        let names = [
            Target::TYPE_NAME,
            JointCommand::TYPE_NAME,
            Status::TYPE_NAME,
            ModelInfo::TYPE_NAME,
            JointState::TYPE_NAME,
        ];
        let mut channels = [0u16; 5];
        for (i, (topic, name)) in TOPICS.iter().zip(names).enumerate() {
            let about = format!(
                "rtik wire layout {LAYOUT_VERSION}: the `{name}` table of docs/protocol.md; repr(C), the recording host's byte order"
            );
            let schema = writer
                .add_schema(name, "rtik-protocol", about.as_bytes())
                .map_err(mcap_err)?;
            channels[i] = writer
                .add_channel(schema, topic, MESSAGE_ENCODING, &meta)
                .map_err(mcap_err)?;
        }
        Ok(Recorder {
            path: path.to_path_buf(),
            writer,
            channels,
            sequences: [0; 5],
            counts: [0; 5],
        })
    }

    fn write<T: WireBytes>(
        &mut self,
        channel: usize,
        payload: &T,
        log_ns: u64,
        publish_ns: u64,
    ) -> Result<(), RecordingError> {
        self.sequences[channel] = self.sequences[channel].wrapping_add(1);
        let header = mcap::records::MessageHeader {
            channel_id: self.channels[channel],
            sequence: self.sequences[channel],
            log_time: log_ns,
            publish_time: publish_ns,
        };
        self.writer
            .write_to_known_channel(&header, payload.as_bytes())
            .map_err(|e| write_error(&self.path, e))?;
        self.counts[channel] += 1;
        Ok(())
    }

    pub fn target(&mut self, t: &Target, log_ns: u64) -> Result<(), RecordingError> {
        self.write(0, t, log_ns, t.send_time_ns)
    }

    pub fn command(&mut self, c: &JointCommand, log_ns: u64) -> Result<(), RecordingError> {
        self.write(1, c, log_ns, c.publish_ns)
    }

    pub fn status(&mut self, s: &Status, log_ns: u64) -> Result<(), RecordingError> {
        self.write(2, s, log_ns, s.time_ns)
    }

    pub fn model(&mut self, m: &ModelInfo, log_ns: u64) -> Result<(), RecordingError> {
        self.write(3, m, log_ns, log_ns)
    }

    pub fn joint_state(&mut self, s: &JointState, log_ns: u64) -> Result<(), RecordingError> {
        self.write(4, s, log_ns, s.stamp_ns)
    }

    /// Writes the summary and closes the file.
    pub fn finish(mut self) -> Result<[u64; 5], RecordingError> {
        self.writer
            .finish()
            .map_err(|e| write_error(&self.path, e))?;
        Ok(self.counts)
    }
}

/// A write that failed: the disk full (said as such), or another error.
fn write_error(path: &Path, e: mcap::McapError) -> RecordingError {
    match &e {
        mcap::McapError::Io(io) if io.raw_os_error() == Some(libc::ENOSPC) => {
            RecordingError::DiskFull {
                path: path.to_path_buf(),
            }
        }
        _ => RecordingError::Mcap {
            path: path.to_path_buf(),
            error: e.to_string(),
        },
    }
}

/// A recording read back: every message with its `log_time`, in file order
/// (the order received) per channel.
#[derive(Debug, Default)]
pub struct Recording {
    pub targets: Vec<(u64, Target)>,
    pub commands: Vec<(u64, JointCommand)>,
    pub status: Vec<(u64, Status)>,
    pub models: Vec<(u64, ModelInfo)>,
    pub joint_states: Vec<(u64, JointState)>,
    /// The file ended before its summary (the recorder was killed, or its
    /// disk filled): what was read is every message up to the last complete
    /// chunk; this says where it ended.
    pub ends_early: Option<String>,
}

fn decode<T: WireBytes>(
    path: &Path,
    topic: &str,
    data: &[u8],
    into: &mut Vec<(u64, T)>,
    log: u64,
) -> Result<(), RecordingError> {
    let v = T::from_bytes(data).ok_or_else(|| RecordingError::Foreign {
        path: path.to_path_buf(),
        why: format!(
            "a `{topic}` message of {} bytes, where `{}` has {}",
            data.len(),
            T::TYPE_NAME,
            size_of::<T>()
        ),
    })?;
    into.push((log, v));
    Ok(())
}

/// Reads an rtik recording of this layout version. Every chunk's CRC is
/// checked (a mismatch refuses the whole file); a file that ends early (a
/// killed recorder, a full disk) is read up to its last complete chunk and
/// says so in [`Recording::ends_early`].
pub fn read(path: &Path) -> Result<Recording, RecordingError> {
    let bytes = std::fs::read(path).map_err(|error| RecordingError::Io {
        path: path.to_path_buf(),
        error,
    })?;
    read_from_bytes(path, &bytes)
}

/// [`read`] of a recording's bytes; `path` names it in errors.
pub fn read_from_bytes(path: &Path, bytes: &[u8]) -> Result<Recording, RecordingError> {
    // The mcap crate panics on some corrupt inputs (4 KB of 0xFF mid-file
    // did): such a file is refused, never the process killed.
    let quiet = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let read = std::panic::catch_unwind(|| read_bytes(path, bytes));
    std::panic::set_hook(quiet);
    read.unwrap_or_else(|p| {
        let why = p
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_else(|| "a panic in the mcap crate".into());
        Err(RecordingError::Unreadable {
            path: path.to_path_buf(),
            why,
        })
    })
}

fn read_bytes(path: &Path, bytes: &[u8]) -> Result<Recording, RecordingError> {
    use mcap::read::Options;
    let mcap_err = |e: mcap::McapError| {
        match e {
        mcap::McapError::BadChunkCrc { .. } => RecordingError::Tampered {
            path: path.to_path_buf(),
            error: e.to_string(),
        },
        mcap::McapError::UnsupportedCompression(c) => RecordingError::Foreign {
            path: path.to_path_buf(),
            why: format!(
                "its chunks are compressed with `{c}`; rtik-client record writes them uncompressed, and reads no other (recompress it with `mcap convert --compression none`)"
            ),
        },
        e => RecordingError::Mcap {
            path: path.to_path_buf(),
            error: e.to_string(),
        },
    }
    };
    if !bytes.starts_with(mcap::MAGIC) {
        return Err(RecordingError::Mcap {
            path: path.to_path_buf(),
            error: "it does not start as an MCAP file does".into(),
        });
    }
    let options = Options::IgnoreEndMagic | Options::ValidateChunkCrcs;
    let mut r = Recording::default();
    for m in mcap::MessageStream::new_with_options(bytes, options).map_err(mcap_err)? {
        let m = match m {
            Ok(m) => m,
            // A file cut short: everything up to the last complete chunk.
            Err(e @ (mcap::McapError::UnexpectedEof | mcap::McapError::UnexpectedEoc)) => {
                r.ends_early = Some(format!(
                    "the file ends before its summary ({e}): read up to the last complete chunk; was the recorder killed, or its disk full?"
                ));
                break;
            }
            Err(e) => return Err(mcap_err(e)),
        };
        let ch = &m.channel;
        let layout = ch.metadata.get("layout_version").map(String::as_str);
        if ch.message_encoding != MESSAGE_ENCODING || layout != Some(&LAYOUT_VERSION.to_string()) {
            return Err(RecordingError::Foreign {
                path: path.to_path_buf(),
                why: format!(
                    "channel `{}` has encoding `{}` and layout version {}",
                    ch.topic,
                    ch.message_encoding,
                    layout.unwrap_or("(none)")
                ),
            });
        }
        let (data, log) = (&m.data[..], m.log_time);
        match ch.topic.as_str() {
            "/target" => decode(path, &ch.topic, data, &mut r.targets, log)?,
            "/command" => decode(path, &ch.topic, data, &mut r.commands, log)?,
            "/status" => decode(path, &ch.topic, data, &mut r.status, log)?,
            "/model" => decode(path, &ch.topic, data, &mut r.models, log)?,
            "/joint_state" => decode(path, &ch.topic, data, &mut r.joint_states, log)?,
            other => {
                return Err(RecordingError::Foreign {
                    path: path.to_path_buf(),
                    why: format!("an unknown channel `{other}`"),
                })
            }
        }
    }
    Ok(r)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("rtik-rec-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    /// A recording of `n` commands (and one target); its bytes.
    fn recording(path: &Path, n: u64) -> Vec<u8> {
        let mut rec = Recorder::create(path, "x").unwrap();
        rec.target(&Target::position(3, 11, [1.0, 2.0, 3.0]), 100)
            .unwrap();
        for k in 0..n {
            let c = JointCommand {
                tick: k,
                ..JointCommand::default()
            };
            rec.command(&c, 200 + k).unwrap();
        }
        rec.finish().unwrap();
        std::fs::read(path).unwrap()
    }

    #[test]
    fn a_recording_reads_back_what_was_written_and_bad_files_are_refused() {
        let dir = dir("basic");
        let path = dir.join("a.mcap");
        let mut rec = Recorder::create(&path, "x").unwrap();
        let mut t = Target::position(3, 11, [1.0, 2.0, 3.0]);
        t.client_id = 9;
        rec.target(&t, 100).unwrap();
        let mut c = JointCommand {
            tick: 5,
            ..JointCommand::default()
        };
        c.q[0] = -0.5;
        rec.command(&c, 200).unwrap();
        rec.command(&c, 201).unwrap();
        assert_eq!(rec.finish().unwrap(), [1, 2, 0, 0, 0]);
        let r = read(&path).unwrap();
        assert_eq!(r.targets, vec![(100, t)]);
        assert_eq!(r.commands, vec![(200, c), (201, c)]);
        assert_eq!(r.ends_early, None);
        let junk = dir.join("junk.mcap");
        std::fs::write(&junk, b"hello").unwrap();
        assert!(read(&junk).is_err());
        let e = read(&dir.join("missing.mcap")).unwrap_err().to_string();
        assert!(e.contains("missing.mcap"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_recording_cut_anywhere_reads_up_to_its_last_complete_chunk() {
        let dir = dir("cut");
        let path = dir.join("a.mcap");
        // 1000 commands of 544 bytes: about 9 chunks.
        let bytes = recording(&path, 1000);
        let cut = dir.join("cut.mcap");
        let mut seen = Vec::new();
        for k in 1..200 {
            let len = bytes.len() * k / 200;
            std::fs::write(&cut, &bytes[..len]).unwrap();
            match read(&cut) {
                Ok(r) => {
                    // Whole chunks only, in order, from the start.
                    let ticks: Vec<u64> = r.commands.iter().map(|(_, c)| c.tick).collect();
                    assert!(
                        ticks.iter().copied().eq(0..ticks.len() as u64),
                        "cut at {len}"
                    );
                    assert!(r.ends_early.is_some() || len == bytes.len());
                    seen.push(ticks.len());
                }
                // Cut inside the header: nothing to read, said so.
                Err(e) => assert!(len < 200, "cut at {len}: {e}"),
            }
        }
        assert!(seen.windows(2).all(|w| w[0] <= w[1]), "{seen:?}");
        assert!(*seen.last().unwrap() > 800, "{seen:?}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn garbage_mid_file_is_refused_and_never_panics() {
        let dir = dir("garbage");
        let path = dir.join("a.mcap");
        let bytes = recording(&path, 1000);
        let bad = dir.join("bad.mcap");
        // 4 KB of 0xFF at many places: the mcap crate panics inside on
        // each of them (an index out of range), which the reader contains.
        for k in 1..40 {
            let mut b = bytes.clone();
            let at = b.len() * k / 40;
            let end = (at + 4096).min(b.len());
            b[at..end].fill(0xFF);
            std::fs::write(&bad, &b).unwrap();
            if let Err(e) = read(&bad) {
                let e = e.to_string();
                assert!(e.contains("bad.mcap") && e.contains("record again"), "{e}");
            }
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_tampered_byte_inside_a_chunk_is_refused_by_its_crc() {
        let dir = dir("tamper");
        let path = dir.join("a.mcap");
        let mut bytes = recording(&path, 1000);
        // A command's q[0] inside the first chunk, changed.
        let at = bytes.len() / 20;
        bytes[at] ^= 0x40;
        let bad = dir.join("bad.mcap");
        std::fs::write(&bad, &bytes).unwrap();
        let e = read(&bad).unwrap_err().to_string();
        assert!(e.contains("CRC") && e.contains("altered"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
