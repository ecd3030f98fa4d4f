//! A log cut at any byte reads back as exactly the messages of its complete chunks.
//!
//! The expectations come from the complete file through the mcap crate's indexed reader
//! (its summary's chunk and metadata indexes) and from walking the MCAP record framing
//! (opcode u8, length u64 LE) by hand: never from `log::read` itself.

use std::collections::BTreeMap;
use std::path::PathBuf;

use rhi_view::ViewError;
use rhi_view::log::{
    self, FreeEnergy, Joints, LogCompression, LogEnd, LogOptions, SkinProximity, TrialLog, topics,
};

const MAGIC_LEN: usize = 8;
const OP_FOOTER: u8 = 0x02;
const OP_CHUNK: u8 = 0x06;
const OP_DATA_END: u8 = 0x0F;

fn temp_path(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("rhi-sim-{}-{name}.mcap", std::process::id()))
}

/// Writes a 6 s trial of three topics at 20 Hz in small chunks, with a metadata record.
fn write_log(path: &std::path::Path, compression: LogCompression) -> Vec<u8> {
    let mut log = TrialLog::create_with(
        path,
        LogOptions {
            compression,
            chunk_size_bytes: 4 * 1024,
            flush_interval_s: 1.0,
            live: None,
        },
    )
    .unwrap();
    let mut entries = BTreeMap::new();
    entries.insert("seed".to_owned(), "7".to_owned());
    log.write_metadata("rhi.trial", entries).unwrap();
    for k in 0..120u32 {
        let t = f64::from(k) * 0.05;
        log.write(
            topics::JOINTS_TRUE,
            t,
            &Joints {
                angles_rad: vec![t.sin(), t.cos(), 1.0 / (1.0 + t)],
            },
        )
        .unwrap();
        let proximity = (0..117).map(|i| f64::from(i) / 117.0 * (t / 6.0)).collect();
        log.write(
            topics::SKIN_PROXIMITY,
            t,
            &SkinProximity {
                proximity,
                touch: f64::from(k % 2),
            },
        )
        .unwrap();
        log.write(topics::ESTIMATOR_FREE_ENERGY, t, &FreeEnergy { f: -t * t })
            .unwrap();
    }
    log.finish().unwrap();
    std::fs::read(path).unwrap()
}

/// (opcode, start, end) of every top-level record, walking the framing from the magic.
fn records(bytes: &[u8]) -> Vec<(u8, usize, usize)> {
    let mut at = MAGIC_LEN;
    let mut out = Vec::new();
    loop {
        let opcode = bytes[at];
        let len = u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) as usize;
        let end = at + 9 + len;
        out.push((opcode, at, end));
        at = end;
        if opcode == OP_FOOTER {
            assert_eq!(at + MAGIC_LEN, bytes.len());
            return out;
        }
    }
}

/// A message as (topic, log time ns, JSON).
type Row = (String, u64, serde_json::Value);

/// Each chunk's end offset and messages, and each metadata record's end offset and name.
type Expected = (Vec<(usize, Vec<Row>)>, Vec<(usize, String)>);

/// The messages of the complete file per chunk, by its summary's chunk indexes, with the
/// end offset of each chunk; and each metadata record's end offset and name.
fn expected_by_chunk(bytes: &[u8]) -> Expected {
    let summary = mcap::Summary::read(bytes).unwrap().unwrap();
    let mut chunks = Vec::new();
    for index in &summary.chunk_indexes {
        let end = (index.chunk_start_offset + index.chunk_length) as usize;
        let rows = summary
            .stream_chunk(bytes, index)
            .unwrap()
            .map(|m| {
                let m = m.unwrap();
                let value = serde_json::from_slice(&m.data).unwrap();
                (m.channel.topic.clone(), m.log_time, value)
            })
            .collect();
        chunks.push((end, rows));
    }
    let metadata = summary
        .metadata_indexes
        .iter()
        .map(|i| ((i.offset + i.length) as usize, i.name.clone()))
        .collect();
    (chunks, metadata)
}

fn rows(contents: &log::LogContents) -> Vec<Row> {
    contents
        .messages
        .iter()
        .map(|m| (m.topic.clone(), m.log_time_ns, m.data.clone()))
        .collect()
}

#[test]
fn a_complete_log_reads_as_the_mcap_crate_reads_it() {
    let path = temp_path("recover-complete");
    let bytes = write_log(&path, LogCompression::Zstd);
    let contents = log::read(&path).unwrap();
    assert_eq!(contents.end, LogEnd::Complete);
    assert!(contents.is_complete());
    assert_eq!(contents.file_bytes, bytes.len() as u64);
    let peer: Vec<Row> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| {
            let m = m.unwrap();
            let value = serde_json::from_slice(&m.data).unwrap();
            (m.channel.topic.clone(), m.log_time, value)
        })
        .collect();
    assert_eq!(peer.len(), 360);
    assert_eq!(rows(&contents), peer);
    let schemas: Vec<&str> = contents.messages[..3]
        .iter()
        .map(|m| m.schema_name.as_str())
        .collect();
    assert_eq!(
        schemas,
        ["rhi.Joints", "rhi.SkinProximity", "rhi.FreeEnergy"]
    );
    assert_eq!(contents.metadata.len(), 1);
    assert_eq!(contents.metadata[0].name, "rhi.trial");
    assert_eq!(contents.metadata[0].entries["seed"], "7");
    std::fs::remove_file(&path).unwrap();
}

#[test]
fn a_log_cut_anywhere_reads_back_every_message_of_its_complete_chunks() {
    for compression in [LogCompression::Zstd, LogCompression::None] {
        let path = temp_path(&format!("recover-{compression:?}"));
        let bytes = write_log(&path, compression);
        let framing = records(&bytes);
        let (chunks, metadata) = expected_by_chunk(&bytes);
        let chunk_records: Vec<&(u8, usize, usize)> =
            framing.iter().filter(|r| r.0 == OP_CHUNK).collect();
        assert!(chunk_records.len() >= 5, "{} chunks", chunk_records.len());
        assert_eq!(chunk_records.len(), chunks.len());
        let data_end = framing.iter().find(|r| r.0 == OP_DATA_END).unwrap();
        let footer = framing.iter().find(|r| r.0 == OP_FOOTER).unwrap();

        let mut cuts = vec![
            MAGIC_LEN - 3,               // inside the start magic: not an MCAP file
            MAGIC_LEN,                   // just the magic
            framing[0].2 + 5,            // inside the first record after the header
            data_end.1,                  // after the last chunk and its message indexes
            data_end.2,                  // after the data end record: no summary
            (data_end.2 + footer.1) / 2, // inside the summary
            footer.1,                    // before the footer
            footer.1 + 10,               // inside the footer
            footer.2,                    // before the end magic
            bytes.len() - 1,             // inside the end magic
        ];
        for &&(_, start, end) in &chunk_records {
            cuts.push(start + 1); // inside a chunk's record header
            cuts.push((start + end) / 2); // mid-chunk
            cuts.push(end - 1); // the chunk's last byte missing
            cuts.push(end); // right after the chunk
        }
        let all: Vec<Row> = chunks.iter().flat_map(|(_, r)| r.clone()).collect();
        let cut_path = temp_path(&format!("recover-{compression:?}-cut"));
        for cut in cuts {
            std::fs::write(&cut_path, &bytes[..cut]).unwrap();
            let result = log::read(&cut_path);
            if cut < MAGIC_LEN {
                assert!(matches!(result, Err(ViewError::Log { .. })), "{result:?}");
                continue;
            }
            let contents = result.unwrap_or_else(|e| panic!("cut at {cut}: {e}"));
            // The end of the last whole record before the cut, by the framing.
            let readable = framing
                .iter()
                .map(|r| r.2)
                .filter(|&end| end <= cut)
                .max()
                .unwrap_or(MAGIC_LEN);
            assert_eq!(
                contents.end,
                LogEnd::Truncated {
                    readable_bytes: readable as u64,
                    unreadable_bytes: (cut - readable) as u64,
                },
                "cut at {cut}"
            );
            assert_eq!(contents.file_bytes, cut as u64);
            let expected: Vec<Row> = chunks
                .iter()
                .filter(|(end, _)| *end <= cut)
                .flat_map(|(_, r)| r.clone())
                .collect();
            let got = rows(&contents);
            assert_eq!(got.len(), expected.len(), "cut at {cut}");
            assert_eq!(got, expected, "cut at {cut}");
            assert_eq!(got[..], all[..got.len()], "a prefix of the complete log");
            let expected_metadata: Vec<&str> = metadata
                .iter()
                .filter(|(end, _)| *end <= cut)
                .map(|(_, n)| n.as_str())
                .collect();
            let got_metadata: Vec<&str> =
                contents.metadata.iter().map(|m| m.name.as_str()).collect();
            assert_eq!(got_metadata, expected_metadata, "cut at {cut}");
        }
        std::fs::remove_file(&cut_path).unwrap();
        std::fs::remove_file(&path).unwrap();
    }
}

#[test]
fn garbage_and_corruption_are_errors_naming_the_file_not_truncation() {
    let path = temp_path("recover-garbage");
    let garbage: [&[u8]; 3] = [b"", b"not an mcap file at all, just text\n", &[0u8; 4096]];
    for garbage in garbage {
        std::fs::write(&path, garbage).unwrap();
        match log::read(&path) {
            Err(e @ ViewError::Log { .. }) => {
                assert!(e.to_string().contains(&path.display().to_string()), "{e}");
            }
            other => panic!("{other:?}"),
        }
    }
    // A complete file with one byte flipped inside a chunk's compressed data: a CRC or
    // decompression failure, reported with its offset, not a quiet truncation.
    let bytes = write_log(&path, LogCompression::Zstd);
    let (_, start, end) = *records(&bytes).iter().find(|r| r.0 == OP_CHUNK).unwrap();
    let mut corrupt = bytes.clone();
    corrupt[end - 20] ^= 0xFF;
    std::fs::write(&path, &corrupt).unwrap();
    match log::read(&path) {
        Err(e @ ViewError::Log { .. }) => {
            assert!(e.to_string().contains(&format!("at byte {start}")), "{e}");
        }
        other => panic!("{other:?}"),
    }
    let missing = temp_path("recover-missing");
    assert!(matches!(log::read(&missing), Err(ViewError::Io { .. })));
    std::fs::remove_file(&path).unwrap();
}
