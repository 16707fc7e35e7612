//! A replayed intruder track: the CSV file a tracker logs, one sample a line.
//!
//! ```text
//! # comments and blank lines are skipped
//! t,x,y            <- an optional header (the first line that is not a comment)
//! 0.000,2.04,7.68
//! 0.010,2.01,7.59
//! ```
//!
//! Each sample is `time, x, y` (seconds on the tracker's clock, metres), times strictly
//! increasing. The guarantee assumes the intruder never outruns `v_A` (A1 of
//! robust-control.md), and a replay moves in straight lines between samples, so a track whose
//! consecutive samples are further apart than `v_A` allows is refused, naming the line: the
//! simulator would otherwise judge the defenders against an intruder the paper does not
//! cover.

use barrier::Vec2;

use super::TrackPoint;

/// Relative slack on the speed check, for the rounding of logged numbers.
const SPEED_SLACK: f64 = 1e-9;

/// The samples of a track file's text, or one line naming the line at fault.
pub(super) fn parse(text: &str, max_speed: f64) -> Result<Vec<TrackPoint>, String> {
    let mut track: Vec<(usize, TrackPoint)> = Vec::new();
    let mut header_allowed = true;
    for (index, line) in text.lines().enumerate() {
        let number = index + 1;
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if std::mem::take(&mut header_allowed) && is_header(&fields) {
            continue;
        }
        let sample = sample(number, &fields)?;
        if let Some((previous_line, previous)) = track.last() {
            check_step(number, *previous_line, previous, &sample, max_speed)?;
        }
        track.push((number, sample));
    }
    if track.is_empty() {
        return Err("the track has no samples (expected lines of t,x,y)".to_string());
    }
    Ok(track.into_iter().map(|(_, sample)| sample).collect())
}

/// A header is three fields none of which is a number, e.g. `t,x,y` or `time,x,y`.
fn is_header(fields: &[&str]) -> bool {
    fields.len() == 3 && fields.iter().all(|f| !f.is_empty() && f.parse::<f64>().is_err())
}

fn sample(line: usize, fields: &[&str]) -> Result<TrackPoint, String> {
    let [t, x, y] = fields else {
        return Err(format!(
            "line {line}: expected 3 comma-separated numbers t,x,y, got {} field(s)",
            fields.len()
        ));
    };
    let number = |name: &str, field: &str| -> Result<f64, String> {
        let value: f64 =
            field.parse().map_err(|_| format!("line {line}: {name} = {field:?} is not a number"))?;
        if value.is_finite() {
            Ok(value)
        } else {
            Err(format!("line {line}: {name} = {field} is not a finite number"))
        }
    };
    Ok(TrackPoint { time: number("t", t)?, position: Vec2::new(number("x", x)?, number("y", y)?) })
}

/// Times strictly increase and the straight leg from the previous sample is within `v_A`.
fn check_step(
    line: usize,
    previous_line: usize,
    previous: &TrackPoint,
    sample: &TrackPoint,
    max_speed: f64,
) -> Result<(), String> {
    let elapsed = sample.time - previous.time;
    if elapsed <= 0.0 {
        return Err(format!(
            "line {line}: time {} is not after the previous sample's time {} (line {previous_line})",
            sample.time, previous.time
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
    fn errors_name_the_line() {
        assert!(
            error("t,x,y\n0,0,0\n1,2\n").starts_with("line 3: expected 3"),
            "{}",
            error("t,x,y\n0,0,0\n1,2\n")
        );
        assert!(error("0,0,0\n1,a,0\n").starts_with("line 2: x = \"a\" is not a number"));
        assert!(error("0,0,0\n1,inf,0\n").starts_with("line 2: x = inf is not a finite number"));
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
