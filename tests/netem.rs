//! Latency on real links: the router, the coordinator and the sim bridge run in one network
//! namespace, the nine agents in another, and the link between them is delayed by `tc netem`
//! (a qdisc on both ends of the veth pair, so that every packet is late by the delay each
//! way). Every process is the real binary, over plain TCP (the secured deployment across
//! namespaces is `tests/netns.rs`'s); the sim bridge runs in real time.
//!
//! Shown here, each against another run of the same test:
//! 1. the delay is what the agents measure: their median sample age grows by the delay;
//! 2. under a robust lease whose latency budget is below the delay, every agent counts (nearly)
//!    every sample over budget and raises the budget alarm; with a budget well above, the
//!    typical sample is well within and at most 10% arrive over (scheduling stalls, not the
//!    link);
//! 3. against the adversarial intruder on a 5 ms link, the paper's nominal law (whose
//!    guarantee allows no delay) runs under a `late` alarm for every defender until the end, so
//!    that a miss is never unannounced, while the robust law, whose budget covers the link's
//!    round trip and the period, lets nothing through (a run in which it gets through while
//!    samples arrived over budget, the guarantee's premise broken by a stall of the machine, is
//!    repeated). Whether the adversary actually gets through the nominal law is measured and
//!    printed, not asserted: with every message delayed alike (the poses with the samples) it
//!    often does not (docs/performance.md, "Latency on real links").
//!
//! The same three checks run with a userspace delay line in place of netem (`delay_line_*`,
//! [`hosts::delay_line`], which needs only TUN devices), so that they are shown on kernels built
//! without netem too, like the CI machine's. There the `netem_*` tests are ignored (cargo test
//! lists them as ignored, not passed); `cargo test --release --test netem -- --ignored` runs
//! them where the kernel has netem, and where it has not (or namespaces are missing) they fail
//! and say why.
//!
//! The bridge runs at its default 4 ms period, which leaves the fleet room on two cores (a
//! shorter one shows scheduling stalls in the sample ages). Items 2 and 3 need budgets of tens
//! of ms, which the paper's fleet cannot hold against a 10 m/s intruder (4.78 ms at a 1 ms
//! period, docs/robust-control.md section 9): they run the paper's polygon and fleet against
//! an intruder of 8.5 m/s, the fastest defender's speed, where `perimeter plan` gives the
//! fleet 21.2 ms of latency at the 4 ms period. What the runs measured: docs/performance.md,
//! "Latency on real links".

mod kit;

use std::path::Path;
use std::sync::Mutex;
use std::time::Duration;

use kit::hosts::delay_line::DelayLine;
use kit::hosts::{Forward, Hosts};
use kit::{
    args, assert_misses_announced_late, client_config, client_flags, defender, defenders_of, leased, poll,
    scenario, scenario_edited, take_turn, wait_status, Crew, Member, RouterKind, TempDir, Text,
};
use protocol::messages::AgentState;
use protocol::{keys, Site};
use serde_json::Value;
use zenoh::query::{ConsolidationMode, QueryTarget};
use zenoh::Wait;

/// The agents' host; the router's host holds everything else.
const FLEET: &str = "fleet";
const PORT: u16 = 7447;
/// The real-time bridge's period, and the control period of the robust leases, s.
const PERIOD: f64 = 0.004;
/// How long the bridge runs for the age and budget checks, s: 1000 samples, about the window
/// the agents take their median age over.
const SHORT_RUN: f64 = 4.0;
/// How long the adversary runs, s (about six attacks). Short, because a scheduling stall
/// anywhere in it voids the robust run (below), and a longer run is more likely to have one
/// (docs/performance.md, "Latency on real links").
const ATTACK_RUN: f64 = 6.0;
/// The fastest defender's speed: the slowest intruder the paper's fleet may face (v_A >= v_D).
const SLOW_INTRUDER: f64 = 8.5;
const MS: f64 = 1e-3;

/// One fleet at a time: each one measures real time, and two would share the two cores.
static ONE_FLEET: Mutex<()> = Mutex::new(());

/// How a host's link is delayed.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Delayer {
    /// `tc netem` on both ends of the veth pair.
    Netem,
    /// The userspace delay line of [`hosts::delay_line`].
    DelayLine,
}

/// What one run of the fleet gave: the bridge's report, then the status and the agents' own
/// states once it had ended.
struct Run {
    report: Value,
    status: Value,
    states: Vec<AgentState>,
}

impl Run {
    /// Each defender's `(id, sample_age, sample_age_max)` from the status, in seconds.
    fn ages(&self) -> Vec<(String, f64, f64)> {
        let defenders = self.status["defenders"].as_array().expect("a defenders array");
        let num = |d: &Value, k: &str| d[k].as_f64().unwrap_or_else(|| panic!("{k} of {d}"));
        let id = |d: &Value| d["defender"].as_str().unwrap_or("?").to_string();
        defenders.iter().map(|d| (id(d), num(d, "sample_age"), num(d, "sample_age_max"))).collect()
    }

    /// The agent's own state.
    fn state(&self, id: &str) -> &AgentState {
        let found = self.states.iter().find(|s| s.defender.as_str() == id);
        found.unwrap_or_else(|| panic!("no state from {id}"))
    }

    /// The sim bridge's median time from publishing a sample to holding every command for it.
    fn round_trip(&self) -> f64 {
        self.report["bridge"]["command_latency"]["p50"].as_f64().expect("a command latency")
    }

    fn missed(&self) -> u64 {
        self.report["missed"].as_u64().expect("missed")
    }
}

/// On fresh hosts whose fleet link is delayed by `delay`: the router, the coordinator for
/// `scenario` and every defender's agent; once all are leased, the sim bridge in real time for
/// `seconds` (with `bridge_flags`); then what the fleet measured.
fn measure(scenario: &Path, delayer: Delayer, delay: Duration, seconds: f64, bridge_flags: &[&str]) -> Run {
    let _alone = take_turn(&ONE_FLEET);
    let hosts = Hosts::new(&[FLEET]);
    if delayer == Delayer::Netem {
        hosts.require_netem(FLEET);
    }
    let _line: Option<DelayLine> = match delayer {
        _ if delay.is_zero() => None,
        Delayer::Netem => {
            hosts.netem_delay(FLEET, delay);
            None
        }
        Delayer::DelayLine => Some(hosts.delay_line(FLEET, delay)),
    };
    let router_ns = hosts.router_ns().to_string();
    let endpoint = format!("tcp/{}:{PORT}", hosts.router_address());
    let net = client_flags(&endpoint);
    let listen = args(&["--listen", &endpoint, "--no-multicast-scouting"]);
    let mut router = RouterKind::Perimeter.spawn(&listen, &hosts.exec_in(&router_ns));
    router.wait_line(Duration::from_secs(30), |l| l.contains("up, listening"));
    let path = scenario.to_string_lossy().into_owned();
    let fleet_ns = hosts.ns(FLEET);
    let host = |m: Member| match m {
        Member::Coordinator => hosts.exec_in(&router_ns),
        Member::Agent(_) => hosts.exec_in(&fleet_ns),
    };
    let _crew = Crew::start(scenario, |_| net.clone(), host, &[]);
    let fleet = defenders_of(scenario);
    let status = || hosts.status_in(&router_ns, &net);
    let all_leased = |s: &Value| fleet.iter().all(|(id, _, _)| leased(s, id));
    wait_status("every defender leased", Duration::from_secs(120), Duration::ZERO, status, all_leased);

    let (duration, period) = (seconds.to_string(), PERIOD.to_string());
    let mut sim = args(&["sim", &path, "--duration", &duration, "--period", &period, "--json"]);
    sim.extend(bridge_flags.iter().map(|f| f.to_string()));
    sim.extend(net.clone());
    let mut bridge = hosts.spawn(&router_ns, "sim", &sim);
    let (code, out) = bridge.wait_exit(Duration::from_secs(120 + seconds as u64 * 3));
    assert_eq!(code, Some(0), "the sim bridge failed; stderr tail:\n{}", bridge.stderr_tail());
    let report: Value =
        serde_json::from_str(&out).unwrap_or_else(|e| panic!("the sim bridge printed no JSON ({e}): {out}"));
    let aged = |s: &Value, id: &str| defender(s, id).is_some_and(|d| d["sample_age"].is_f64());
    let every_age = |s: &Value| fleet.iter().all(|(id, _, _)| aged(s, id));
    let status =
        wait_status("every agent's ages", Duration::from_secs(60), Duration::ZERO, status, every_age);
    let router_at = format!("{}:{PORT}", hosts.router_address()).parse().expect("an IPv4 address and port");
    let forward = Forward::new(&router_ns, router_at);
    let states = agent_states(&forward.endpoint(), fleet.len());
    Run { report, status, states }
}

/// Every agent's own state (`AgentState`, with the budget alarm and its counter, which the
/// status does not carry), from an in-process client of the router at `endpoint`.
fn agent_states(endpoint: &str, n: usize) -> Vec<AgentState> {
    let session = zenoh::open(client_config(endpoint))
        .wait()
        .unwrap_or_else(|e| panic!("the test's client cannot connect: {e}"));
    let key = keys::agent_states(&Site::new("default").expect("a valid site"));
    let states =
        poll(&format!("{n} agents to answer {key}"), Duration::from_secs(60), Duration::ZERO, || {
            let replies = session
                .get(&key)
                .target(QueryTarget::All)
                .consolidation(ConsolidationMode::None)
                .timeout(Duration::from_secs(3))
                .wait()
                .unwrap_or_else(|e| panic!("cannot query {key}: {e}"));
            let mut states = Vec::new();
            while let Ok(reply) = replies.recv() {
                let decoded =
                    reply.into_result().ok().map(|s| protocol::decode::<AgentState>(&s.payload().to_bytes()));
                states.extend(decoded.and_then(Result::ok));
            }
            if states.len() >= n {
                Ok(states)
            } else {
                Err(Text(format!("{} answered", states.len())))
            }
        });
    let _ = session.close().wait();
    states
}

/// `scenarios/paper.toml` against an intruder of [`SLOW_INTRUDER`] (its limit and its
/// motion's speed), with a `[control]` budget (period [`PERIOD`], `latency_budget`) when given.
fn slow_paper(latency_budget: Option<f64>) -> String {
    let v = SLOW_INTRUDER;
    let (max_speed, speed) =
        (format!("[intruder]\nmax_speed = {v:?}"), format!("theta0 = 0.23\nspeed = {v:?}"));
    let edits = [
        ("[intruder]\nmax_speed = 10.0", max_speed.as_str()),
        ("theta0 = 0.23\nspeed = 10.0", speed.as_str()),
    ];
    let mut text = scenario_edited("paper.toml", &edits);
    if let Some(budget) = latency_budget {
        text += &format!("\n[control]\nperiod = {PERIOD:?}\nlatency_budget = {budget:?}\n");
    }
    text
}

/// Whether the report's lateness watch has defender `id` late when the run ended: an episode
/// of its that never closed (`"to": null`).
fn late_at_the_end(report: &Value, id: &str) -> bool {
    let episodes = report["late"].as_array().map(Vec::as_slice).unwrap_or_default();
    episodes.iter().any(|e| e["defender"] == id && e["to"].is_null())
}

fn ms(seconds: f64) -> String {
    format!("{:.3} ms", seconds / MS)
}

fn median(mut values: Vec<f64>) -> f64 {
    values.sort_by(f64::total_cmp);
    values[values.len() / 2]
}

/// Item 1: the agents' median sample age, on the plain link and on a 3 ms one.
fn the_agents_measure_the_delay(delayer: Delayer) {
    let delay = Duration::from_millis(3);
    let d = delay.as_secs_f64();
    let paper = scenario("paper.toml");
    let base = measure(&paper, delayer, Duration::ZERO, SHORT_RUN, &[]);
    let late = measure(&paper, delayer, delay, SHORT_RUN, &[]);
    let mut growth = Vec::new();
    eprintln!("{delayer:?} {}: sample age p50 and max per defender, without -> with the delay", ms(d));
    for ((id, p50, max), (id_late, p50_late, max_late)) in base.ages().into_iter().zip(late.ages()) {
        assert_eq!(id, id_late, "the status lists the defenders in the same order");
        eprintln!("  {id}: p50 {} -> {}, max {} -> {}", ms(p50), ms(p50_late), ms(max), ms(max_late));
        assert!(p50_late >= d, "{id}: median sample age {} under a {} delay", ms(p50_late), ms(d));
        growth.push(p50_late - p50);
    }
    let grew = median(growth);
    let round_trip = late.round_trip() - base.round_trip();
    eprintln!(
        "  the median age grew by {}; the bridge's sample -> commands p50 {} -> {} (+{})",
        ms(grew),
        ms(base.round_trip()),
        ms(late.round_trip()),
        ms(round_trip)
    );
    // Loose bounds: this is wall-clock time on a shared machine.
    assert!(grew > 0.5 * d && grew < 2.0 * d, "the median age grew by {}, not about {}", ms(grew), ms(d));
    assert!(round_trip > 1.5 * d, "sample -> commands grew by {} with {} each way", ms(round_trip), ms(d));
}

/// Item 2: the budget alarm on a 10 ms link, under a 2 ms and a 20 ms budget.
fn a_budget_below_the_delay_raises_the_alarm(delayer: Delayer) {
    let delay = Duration::from_millis(10);
    let dir = TempDir::new("netem-budget");
    let run = |budget: f64| {
        let path = dir.write(&format!("budget-{}ms.toml", budget / MS), &slow_paper(Some(budget)));
        measure(&path, delayer, delay, SHORT_RUN, &[])
    };
    let (tight, loose) = (2.0 * MS, 20.0 * MS);
    let published = (SHORT_RUN / PERIOD) as u64;
    let over = run(tight);
    for (id, _, max) in over.ages() {
        let state = over.state(&id);
        let count = state.over_budget_samples;
        eprintln!("{delayer:?} 10 ms, budget {}: {id} {count} of ~{published} samples over", ms(tight));
        assert!(count > published / 2, "{id}: only {count} samples over a {} budget", ms(tight));
        assert!(state.budget_exceeded, "{id}: the alarm is up after the run: {state:?}");
        assert!(max > tight, "{id}: the status shows samples older than the budget ({})", ms(max));
    }
    // Well within the budget, but not always: a process that waits for a core holds up the
    // samples it would have read, and they arrive over budget (how many: docs/performance.md).
    // A stall is not the link: allow 10% of the samples, where the tight budget has nearly all
    // of them over.
    let within = run(loose);
    for (id, p50, max) in within.ages() {
        let count = within.state(&id).over_budget_samples;
        eprintln!(
            "{delayer:?} 10 ms, budget {}: {id} p50 {} max {}, {count} over",
            ms(loose),
            ms(p50),
            ms(max)
        );
        let halfway = (delay.as_secs_f64() + loose) / 2.0;
        assert!(p50 < halfway, "{id}: median age {} not well within {}", ms(p50), ms(loose));
        assert!(
            count <= published / 10,
            "{id}: {count} samples over a {} budget (max {})",
            ms(loose),
            ms(max)
        );
    }
    eprintln!(
        "missed crossings: {} under the tight budget, {} under the loose one",
        over.missed(),
        within.missed()
    );
}

/// Item 3: the adversary against the nominal law and against the robust law on a 5 ms link.
fn the_adversary_is_announced_under_the_nominal_law_and_held_by_the_robust_one(delayer: Delayer) {
    let delay = Duration::from_millis(5);
    let dir = TempDir::new("netem-adversary");
    let nominal = dir.write("nominal.toml", &slow_paper(None));
    // The budget covers a sample's trip (5 ms), the command's trip back (5 ms), the wait for
    // the bridge's next period (up to 4 ms) and the processes' own time (docs/performance.md,
    // "Latency on real links", measures it).
    let robust = dir.write("robust.toml", &slow_paper(Some(20.0 * MS)));
    let attack = |path: &Path, law: &str| {
        let run = measure(path, delayer, delay, ATTACK_RUN, &["--motion", "adversarial"]);
        let over: u64 = run.states.iter().map(|s| s.over_budget_samples).sum();
        eprintln!(
            "{delayer:?} 5 ms, {law} law: {} crossings, {} missed; sample -> commands p50 {}; {over} samples over budget",
            run.report["crossings"],
            run.missed(),
            ms(run.round_trip()),
        );
        (run, over)
    };
    let (n, _) = attack(&nominal, "nominal");
    assert_misses_announced_late(&n.report);
    for (id, _, _) in defenders_of(&nominal) {
        assert!(
            late_at_the_end(&n.report, &id),
            "{id} is not late at the end under the nominal law: {}",
            n.report
        );
    }
    // The guarantee holds for samples within the budget. A run in which the adversary got
    // through while the agents counted samples over budget (a stall of the machine, the alarm
    // up) says nothing about the law: it is run again, at most three times. It passes only on
    // a run that missed nothing.
    const ATTEMPTS: u32 = 4;
    for attempt in 1..=ATTEMPTS {
        let (r, over) = attack(&robust, "robust");
        if r.missed() == 0 {
            return;
        }
        assert!(over > 0, "the adversary got through the robust law within its budget: {}", r.report);
        assert!(attempt < ATTEMPTS, "samples over budget in {ATTEMPTS} runs: the machine stalls too often");
    }
}

#[test]
#[ignore = "needs a kernel with sch_netem (CONFIG_NET_SCH_NETEM), which this CI machine lacks; run with --ignored where it has it"]
fn netem_delay_is_what_the_agents_measure() {
    the_agents_measure_the_delay(Delayer::Netem);
}

#[test]
#[ignore = "needs a kernel with sch_netem (CONFIG_NET_SCH_NETEM), which this CI machine lacks; run with --ignored where it has it"]
fn netem_delay_above_the_budget_raises_the_budget_alarm() {
    a_budget_below_the_delay_raises_the_alarm(Delayer::Netem);
}

#[test]
#[ignore = "needs a kernel with sch_netem (CONFIG_NET_SCH_NETEM), which this CI machine lacks; run with --ignored where it has it"]
fn netem_delay_puts_the_nominal_law_under_alarm_and_the_robust_law_holds() {
    the_adversary_is_announced_under_the_nominal_law_and_held_by_the_robust_one(Delayer::Netem);
}

#[test]
fn delay_line_delay_is_what_the_agents_measure() {
    the_agents_measure_the_delay(Delayer::DelayLine);
}

#[test]
fn delay_line_delay_above_the_budget_raises_the_budget_alarm() {
    a_budget_below_the_delay_raises_the_alarm(Delayer::DelayLine);
}

#[test]
fn delay_line_delay_puts_the_nominal_law_under_alarm_and_the_robust_law_holds() {
    the_adversary_is_announced_under_the_nominal_law_and_held_by_the_robust_one(Delayer::DelayLine);
}
