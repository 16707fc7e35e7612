//! Seeded fault schedules for the endurance test (`tests/endurance.rs`): which faults, on whom,
//! when and for how long, all drawn from one seed, so that a failed run can be replayed with
//! `PERIMETER_ENDURANCE_SEED`.
//!
//! A schedule is plain data, made and checked without a fleet. [`Schedule::generate`] places
//! faults one after another so that the guarantee stays possible wherever the coordinator's
//! alarms cannot cover a loss: the coordinator and the router are faulted alone (while either
//! is down nobody raises an alarm, and while the router is down no process can start), agents
//! may be faulted together (every stretch they lose is alarmed), and the outside clients (the
//! watchers, the recorder) come and go at any time but inside those two windows. The last fault
//! ends [`HEAL_ROOM`] before the run does, so that healing can be watched. [`Schedule::check`]
//! states the same rules independently of how they were met.

use std::fmt;

/// The least time between two faults' starts, s.
pub const MIN_GAP: f64 = 1.5;

/// The time the run goes on after the last fault ended, s: room to watch the fleet heal.
pub const HEAL_ROOM: f64 = 15.0;

/// The shortest run, s of wall time (the bridge runs paced to the wall clock).
pub const MIN_RUN: f64 = 60.0;

/// The longest run a schedule may ask for, s: the test must fit in CI's ~100 s.
pub const MAX_RUN: f64 = 66.0;

/// How many faults a schedule has.
pub const FAULTS: usize = 12;

/// When the first fault starts, s into the run.
const FIRST: f64 = 3.0;

/// How long after the coordinator is back, or after any fault of the fleet ended, before the
/// coordinator or the router is faulted, s (the new coordinator is in charge within about 2 s).
const SETTLE: f64 = 2.0;

/// How long after the router is back before the next fault, s (everyone reconnects in 2 to
/// 3.5 s, docs/performance.md).
const ROUTER_SETTLE: f64 = 3.5;

/// How long a restarted recorder records before it may be killed again, s.
const RECORDER_RUNS: f64 = 2.0;

/// A fault, and what ends it.
#[derive(Debug, Clone, PartialEq)]
pub enum Fault {
    /// SIGKILL an agent; at the end, a new agent process with the same id and flags.
    KillAgent(String),
    /// SIGSTOP an agent; SIGCONT at the end.
    FreezeAgent(String),
    /// SIGKILL the coordinator; at the end, a new coordinator.
    KillCoordinator,
    /// SIGKILL the router; at the end, a new router on the same port.
    RestartRouter,
    /// An outside watcher subscribed to the whole site that reads every message (and publishes
    /// nothing); stopped with SIGTERM at the end, saying how many it got.
    PassiveWatcher,
    /// An outside watcher that subscribes to the whole site, never reads and is SIGSTOPped;
    /// SIGKILLed at the end.
    HungWatcher,
    /// SIGKILL the recorder; at the end, a new recorder writing a new file.
    KillRecorder,
}

impl Fault {
    /// The coordinator or the router: faulted alone.
    pub fn exclusive(&self) -> bool {
        matches!(self, Fault::KillCoordinator | Fault::RestartRouter)
    }

    /// A watcher: an outside client whose coming needs the router and whose going needs nothing.
    pub fn watcher(&self) -> bool {
        matches!(self, Fault::PassiveWatcher | Fault::HungWatcher)
    }

    /// A fault of the fleet (an agent, the coordinator, the router): one the plan must heal from.
    pub fn on_the_fleet(&self) -> bool {
        matches!(
            self,
            Fault::KillAgent(_) | Fault::FreezeAgent(_) | Fault::KillCoordinator | Fault::RestartRouter
        )
    }

    /// The agent it is about, if any.
    pub fn agent(&self) -> Option<&str> {
        match self {
            Fault::KillAgent(id) | Fault::FreezeAgent(id) => Some(id),
            _ => None,
        }
    }

    /// The seconds after a window's end during which the coordinator and the router are not
    /// faulted: [`ROUTER_SETTLE`] after the router, [`SETTLE`] after anything else.
    fn settle(&self) -> f64 {
        if *self == Fault::RestartRouter {
            ROUTER_SETTLE
        } else {
            SETTLE
        }
    }

    /// How long it lasts, drawn from `rng`, s.
    fn draw_length(&self, rng: &mut Prng) -> f64 {
        let (lo, hi) = match self {
            Fault::KillAgent(_) => (0.5, 3.0),
            Fault::FreezeAgent(_) => (0.3, 3.0),
            Fault::KillCoordinator => (0.5, 2.5),
            Fault::RestartRouter => (0.5, 2.0),
            Fault::PassiveWatcher | Fault::HungWatcher => (6.0, 14.0),
            Fault::KillRecorder => (0.3, 2.0),
        };
        rng.between(lo, hi)
    }
}

impl fmt::Display for Fault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Fault::KillAgent(id) => write!(f, "agent {id} killed (SIGKILL); a new {id} started"),
            Fault::FreezeAgent(id) => write!(f, "agent {id} frozen (SIGSTOP); SIGCONT"),
            Fault::KillCoordinator => write!(f, "coordinator killed (SIGKILL); a new coordinator started"),
            Fault::RestartRouter => write!(f, "router killed (SIGKILL); a new router started on its port"),
            Fault::PassiveWatcher => write!(f, "passive watcher (reads everything) joins; leaves (SIGTERM)"),
            Fault::HungWatcher => write!(f, "hung watcher (never reads, SIGSTOP) joins; killed (SIGKILL)"),
            Fault::KillRecorder => write!(f, "recorder killed (SIGKILL); a new recorder on a new file"),
        }
    }
}

/// A fault with its window: it starts `start` s into the run and ends (the process restarted,
/// SIGCONT, the watcher gone) at `end`.
#[derive(Debug, Clone, PartialEq)]
pub struct Scheduled {
    pub fault: Fault,
    pub start: f64,
    pub end: f64,
}

/// Which edge of a fault's window a step is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Edge {
    Begin,
    End,
}

/// One thing the test does at `at` s into the run: the `edge` of fault number `fault`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    pub at: f64,
    pub fault: usize,
    pub edge: Edge,
}

/// The faults of one run, by start, and the run's length.
#[derive(Debug, Clone, PartialEq)]
pub struct Schedule {
    pub seed: u64,
    /// The run's length, s.
    pub run: f64,
    pub faults: Vec<Scheduled>,
}

impl Schedule {
    /// The schedule of `seed` for a fleet of `agents`: [`FAULTS`] faults, each kind at least
    /// once, placed by the rules of the module's doc, in a run of at least [`MIN_RUN`] and at
    /// most [`MAX_RUN`] seconds. Draws again (from the same stream) when the faults would not
    /// fit, so that the seed alone gives the schedule.
    pub fn generate(seed: u64, agents: &[String]) -> Schedule {
        assert!(!agents.is_empty(), "a schedule needs agents to fault");
        let mut rng = Prng::new(seed);
        for _ in 0..1000 {
            let faults = place(&mut rng, agents);
            let last_end = faults.iter().map(|f| f.end).fold(0.0, f64::max);
            let run = MIN_RUN.max((last_end + HEAL_ROOM).ceil());
            if run <= MAX_RUN {
                return Schedule { seed, run, faults };
            }
        }
        panic!("seed {seed}: no schedule of {FAULTS} faults fits in a {MAX_RUN} s run after 1000 draws")
    }

    /// Every edge of every window, in time order.
    pub fn steps(&self) -> Vec<Step> {
        let mut steps: Vec<Step> = self
            .faults
            .iter()
            .enumerate()
            .flat_map(|(i, f)| {
                [
                    Step { at: f.start, fault: i, edge: Edge::Begin },
                    Step { at: f.end, fault: i, edge: Edge::End },
                ]
            })
            .collect();
        steps.sort_by(|a, b| a.at.total_cmp(&b.at));
        steps
    }

    /// When the last fault of the fleet ends, s into the run.
    pub fn last_fleet_end(&self) -> f64 {
        self.faults.iter().filter(|f| f.fault.on_the_fleet()).map(|f| f.end).fold(0.0, f64::max)
    }

    /// What breaks the rules of the module's doc (empty: nothing).
    pub fn check(&self) -> Vec<String> {
        let mut broken = Vec::new();
        let f = &self.faults;
        if f.len() < 10 {
            broken.push(format!("{} faults, fewer than ten", f.len()));
        }
        let kinds: [fn(&Fault) -> bool; 7] = [
            |x| matches!(x, Fault::KillAgent(_)),
            |x| matches!(x, Fault::FreezeAgent(_)),
            |x| *x == Fault::KillCoordinator,
            |x| *x == Fault::RestartRouter,
            |x| *x == Fault::PassiveWatcher,
            |x| *x == Fault::HungWatcher,
            |x| *x == Fault::KillRecorder,
        ];
        for (k, is) in kinds.iter().enumerate() {
            if !f.iter().any(|s| is(&s.fault)) {
                broken.push(format!("kind {k} of 7 is missing"));
            }
        }
        let mut starts: Vec<f64> = f.iter().map(|s| s.start).collect();
        starts.sort_by(f64::total_cmp);
        for w in starts.windows(2) {
            if w[1] - w[0] < MIN_GAP - 1e-9 {
                broken.push(format!("faults start {:.1} s apart at {:.1} s", w[1] - w[0], w[0]));
            }
        }
        let last_end = f.iter().map(|s| s.end).fold(0.0, f64::max);
        if last_end + HEAL_ROOM > self.run + 1e-9 || self.run < MIN_RUN || self.run > MAX_RUN {
            broken.push(format!("last fault ends at {last_end:.1} s of a {:.1} s run", self.run));
        }
        for (i, a) in f.iter().enumerate() {
            if a.end <= a.start || a.start < 0.0 {
                broken.push(format!("{} has the window {:.1}..{:.1} s", a.fault, a.start, a.end));
            }
            for b in f.iter().skip(i + 1) {
                let overlap = a.start < b.end && b.start < a.end;
                if overlap && a.fault.agent().is_some() && a.fault.agent() == b.fault.agent() {
                    broken.push(format!("{} and {} overlap", a.fault, b.fault));
                }
                if a.fault == Fault::KillRecorder && b.fault == Fault::KillRecorder {
                    let (first, second) = if a.start < b.start { (a, b) } else { (b, a) };
                    if second.start < first.end + RECORDER_RUNS - 1e-9 {
                        broken.push(format!("the recorder is killed at {:.1} s, too soon", second.start));
                    }
                }
            }
            if !a.fault.exclusive() {
                continue;
            }
            let (from, to) = (a.start, a.end + a.fault.settle());
            for (j, b) in f.iter().enumerate().filter(|(j, _)| *j != i) {
                let clash = if b.fault.watcher() {
                    b.start > from - 1e-9 && b.start < to - 1e-9
                } else {
                    b.start < to - 1e-9 && b.end + b.fault.settle() > from + 1e-9
                };
                if clash {
                    broken
                        .push(format!("{} ({:.1} s) is not alone: fault {j}, {}", a.fault, a.start, b.fault));
                }
            }
        }
        broken
    }
}

impl fmt::Display for Schedule {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "{} faults in a {:.0} s run (times in s from the run's start):",
            self.faults.len(),
            self.run
        )?;
        for (i, s) in self.faults.iter().enumerate() {
            writeln!(f, "  #{i:<2} {:>5.1} .. {:>5.1}  {}", s.start, s.end, s.fault)?;
        }
        write!(f, "  last fault of the fleet ends at {:.1} s", self.last_fleet_end())
    }
}

/// [`FAULTS`] faults, each kind at least once, in a shuffled order, each placed as early as
/// the rules allow after the previous one's start plus a drawn gap.
fn place(rng: &mut Prng, agents: &[String]) -> Vec<Scheduled> {
    let pick_agent = |rng: &mut Prng| agents[rng.below(agents.len())].clone();
    let mut kinds = vec![
        Fault::KillAgent(String::new()),
        Fault::FreezeAgent(String::new()),
        Fault::KillCoordinator,
        Fault::RestartRouter,
        Fault::PassiveWatcher,
        Fault::HungWatcher,
        Fault::KillRecorder,
    ];
    // The extra faults: mostly agents, as a fleet's faults mostly are.
    let extras = [
        Fault::KillAgent(String::new()),
        Fault::KillAgent(String::new()),
        Fault::FreezeAgent(String::new()),
        Fault::FreezeAgent(String::new()),
        Fault::KillRecorder,
        Fault::KillCoordinator,
        Fault::RestartRouter,
    ];
    while kinds.len() < FAULTS {
        kinds.push(extras[rng.below(extras.len())].clone());
    }
    for i in (1..kinds.len()).rev() {
        kinds.swap(i, rng.below(i + 1));
    }
    let mut placed: Vec<Scheduled> = Vec::new();
    let mut earliest = FIRST;
    for kind in kinds {
        let mut start = earliest;
        // Nothing starts in a coordinator's or a router's window, nor while it settles.
        for s in placed.iter().filter(|s| s.fault.exclusive()) {
            start = start.max(s.end + s.fault.settle());
        }
        if kind.exclusive() {
            for s in placed.iter().filter(|s| !s.fault.watcher()) {
                start = start.max(s.end + s.fault.settle());
            }
        }
        if kind == Fault::KillRecorder {
            for s in placed.iter().filter(|s| s.fault == Fault::KillRecorder) {
                start = start.max(s.end + RECORDER_RUNS);
            }
        }
        let start = round(start);
        let fault = match kind {
            Fault::KillAgent(_) | Fault::FreezeAgent(_) => {
                // An agent not faulted at `start` (nine agents, at most a few faulted at once).
                let busy = |id: &str| placed.iter().any(|s| s.fault.agent() == Some(id) && s.end > start);
                let mut id = pick_agent(rng);
                while busy(&id) {
                    id = pick_agent(rng);
                }
                if matches!(kind, Fault::KillAgent(_)) {
                    Fault::KillAgent(id)
                } else {
                    Fault::FreezeAgent(id)
                }
            }
            other => other,
        };
        let end = round(start + fault.draw_length(rng)).max(start + 0.1);
        placed.push(Scheduled { fault, start, end });
        earliest = start + round(rng.between(MIN_GAP, MIN_GAP + 1.0));
    }
    placed
}

/// `x` to a tenth of a second, so that the printed schedule is the one run.
fn round(x: f64) -> f64 {
    (x * 10.0).round() / 10.0
}

/// A small seeded generator (SplitMix64): the same seed, the same schedule, on every machine.
pub struct Prng(u64);

impl Prng {
    pub fn new(seed: u64) -> Prng {
        Prng(seed)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[lo, hi)`.
    pub fn between(&mut self, lo: f64, hi: f64) -> f64 {
        let unit = (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        lo + (hi - lo) * unit
    }

    /// Uniform in `0..n` (`n > 0`).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }
}
