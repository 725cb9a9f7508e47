//! Walking an MCAP's records by hand, before the mcap crate reads them.

/// Largest chunk swarmsim writes is 1 MiB uncompressed; anything claiming far
/// more is corrupt.
const MAX_CHUNK_BYTES: u64 = 64 << 20;

/// How far the data section's records read.
pub(crate) struct Walk {
    /// Offset of the first record not walked: the data-end record of a
    /// finalised file, else the first incomplete or corrupt one.
    pub(crate) end: usize,
    /// Why the walk stopped short of a data-end record (`None` when it reached one).
    pub(crate) stopped: Option<String>,
}

/// Walks the data section's records before the mcap crate reads them. The
/// crate trusts the lengths it finds and reserves memory for them, so one
/// flipped bit in a chunk could ask for exabytes and abort the process: each
/// chunk is decompressed here, its CRC checked and its inner records walked.
pub(crate) fn walk_records(bytes: &[u8]) -> Walk {
    const CHUNK: u8 = 0x06;
    const DATA_END: u8 = 0x0F;
    let mut at = mcap::MAGIC.len();
    loop {
        let (opcode, body) = match record_at(bytes, at) {
            Ok(record) => record,
            Err(reason) => {
                return Walk {
                    end: at,
                    stopped: Some(reason),
                };
            }
        };
        if opcode == CHUNK
            && let Err(e) = check_chunk(body)
        {
            return Walk {
                end: at,
                stopped: Some(format!("chunk at byte {at}: {e}")),
            };
        }
        if opcode == DATA_END {
            return Walk { end: at, stopped: None };
        }
        at += 9 + body.len();
    }
}

/// The opcode and body of the record at `at`, if it fits in `bytes`.
fn record_at(bytes: &[u8], at: usize) -> Result<(u8, &[u8]), String> {
    let (Some(&opcode), Some(length)) = (bytes.get(at), u64_at(bytes, at + 1)) else {
        return Err(format!("truncated at byte {at}"));
    };
    let body = at + 9;
    if length > (bytes.len() - body) as u64 {
        return Err(format!(
            "record at byte {at} claims {length} bytes, past the end of the file"
        ));
    }
    Ok((opcode, &bytes[body..body + length as usize]))
}

fn u64_at(bytes: &[u8], at: usize) -> Option<u64> {
    bytes
        .get(at..at + 8)
        .map(|b| u64::from_le_bytes(b.try_into().expect("8 bytes")))
}

fn check_chunk(body: &[u8]) -> Result<(), String> {
    // start time, end time, uncompressed size, CRC, compression string, records.
    let uncompressed = u64_at(body, 16).ok_or("cut short")?;
    let crc = body
        .get(24..28)
        .map(|b| u32::from_le_bytes(b.try_into().expect("4 bytes")))
        .ok_or("cut short")?;
    let name_len = body
        .get(28..32)
        .map(|b| u32::from_le_bytes(b.try_into().expect("4 bytes")))
        .ok_or("cut short")? as usize;
    let name = body.get(32..32 + name_len).ok_or("cut short")?;
    let records_len = u64_at(body, 32 + name_len).ok_or("cut short")?;
    let records = body
        .get(40 + name_len..)
        .filter(|r| r.len() as u64 == records_len)
        .ok_or("records length is wrong")?;
    if uncompressed > MAX_CHUNK_BYTES {
        return Err(format!("claims {uncompressed} uncompressed bytes"));
    }
    let data = match name {
        b"" => records.to_vec(),
        b"zstd" => zstd::bulk::decompress(records, uncompressed as usize).map_err(|e| format!("zstd: {e}"))?,
        other => return Err(format!("unexpected compression `{}`", String::from_utf8_lossy(other))),
    };
    if data.len() as u64 != uncompressed {
        return Err("decompressed size differs from the header".into());
    }
    if crc != 0 && crc32fast::hash(&data) != crc {
        return Err("CRC mismatch".into());
    }
    let mut at = 0;
    while at < data.len() {
        let (_, inner) = record_at(&data, at)?;
        at += 9 + inner.len();
    }
    Ok(())
}
