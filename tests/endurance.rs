//! Endurance: the paper fleet (router, coordinator, nine agents and the sim bridge in paced
//! lockstep, as `tests/faults.rs` runs it, at a coarser step) for at least a minute of wall
//! time under a seeded schedule of twelve mixed faults (`kit::schedule`): agents killed and
//! restarted, agents frozen and thawed, the coordinator killed and restarted, the router
//! restarted on its port, a passive and a hung outside watcher for part of the run, the
//! recorder killed and restarted on a new file. Each fault alone is tested in
//! `tests/faults.rs`, `tests/watchers.rs` and `tests/record.rs`; this test is about their
//! mixture, one after another and sometimes together, and about what is left at the end. It
//! asserts, and names each assertion that failed and why:
//!
//! 1. no miss outside an alarm: the bridge's `missed_unexpected` is 0;
//! 2. every process answers: the status lists the nine defenders alive, each with an
//!    acknowledged lease; every agent, the coordinator, the router and the recorder run; the
//!    passive watcher got messages;
//! 3. the fleet is back on a fresh start's plan (`perimeter plan --json`'s assignments, to
//!    1e-9 m) within [`HEAL_WITHIN`] of the end of the last fault of the fleet;
//! 4. no alarm is in force at the end;
//! 5. every recorder file is readable: `perimeter report --json` exits 0 on it, and Python's
//!    `mcap` stream reader reads it through.
//!
//! The seed and the schedule are printed first; `PERIMETER_ENDURANCE_SEED=N` replays the
//! schedule, `PERIMETER_ENDURANCE_LOGS=DIR` keeps the processes' logs, the bridge's report and
//! the recordings. The test has its own binary: no other fleet shares its cores.

mod kit;

use std::path::{Path, PathBuf};
use std::thread::JoinHandle;
use std::time::{Duration, Instant, SystemTime};

use kit::schedule::{Edge, Fault, Schedule, HEAL_ROOM};
use kit::status::try_wait_status;
use kit::*;
use serde_json::Value;

/// How soon after the last fault of the fleet ended (the last restarted agent, coordinator or
/// router started, or the last SIGCONT) the fleet must hold the plan of a fresh start: the bound
/// docs/design.md states (section Healing).
const HEAL_WITHIN: Duration = Duration::from_secs(10);

/// How far a lease's stretch end may be from the fresh plan's, m.
const PLAN_TOLERANCE_M: f64 = 1e-9;

/// The environment variable that replays a seed.
const SEED_VAR: &str = "PERIMETER_ENDURANCE_SEED";

/// How long the healing is watched after the last fault of the fleet ended: past
/// [`HEAL_WITHIN`], to say how late it healed, and short of the room the schedule leaves.
const HEALING_WATCHED: Duration = Duration::from_secs(HEAL_ROOM as u64 - 2);

/// The environment variable naming a directory where every process's log is kept (each
/// replaced process's when it is replaced, the others' at the end), for a replayed failure.
const LOGS_VAR: &str = "PERIMETER_ENDURANCE_LOGS";

/// How long past its run's end (on the wall clock) the bridge may take to report, s.
const REPORT_WITHIN: f64 = 30.0;

/// How long before the run's end the final status is taken, s: the fleet is still defending.
const FINAL_STATUS_BEFORE_END: f64 = 4.0;

/// The bridge's step, s of run time a tick. Not the 1 ms of `tests/faults.rs`: with a
/// recorder listening (which halves the lockstep rate) two shared cores made about 260 ticks
/// a second of the paper fleet, and the faults, on the wall clock, would land ever earlier in
/// the run. 4 ms is within every fresh lease's hold tolerance (the least, d1's, is
/// 1/γ = 5.8 ms), and the offline run of a minute at 4 ms misses nothing.
const STEP: f64 = 0.004;

/// The bridge's pace, s of wall time a tick: the run's clock goes at half the wall's, so that
/// the bridge keeps its pace (125 ticks a second) on two cores shared with other builds, and
/// catches up after the seconds a frozen agent holds a tick.
const PACE: f64 = 0.008;

/// The agents' flags: the liveliness lease of `tests/faults.rs` (1 s, a keep-alive every
/// 250 ms), so that a frozen agent is lost within a second, and its 0.3 s staleness bound.
/// Unlike there, the agents age their samples on the clock each sample names (the run's, for
/// a lockstep bridge's): on the wall clock every agent holds its own `stale_sample` alarm
/// throughout (the paper's law tolerates no age), and "no alarm at the end" could not hold.
fn agent_flags() -> Vec<String> {
    args(&[
        "--cfg",
        "transport/link/tx/lease:1000",
        "--cfg",
        "transport/link/tx/keep_alive:4",
        "--stale-after",
        "0.3",
    ])
}

/// The seed: `PERIMETER_ENDURANCE_SEED` when set, the clock otherwise.
fn seed() -> u64 {
    match std::env::var(SEED_VAR) {
        Ok(text) => text.trim().parse().unwrap_or_else(|e| panic!("{SEED_VAR}={text:?} is not a u64: {e}")),
        Err(_) => {
            let now = SystemTime::now().duration_since(SystemTime::UNIX_EPOCH).unwrap_or_default();
            now.as_nanos() as u64
        }
    }
}

/// One stretch of the fresh plan: `(defender, side, from, to)`.
type Stretch = (String, u64, [f64; 2], [f64; 2]);

/// The assignments of `perimeter plan scenarios/paper.toml --json`.
fn fresh_plan() -> Vec<Stretch> {
    let report = plan(&paper(), true).json("perimeter plan");
    let assignments = report["assignments"].as_array().expect("the plan's assignments");
    assignments
        .iter()
        .map(|a| {
            let id = a["defender"].as_str().expect("an assignment's defender").to_string();
            (id, a["side"].as_u64().expect("an assignment's side"), point(&a["from"]), point(&a["to"]))
        })
        .collect()
}

/// A JSON `[x, y]`; NaN where it is not one (and then equal to nothing).
fn point(v: &Value) -> [f64; 2] {
    let at = |k: usize| v[k].as_f64().unwrap_or(f64::NAN);
    [at(0), at(1)]
}

/// How far apart two points are, m.
fn distance(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// Where `status` is not on `plan`: each defender not alive, not holding its planned stretch
/// (side and ends within [`PLAN_TOLERANCE_M`]) with an acknowledged lease, and each lease the
/// plan does not give. Empty: on the plan.
fn off_plan(status: &Value, plan: &[Stretch]) -> Vec<String> {
    let mut off = Vec::new();
    for (id, side, from, to) in plan {
        let Some(d) = defender(status, id) else {
            off.push(format!("{id} is not in the roster"));
            continue;
        };
        let lease = &d["lease"];
        if d["alive"] != true || lease.is_null() || d["acknowledged"] != true {
            off.push(format!(
                "{id}: alive {}, acknowledged {}, lease {lease}",
                d["alive"], d["acknowledged"]
            ));
            continue;
        }
        let (held_from, held_to) = (point(&lease["from"]), point(&lease["to"]));
        // An end that is not a point (NaN) is off the plan too.
        let on = distance(held_from, *from) <= PLAN_TOLERANCE_M && distance(held_to, *to) <= PLAN_TOLERANCE_M;
        if lease["side"].as_u64() != Some(*side) || !on {
            off.push(format!(
                "{id} holds side {} {held_from:?} -> {held_to:?}, the plan gives side {side} {from:?} -> {to:?}",
                lease["side"]
            ));
        }
    }
    for d in status["defenders"].as_array().into_iter().flatten() {
        let id = d["defender"].as_str().unwrap_or_default();
        if !d["lease"].is_null() && !plan.iter().any(|(p, ..)| p == id) {
            off.push(format!("{id} holds a lease the plan does not give: {}", d["lease"]));
        }
    }
    off
}

/// The leases of `status` against the fresh plan, one row per planned defender.
fn plan_table(status: &Value, plan: &[Stretch]) -> String {
    let xy = |p: [f64; 2]| format!("({:7.4}, {:7.4})", p[0], p[1]);
    let mut out = format!(
        "{:<4} | {:<45} | {:<45} | {:<8} | {}\n",
        "id", "fresh plan: side  from -> to", "end lease: side  from -> to", "epoch", "off by (m)"
    );
    for (id, side, from, to) in plan {
        let lease = defender(status, id).map(|d| d["lease"].clone()).unwrap_or(Value::Null);
        let planned = format!("{side}  {} -> {}", xy(*from), xy(*to));
        let (held, epoch, off) = if lease.is_object() {
            let (f, t) = (point(&lease["from"]), point(&lease["to"]));
            let off = if lease["side"].as_u64() == Some(*side) {
                format!("{:.2e}", distance(f, *from).max(distance(t, *to)))
            } else {
                "other side".to_string()
            };
            (format!("{}  {} -> {}", lease["side"], xy(f), xy(t)), lease["epoch"].to_string(), off)
        } else {
            ("no lease".to_string(), "-".to_string(), "-".to_string())
        };
        out += &format!("{id:<4} | {planned:<45} | {held:<45} | {epoch:<8} | {off}\n");
    }
    out
}

/// Watches the status from the end of the last fault of the fleet (`since`) until it is on
/// `plan` or `until` has passed: how long after `since` it was (the answer's arrival), or what
/// was off in the last status.
fn watch_healing(
    endpoint: String,
    plan: Vec<Stretch>,
    since: Instant,
    until: Duration,
) -> JoinHandle<Result<f64, String>> {
    std::thread::spawn(move || {
        let mut last = vec!["no status answered".to_string()];
        while since.elapsed() < until {
            if let Some(s) = status(&endpoint) {
                let after = since.elapsed().as_secs_f64();
                last = off_plan(&s, &plan);
                if last.is_empty() {
                    return Ok(after);
                }
            }
            std::thread::sleep(ms(200));
        }
        Err(last.join("; "))
    })
}

/// `perimeter record FILE` on `endpoint`, once it says it records.
fn recorder(file: &Path, endpoint: &str) -> Proc {
    let mut a = args(&["record", &file.to_string_lossy()]);
    a.extend(client_flags(endpoint));
    let mut p = Proc::spawn("record", bin(), &a);
    p.wait_line(secs(30), |l| l.starts_with("recording perimeter/default/** into"));
    p
}

/// Copies `p`'s log into the directory [`LOGS_VAR`] names, if it names one.
fn keep_log(p: &Proc) {
    let Some(dir) = std::env::var_os(LOGS_VAR).map(PathBuf::from) else { return };
    let _ = std::fs::create_dir_all(&dir);
    let n = (0..).find(|n| !dir.join(format!("{}-{n}.log", p.name)).exists()).unwrap_or(0);
    let file = dir.join(format!("{}-{n}.log", p.name));
    if let Err(e) = std::fs::write(&file, p.stderr_text()) {
        eprintln!("cannot keep {}'s log in {}: {e}", p.name, file.display());
    }
}

/// Copies `file` (a recording, the bridge's report) into the directory [`LOGS_VAR`] names, if
/// it names one.
fn keep_file(file: &Path) {
    let Some(dir) = std::env::var_os(LOGS_VAR).map(PathBuf::from) else { return };
    let _ = std::fs::create_dir_all(&dir);
    if let Some(name) = file.file_name() {
        if let Err(e) = std::fs::copy(file, dir.join(name)) {
            eprintln!("cannot keep {} in {}: {e}", file.display(), dir.display());
        }
    }
}

/// Waits up to `timeout` for `p` to exit: its status code and stdout, or `None` while it runs.
fn exited(p: &mut Proc, timeout: Duration) -> Option<(Option<i32>, String)> {
    let what = format!("{} to exit", p.name);
    try_poll(&what, timeout, ms(20), || if p.is_running() { Err(()) } else { Ok(()) }).ok()?;
    Some(p.wait_exit(secs(1)))
}

/// Prints the bridge's figures; what it missed outside an alarm, if anything.
fn misses_outside_alarms(report: &Value) -> Vec<String> {
    eprintln!(
        "bridge: {} crossings, {} missed ({} under an alarm, {} outside one), {} tick timeouts, {} fleet changes",
        report["crossings"],
        report["missed"],
        report["missed_expected"],
        report["missed_unexpected"],
        report["bridge"]["tick_timeouts"],
        report["bridge"]["changes"].as_array().map_or(0, Vec::len)
    );
    if report["missed_unexpected"] == 0 {
        return Vec::new();
    }
    let unexpected: Vec<Value> = report["crossing_events"]
        .as_array()
        .into_iter()
        .flatten()
        .filter(|c| {
            c["defender"].is_null() && c["covered"] == true && c["late"] != true && c["unguaranteed"] != true
        })
        .cloned()
        .collect();
    vec![format!("missed_unexpected is {}: {}", report["missed_unexpected"], Value::Array(unexpected))]
}

/// A recording and whether its recorder was killed (or stopped with SIGINT at the end).
struct Recording {
    file: PathBuf,
    killed: bool,
}

/// The fleet under the schedule, and the outside clients.
struct Site {
    fleet: Fleet,
    recorder: Proc,
    recordings: Vec<Recording>,
    dir: TempDir,
    /// The watchers in the site, by their fault's number.
    watchers: Vec<(usize, Proc)>,
    /// What each passive watcher said it got when it left: `Ok(messages)`, or what went wrong.
    received: Vec<Result<u64, String>>,
    coordinators: usize,
}

impl Site {
    fn endpoint(&self) -> String {
        self.fleet.endpoint().to_string()
    }

    fn start_recorder(&mut self) {
        let file = self.dir.join(format!("record-{}.mcap", self.recordings.len() + 1));
        self.recorder = recorder(&file, &self.endpoint());
        self.recordings.push(Recording { file, killed: false });
    }

    fn watcher(&mut self, fault: usize) -> Proc {
        let slot = self.watchers.iter().position(|(i, _)| *i == fault).expect("the watcher joined");
        self.watchers.remove(slot).1
    }

    fn begin(&mut self, fault: usize, what: &Fault) {
        match what {
            Fault::KillAgent(id) => self.fleet.agent(id).signal("KILL"),
            Fault::FreezeAgent(id) => self.fleet.agent(id).signal("STOP"),
            Fault::KillCoordinator => self.fleet.coordinator.signal("KILL"),
            Fault::RestartRouter => {
                self.fleet.router.proc.signal("KILL");
                self.fleet.router.proc.wait_exit(secs(5));
            }
            Fault::PassiveWatcher => {
                let w = watcher(&self.endpoint(), "count");
                self.watchers.push((fault, w));
            }
            Fault::HungWatcher => {
                let w = watcher(&self.endpoint(), "passive");
                w.signal("STOP");
                self.watchers.push((fault, w));
            }
            Fault::KillRecorder => {
                self.recorder.signal("KILL");
                self.recorder.wait_exit(secs(5));
                self.recordings.last_mut().expect("a recording").killed = true;
            }
        }
    }

    fn end(&mut self, fault: usize, what: &Fault) {
        match what {
            Fault::KillAgent(id) => {
                let (_, v_d, s) =
                    defenders_of(&paper()).into_iter().find(|(d, ..)| d == id).expect("a defender");
                let mut a = agent_args(id, v_d, s);
                a.extend(agent_flags());
                a.extend(client_flags(&self.endpoint()));
                let name = Member::Agent(id).name();
                let slot = self.fleet.agents.iter().position(|p| p.name == name).expect("the agent's slot");
                keep_log(&self.fleet.agents[slot]);
                self.fleet.agents[slot] = Proc::spawn(&name, bin(), &a);
            }
            Fault::FreezeAgent(id) => self.fleet.agent(id).signal("CONT"),
            Fault::KillCoordinator => {
                self.coordinators += 1;
                keep_log(&self.fleet.coordinator);
                self.fleet.coordinator =
                    self.fleet.start_coordinator(&format!("coordinator-{}", self.coordinators));
            }
            Fault::RestartRouter => {
                keep_log(&self.fleet.router.proc);
                self.fleet.router = Router::start_on(RouterKind::Perimeter, self.fleet.router.port);
            }
            Fault::PassiveWatcher => {
                let mut w = self.watcher(fault);
                w.signal("TERM");
                let said = match exited(&mut w, secs(10)) {
                    None => Err("it did not exit within 10 s of SIGTERM".to_string()),
                    Some((code, out)) => {
                        let n = out.lines().find_map(|l| l.strip_prefix("received ")?.parse::<u64>().ok());
                        n.ok_or(format!("it exited ({code:?}) without saying what it got: {out:?}"))
                    }
                };
                eprintln!("         the passive watcher left: {said:?}");
                self.received.push(said);
            }
            Fault::HungWatcher => {
                let mut w = self.watcher(fault);
                w.signal("KILL");
                w.wait_exit(secs(5));
            }
            Fault::KillRecorder => {
                keep_log(&self.recorder);
                self.start_recorder();
            }
        }
    }
}

/// Runs the schedule, step by step, from `t0`, the run's start. A step that comes late (a
/// watcher slow to start) delays every later one by as much, so that the gaps between them
/// stay as drawn. Once the last fault of the fleet has ended it starts watching the healing;
/// that watch, and when (s into the run) the fault ended.
fn run_schedule(
    site: &mut Site,
    schedule: &Schedule,
    plan: &[Stretch],
    t0: Instant,
) -> (JoinHandle<Result<f64, String>>, f64) {
    let steps = schedule.steps();
    let last_fleet_step = steps
        .iter()
        .rposition(|s| s.edge == Edge::End && schedule.faults[s.fault].fault.on_the_fleet())
        .expect("the schedule faults the fleet");
    let mut shift = Duration::ZERO;
    let mut healing = None;
    for (k, step) in steps.iter().enumerate() {
        let due = t0 + Duration::from_secs_f64(step.at) + shift;
        let now = Instant::now();
        if now < due {
            std::thread::sleep(due - now);
        } else {
            shift += now - due;
        }
        let fault = &schedule.faults[step.fault].fault;
        let edge = if step.edge == Edge::Begin { "begins" } else { "ends" };
        eprintln!("{:6.2} s  #{:<2} {edge:<6} {fault}", t0.elapsed().as_secs_f64(), step.fault);
        match step.edge {
            Edge::Begin => site.begin(step.fault, fault),
            Edge::End => site.end(step.fault, fault),
        }
        if k == last_fleet_step {
            let since = Instant::now();
            let watch = watch_healing(site.endpoint(), plan.to_vec(), since, HEALING_WATCHED);
            healing = Some((watch, (since - t0).as_secs_f64()));
        }
    }
    eprintln!(
        "schedule done at {:.2} s, {:.2} s behind the drawn times",
        t0.elapsed().as_secs_f64(),
        shift.as_secs_f64()
    );
    healing.expect("the last fault of the fleet ended")
}

/// Assertion 2: what did not answer at the end (the final status `last`, whether each process
/// runs, what each passive watcher said it got).
fn silent_processes(
    last: Option<&Value>,
    running: &[(String, bool)],
    received: &[Result<u64, String>],
) -> Vec<String> {
    let ids = paper_ids();
    let mut problems = Vec::new();
    match last {
        None => problems.push("no coordinator answered `perimeter status` at the end".to_string()),
        Some(s) => {
            let listed = s["defenders"].as_array().map_or(0, Vec::len);
            if listed != ids.len() {
                problems.push(format!("the status lists {listed} defenders, not {}", ids.len()));
            }
            problems.extend(ids.iter().filter(|id| !leased(s, id)).map(|id| {
                let entry = defender(s, id).unwrap_or(&Value::Null);
                format!("{id} is not alive with an acknowledged lease: {entry}")
            }));
        }
    }
    problems.extend(running.iter().filter(|(_, up)| !up).map(|(name, _)| format!("{name} is not running")));
    eprintln!("passive watchers got: {received:?}");
    for said in received {
        match said {
            Ok(0) => problems.push("the passive watcher got no message".to_string()),
            Ok(_) => {}
            Err(e) => problems.push(format!("the passive watcher: {e}")),
        }
    }
    problems
}

/// Assertion 3: how the fleet was off a fresh start's plan: not healed within [`HEAL_WITHIN`]
/// of `last_fleet_end` (`healed`: the watch's outcome), or off it in the final status `last`.
fn off_the_plan(
    healed: Result<f64, String>,
    last_fleet_end: f64,
    last: Option<&Value>,
    plan: &[Stretch],
) -> Vec<String> {
    let watched = HEALING_WATCHED.as_secs_f64();
    let mut problems = match healed {
        Ok(after) if after <= HEAL_WITHIN.as_secs_f64() => {
            eprintln!("healed: on the fresh plan {after:.2} s after the last fault of the fleet ended (at {last_fleet_end:.2} s)");
            Vec::new()
        }
        Ok(after) => {
            eprintln!("healed late: on the fresh plan {after:.2} s after the last fault of the fleet ended");
            vec![format!("on the fresh plan only {after:.2} s after the last fault of the fleet ended, more than {HEAL_WITHIN:?}")]
        }
        Err(off) => {
            eprintln!(
                "did not heal: not on the fresh plan {watched:.0} s after the last fault of the fleet ended"
            );
            vec![format!(
                "not on the fresh plan {watched:.0} s after the last fault of the fleet ended (at {last_fleet_end:.2} s; \
                 bound {HEAL_WITHIN:?}); the last status watched was off by: {off}"
            )]
        }
    };
    if let Some(s) = last {
        problems.extend(off_plan(s, plan).into_iter().map(|o| format!("at the end: {o}")));
    }
    problems
}

/// Assertion 5: each recording `perimeter report --json` or Python's `mcap` cannot read, and
/// the last recorder's exit on SIGINT (`stopped`) if it was not clean.
fn unreadable_recordings(recordings: &[Recording], stopped: Option<(Option<i32>, String)>) -> Vec<String> {
    let mut problems = Vec::new();
    match stopped {
        Some((Some(0), out)) => eprintln!("the last recorder: {}", out.lines().last().unwrap_or_default()),
        other => problems.push(format!("the last recorder did not end cleanly on SIGINT: {other:?}")),
    }
    for rec in recordings {
        keep_file(&rec.file);
        let file = rec.file.to_string_lossy();
        let name = rec.file.file_name().unwrap_or_default().to_string_lossy().into_owned();
        let how = if rec.killed { "killed" } else { "stopped with SIGINT" };
        let size = std::fs::metadata(&rec.file).map_or(0, |m| m.len());
        let report = run(&args(&["report", &file, "--json"]), secs(120));
        let mut line = format!("{name} ({how}, {size} bytes): perimeter report exit {:?}", report.code);
        if report.success() {
            let r: Value = serde_json::from_str(&report.stdout).unwrap_or(Value::Null);
            let recording = &r["recording"];
            line += &format!(
                " ({} messages, {} steps observed",
                recording["messages"], recording["observed_steps"]
            );
            if !recording["truncated"].is_null() {
                line += &format!(", truncated {}", recording["truncated"]);
            }
            line += ")";
        } else {
            let why = report.stderr.lines().rfind(|l| l.contains("error")).unwrap_or_default().to_string();
            line += &format!(": {why}");
            problems.push(format!("perimeter report cannot read {name} ({how}): {why}"));
        }
        // A killed recorder's file ends where a record would start: the reader reads every
        // record to the end ("end of file"); a finished one ends with its footer.
        let python = python_mcap_stream(&rec.file);
        match python["ended"].as_str() {
            Some("footer" | "end of file") => {
                line +=
                    &format!("; python mcap: {} messages, ended by {}", python["messages"], python["ended"])
            }
            _ => {
                line += &format!("; python mcap fails: {}", python["ended"]);
                problems.push(format!("python mcap cannot read {name} ({how}): {}", python["ended"]));
            }
        }
        eprintln!("{line}");
    }
    problems
}

/// The assertions' outcomes: each one's problems, printed as they are found.
#[derive(Default)]
struct Verdict {
    failed: Vec<String>,
}

impl Verdict {
    fn check(&mut self, n: u8, what: &str, problems: Vec<String>) {
        if problems.is_empty() {
            eprintln!("assertion {n} ({what}): holds");
        } else {
            let why = problems.join("\n    ");
            eprintln!("assertion {n} ({what}): FAILED\n    {why}");
            self.failed.push(format!("assertion {n} ({what}) failed:\n    {why}"));
        }
    }
}

#[test]
fn the_paper_fleet_survives_a_minute_of_mixed_faults_and_heals() {
    require_python_zenoh();
    assert!(
        tool_works("python3", &["-c", "import mcap.stream_reader, zstandard"]),
        "python3 cannot `import mcap.stream_reader, zstandard`: `python3 -m pip install mcap zstandard`"
    );
    let seed = seed();
    let ids = paper_ids();
    let schedule = Schedule::generate(seed, &ids);
    eprintln!("endurance seed {seed}: schedule {schedule}\n(replay: {SEED_VAR}={seed})");
    let broken = schedule.check();
    assert!(broken.is_empty(), "seed {seed}: the schedule breaks its rules: {broken:?}");
    let plan = fresh_plan();
    assert_eq!(plan.len(), ids.len(), "the fresh plan places every defender");

    let dir = TempDir::new("endurance");
    let fleet = Fleet::start(RouterKind::Perimeter, &paper(), &agent_flags());
    wait_all_leased(fleet.endpoint(), ids.len(), secs(60));
    let first = dir.join("record-1.mcap");
    let mut site = Site {
        recorder: recorder(&first, fleet.endpoint()),
        recordings: vec![Recording { file: first, killed: false }],
        fleet,
        dir,
        watchers: Vec::new(),
        received: Vec::new(),
        coordinators: 1,
    };
    // The run lasts `schedule.run` s of wall time when the bridge keeps its pace.
    let duration = format!("{}", schedule.run * STEP / PACE);
    let (step, pace) = (STEP.to_string(), PACE.to_string());
    let mut a = args(&["sim", &paper().to_string_lossy()]);
    a.extend(args(&["--lockstep", "--pace", &pace, "--dt", &step, "--json", "--duration", &duration]));
    a.extend(client_flags(&site.endpoint()));
    let mut sim = Proc::spawn("sim", bin(), &a);
    sim.wait_log(&["starting the run"], secs(60));
    let t0 = Instant::now();

    let (healing, last_fleet_end) = run_schedule(&mut site, &schedule, &plan, t0);
    let healed = healing.join().expect("the healing watch ran");
    let end_check = t0 + Duration::from_secs_f64(schedule.run - FINAL_STATUS_BEFORE_END);
    if let Some(wait) = end_check.checked_duration_since(Instant::now()) {
        std::thread::sleep(wait);
    }
    let endpoint = site.endpoint();
    let last = try_wait_status("the final status", secs(10), ms(200), || status(&endpoint), |_| true).ok();
    eprintln!("final status at {:.2} s of the run", t0.elapsed().as_secs_f64());
    let mut running = Vec::new();
    for p in site.fleet.agents.iter_mut().chain([&mut site.fleet.coordinator, &mut site.fleet.router.proc]) {
        running.push((p.name.clone(), p.is_running()));
    }
    running.push(("recorder".to_string(), site.recorder.is_running()));

    let mut verdict = Verdict::default();
    verdict.check(
        2,
        "every process answers at the end",
        silent_processes(last.as_ref(), &running, &site.received),
    );
    if let Some(s) = &last {
        eprintln!("the end leases against a fresh start's plan:\n{}", plan_table(s, &plan));
    }
    verdict.check(
        3,
        "back on the plan of a fresh start",
        off_the_plan(healed, last_fleet_end, last.as_ref(), &plan),
    );
    let in_force = last.as_ref().map(alarms).unwrap_or_default();
    for a in &in_force {
        eprintln!("alarm in force at the end: {a}");
    }
    let problems = match &last {
        None => vec!["no status to read the alarms from".to_string()],
        Some(_) => in_force.iter().map(|a| format!("in force: {a}")).collect(),
    };
    verdict.check(4, "no alarm in force at the end", problems);

    site.recorder.signal("INT");
    let stopped = exited(&mut site.recorder, secs(30));
    let report_by = Duration::from_secs_f64(schedule.run + REPORT_WITHIN).saturating_sub(t0.elapsed());
    let ended = exited(&mut sim, report_by);
    for p in site.fleet.agents.iter().chain([
        &site.fleet.coordinator,
        &site.fleet.router.proc,
        &site.recorder,
        &sim,
    ]) {
        keep_log(p);
    }
    let problems = match ended {
        None => vec![format!(
            "the bridge had not ended its {} s run {REPORT_WITHIN} s after its end; its log's tail:\n{}",
            schedule.run,
            sim.stderr_tail()
        )],
        Some((Some(0), out)) => {
            keep_file(&site.dir.write("bridge-report.json", &out));
            match serde_json::from_str::<Value>(&out) {
                Ok(report) => misses_outside_alarms(&report),
                Err(e) => vec![format!("the bridge printed no JSON report ({e}): {out}")],
            }
        }
        Some((code, _)) => vec![format!("the bridge exited {code:?}: {}", sim.stderr_tail())],
    };
    verdict.check(1, "no miss outside an alarm", problems);
    verdict.check(5, "every recorder file is readable", unreadable_recordings(&site.recordings, stopped));

    eprintln!("endurance seed {seed}: test took {:.1} s from the run's start", t0.elapsed().as_secs_f64());
    assert!(
        verdict.failed.is_empty(),
        "endurance seed {seed} ({SEED_VAR}={seed} replays it): {} of 5 assertions failed\n{}",
        verdict.failed.len(),
        verdict.failed.join("\n")
    );
}

/// The generator keeps its rules for every seed, and one seed gives one schedule.
#[test]
fn every_seed_gives_a_schedule_that_keeps_the_rules() {
    let ids = paper_ids();
    for seed in 0..2000 {
        let schedule = Schedule::generate(seed, &ids);
        let broken = schedule.check();
        assert!(broken.is_empty(), "seed {seed}: {broken:?}\n{schedule}");
        assert_eq!(schedule, Schedule::generate(seed, &ids), "seed {seed} gives one schedule");
    }
    assert_ne!(Schedule::generate(1, &ids), Schedule::generate(2, &ids), "seeds differ");
}
