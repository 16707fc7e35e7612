//! The motion kinds beyond the contract's three: `adversarial`, `replay` and `pincer`.

use super::*;

/// A square with no defenders, and the motion table given.
fn with_motion(motion: &str) -> String {
    format!(
        "[intruder]\nmax_speed = 10.0\nepsilon = 0.001\n\n[intruder.motion]\n{motion}\n\
         [perimeter]\nvertices = [[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0]]\n"
    )
}

fn error_at(text: &str, origin: &str) -> String {
    match Scenario::parse(text, origin) {
        Ok(s) => panic!("accepted an invalid scenario: {s:?}"),
        Err(ScenarioError::Invalid(message)) => {
            assert!(!message.contains('\n'), "not one line: {message}");
            message
        }
    }
}

/// A fresh directory holding `files`, for the replay tests.
fn directory(tag: &str, files: &[(&str, &str)]) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("coordinator-track-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("tracks")).unwrap();
    for (name, text) in files {
        std::fs::write(dir.join(name), text).unwrap();
    }
    dir
}

#[test]
fn adversarial_takes_defaults_for_all_but_its_start() {
    let s = Scenario::parse(&with_motion("kind = \"adversarial\"\nstart = [2.0, -3.0]\n"), "t.toml").unwrap();
    let expected = MotionSpec::Adversarial {
        start: Vec2::new(2.0, -3.0),
        speed: 10.0,
        seed: 0,
        reaim_every: 1,
        depth: 1.0,
    };
    assert_eq!(s.motion, Some(expected));
    assert_eq!(s.motion.unwrap().initial_position(), Vec2::new(2.0, -3.0));
    let full =
        "kind = \"adversarial\"\nstart = [2.0, -3.0]\nspeed = 8.0\nseed = 7\nreaim_every = 5\ndepth = 0.5\n";
    let s = Scenario::parse(&with_motion(full), "t.toml").unwrap();
    let expected = MotionSpec::Adversarial {
        start: Vec2::new(2.0, -3.0),
        speed: 8.0,
        seed: 7,
        reaim_every: 5,
        depth: 0.5,
    };
    assert_eq!(s.motion, Some(expected));
}

#[test]
fn adversarial_is_refused_faster_than_the_limit_or_with_bad_settings() {
    let base = "kind = \"adversarial\"\nstart = [2.0, -3.0]\n";
    let cases = [
        ("speed = 10.5\n", "intruder.motion.speed = 10.5 exceeds intruder.max_speed = 10"),
        (
            "reaim_every = 0\n",
            "intruder.motion.reaim_every must be a whole number of steps, at least 1, got 0",
        ),
        ("reaim_every = 5000000000\n", "intruder.motion.reaim_every must be a whole number"),
        ("depth = 0.0\n", "intruder.motion.depth must be positive"),
        ("seed = -1\n", "intruder.motion.seed must be a non-negative integer, got -1"),
        ("seed = 1.5\n", "invalid type: floating point `1.5`, expected i64"),
        ("target = [1, 1]\n", "unknown field `target`"),
    ];
    for (extra, expected) in cases {
        let message = error_at(&with_motion(&format!("{base}{extra}")), "t.toml");
        assert!(message.contains(expected), "{expected:?} in {message:?}");
    }
    let message = error_at(&with_motion("kind = \"adversarial\"\n"), "t.toml");
    assert!(message.contains("missing field `start`"), "{message}");
}

#[test]
fn replay_reads_its_track_relative_to_the_scenario_file() {
    let dir = directory("ok", &[("tracks/a.csv", "t,x,y\n100.0,2.0,-3.0\n100.5,2.0,1.0\n")]);
    let origin = dir.join("scenario.toml").display().to_string();
    let s = Scenario::parse(&with_motion("kind = \"replay\"\nfile = \"tracks/a.csv\"\n"), &origin).unwrap();
    let Some(MotionSpec::Replay { file, track }) = &s.motion else { panic!("a replay: {:?}", s.motion) };
    assert_eq!(file, &dir.join("tracks/a.csv"));
    assert_eq!(track.len(), 2);
    assert_eq!(track[1].time, 0.5, "times count from the first sample");
    assert_eq!(track[0], TrackPoint { time: 0.0, position: Vec2::new(2.0, -3.0) });
    assert_eq!(s.motion.as_ref().unwrap().initial_position(), Vec2::new(2.0, -3.0));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn replay_refuses_a_track_faster_than_the_limit_naming_file_and_line() {
    // 4 m in 0.3 s: 13.3 m/s on line 3.
    let dir = directory("fast", &[("fast.csv", "0.0,2.0,-3.0\n0.5,2.0,1.0\n0.8,2.0,5.0\n")]);
    let origin = dir.join("s.toml").display().to_string();
    let message = error_at(&with_motion("kind = \"replay\"\nfile = \"fast.csv\"\n"), &origin);
    assert!(message.starts_with(&format!("{origin}: intruder.motion.file fast.csv: line 3:")), "{message}");
    assert!(message.contains("above intruder.max_speed = 10"), "{message}");
    let message = error_at(&with_motion("kind = \"replay\"\nfile = \"missing.csv\"\n"), &origin);
    assert!(
        message.contains("intruder.motion.file: cannot read") && message.contains("missing.csv"),
        "{message}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A pincer pair on the square: `i1` from `first` (its table's lines), `i2` from `second`.
fn pincer_pair(first: &str, second: &str) -> String {
    with_motion(&format!("kind = \"pincer\"\n{first}"))
        + &format!(
            "\n[[intruder.extra]]\nid = \"i2\"\n\n[intruder.extra.motion]\nkind = \"pincer\"\n{second}"
        )
}

const LEFT: &str = "start = [1.0, -3.0]\npartner = [3.0, -3.0]\nend = \"left\"\n";
const RIGHT: &str = "start = [3.0, -3.0]\npartner = [1.0, -3.0]\nend = \"right\"\n";

#[test]
fn a_pincer_pair_takes_defaults_for_speed_and_depth() {
    let s = Scenario::parse(&pincer_pair(LEFT, RIGHT), "t.toml").unwrap();
    let expected = MotionSpec::Pincer {
        start: Vec2::new(1.0, -3.0),
        partner: Vec2::new(3.0, -3.0),
        end: PincerEnd::Left,
        speed: 10.0,
        depth: MotionSpec::DEFAULT_ADVERSARY_DEPTH,
    };
    assert_eq!(s.motion, Some(expected));
    assert_eq!(s.intruder_starts(), [Vec2::new(1.0, -3.0), Vec2::new(3.0, -3.0)]);
    assert!(matches!(s.extra[0].motion, MotionSpec::Pincer { end: PincerEnd::Right, .. }));
}

#[test]
fn a_pincer_without_exactly_one_partner_is_refused_in_one_line() {
    let alone = error_at(&with_motion(&format!("kind = \"pincer\"\n{LEFT}")), "t.toml");
    assert!(
        alone.contains("intruder i1: a pincer needs exactly one partner") && alone.contains("found 0"),
        "{alone}"
    );
    assert!(!alone.contains("  "), "no run of spaces in the message: {alone}");
    let same_end = error_at(&pincer_pair(LEFT, &RIGHT.replace("right", "left")), "t.toml");
    assert!(same_end.contains("found 0"), "both take the left end: {same_end}");
    let elsewhere = error_at(&pincer_pair(LEFT, &RIGHT.replace("[3.0, -3.0]", "[5.0, -3.0]")), "t.toml");
    assert!(elsewhere.contains("partner [3.0, -3.0]"), "i2 does not start at i1's partner: {elsewhere}");
    let bad_end = error_at(
        &with_motion("kind = \"pincer\"\nstart = [1.0, -3.0]\npartner = [3.0, -3.0]\nend = \"middle\"\n"),
        "t.toml",
    );
    assert!(bad_end.contains("middle"), "{bad_end}");
    let too_fast = error_at(&pincer_pair(&format!("{LEFT}speed = 12.0\n"), RIGHT), "t.toml");
    assert!(too_fast.contains("speed = 12 exceeds intruder.max_speed"), "{too_fast}");
}
