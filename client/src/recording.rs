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

/// The message encoding of every channel.
pub const MESSAGE_ENCODING: &str = "rtik-repr-c";

/// Why a recording could not be written or read; says what to do.
#[derive(Debug)]
pub enum RecordingError {
    /// The file could not be made, written or read.
    Io {
        path: PathBuf,
        error: std::io::Error,
    },
    /// The MCAP library refused (a corrupt or truncated file).
    Mcap { path: PathBuf, error: String },
    /// It is not an rtik recording of this layout version.
    Foreign { path: PathBuf, why: String },
}

impl std::fmt::Display for RecordingError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RecordingError::Io { path, error } => write!(f, "{}: {error}", path.display()),
            RecordingError::Mcap { path, error } => write!(
                f,
                "{}: not a readable MCAP file ({error}); was the recorder stopped before it finished writing? record again",
                path.display()
            ),
            RecordingError::Foreign { path, why } => write!(
                f,
                "{}: {why}; record it again with this rtik (layout {LAYOUT_VERSION})",
                path.display()
            ),
        }
    }
}

impl std::error::Error for RecordingError {}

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
        let mut writer = mcap::WriteOptions::new()
            .compression(None)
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
            .map_err(|e| RecordingError::Mcap {
                path: self.path.clone(),
                error: e.to_string(),
            })?;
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
        self.writer.finish().map_err(|e| RecordingError::Mcap {
            path: self.path.clone(),
            error: e.to_string(),
        })?;
        Ok(self.counts)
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

/// Reads an rtik recording of this layout version.
pub fn read(path: &Path) -> Result<Recording, RecordingError> {
    let bytes = std::fs::read(path).map_err(|error| RecordingError::Io {
        path: path.to_path_buf(),
        error,
    })?;
    let mcap_err = |e: mcap::McapError| RecordingError::Mcap {
        path: path.to_path_buf(),
        error: e.to_string(),
    };
    let mut r = Recording::default();
    for m in mcap::MessageStream::new(&bytes).map_err(mcap_err)? {
        let m = m.map_err(mcap_err)?;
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

    #[test]
    fn a_recording_reads_back_what_was_written_and_bad_files_are_refused() {
        let dir = std::env::temp_dir().join(format!("rtik-rec-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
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
        // A truncated file, and a file that is not MCAP, say so.
        let bytes = std::fs::read(&path).unwrap();
        let cut = dir.join("cut.mcap");
        std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
        let e = read(&cut).unwrap_err().to_string();
        assert!(e.contains("not a readable MCAP file"), "{e}");
        let junk = dir.join("junk.mcap");
        std::fs::write(&junk, b"hello").unwrap();
        assert!(read(&junk).is_err());
        let e = read(&dir.join("missing.mcap")).unwrap_err().to_string();
        assert!(e.contains("missing.mcap"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
