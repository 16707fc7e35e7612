//! A recording folded into the judge of `judge::rejudge`: which plan and leases the run started
//! from (a lease is held when the site's one fold, `protocol::site`, says so), every `World`
//! as an observed step with each defender's command for it and whether its executor measured
//! it late, the alarms on the run's clock, the lateness episodes, and where the run ended. Plain Rust over decoded messages; `report` reads the file.
//!
//! Run time of an event that carries none (an alarm set) is the time of the newest `World`
//! received before it, as the sim bridge files an alarm set at its world's time when it
//! arrives.

use std::collections::{BTreeMap, HashMap};

use agents::alarms::raised_of;
use barrier::{Raised, Segment, Tolerance, Vec2};
use judge::rejudge::{perimeter_of, DefenderAt, Judge, Judged, Observed};
use judge::LateEpisode;
use protocol::messages::{Alarm, AlarmReason, Grant, Lateness, PlanAnnouncement, World};
use protocol::site::SiteState;
use protocol::DefenderId;

use crate::cmd::recording::Entry;
use protocol::{decode_any, Msg};

/// Why a recording cannot be judged.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FoldError {
    #[error("the recording holds no run (no sim/world message)")]
    NoWorld,
    #[error("the recording holds no plan (record with the coordinator up: the recorder asks for it)")]
    NoPlan,
    #[error("{0}")]
    Perimeter(#[from] judge::rejudge::PerimeterError),
    #[error("the step of the run cannot be read from the recorded worlds (a single world at tick 0)")]
    NoStep,
    #[error("the lease of {defender} cannot be judged: {reason}")]
    Lease { defender: String, reason: String },
    #[error("the recording holds a run of {0} intruders; the report is recomputed for runs of one intruder only (the run's own report, on sim/report, judges them all)")]
    SeveralIntruders(usize),
}

/// A recording judged, with what the recording says of itself.
#[derive(Debug, Clone, PartialEq)]
pub struct Folded {
    pub judged: Judged,
    /// Whether the recorded worlds waited for the defenders (a lockstep bridge's).
    pub lockstep: bool,
    /// The first observed tick (0 when the recording has the run from its start).
    pub first_tick: u64,
    /// Frames that did not decode.
    pub undecodable: u64,
    /// Observed steps at which a guarding defender's command was not in the recording.
    pub missing_commands: u64,
    /// The run time of the last recorded `World` (where a truncated recording's run stops).
    pub last_world_time: f64,
}

/// The decoded frames of a recording, in log-time order.
fn decoded(entries: &[Entry]) -> (Vec<(u64, Msg)>, u64) {
    let mut undecodable = 0;
    let frames = entries
        .iter()
        .filter(|e| e.is_frame())
        .filter_map(|e| match decode_any(&e.data) {
            Ok(msg) => Some((e.log_time, msg)),
            Err(_) => {
                undecodable += 1;
                None
            }
        })
        .collect();
    (frames, undecodable)
}

/// The grant of the lease `id` holds, when the site knows the whole lease.
fn grant<'a>(site: &'a SiteState, id: &DefenderId) -> Option<&'a Grant> {
    site.held_lease(id)?.grant.as_ref()
}

/// Gives `judge` the law of `id`'s held lease.
fn hold(judge: &mut Judge, site: &SiteState, id: &DefenderId) -> Result<(), FoldError> {
    let Some(grant) = grant(site, id) else { return Ok(()) };
    let law = agents::lease::law_of(grant, &agents::Robot::granted(grant))
        .map_err(|reason| FoldError::Lease { defender: id.to_string(), reason })?;
    judge.hold(id.as_str(), grant.side as usize, *law.nominal());
    Ok(())
}

/// The recording's run judged again.
pub fn fold(entries: &[Entry]) -> Result<Folded, FoldError> {
    let (frames, undecodable) = decoded(entries);
    let worlds: Vec<&World> =
        frames.iter().filter_map(|(_, m)| if let Msg::World(w) = m { Some(w) } else { None }).collect();
    let first = *worlds.first().ok_or(FoldError::NoWorld)?;
    if let Some(most) = worlds.iter().map(|w| w.others.len()).max().filter(|&n| n > 0) {
        return Err(FoldError::SeveralIntruders(most + 1));
    }
    let dt = step_of(&worlds).ok_or(FoldError::NoStep)?;
    let start = frames.iter().position(|(_, m)| matches!(m, Msg::World(_))).unwrap_or(0);
    let plan = plan_before(&frames, start).ok_or(FoldError::NoPlan)?;
    let mut judge = Judge::new(perimeter_of(&stretches(plan))?, dt);
    let mut site = SiteState::default();
    for (log_time, msg) in &frames[..start] {
        site.apply(msg, seconds(*log_time));
    }
    for a in &plan.assignments {
        hold(&mut judge, &site, &a.defender)?;
    }
    judge.alarms(0.0, unheld(status_alarms_before(&frames, start)));
    let commands = commands_of(&frames);
    let late = Late::of(&frames);
    let mut run_time = first.sample.time;
    let mut missing_commands = 0;
    let mut end = None;
    for (log_time, msg) in &frames[start..] {
        match msg {
            Msg::World(world) => {
                run_time = world.sample.time;
                let step = observed(world, &commands, &late);
                missing_commands += step.defenders.iter().filter(|d| d.u.is_none()).count() as u64;
                judge.observe(step);
            }
            Msg::Alarms(alarms) => judge.alarms(run_time, unheld(&alarms.alarms)),
            Msg::Clock(clock) if clock.done => end = Some(clock.tick),
            other => {
                for id in site.apply(other, seconds(*log_time)).held {
                    hold(&mut judge, &site, &id)?;
                }
            }
        }
    }
    let duration = end.map_or(run_time + dt, |tick| tick as f64 * dt);
    let mut judged = judge.finish(duration, end);
    judged.report.late = late.episodes(&site);
    Ok(Folded {
        judged,
        lockstep: first.sample.lockstep,
        first_tick: first.sample.tick,
        undecodable,
        missing_commands,
        last_world_time: run_time,
    })
}

/// A log time, ns, in seconds.
fn seconds(log_time: u64) -> f64 {
    log_time as f64 * 1e-9
}

/// The integration step: the time of tick 1 when it was observed (exactly `dt`), else the
/// time per tick of the latest observed world.
fn step_of(worlds: &[&World]) -> Option<f64> {
    if let Some(w) = worlds.iter().find(|w| w.sample.tick == 1) {
        return Some(w.sample.time);
    }
    let last = worlds.iter().filter(|w| w.sample.tick > 0).max_by_key(|w| w.sample.tick)?;
    Some(last.sample.time / last.sample.tick as f64)
}

/// The newest plan received before frame `start` (else the first one at all).
fn plan_before(frames: &[(u64, Msg)], start: usize) -> Option<&PlanAnnouncement> {
    fn plan((_, m): &(u64, Msg)) -> Option<&PlanAnnouncement> {
        if let Msg::Plan(p) = m {
            Some(p)
        } else {
            None
        }
    }
    frames[..start].iter().filter_map(plan).max_by_key(|p| p.epoch).or_else(|| frames.iter().find_map(plan))
}

/// Every stretch of a plan, assigned or not: they tile the perimeter.
pub fn stretches(plan: &PlanAnnouncement) -> Vec<(usize, Vec2, Vec2)> {
    let assigned = plan.assignments.iter().map(|a| (a.side, a.from, a.to));
    let uncovered = plan.uncovered.iter().map(|u| (u.side, u.from, u.to));
    assigned
        .chain(uncovered)
        .map(|(side, from, to)| (side as usize, Vec2::from(from), Vec2::from(to)))
        .collect()
}

/// The alarms of the newest status received before frame `start`.
fn status_alarms_before(frames: &[(u64, Msg)], start: usize) -> &[Alarm] {
    let status =
        frames[..start].iter().rev().find_map(|(_, m)| if let Msg::Status(s) = m { Some(s) } else { None });
    status.map_or(&[], |s| s.alarms.as_slice())
}

/// The stretches no defender holds (`unguarded`, or `unfit`: no lease fits there).
fn unheld(alarms: &[Alarm]) -> Vec<(usize, Segment)> {
    alarms
        .iter()
        .filter(|a| matches!(a.reason, AlarmReason::Unguarded | AlarmReason::Unfit))
        .map(|a| (a.side as usize, Segment::new(Vec2::from(a.from), Vec2::from(a.to))))
        .collect()
}

/// Each defender's command for each tick, with the alarms its agent raised with it: the first
/// that answers the tick from the tick's own pose (what a lockstep bridge takes).
fn commands_of(frames: &[(u64, Msg)]) -> HashMap<(String, u64), (f64, Raised)> {
    let mut commands = HashMap::new();
    for (_, msg) in frames {
        if let Msg::Command(c) = msg {
            if c.tick == c.pose_tick {
                commands.entry((c.defender.to_string(), c.tick)).or_insert((c.u, raised_of(&c.alarms)));
            }
        }
    }
    commands
}

fn observed(world: &World, commands: &HashMap<(String, u64), (f64, Raised)>, late: &Late) -> Observed {
    let tick = world.sample.tick;
    let defenders = world
        .poses
        .iter()
        .map(|p| {
            let id = p.defender.to_string();
            let (u, raised) = match commands.get(&(id.clone(), tick)) {
                Some(&(u, raised)) => (Some(u), raised),
                None => (None, Raised::default()),
            };
            let late = late.at(&id, world.sample.time);
            DefenderAt { id, position: Vec2::from(p.position), u, late, raised }
        })
        .collect();
    Observed { tick, time: world.sample.time, intruder: Vec2::from(world.sample.position), defenders }
}

/// The executors' lateness reports, by defender, in run-time order.
struct Late {
    reports: BTreeMap<String, Vec<Lateness>>,
}

impl Late {
    fn of(frames: &[(u64, Msg)]) -> Self {
        let mut reports: BTreeMap<String, Vec<Lateness>> = BTreeMap::new();
        for (_, msg) in frames {
            if let Msg::Lateness(l) = msg {
                reports.entry(l.defender.to_string()).or_default().push(l.clone());
            }
        }
        for list in reports.values_mut() {
            list.sort_by(|a, b| a.time.total_cmp(&b.time));
        }
        Self { reports }
    }

    /// Whether `id` was late over the step from run time `t`: its newest report at or before `t`.
    fn at(&self, id: &str, t: f64) -> bool {
        let Some(list) = self.reports.get(id) else { return false };
        let newest = list.partition_point(|l| l.time <= t);
        newest > 0 && list[newest - 1].late
    }

    /// The episodes the reports show. The worst age and hold are the worst *reported* (each
    /// change and every 0.5 s), not the worst of every step, which only the executor saw.
    fn episodes(&self, site: &SiteState) -> Vec<LateEpisode> {
        let mut episodes = Vec::new();
        for (id, list) in &self.reports {
            let mut open: Option<LateEpisode> = None;
            for l in list {
                match (&mut open, l.late) {
                    (None, true) => open = Some(episode(id, l, grant(site, &l.defender))),
                    (Some(e), true) => worsen(e, l),
                    (Some(_), false) => {
                        if let Some(mut e) = open.take() {
                            e.to = Some(l.since);
                            episodes.push(e);
                        }
                    }
                    (None, false) => {}
                }
            }
            episodes.extend(open);
        }
        episodes.sort_by(|a, b| a.from.total_cmp(&b.from));
        episodes
    }
}

fn episode(id: &str, l: &Lateness, grant: Option<&Grant>) -> LateEpisode {
    let (side, stretch) = grant.map_or((0, [[0.0; 2]; 2]), |g| (g.side as usize, [g.from, g.to]));
    let mut e = LateEpisode {
        defender: id.to_string(),
        side,
        stretch,
        from: l.since,
        to: None,
        worst_age: None,
        worst_held: None,
        uncommanded: false,
        // The executor's reports do not say why a command was outside the tolerance.
        degraded: false,
        tolerance: Tolerance { age: l.tolerance.age, hold: l.tolerance.hold },
    };
    worsen(&mut e, l);
    e
}

fn worsen(e: &mut LateEpisode, l: &Lateness) {
    let max = |a: Option<f64>, b: Option<f64>| match (a, b) {
        (Some(a), Some(b)) => Some(a.max(b)),
        (a, b) => a.or(b),
    };
    e.worst_age = max(e.worst_age, l.age);
    e.worst_held = max(e.worst_held, l.held);
    e.uncommanded |= l.age.is_none();
}

#[cfg(test)]
#[path = "fold_tests.rs"]
mod tests;
