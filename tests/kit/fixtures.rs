//! Fixtures: scenario variants, the offline reference run, the Python watcher and MCAP reader
//! of `tests/fixtures/` and the Python world of `examples/python/world.py`.

use std::path::Path;
use std::time::Duration;

use serde_json::Value;

use super::{args, repo_root, run, scenario, tool_works, Proc};

/// `text` with `from` replaced, once, by `to`; fails the test when `text` has no `from` (the
/// file it came from changed under the test).
pub fn edited(text: &str, from: &str, to: &str) -> String {
    assert!(text.contains(from), "{from:?} is not in the text to edit:\n{text}");
    text.replacen(from, to, 1)
}

/// The text of `scenarios/{name}` with each `(from, to)` of `edits` made by [`edited`].
pub fn scenario_edited(name: &str, edits: &[(&str, &str)]) -> String {
    let path = scenario(name);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    edits.iter().fold(text, |text, (from, to)| edited(&text, from, to))
}

/// `perimeter simulate SCENARIO FLAGS --json`: the offline simulator's report, the reference of
/// every distributed run.
pub fn offline_report(scenario: &Path, flags: &[&str]) -> Value {
    let mut a = args(&["simulate", &scenario.to_string_lossy(), "--json"]);
    a.extend(args(flags));
    run(&a, Duration::from_secs(120)).json("offline simulate")
}

/// A watcher process of `tests/fixtures/watcher.py` (the stock Python client), subscribed to
/// every key of the site, once it says it is ready. `mode`: `passive`, `count` or `slow`.
pub fn watcher(endpoint: &str, mode: &str) -> Proc {
    let script = repo_root().join("tests/fixtures/watcher.py");
    let a = args(&[
        &script.to_string_lossy(),
        "--connect",
        endpoint,
        "--key",
        "perimeter/default/**",
        "--mode",
        mode,
    ]);
    let mut p = Proc::spawn(&format!("watcher-{mode}"), "python3", &a);
    p.wait_line(Duration::from_secs(30), |l| l == "ready");
    p
}

/// Whether python3 with the `eclipse-zenoh` package is installed (what [`watcher`] needs).
pub fn has_python_zenoh() -> bool {
    tool_works("python3", &["-c", "import zenoh"])
}

/// The outside-client tests need python3 with `eclipse-zenoh` (`.ci/run` installs it): without
/// it the test fails, saying so, rather than passing without having run.
pub fn require_python_zenoh() {
    assert!(
        has_python_zenoh(),
        "python3 cannot `import zenoh`: install the stock client with \
         `python3 -m pip install eclipse-zenoh==1.10.2` (as .ci/run does)"
    );
}

/// The recorder's tests read recordings with the stock Python `mcap` package too (`.ci/run`
/// installs it): without it the test fails, saying so, rather than passing without having run.
pub fn require_python_mcap() {
    assert!(
        tool_works("python3", &["-c", "import mcap.stream_reader, zstandard"]),
        "python3 cannot `import mcap`: install it with `python3 -m pip install mcap==1.6.0` (as .ci/run does)"
    );
}

/// The recording at `file` read by an independent reader, the Python `mcap` package's stream
/// reader over a stream that cannot seek (`tests/fixtures/mcap_stream.py`): its messages (in
/// all, `by_topic`, `last_log_time`), the header's `library`, `records_end` (where the last
/// record read whole ends), `file_bytes`, and how reading `ended` (`footer`, `end of file` or
/// `error: ...`).
pub fn python_mcap_stream(file: &Path) -> Value {
    let script = repo_root().join("tests/fixtures/mcap_stream.py");
    let a = args(&[&script.to_string_lossy(), &file.to_string_lossy()]);
    let out = super::run_program("python3", &a, &[], Duration::from_secs(120));
    assert_eq!(out.code, Some(0), "mcap_stream.py failed: {}", out.stderr_tail());
    serde_json::from_str(out.stdout.trim())
        .unwrap_or_else(|e| panic!("mcap_stream.py printed no JSON ({e}): {}", out.stdout))
}

/// The world's figures: `python3 examples/python/world.py` against the fleet at `endpoint`,
/// `duration` seconds of `scenario`'s intruder, with `extra` flags (`--accel`, `--plan`, ...).
pub fn python_world(endpoint: &str, scenario: &Path, duration: f64, extra: &[&str]) -> Value {
    let script = repo_root().join("examples/python/world.py");
    let mut a = args(&[
        &script.to_string_lossy(),
        "--connect",
        endpoint,
        "--scenario",
        &scenario.to_string_lossy(),
        "--duration",
        &duration.to_string(),
    ]);
    a.extend(args(extra));
    let mut world = Proc::spawn("world.py", "python3", &a);
    let (code, stdout) = world.wait_exit(Duration::from_secs(120));
    assert_eq!(code, Some(0), "world.py failed; stderr tail:\n{}", world.stderr_tail());
    let last = stdout.lines().last().unwrap_or_default();
    serde_json::from_str(last).unwrap_or_else(|e| panic!("world.py printed no figures ({e}): {stdout}"))
}

/// A generated site of `n` defenders, for the scale tests and bench: a regular `n`-gon with
/// 1.2 m sides, counterclockwise, one defender on each whole side (`v_D = 7`, `s = 0.5`, as d2 of
/// the paper, the same margin on every side) at its middle; robust leases for a 20 ms control
/// period and a 20 ms latency budget (the plan's margin is then 18 %, its tolerable latency
/// 25.6 ms); the paper's intruder (`v_A = 10`, `ε = 0.001`) on a figure-eight from the centre,
/// `1.1` times the circumradius wide, so that each lobe crosses the perimeter out and back in.
pub fn ring_scenario(n: usize) -> String {
    const SIDE: f64 = 1.2;
    let radius = SIDE / (2.0 * (std::f64::consts::PI / n as f64).sin());
    let vertex = |k: usize| {
        let angle = std::f64::consts::TAU * (k % n) as f64 / n as f64 + std::f64::consts::FRAC_PI_2;
        [radius * angle.cos(), radius * angle.sin()]
    };
    let point = |p: [f64; 2]| format!("[{:.9}, {:.9}]", p[0], p[1]);
    let vertices: Vec<String> = (0..n).map(|k| point(vertex(k))).collect();
    let amplitude = 1.1 * radius;
    let mut text = format!(
        "name = \"ring-{n}\"\n\n[intruder]\nmax_speed = 10.0\nepsilon = 0.001\n\n\
         [intruder.motion]\nkind = \"lissajous\"\namplitude = [{amplitude}, {amplitude}]\n\
         frequency = [1.0, 2.0]\ncenter = [0.0, 0.0]\ntheta0 = {}\nspeed = 10.0\n\n\
         [perimeter]\nvertices = [{}]\n",
        std::f64::consts::FRAC_PI_2,
        vertices.join(", ")
    );
    for k in 0..n {
        let (a, b) = (vertex(k), vertex(k + 1));
        let middle = [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0];
        text += &format!(
            "\n[[defender]]\nid = \"r{}\"\nmax_speed = 7.0\nguard = 0.5\nsegment = [{}, {}]\nposition = {}\n",
            k + 1,
            point(a),
            point(b),
            point(middle)
        );
    }
    text + "\n[control]\nperiod = 0.02\nlatency_budget = 0.02\n"
}
