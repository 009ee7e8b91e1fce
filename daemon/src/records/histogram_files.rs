//! Writing histograms: the HdrHistogram interval log format (V2, compressed),
//! readable by HdrHistogram's own tools, and a percentile distribution text
//! in the layout of HdrHistogram's `outputPercentileDistribution` (values in
//! microseconds).
use hdrhistogram::serialization::interval_log::{IntervalLogWriterBuilder, Tag};
use hdrhistogram::serialization::V2DeflateSerializer;
use hdrhistogram::Histogram;
use inchworm_protocol::replace_file;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime};

/// Writes `<dir>/<name>.hlog` and `<dir>/<name>.hgrm`, each whole or not at all
/// (made in memory, then [`replace_file`]: a full disk leaves no empty or cut file);
/// returns both paths.
pub fn write_histogram(
    dir: &Path,
    name: &str,
    h: &Histogram<u64>,
    span: Duration,
) -> std::io::Result<[PathBuf; 2]> {
    let log_path = dir.join(format!("{name}.hlog"));
    let mut log = Vec::new();
    let mut serializer = V2DeflateSerializer::new();
    let mut writer = IntervalLogWriterBuilder::new()
        .add_comment(&format!("inchworm {name}, values in nanoseconds"))
        .with_start_time(SystemTime::now())
        .with_max_value_divisor(1000.0)
        .begin_log_with(&mut log, &mut serializer)?;
    let tag = Tag::new(name);
    writer
        .write_histogram(h, Duration::ZERO, span, tag)
        .map_err(|e| std::io::Error::other(format!("{e}")))?;
    drop(writer);
    replace_file(&log_path, &log)?;

    let text_path = dir.join(format!("{name}.hgrm"));
    replace_file(&text_path, percentile_distribution(h, 1000.0).as_bytes())?;
    Ok([log_path, text_path])
}

/// The percentile distribution text, values divided by `scale`.
pub fn percentile_distribution(h: &Histogram<u64>, scale: f64) -> String {
    let mut out = Vec::new();
    let _ = writeln!(
        out,
        "{:>12} {:>14} {:>10} {:>14}\n",
        "Value", "Percentile", "TotalCount", "1/(1-Percentile)"
    );
    if !h.is_empty() {
        let mut total = 0u64;
        for v in h.iter_quantiles(5) {
            total += v.count_since_last_iteration();
            let q = v.quantile_iterated_to();
            let inv = if q < 1.0 {
                format!("{:>14.2}", 1.0 / (1.0 - q))
            } else {
                String::new()
            };
            let _ = writeln!(
                out,
                "{:>12.3} {:>14.12} {:>10} {}",
                v.value_iterated_to() as f64 / scale,
                q,
                total,
                inv
            );
        }
    }
    let _ = writeln!(
        out,
        "#[Mean    = {:>12.3}, StdDeviation   = {:>12.3}]",
        h.mean() / scale,
        h.stdev() / scale
    );
    let _ = writeln!(
        out,
        "#[Max     = {:>12.3}, Total count    = {:>12}]",
        h.max() as f64 / scale,
        h.len()
    );
    let _ = writeln!(
        out,
        "#[Buckets = {:>12}, SubBuckets     = {:>12}]",
        h.buckets(),
        h.distinct_values()
    );
    String::from_utf8(out).expect("ascii")
}

#[cfg(test)]
mod tests {
    use super::*;
    use hdrhistogram::serialization::interval_log::{IntervalLogIterator, LogEntry};
    use hdrhistogram::serialization::Deserializer;

    #[test]
    fn a_written_log_reads_back_as_the_same_histogram() {
        let dir = tempfile::tempdir().unwrap();
        let mut h = Histogram::<u64>::new_with_bounds(1, 60_000_000_000, 3).unwrap();
        for v in [1_000u64, 2_000, 3_000, 50_000] {
            h.record(v).unwrap();
        }
        let [log, text] =
            write_histogram(dir.path(), "wake_latency", &h, Duration::from_secs(1)).unwrap();
        let bytes = std::fs::read(&log).unwrap();
        let mut found = None;
        for entry in IntervalLogIterator::new(&bytes) {
            if let Ok(LogEntry::Interval(ih)) = entry {
                let raw = base64_decode(ih.encoded_histogram());
                let back: Histogram<u64> = Deserializer::new()
                    .deserialize(&mut raw.as_slice())
                    .unwrap();
                found = Some(back);
            }
        }
        let back = found.expect("one interval histogram in the log");
        assert_eq!(back.len(), 4);
        assert_eq!(back.max(), h.max());
        let text = std::fs::read_to_string(text).unwrap();
        assert!(text.contains("Total count    =            4"), "{text}");
    }

    fn base64_decode(s: &str) -> Vec<u8> {
        const ALPHABET: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
        let mut out = Vec::new();
        let (mut acc, mut bits) = (0u32, 0);
        for c in s.bytes().filter(|&c| c != b'=') {
            let v = ALPHABET
                .iter()
                .position(|&a| a == c)
                .expect("base64 character") as u32;
            acc = (acc << 6) | v;
            bits += 6;
            if bits >= 8 {
                bits -= 8;
                out.push((acc >> bits) as u8);
                acc &= (1 << bits) - 1;
            }
        }
        out
    }
}
