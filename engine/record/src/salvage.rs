//! What a killed run leaves: an MCAP with no summary or footer, and perhaps a
//! last chunk cut off mid-write. Everything up to the last complete record
//! survives; this module finds that point and rebuilds a finalised MCAP from
//! the records before it.

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::io::Cursor;

use mcap::records::{Metadata, Record};

use crate::mcap_sink::{RESULT_METADATA, STATE_TOPIC, write_options};
use crate::records::walk_records;
use swarmsim_core::capture::frame::StepFrame;

const DATA_END: u8 = 0x0F;

/// A finalised MCAP rebuilt from an unfinished one.
pub struct Salvaged {
    /// The rebuilt file: the same metadata, attachments and messages, with a summary.
    pub bytes: Vec<u8>,
    /// Bytes of the original file in complete records (the rest is lost).
    pub kept: u64,
    /// The last recorded step and its state hash, if any step survived.
    pub last_step: Option<(u64, u64)>,
}

/// The complete records of `bytes` (an unfinished MCAP), as a readable file:
/// the prefix, then a data-end record, an empty footer and the closing magic.
fn closed_prefix(bytes: &[u8], end: usize) -> Vec<u8> {
    let mut out = Vec::with_capacity(end + 64);
    out.extend_from_slice(&bytes[..end]);
    // Data end: the data section's CRC, 0 = not given.
    out.push(DATA_END);
    out.extend_from_slice(&4u64.to_le_bytes());
    out.extend_from_slice(&0u32.to_le_bytes());
    // Footer: no summary section.
    out.push(0x02);
    out.extend_from_slice(&20u64.to_le_bytes());
    out.extend_from_slice(&[0u8; 20]);
    out.extend_from_slice(mcap::MAGIC);
    out
}

/// Rebuilds an unfinished MCAP into a finalised one holding every complete
/// record. With `mark_incomplete`, the rebuilt file also gets a
/// `swarmsim.result` record saying `complete = false` at the last step.
pub fn salvage(bytes: &[u8], mark_incomplete: bool) -> Result<Salvaged, String> {
    if !bytes.starts_with(mcap::MAGIC) {
        return Err("not an MCAP file (it does not start with the MCAP magic bytes)".into());
    }
    let walk = walk_records(bytes);
    if walk.stopped.is_none() {
        return Err("the file is finalised; nothing to recover".into());
    }
    rebuild(bytes, walk.end, mark_incomplete)
}

/// A finalised MCAP holding the records of `bytes` before `end`.
pub(crate) fn rebuild(bytes: &[u8], end: usize, mark_incomplete: bool) -> Result<Salvaged, String> {
    let closed = closed_prefix(bytes, end);
    let mut writer = write_options()
        .create(Cursor::new(Vec::new()))
        .map_err(|e| format!("cannot start the rebuilt file: {e}"))?;
    let mut had_result = false;
    for record in mcap::read::LinearReader::new(&closed).map_err(|e| e.to_string())? {
        match record.map_err(|e| format!("reading the surviving records: {e}"))? {
            Record::Metadata(m) => {
                had_result |= m.name == RESULT_METADATA;
                writer.write_metadata(&m).map_err(|e| e.to_string())?;
            }
            Record::Attachment { header, data, .. } => writer
                .attach(&mcap::Attachment {
                    log_time: header.log_time,
                    create_time: header.create_time,
                    name: header.name,
                    media_type: header.media_type,
                    data: Cow::Borrowed(&data),
                })
                .map_err(|e| e.to_string())?,
            _ => {}
        }
    }
    let mut last_state: Option<Vec<u8>> = None;
    for message in mcap::MessageStream::new(&closed).map_err(|e| e.to_string())? {
        let message = message.map_err(|e| format!("reading the surviving messages: {e}"))?;
        if message.channel.topic == STATE_TOPIC {
            last_state = Some(message.data.to_vec());
        }
        writer.write(&message).map_err(|e| e.to_string())?;
    }
    let last_step = match last_state {
        Some(data) => {
            // Step and hash are stored whole even in a state stored as a difference.
            let frame: StepFrame =
                ciborium::from_reader(data.as_slice()).map_err(|e| format!("the last state does not decode: {e}"))?;
            Some((frame.step, frame.hash))
        }
        None => None,
    };
    if mark_incomplete && !had_result {
        let (steps, hash) = last_step.unwrap_or((0, 0));
        let mut m = BTreeMap::new();
        m.insert("complete".into(), "false".into());
        m.insert("steps".into(), steps.to_string());
        m.insert("final_hash".into(), format!("{hash:016x}"));
        m.insert("recovered".into(), "true".into());
        writer
            .write_metadata(&Metadata {
                name: RESULT_METADATA.into(),
                metadata: m,
            })
            .map_err(|e| e.to_string())?;
    }
    writer.finish().map_err(|e| e.to_string())?;
    Ok(Salvaged {
        bytes: writer.into_inner().into_inner(),
        kept: end as u64,
        last_step,
    })
}
