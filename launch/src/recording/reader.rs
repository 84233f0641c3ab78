//! Reads a flight's recording back: its messages by channel, decoded, and
//! what its metadata says of the flight and of what was lost.

use super::schema::Recorded;
use super::writer::{FLIGHT_METADATA, LOSSES_METADATA};
use anyhow::{Context, Result, bail};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One message as recorded.
#[derive(Debug, Clone)]
pub struct Raw {
    pub topic: String,
    pub log_time_ns: u64,
    pub publish_time_ns: u64,
    pub data: Vec<u8>,
}

pub struct Recording {
    pub path: PathBuf,
    /// In the order they were written.
    pub messages: Vec<Raw>,
    /// Metadata records by name.
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
    /// The file ends before its summary (the launcher was killed): what
    /// was written up to its last flush.
    pub truncated: bool,
}

impl Recording {
    pub fn open(path: &Path) -> Result<Self> {
        let bytes =
            std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
        let not_mcap = || format!("{} is not an MCAP recording", path.display());
        let mut messages = Vec::new();
        let mut truncated = false;
        // A file cut short has no end magic: read what it holds.
        let whole_or_not = mcap::read::Options::IgnoreEndMagic.into();
        for m in
            mcap::MessageStream::new_with_options(&bytes, whole_or_not).with_context(not_mcap)?
        {
            match m {
                Ok(m) => messages.push(Raw {
                    topic: m.channel.topic.clone(),
                    log_time_ns: m.log_time,
                    publish_time_ns: m.publish_time,
                    data: m.data.into_owned(),
                }),
                Err(mcap::McapError::UnexpectedEof | mcap::McapError::UnexpectedEoc) => {
                    truncated = true;
                    break;
                }
                Err(e) => return Err(e).with_context(not_mcap),
            }
        }
        let mut metadata = BTreeMap::new();
        match mcap::Summary::read(&bytes) {
            Ok(Some(summary)) => {
                for index in &summary.metadata_indexes {
                    let m = mcap::read::metadata(&bytes, index).with_context(not_mcap)?;
                    metadata.insert(m.name, m.metadata);
                }
            }
            _ => truncated = true,
        }
        Ok(Self {
            path: path.to_path_buf(),
            messages,
            metadata,
            truncated,
        })
    }

    /// The messages of `M`'s channel, decoded, with their publish times.
    pub fn decoded<M: Recorded>(&self) -> Result<Vec<(M, u64)>> {
        self.messages
            .iter()
            .filter(|m| m.topic == M::TOPIC)
            .map(|m| {
                M::decode(&m.data)
                    .map(|d| (d, m.publish_time_ns))
                    .with_context(|| format!("{}: a message on {}", self.path.display(), M::TOPIC))
            })
            .collect()
    }

    /// Just the messages of `M`'s channel.
    pub fn all<M: Recorded>(&self) -> Result<Vec<M>> {
        Ok(self.decoded::<M>()?.into_iter().map(|(m, _)| m).collect())
    }

    /// What the flight's metadata says (`flight`, `scenario`, `controller`,
    /// `mode`, `ts_s`, `ticks`).
    pub fn flight(&self, key: &str) -> Option<&str> {
        self.metadata
            .get(FLIGHT_METADATA)?
            .get(key)
            .map(String::as_str)
    }

    /// Messages lost before they were recorded, as the file counts them.
    pub fn lost_messages(&self) -> Option<u64> {
        self.metadata
            .get(LOSSES_METADATA)?
            .get("total")?
            .parse()
            .ok()
    }

    /// Fails unless the recording is whole: finished, nothing lost. What
    /// a replay that compares every message needs.
    pub fn require_complete(&self) -> Result<()> {
        if self.truncated {
            bail!(
                "{} ends before its summary (its launcher stopped mid-flight): it cannot be verified",
                self.path.display()
            );
        }
        match self.lost_messages() {
            Some(0) => Ok(()),
            Some(n) => bail!(
                "{} lost {n} message(s) before they were recorded (real-time mode does not wait for the recorder): it cannot be verified",
                self.path.display()
            ),
            None => bail!("{} does not say what it lost", self.path.display()),
        }
    }
}
