//! `perimeter sweep` and the control flags of `perimeter simulate`, as a user runs them:
//! the paper's fleet against the adversary, with the paper's law and the robust one, short
//! runs; and every bad flag is a one-line error with exit status 1.

mod kit;

use kit::{assert_misses_announced_late, assert_refused, cli, paper, scenario, Output, TempDir};

fn stdout_of(output: &Output) -> String {
    assert!(output.success(), "stderr: {}", output.stderr);
    output.stdout.clone()
}

/// One second of the paper's scenario against the adversary, at a 1 ms control period.
fn sweep(extra: &[&str]) -> Output {
    let paper = paper().display().to_string();
    let mut args =
        vec!["sweep", paper.as_str(), "--motion", "adversarial", "--periods", "1ms", "--duration", "1"];
    args.extend_from_slice(extra);
    cli(&args)
}

#[test]
fn the_table_shows_both_laws_and_the_fleets_tolerance() {
    let text = stdout_of(&sweep(&["--latencies", "0,2,20ms"]));
    assert!(text.contains("sweep of paper-fig2: adversarial intruder"), "{text}");
    assert!(
        text.contains("period 1.000 ms: the fleet tolerates a sample latency up to 4.782 ms (bottleneck d1)")
    );
    let row = |latency: &str| {
        text.lines()
            .find(|l| l.split_whitespace().nth(1) == Some(latency))
            .unwrap_or_else(|| panic!("a row for {latency} ms in {text}"))
            .to_string()
    };
    assert!(row("20.000").ends_with("over budget"), "{}", row("20.000"));
    assert!(!row("2.000").contains("over budget"), "{}", row("2.000"));
}

#[test]
fn json_has_a_row_per_law_and_latency() {
    let report = sweep(&["--latencies", "0,2,20ms", "--json"]).json("sweep");
    let rows = report["rows"].as_array().expect("rows");
    assert_eq!(rows.len(), 6);
    let row = |latency: f64, law: &str| {
        rows.iter()
            .find(|r| (r["latency"].as_f64().unwrap() - latency).abs() < 1e-12 && r["law"] == law)
            .unwrap_or_else(|| panic!("{law} at {latency} in {report}"))
    };
    assert_eq!(row(0.0, "nominal")["missed"], 0, "{report}");
    assert!(row(0.002, "nominal")["missed"].as_u64().unwrap() > 0, "a 2 ms lag is enough: {report}");
    assert!(row(0.002, "nominal")["min_h"].as_f64().unwrap() < -0.0019);
    let robust = row(0.002, "robust");
    assert_eq!(robust["missed"], 0, "{report}");
    assert!(robust["crossings"].as_u64().unwrap() > 0 && robust["min_h"].as_f64().unwrap() >= -1e-9);
    assert!(row(0.02, "robust")["refused"].as_str().unwrap().contains("defender d1"), "{report}");
    assert!(row(0.02, "robust")["min_h"].is_null());
    let tolerance = &report["tolerances"][0];
    assert!((tolerance["max_latency"].as_f64().unwrap() - 0.0047824).abs() < 1e-6, "{tolerance}");
    assert_eq!(tolerance["bottleneck"], "d1");
}

#[test]
fn a_range_of_latencies_and_the_plot() {
    let dir = TempDir::new("plot");
    let plot = dir.join("figures").join("sweep.svg");
    let out = sweep(&["--from", "0", "--to", "2ms", "--step", "1ms", "--plot", &plot.display().to_string()]);
    let text = stdout_of(&out);
    assert_eq!(text.lines().filter(|l| l.trim_start().starts_with("1.000 ")).count(), 3, "{text}");
    let svg = std::fs::read_to_string(&plot).expect("the plot is written");
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    assert!(svg.contains("missed crossings") && svg.contains("true min h (ms)"), "both panels");
}

#[test]
fn bad_sweep_flags_are_one_line_errors() {
    let paper = paper().display().to_string();
    let cases: [(&[&str], &str); 8] = [
        (&["--periods", "0.15ms"], "--periods: the control period 0.00015 s is not a whole number"),
        (&["--latencies", "1ms,2"], "mixes times with and without units"),
        (&["--latencies", "-1ms"], "--latencies: latency must be a finite, non-negative"),
        (&["--jitter", "-1ms"], "--jitter must be a finite, non-negative"),
        (&["--loss", "1.5"], "--loss must be a probability"),
        (&["--from", "0", "--to", "1ms"], "--from, --to and --step go together"),
        (&["--from", "0", "--to", "1ms", "--step", "0"], "--step must be a positive time"),
        (&["--latencies", "1ms", "--from", "0"], "cannot be used with"),
    ];
    for (flags, needle) in cases {
        let mut args = vec!["sweep", paper.as_str(), "--duration", "0.1"];
        args.extend_from_slice(flags);
        assert_refused("sweep", &cli(&args), &[needle]);
    }
    assert_refused("sweep", &cli(&["sweep", "/nonexistent/s.toml"]), &["/nonexistent/s.toml"]);
}

/// `simulate` on the paper's scenario with extra flags.
fn simulate(extra: &[&str]) -> Output {
    let paper = paper().display().to_string();
    let mut args = vec!["simulate", paper.as_str(), "--json"];
    args.extend_from_slice(extra);
    cli(&args)
}

#[test]
fn simulate_runs_the_robust_law_against_the_adversary_and_reports_the_loop() {
    let flags = [
        "--motion",
        "adversarial",
        "--law",
        "robust",
        "--latency",
        "4.7ms",
        "--control-period",
        "1ms",
        "--duration",
        "1",
    ];
    let report = simulate(&flags).json("simulate");
    for field in
        ["duration", "dt", "steps", "initially_safe", "crossings", "intercepted", "missed", "defenders"]
    {
        assert!(report.get(field).is_some(), "the contract's {field} stays: {report}");
    }
    assert!(report["crossings"].as_u64().unwrap() > 0);
    assert_eq!(report["missed"], 0, "{report}");
    let control = &report["control"];
    assert_eq!(control["law"], "robust");
    assert_eq!(control["control_period"], 0.001);
    assert_eq!(control["samples"]["latency"], 0.0047);
    assert!((control["budget"]["latency"].as_f64().unwrap() - 0.0047).abs() < 1e-12, "{control}");
    assert_eq!(control["budget"]["bottleneck"], "d1");
    assert!((control["observed"]["max_sample_age"].as_f64().unwrap() - 0.0047).abs() < 1e-9, "{control}");
}

/// The paper's law has no latency tolerance (it assumes the sample it answers is current), so
/// 20 ms old samples put every defender in a `late` alarm from the first step, and the
/// adversary's crossings are misses the alarm announced: never an unannounced failure.
#[test]
fn simulate_with_the_papers_law_late_lets_the_adversary_through_under_a_late_alarm() {
    let flags =
        ["--motion", "adversarial", "--latency", "20ms", "--control-period", "1ms", "--duration", "1"];
    let report = simulate(&flags).json("simulate");
    assert_eq!(report["control"]["law"], "nominal");
    assert!(report["control"]["budget"].is_null());
    assert!(report["missed"].as_u64().unwrap() > 0, "{report}");
    assert_misses_announced_late(&report);
    let late = report["late"].as_array().expect("late episodes");
    assert_eq!(late.len(), 9, "every defender is late: {report}");
}

#[test]
fn simulate_reproduces_errata_seven_through_the_flags() {
    let flags = ["--dt", "0.001", "--control-period", "50ms", "--latency", "20ms", "--duration", "10"];
    let report = simulate(&flags).json("simulate");
    assert_eq!((report["crossings"].as_u64(), report["missed"].as_u64()), (Some(14), Some(4)), "{report}");
    let plain = simulate(&["--duration", "0.5"]).json("simulate");
    assert!(plain.get("control").is_none(), "no control flags, the contract's report: {plain}");
}

#[test]
fn bad_simulate_control_flags_are_one_line_errors() {
    let cases: [(&[&str], &str); 7] = [
        (
            &["--law", "robust", "--latency", "10ms", "--control-period", "1ms"],
            "defender d1: the robust law cannot be used",
        ),
        (
            &["--control-period", "0.15ms"],
            "--control-period: the control period 0.00015 s is not a whole number",
        ),
        (&["--latency", "-2ms"], "--latency must be a finite, non-negative"),
        (&["--command-loss", "2"], "--command-loss must be a probability"),
        (&["--budget-latency", "1ms"], "--budget-latency and --budget-period are for --law robust"),
        (&["--latency", "4xs"], "\"4xs\" is not a time"),
        (&["--law", "fast"], "invalid value 'fast'"),
    ];
    for (flags, needle) in cases {
        let mut extra = vec!["--duration", "0.1"];
        extra.extend_from_slice(flags);
        assert_refused("sweep", &simulate(&extra), &[needle]);
    }
}

/// `perimeter sweep --intruders`: copies of the paper's nine against one to three adversaries
/// at once. `k` layers exist exactly when there are `k` copies, and then nothing gets through;
/// with fewer, the fleet guarantees as many intruders as it has copies, and every miss is an
/// outnumbered intruder's, expected.
#[test]
fn the_sweep_over_intruders_and_fleet_size_guarantees_one_intruder_per_copy() {
    let file = scenario("sweep-intruders.toml").display().to_string();
    let args = ["sweep", &file, "--intruders", "1,2,3", "--copies", "1,2,3", "--motion", "adversarial"];
    let report = cli(&[&args[..], &["--duration", "3", "--json"]].concat()).json("sweep --intruders");
    let rows = report["rows"].as_array().expect("rows");
    assert_eq!(rows.len(), 9);
    for r in rows {
        let n = |f: &str| r[f].as_u64().unwrap_or_else(|| panic!("{f} in {r}"));
        let (copies, k) = (n("copies"), n("intruders"));
        assert_eq!(n("guaranteed"), copies.min(k), "{r}");
        assert_eq!(r["feasible"], copies >= k, "{r}");
        assert!(n("crossings") > 0, "{r}");
        assert_eq!(n("missed_unexpected"), 0, "{r}");
        assert_eq!(n("missed") == 0, copies >= k, "{r}");
    }
    let table = stdout_of(&cli(&[&args[..], &["--duration", "0.5"]].concat()));
    assert!(
        table.contains("over intruders at once and fleet size") && table.contains("guaranteed"),
        "{table}"
    );
}

#[test]
fn a_sweep_over_intruders_refuses_what_it_cannot_run_in_one_line() {
    let file = scenario("sweep-intruders.toml").display().to_string();
    let too_many = cli(&["sweep", &file, "--intruders", "4", "--duration", "0.1"]);
    assert_refused("sweep", &too_many, &["--intruders 4: the scenario has 3 intruder(s)"]);
    let zero = cli(&["sweep", &file, "--intruders", "1", "--copies", "0", "--duration", "0.1"]);
    assert_refused("sweep", &zero, &["count from 1"]);
    let mixed = cli(&["sweep", &file, "--intruders", "1", "--latencies", "1ms"]);
    assert!(!mixed.success() && mixed.stderr.contains("cannot be used with"), "{}", mixed.stderr);
}

/// Two layers against two intruders: each point of the latency sweep is `simulate` with the
/// same links, intruder by intruder (each layer's agents sense their own intruder late).
#[test]
fn the_latency_sweep_runs_every_intruder_as_simulate_does() {
    let two = scenario("paper-two-intruders.toml").display().to_string();
    let run = ["--control-period", "50ms", "--duration", "10", "--dt", "0.001"];
    let mut args = vec!["sweep", two.as_str(), "--latencies", "0,20ms", "--periods", "50ms", "--json"];
    args.extend_from_slice(&run[2..]);
    let report = cli(&args).json("sweep");
    assert_eq!(report["intruders"], serde_json::json!(["i1", "i2"]));
    let nominal: Vec<&serde_json::Value> =
        report["rows"].as_array().expect("rows").iter().filter(|r| r["law"] == "nominal").collect();
    assert_eq!(nominal.len(), 2);
    for (row, latency) in nominal.iter().zip(["0ms", "20ms"]) {
        let mut flags = vec!["simulate", two.as_str(), "--json", "--latency", latency];
        flags.extend_from_slice(&run);
        let alone = cli(&flags).json("simulate");
        assert_eq!(row["intruders"], alone["intruders"], "latency {latency}");
        assert_eq!(row["missed_unexpected"], alone["missed_unexpected"], "latency {latency}");
        println!("latency {latency}: {}", row["intruders"]);
    }
    let late = &nominal[1]["intruders"];
    assert!(late.as_array().is_some_and(|l| l.iter().all(|i| i["missed"].as_u64() > Some(0))), "{late}");
}

/// `perimeter sweep --accels`: the paper's nine on robots of 40 and 15 m/s², the plan not
/// knowing it, miss crossings, each under an alarm the defenders raised; each point is
/// `simulate --robot-accel` of the same plan. Declared, no plan of the nine holds, and the row
/// says what the fleet could hold; the fleet of scenarios/accel-15.toml, planned for 15 m/s²,
/// misses nothing.
#[test]
fn the_sweep_over_acceleration_limits_announces_every_miss_and_refuses_what_no_law_holds() {
    let paper = paper().display().to_string();
    let args =
        ["sweep", paper.as_str(), "--accels", "none,40,15", "--duration", "4", "--dt", "0.001", "--json"];
    let report = cli(&args).json("sweep --accels");
    let rows = report["rows"].as_array().expect("rows");
    assert_eq!(rows.len(), 6);
    for r in rows {
        assert_eq!(r["missed_unexpected"], 0, "{r}");
    }
    let undeclared: Vec<_> = rows.iter().filter(|r| r["plan"] == "undeclared").collect();
    assert_eq!(undeclared[0]["accel"], serde_json::Value::Null);
    assert_eq!((undeclared[0]["missed"].as_u64(), undeclared[0]["alarms"].as_u64()), (Some(0), Some(0)));
    for (row, accel) in undeclared[1..].iter().zip(["40", "15"]) {
        assert!(row["missed"].as_u64() > Some(0) && row["alarms"].as_u64() > Some(0), "{row}");
        let alone =
            cli(&["simulate", &paper, "--robot-accel", accel, "--duration", "4", "--dt", "0.001", "--json"])
                .json("simulate --robot-accel");
        assert_eq!((&row["crossings"], &row["missed"]), (&alone["crossings"], &alone["missed"]), "{accel}");
        assert_eq!(row["alarms"].as_u64(), alone["alarms"].as_array().map(|a| a.len() as u64), "{accel}");
    }
    for declared in rows.iter().filter(|r| r["plan"] == "declared" && !r["accel"].is_null()) {
        let refused = declared["refused"].as_str().unwrap_or_else(|| panic!("refused: {declared}"));
        assert!(refused.starts_with("no law holds"), "{refused}");
        let fleet = &declared["fleet"];
        assert!(fleet["capacity"].as_f64() < fleet["needed"].as_f64(), "{fleet}");
    }
    let holds = scenario("accel-15.toml").display().to_string();
    let table = stdout_of(&cli(&["sweep", &holds, "--accels", "15", "--duration", "4"]));
    let declared = table.lines().find(|l| l.contains(" declared |")).unwrap_or_else(|| panic!("{table}"));
    let cells: Vec<&str> = declared.split('|').nth(1).expect("the run's cells").split_whitespace().collect();
    assert!(cells[0].parse::<u32>().is_ok_and(|c| c > 0), "it crosses: {table}");
    assert_eq!(&cells[1..3], ["0", "0"], "none missed: {table}");
}

#[test]
fn bad_acceleration_sweeps_are_one_line_errors() {
    let paper = paper().display().to_string();
    for (bad, needle) in
        [("0", "\"0\" is not an acceleration limit"), ("fast", "\"fast\" is not"), ("-3", "is not")]
    {
        let output = cli(&["sweep", &paper, "--accels", bad, "--duration", "0.1"]);
        assert!(!output.success() && output.stderr.contains(needle), "{bad}: {}", output.stderr);
    }
    let mixed = cli(&["sweep", &paper, "--accels", "40", "--latencies", "1ms"]);
    assert!(!mixed.success() && mixed.stderr.contains("cannot be used with"), "{}", mixed.stderr);
    let zero = cli(&["sweep", &paper, "--accels", "40", "--copies", "0", "--duration", "0.1"]);
    assert_refused("sweep", &zero, &["--copies counts from 1"]);
    let alone = cli(&["sweep", &paper, "--copies", "2", "--duration", "0.1"]);
    assert!(!alone.success() && alone.stderr.contains("--intruders"), "{}", alone.stderr);
}
