//! Structural checks of MCAP records before the `mcap` crate parses them.
//!
//! The crate trusts the length prefixes inside a record: a string whose
//! `u32` prefix says 4 GiB is allocated before the read finds the record
//! short, and a chunk header's uncompressed size is reserved as given
//! (28 PB in one fuzzed file), which aborts the process. A log is a file
//! a user hands us, so every length is checked against the bytes that are
//! actually there (and chunk sizes against [`RECORD_LIMIT`]) first; a
//! violation is a [`SimError::LogFormat`]. Field layouts are those of the
//! MCAP specification (<https://mcap.dev/spec>), records 0x01 to 0x0F.

use crate::error::SimError;

/// Largest record, and largest decompressed chunk, accepted, bytes. The
/// writer's chunks are a few hundred kilobytes; 256 MiB is far above any
/// log quad-sim writes and bounds what a corrupt size can make us allocate.
pub(super) const RECORD_LIMIT: usize = 256 << 20;

/// The 8-byte magic at both ends of an MCAP file.
pub(super) const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

struct Cur<'a> {
    b: &'a [u8],
}

impl<'a> Cur<'a> {
    fn take(&mut self, n: u64, what: &str) -> Result<&'a [u8], String> {
        if n > self.b.len() as u64 {
            return Err(format!(
                "{what}: {n} bytes claimed, {} left in the record",
                self.b.len()
            ));
        }
        let (head, tail) = self.b.split_at(n as usize);
        self.b = tail;
        Ok(head)
    }
    fn uint(&mut self, size: u64, what: &str) -> Result<u64, String> {
        let s = self.take(size, what)?;
        Ok(s.iter().rev().fold(0u64, |acc, &x| (acc << 8) | x as u64))
    }
    /// A `u32`-prefixed string or byte array.
    fn prefixed32(&mut self, what: &str) -> Result<&'a [u8], String> {
        let n = self.uint(4, what)?;
        self.take(n, what)
    }
    /// A `u32`-byte-length map of string pairs.
    fn string_map(&mut self, what: &str) -> Result<(), String> {
        let mut inner = Cur {
            b: self.prefixed32(what)?,
        };
        while !inner.b.is_empty() {
            inner.prefixed32(what)?;
            inner.prefixed32(what)?;
        }
        Ok(())
    }
}

/// Checks the length-prefixed fields of one record body.
pub(super) fn check_record(opcode: u8, body: &[u8]) -> Result<(), SimError> {
    check(opcode, body).map_err(|e| SimError::LogFormat {
        reason: format!("corrupt record 0x{opcode:02x}: {e}"),
    })
}

fn check(opcode: u8, body: &[u8]) -> Result<(), String> {
    let mut c = Cur { b: body };
    match opcode {
        // Header: profile, library.
        0x01 => {
            c.prefixed32("profile")?;
            c.prefixed32("library")?;
        }
        // Footer, Message, SummaryOffset, DataEnd: fixed fields first.
        0x02 => {
            c.take(20, "footer")?;
        }
        0x05 => {
            c.take(22, "message header")?;
        }
        0x0E => {
            c.take(17, "summary offset")?;
        }
        0x0F => {
            c.take(4, "data end")?;
        }
        // Schema: id, name, encoding, data.
        0x03 => {
            c.take(2, "schema id")?;
            c.prefixed32("schema name")?;
            c.prefixed32("schema encoding")?;
            c.prefixed32("schema data")?;
        }
        // Channel: id, schema id, topic, message encoding, metadata.
        0x04 => {
            c.take(4, "channel ids")?;
            c.prefixed32("topic")?;
            c.prefixed32("message encoding")?;
            c.string_map("channel metadata")?;
        }
        // Chunk: times, uncompressed size and CRC, compression, records.
        0x06 => {
            c.take(16, "chunk times")?;
            let uncompressed = c.uint(8, "chunk size")?;
            if uncompressed > RECORD_LIMIT as u64 {
                return Err(format!(
                    "chunk claims {uncompressed} uncompressed bytes (limit {RECORD_LIMIT})"
                ));
            }
            c.take(4, "chunk crc")?;
            let compression = c.prefixed32("compression")?;
            let n = c.uint(8, "chunk records length")?;
            let records = c.take(n, "chunk records")?;
            if compression.is_empty() {
                check_records(records)?;
            }
        }
        // Message index: channel, (time, offset) pairs.
        0x07 => {
            c.take(2, "channel id")?;
            c.prefixed32("message index entries")?;
        }
        // Chunk index: times, offset, length, index offsets, index length,
        // compression, sizes.
        0x08 => {
            c.take(32, "chunk index")?;
            c.prefixed32("message index offsets")?;
            c.take(8, "message index length")?;
            c.prefixed32("compression")?;
            c.take(16, "chunk sizes")?;
        }
        // Attachment: times, name, media type, data, CRC.
        0x09 => {
            c.take(16, "attachment times")?;
            c.prefixed32("attachment name")?;
            c.prefixed32("media type")?;
            let n = c.uint(8, "attachment length")?;
            c.take(n, "attachment data")?;
            c.take(4, "attachment crc")?;
        }
        // Attachment index: offset, length, times, size, name, media type.
        0x0A => {
            c.take(40, "attachment index")?;
            c.prefixed32("attachment name")?;
            c.prefixed32("media type")?;
        }
        // Statistics: counts, times, per-channel counts.
        0x0B => {
            c.take(38, "statistics")?;
            c.prefixed32("channel message counts")?;
        }
        // Metadata: name, map.
        0x0C => {
            c.prefixed32("metadata name")?;
            c.string_map("metadata")?;
        }
        // Metadata index: offset, length, name.
        0x0D => {
            c.take(16, "metadata index")?;
            c.prefixed32("metadata name")?;
        }
        // Unknown records are skipped by the reader.
        _ => {}
    }
    Ok(())
}

/// Checks a run of records (opcode, `u64` length, body).
fn check_records(mut b: &[u8]) -> Result<(), String> {
    while !b.is_empty() {
        let mut c = Cur { b };
        let opcode = c.uint(1, "opcode")? as u8;
        let n = c.uint(8, "record length")?;
        let body = c.take(n, "record")?;
        check(opcode, body).map_err(|e| format!("record 0x{opcode:02x}: {e}"))?;
        b = c.b;
    }
    Ok(())
}

/// Checks every top-level record of a whole file (and the records of
/// uncompressed chunks); compressed chunks' records are checked one by one
/// as the reader decompresses them.
pub(super) fn check_file(bytes: &[u8]) -> Result<(), SimError> {
    let bad = |reason: String| SimError::LogFormat { reason };
    if bytes.len() < 2 * MAGIC.len() || &bytes[..MAGIC.len()] != MAGIC {
        return Err(bad("not an MCAP file (no magic)".to_string()));
    }
    let mut c = Cur {
        b: &bytes[MAGIC.len()..],
    };
    loop {
        if c.b == MAGIC {
            return Err(bad("no footer record before the end magic".to_string()));
        }
        let opcode = c.uint(1, "opcode").map_err(bad)? as u8;
        let n = c.uint(8, "record length").map_err(bad)?;
        if n > RECORD_LIMIT as u64 {
            return Err(bad(format!(
                "record 0x{opcode:02x} claims {n} bytes (limit {RECORD_LIMIT})"
            )));
        }
        let body = c
            .take(n, "record")
            .map_err(|e| bad(format!("truncated record 0x{opcode:02x}: {e}")))?;
        check_record(opcode, body)?;
        if opcode == 0x02 {
            return Ok(());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(opcode: u8, body: &[u8]) -> Vec<u8> {
        let mut v = vec![opcode];
        v.extend_from_slice(&(body.len() as u64).to_le_bytes());
        v.extend_from_slice(body);
        v
    }

    fn string(s: &[u8]) -> Vec<u8> {
        let mut v = (s.len() as u32).to_le_bytes().to_vec();
        v.extend_from_slice(s);
        v
    }

    fn file(records: &[Vec<u8>]) -> Vec<u8> {
        let mut v = MAGIC.to_vec();
        for r in records {
            v.extend_from_slice(r);
        }
        v.extend_from_slice(&record(0x02, &[0; 20]));
        v.extend_from_slice(MAGIC);
        v
    }

    #[test]
    fn well_formed_records_pass_and_lying_lengths_are_refused() {
        let header = [string(b"quad"), string(b"quad-sim")].concat();
        assert!(check_file(&file(&[record(0x01, &header)])).is_ok());
        // A profile string that claims 4 GiB.
        let mut lying = u32::MAX.to_le_bytes().to_vec();
        lying.extend_from_slice(b"quad");
        let e = check_file(&file(&[record(0x01, &lying)])).unwrap_err();
        assert!(e.to_string().contains("profile"), "{e}");
        // A chunk that claims 28 PB uncompressed.
        let mut chunk = vec![0u8; 16];
        chunk.extend_from_slice(&28_544_921_504_149_518u64.to_le_bytes());
        chunk.extend_from_slice(&[0; 4]);
        chunk.extend_from_slice(&string(b"lz4"));
        chunk.extend_from_slice(&0u64.to_le_bytes());
        let e = check_file(&file(&[record(0x06, &chunk)])).unwrap_err();
        assert!(e.to_string().contains("uncompressed"), "{e}");
        // A record longer than the file, and a file without a footer.
        let mut short = MAGIC.to_vec();
        short.extend_from_slice(&record(0x01, &header)[..12]);
        short.extend_from_slice(MAGIC);
        assert!(check_file(&short).is_err());
        assert!(check_file(&[MAGIC.as_slice(), MAGIC.as_slice()].concat()).is_err());
        assert!(check_file(b"not mcap").is_err());
    }

    #[test]
    fn uncompressed_chunk_records_are_checked_too() {
        let mut bad_channel = vec![0u8; 4];
        bad_channel.extend_from_slice(&1000u32.to_le_bytes());
        let inner = record(0x04, &bad_channel);
        let mut chunk = vec![0u8; 16];
        chunk.extend_from_slice(&(inner.len() as u64).to_le_bytes());
        chunk.extend_from_slice(&[0; 4]);
        chunk.extend_from_slice(&string(b""));
        chunk.extend_from_slice(&(inner.len() as u64).to_le_bytes());
        chunk.extend_from_slice(&inner);
        let e = check_file(&file(&[record(0x06, &chunk)])).unwrap_err();
        assert!(e.to_string().contains("topic"), "{e}");
    }
}
