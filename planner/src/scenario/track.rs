//! A replayed intruder track: the CSV file a tracker logs, one sample a line.
//!
//! ```text
//! # comments and blank lines are skipped
//! t,x,y            <- an optional header (the first line that is not a comment)
//! 1700000000.000,2.04,7.68
//! 1700000000.010,2.01,7.59
//! ```
//!
//! Each sample is `time, x, y` (seconds on the tracker's clock, metres), times strictly
//! increasing. The guarantee assumes the intruder never outruns `v_A` (A1 of
//! robust-control.md), and a replay moves in straight lines between samples, so a track whose
//! consecutive samples are further apart than `v_A` allows is refused, naming the line: the
//! simulator would otherwise judge the defenders against an intruder the paper does not
//! cover.
//!
//! Trackers log Unix time, where a double resolves only about 0.2 µs: 20 ppm of a 10 ms
//! interval, enough to make a track at exactly `v_A` look faster. So a time written as a
//! plain decimal is read exactly and every time is kept relative to the first sample's
//! (computed from the decimal digits, not from two large doubles); only the positions'
//! rounding is left, which [`SPEED_SLACK`] absorbs.

use barrier::Vec2;

use super::TrackPoint;

/// Relative slack on the speed check: one part in a million, for the rounding of logged
/// positions (9 decimals on a 1 cm step is one part in ten million).
const SPEED_SLACK: f64 = 1e-6;
/// The most fraction digits a time is read exactly with.
const MAX_SCALE: u32 = 18;

/// A time as written: exact digits when it is a plain decimal, else a double.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Stamp {
    /// `mantissa / 10^scale`.
    Decimal {
        mantissa: i128,
        scale: u32,
    },
    Float(f64),
}

impl Stamp {
    fn parse(field: &str) -> Option<Stamp> {
        let value: f64 = field.parse().ok()?;
        Some(Self::decimal(field).unwrap_or(Stamp::Float(value)))
    }

    /// `[+-]digits[.digits]` with at most [`MAX_SCALE`] fraction digits.
    fn decimal(field: &str) -> Option<Stamp> {
        let (whole, fraction) = field.split_once('.').unwrap_or((field, ""));
        let unsigned = whole.strip_prefix(['+', '-']).unwrap_or(whole);
        let digits = |s: &str| s.bytes().all(|b| b.is_ascii_digit());
        if !(digits(unsigned) && digits(fraction)) || unsigned.len() + fraction.len() == 0 {
            return None;
        }
        let scale = u32::try_from(fraction.len()).ok().filter(|&s| s <= MAX_SCALE)?;
        let mantissa: i128 = format!("{whole}{fraction}").parse().ok()?;
        Some(Stamp::Decimal { mantissa, scale })
    }

    fn value(&self) -> f64 {
        match *self {
            Stamp::Decimal { mantissa, scale } => mantissa as f64 / 10f64.powi(scale as i32),
            Stamp::Float(v) => v,
        }
    }

    /// `self - earlier` in seconds, exact before the final rounding when both are decimals.
    fn since(&self, earlier: &Stamp) -> f64 {
        match (*self, *earlier) {
            (Stamp::Decimal { mantissa: a, scale: sa }, Stamp::Decimal { mantissa: b, scale: sb }) => {
                let scale = sa.max(sb);
                let widen = |m: i128, s: u32| m.checked_mul(10i128.checked_pow(scale - s)?);
                match (widen(a, sa), widen(b, sb)) {
                    (Some(a), Some(b)) => (a - b) as f64 / 10f64.powi(scale as i32),
                    _ => self.value() - earlier.value(),
                }
            }
            _ => self.value() - earlier.value(),
        }
    }
}

/// One parsed line: its number, its time as written and its position.
struct Line {
    number: usize,
    stamp: Stamp,
    position: Vec2,
}

/// The samples of a track file's text, with times relative to the first sample's, or one
/// line naming the line at fault.
pub(super) fn parse(text: &str, max_speed: f64) -> Result<Vec<TrackPoint>, String> {
    let mut lines: Vec<Line> = Vec::new();
    let mut header_allowed = true;
    for (index, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if std::mem::take(&mut header_allowed) && is_header(&fields) {
            continue;
        }
        let sample = sample(index + 1, &fields)?;
        if let Some(previous) = lines.last() {
            check_step(previous, &sample, max_speed)?;
        }
        lines.push(sample);
    }
    let first = lines.first().ok_or("the track has no samples (expected lines of t,x,y)")?.stamp;
    Ok(lines.iter().map(|l| TrackPoint { time: l.stamp.since(&first), position: l.position }).collect())
}

/// A header is three fields none of which is a number, e.g. `t,x,y` or `time,x,y`.
fn is_header(fields: &[&str]) -> bool {
    fields.len() == 3 && fields.iter().all(|f| !f.is_empty() && f.parse::<f64>().is_err())
}

fn sample(line: usize, fields: &[&str]) -> Result<Line, String> {
    let [t, x, y] = fields else {
        return Err(format!(
            "line {line}: expected 3 comma-separated numbers t,x,y, got {} field(s)",
            fields.len()
        ));
    };
    let not_a_number = |name: &str, field: &str| format!("line {line}: {name} = {field:?} is not a number");
    let finite = |name: &str, field: &str, value: f64| {
        if value.is_finite() {
            Ok(value)
        } else {
            Err(format!("line {line}: {name} = {field} is not a finite number"))
        }
    };
    let coordinate = |name: &str, field: &str| -> Result<f64, String> {
        let value: f64 = field.parse().map_err(|_| not_a_number(name, field))?;
        finite(name, field, value)
    };
    let stamp = Stamp::parse(t).ok_or_else(|| not_a_number("t", t))?;
    finite("t", t, stamp.value())?;
    Ok(Line { number: line, stamp, position: Vec2::new(coordinate("x", x)?, coordinate("y", y)?) })
}

/// Times strictly increase and the straight leg from the previous sample is within `v_A`.
fn check_step(previous: &Line, sample: &Line, max_speed: f64) -> Result<(), String> {
    let (line, previous_line) = (sample.number, previous.number);
    let elapsed = sample.stamp.since(&previous.stamp);
    if elapsed <= 0.0 {
        return Err(format!(
            "line {line}: time {} is not after the previous sample's time {} (line {previous_line})",
            sample.stamp.value(),
            previous.stamp.value()
        ));
    }
    let distance = (sample.position - previous.position).norm();
    let speed = distance / elapsed;
    if speed > max_speed * (1.0 + SPEED_SLACK) {
        return Err(format!(
            "line {line}: the intruder moves {distance:.6} m in {elapsed:.6} s from line {previous_line}, \
             {speed:.6} m/s, above intruder.max_speed = {max_speed}"
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn error(text: &str) -> String {
        let message = parse(text, 10.0).expect_err("the track is invalid");
        assert!(!message.contains('\n'), "one line: {message}");
        message
    }

    #[test]
    fn reads_samples_with_header_comments_and_blank_lines() {
        let text = "# logged by the tracker\n\ntime, x, y\n0.0, 1.0, 2.0\n0.5, 4.0, 6.0\n";
        let track = parse(text, 10.0).unwrap();
        assert_eq!(track.len(), 2);
        assert_eq!(track[1], TrackPoint { time: 0.5, position: Vec2::new(4.0, 6.0) });
        assert_eq!(parse("3,0,0\n", 10.0).unwrap().len(), 1, "no header, one sample");
    }

    #[test]
    fn times_are_kept_exactly_relative_to_the_first() {
        // At 1.7e9 a double resolves 0.24 µs; the digits give the 10 ms exactly, so a step at
        // exactly v_A = 10 passes.
        let text = "1700000000.000000,0,0\n1700000000.010000,0.1,0\n1.70000000002e9,0.2,0\n";
        let track = parse(text, 10.0).unwrap();
        assert_eq!(track[1].time, 0.01);
        assert!((track[2].time - 0.02).abs() < 1e-6, "a time in exponent form is read as a double");
        assert_eq!(Stamp::decimal("-1.50"), Some(Stamp::Decimal { mantissa: -150, scale: 2 }));
        assert_eq!(Stamp::decimal("1e3"), None);
    }

    #[test]
    fn errors_name_the_line() {
        let message = error("t,x,y\n0,0,0\n1,2\n");
        assert!(message.starts_with("line 3: expected 3"), "{message}");
        assert!(error("0,0,0\n1,a,0\n").starts_with("line 2: x = \"a\" is not a number"));
        assert!(error("0,0,0\n1,inf,0\n").starts_with("line 2: x = inf is not a finite number"));
        assert!(error("0,0,0\nnan,1,0\n").starts_with("line 2: t = nan is not a finite number"));
        assert!(error("t,x,y\nt,x,y\n").starts_with("line 2: t = \"t\""), "only the first line is a header");
        assert!(error("# nothing\n").contains("no samples"));
    }

    #[test]
    fn times_must_increase() {
        let message = error("0,0,0\n\n0.5,1,0\n0.5,1,0\n");
        assert!(
            message.starts_with("line 4: time 0.5 is not after") && message.ends_with("(line 3)"),
            "{message}"
        );
    }

    #[test]
    fn refuses_a_step_faster_than_the_intruder_can_move() {
        // 5 m in 0.5 s is exactly 10 m/s: allowed; 5.01 m is not.
        assert!(parse("0,0,0\n0.5,3,4\n", 10.0).is_ok());
        let message = error("0,0,0\n0.5,3,4\n1.0,3,9.01\n");
        assert!(message.starts_with("line 3: the intruder moves 5.01"), "{message}");
        assert!(
            message.contains("from line 2") && message.contains("above intruder.max_speed = 10"),
            "{message}"
        );
    }
}
