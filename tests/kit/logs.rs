//! Reading the processes' logs: lines by their fields, and the time each line was written.

use std::time::{Duration, SystemTime};

/// The last `n` lines of `text`.
pub fn tail(text: &str, n: usize) -> String {
    let lines: Vec<&str> = text.lines().collect();
    lines[lines.len().saturating_sub(n)..].join("\n")
}

/// Whether a log line has every one of `needles`: a `key=value` needle as a whole field
/// (`epoch=1.1` is not `epoch=1.10`), any other text anywhere.
pub fn has_all(line: &str, needles: &[&str]) -> bool {
    needles.iter().all(|needle| {
        if needle.contains('=') && !needle.contains(' ') {
            line.split_whitespace().any(|w| w == *needle)
        } else {
            line.contains(needle)
        }
    })
}

/// The first line of `logs` that has every one of `needles` (see [`has_all`]).
pub fn line_with<'a>(logs: &'a str, needles: &[&str]) -> Option<&'a str> {
    logs.lines().find(|l| has_all(l, needles))
}

/// The times of the lines of `logs` that have every one of `needles`, in order.
pub fn log_times(logs: &str, needles: &[&str]) -> Vec<SystemTime> {
    logs.lines().filter(|l| has_all(l, needles)).filter_map(logged_at).collect()
}

/// The UTC time at the start of a `tracing` log line (`2026-12-12T01:02:03.456789Z ...`).
pub fn logged_at(line: &str) -> Option<SystemTime> {
    let stamp = line.split_whitespace().next()?;
    let (date, time) = stamp.strip_suffix('Z')?.split_once('T')?;
    let ymd: Vec<i64> = date.split('-').map(|x| x.parse().ok()).collect::<Option<_>>()?;
    let (hms, frac) = time.split_once('.').unwrap_or((time, "0"));
    let hms: Vec<u64> = hms.split(':').map(|x| x.parse().ok()).collect::<Option<_>>()?;
    if ymd.len() != 3 || hms.len() != 3 {
        return None;
    }
    let days = u64::try_from(days_from_civil(ymd[0], ymd[1], ymd[2])).ok()?;
    let secs = days * 86_400 + hms[0] * 3600 + hms[1] * 60 + hms[2];
    let nanos: u32 = format!("{frac:0<9}").get(..9)?.parse().ok()?;
    Some(SystemTime::UNIX_EPOCH + Duration::new(secs, nanos))
}

/// Days since 1970-01-01 of a proleptic Gregorian date.
fn days_from_civil(y: i64, m: i64, d: i64) -> i64 {
    let y = if m <= 2 { y - 1 } else { y };
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let doy = (153 * (m + if m > 2 { -3 } else { 9 }) + 2) / 5 + d - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    era * 146_097 + doe - 719_468
}

/// Milliseconds from `a` to `b` (0 when `b` is earlier).
pub fn ms_between(a: SystemTime, b: SystemTime) -> f64 {
    b.duration_since(a).map(|d| d.as_secs_f64() * 1e3).unwrap_or(0.0)
}
