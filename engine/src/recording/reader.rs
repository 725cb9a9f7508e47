//! Reading swarmsim's MCAP recordings back: run metadata, the scenario text,
//! per-step frames and keyframes. A file that is not an MCAP, is truncated or
//! is corrupt gives an error naming the file, never a panic.

use std::collections::BTreeMap;
use std::path::Path;

use super::frame::StepFrame;
use super::keyframe::Keyframe;
use super::mcap_sink::{KEYFRAME_TOPIC, RESULT_METADATA, RUN_METADATA, SCENARIO_ATTACHMENT, STATE_TOPIC};
use crate::error::{EngineError, Result};

/// One channel's facts, for `swarmsim info`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ChannelInfo {
    pub topic: String,
    pub message_encoding: String,
    pub schema: String,
    pub messages: u64,
}

/// A recording loaded in memory and checked.
pub struct RecordingFile {
    file: String,
    bytes: Vec<u8>,
    summary: mcap::Summary,
}

impl RecordingFile {
    pub fn open(path: &Path) -> Result<Self> {
        let file = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|source| EngineError::Read {
            file: file.clone(),
            source,
        })?;
        let bad = |reason: String| EngineError::BadRecording {
            file: file.clone(),
            reason,
        };
        if !bytes.starts_with(mcap::MAGIC) {
            return Err(bad(
                "not an MCAP file (it does not start with the MCAP magic bytes)".into()
            ));
        }
        let summary = match mcap::Summary::read(&bytes) {
            Ok(Some(summary)) => summary,
            Ok(None) => return Err(bad("the MCAP has no summary section (was it finalised?)".into())),
            Err(e) => return Err(bad(format!("truncated or corrupt MCAP: {e}"))),
        };
        Ok(Self { file, bytes, summary })
    }

    pub fn file(&self) -> &str {
        &self.file
    }

    pub fn size(&self) -> u64 {
        self.bytes.len() as u64
    }

    fn bad(&self, reason: impl Into<String>) -> EngineError {
        EngineError::BadRecording {
            file: self.file.clone(),
            reason: reason.into(),
        }
    }

    fn metadata(&self, name: &str) -> Result<Option<BTreeMap<String, String>>> {
        for index in &self.summary.metadata_indexes {
            if index.name == name {
                let record = mcap::read::metadata(&self.bytes, index)
                    .map_err(|e| self.bad(format!("metadata `{name}`: {e}")))?;
                return Ok(Some(record.metadata));
            }
        }
        Ok(None)
    }

    /// The `swarmsim.run` record: engine version, scenario, seed, max_steps, dt.
    pub fn run_metadata(&self) -> Result<BTreeMap<String, String>> {
        self.metadata(RUN_METADATA)?
            .ok_or_else(|| self.bad("not a swarmsim recording (no `swarmsim.run` metadata)"))
    }

    /// The `swarmsim.result` record, absent when the writer never finished.
    pub fn result_metadata(&self) -> Result<Option<BTreeMap<String, String>>> {
        self.metadata(RESULT_METADATA)
    }

    /// A numeric field of the run metadata.
    pub fn run_number(&self, key: &str) -> Result<u64> {
        let meta = self.run_metadata()?;
        meta.get(key)
            .and_then(|v| v.parse().ok())
            .ok_or_else(|| self.bad(format!("metadata field `{key}` is missing or not a number")))
    }

    /// The exact scenario text the run was made from.
    pub fn scenario_text(&self) -> Result<String> {
        for index in &self.summary.attachment_indexes {
            if index.name == SCENARIO_ATTACHMENT {
                let a = mcap::read::attachment(&self.bytes, index).map_err(|e| self.bad(format!("attachment: {e}")))?;
                return String::from_utf8(a.data.into_owned())
                    .map_err(|_| self.bad("the scenario attachment is not UTF-8"));
            }
        }
        Err(self.bad("no scenario attachment"))
    }

    fn messages_on(&self, topic: &'static str) -> impl Iterator<Item = Result<Vec<u8>>> + '_ {
        let stream = mcap::MessageStream::new(&self.bytes);
        let file = self.file.clone();
        let bad = move |e: mcap::McapError| EngineError::BadRecording {
            file: file.clone(),
            reason: format!("reading messages: {e}"),
        };
        let (first_error, stream) = match stream {
            Ok(s) => (None, Some(s)),
            Err(e) => (Some(Err(bad.clone()(e))), None),
        };
        first_error
            .into_iter()
            .chain(stream.into_iter().flatten().filter_map(move |m| match m {
                Ok(m) if m.channel.topic == topic => Some(Ok(m.data.into_owned())),
                Ok(_) => None,
                Err(e) => Some(Err(bad(e))),
            }))
    }

    /// Every recorded step, in order.
    pub fn frames(&self) -> impl Iterator<Item = Result<StepFrame>> + '_ {
        self.messages_on(STATE_TOPIC).map(move |data| {
            let data = data?;
            ciborium::from_reader(data.as_slice())
                .map_err(|e| self.bad(format!("a state message does not decode: {e}")))
        })
    }

    /// The latest keyframe at or before `step`.
    pub fn keyframe_at_or_before(&self, step: u64) -> Result<Option<Keyframe>> {
        let mut best: Option<Keyframe> = None;
        for data in self.messages_on(KEYFRAME_TOPIC) {
            let data = data?;
            let k: Keyframe = ciborium::from_reader(data.as_slice())
                .map_err(|e| self.bad(format!("a keyframe does not decode: {e}")))?;
            if k.step <= step && best.as_ref().is_none_or(|b| k.step > b.step) {
                best = Some(k);
            }
        }
        Ok(best)
    }

    /// Channels with their message counts, by topic.
    pub fn channels(&self) -> Vec<ChannelInfo> {
        let counts = self
            .summary
            .stats
            .as_ref()
            .map(|s| s.channel_message_counts.clone())
            .unwrap_or_default();
        let mut out: Vec<ChannelInfo> = self
            .summary
            .channels
            .values()
            .map(|c| ChannelInfo {
                topic: c.topic.clone(),
                message_encoding: c.message_encoding.clone(),
                schema: c.schema.as_ref().map_or(String::new(), |s| s.name.clone()),
                messages: counts.get(&c.id).copied().unwrap_or(0),
            })
            .collect();
        out.sort_by(|a, b| a.topic.cmp(&b.topic));
        out
    }

    /// Total messages in the file.
    pub fn message_count(&self) -> u64 {
        self.summary.stats.as_ref().map_or(0, |s| s.message_count)
    }
}
