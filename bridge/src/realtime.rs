//! Real time: every `period` of the bridge's clock, the world advances under what each
//! actuator holds (the latest command of its defender, a zero-order hold) and the poses and
//! the intruder sample are published; commands arrive with real network delay and enter their
//! emulated links the moment they arrive; samples cross theirs and are published the moment
//! they come out, in arrival order (a late one after a newer one, as a network reorders them).
//! A defender whose commands stop for longer than the command timeout is stopped (u = 0), as
//! a robot's driver would.
//!
//! The links run on the run's wall-clock time (the bridge's clock since the start), so the
//! agents measure an injected delay in the samples' ages.
//!
//! A command takes effect a period or more after the world it answers was published, and the
//! defender has moved since: the bridge keeps the positions it published ([`PublishedPoses`])
//! so that the lateness watch can count how far the pose behind each command was off.

use std::collections::{HashMap, VecDeque};

use barrier::Vec2;

use links::Setpoint;
use protocol::messages::Command;

use crate::stats::Answers;
use crate::{set, Action, Bridge, BridgeError, Now};

/// Where a real-time run stands.
#[derive(Debug, Default)]
pub(crate) struct State {
    /// When the next period begins, on the bridge's clock.
    next_period: f64,
    /// When each defender's last command arrived, on the bridge's clock.
    last_command: HashMap<usize, f64>,
    /// The samples published and the answers they got.
    pub(crate) answers: Answers,
    /// The positions published with the latest worlds.
    poses: PublishedPoses,
}

/// How many published worlds' positions are kept: a command answering an older one is late
/// anyway (its sample is older than any tolerance).
const POSES_KEPT: usize = 256;

/// The positions the bridge published, by tick, newest last.
#[derive(Debug, Default)]
struct PublishedPoses(VecDeque<(u64, Vec<Vec2>)>);

impl PublishedPoses {
    /// The positions of every simulated defender published at `tick`.
    fn publish(&mut self, tick: u64, positions: impl FnOnce() -> Vec<Vec2>) {
        if self.0.back().is_some_and(|(last, _)| *last == tick) {
            return;
        }
        if self.0.len() == POSES_KEPT {
            self.0.pop_front();
        }
        self.0.push_back((tick, positions()));
    }

    /// Where defender `i` was published at `tick`, if that is still known.
    fn of(&self, tick: u64, i: usize) -> Option<Vec2> {
        let (_, positions) = self.0.iter().rev().find(|(t, _)| *t == tick)?;
        positions.get(i).copied()
    }
}

impl Bridge {
    /// The run time of `now`: seconds since the run started.
    fn run_time(&self, now: Now) -> f64 {
        now.mono - self.started.unwrap_or(now.mono)
    }

    pub(crate) fn realtime_start(&mut self, now: Now, out: &mut Vec<Action>) -> Result<(), BridgeError> {
        self.sense_and_publish(now, out);
        // The first period begins at once.
        self.realtime.next_period = now.mono;
        self.realtime_timer(now, out)
    }

    pub(crate) fn realtime_timer(&mut self, now: Now, out: &mut Vec<Action>) -> Result<(), BridgeError> {
        if self.network.next_sample_due().is_some_and(|due| due <= self.run_time(now)) {
            self.publish_arrivals(now, out);
        }
        if now.mono >= self.realtime.next_period && self.sim.tick() < self.settings.steps {
            self.realtime.next_period += self.settings.period;
            self.period(now, out)?;
        }
        if self.sim.tick() >= self.settings.steps {
            self.done(out);
            return Ok(());
        }
        self.realtime_wake(out);
        Ok(())
    }

    /// Asks to be woken for the next period or the next sample the emulated link delivers,
    /// whichever comes first.
    pub(crate) fn realtime_wake(&mut self, out: &mut Vec<Action>) {
        let Some(started) = self.started else { return };
        let due = self.network.next_sample_due().map(|t| started + t);
        let wake = due.map_or(self.realtime.next_period, |due| due.min(self.realtime.next_period));
        out.push(Action::WakeAt(wake));
    }

    /// A command enters its link the moment it arrives.
    pub(crate) fn realtime_command(&mut self, i: usize, command: &Command, now: Now) {
        let at = self.run_time(now);
        // The links run on the wall clock; the age of what it executes is measured on the
        // world's, from the sample it answers (`late`).
        let pose = self.realtime.poses.of(command.pose_tick, i);
        self.network.command(
            i,
            at,
            Setpoint {
                computed_at: at,
                sample_time: command.sample_time,
                pose,
                degraded: command.degraded,
                u: command.u,
                raised: agents::alarms::raised_of(&command.alarms),
            },
        );
        self.realtime.last_command.insert(i, now.mono);
        self.realtime.answers.answered(command.tick, at, self.roster.guarding_count());
    }

    /// One period: the fleet settles, the actuators act (a driver's watchdog stops a defender
    /// without fresh commands), the world steps a period's worth, and the new state is
    /// published.
    fn period(&mut self, now: Now, out: &mut Vec<Action>) -> Result<(), BridgeError> {
        self.roster.settle(now.mono, &mut self.sim);
        let mut controls = self.actuate(self.run_time(now));
        self.note_effects();
        for (&i, &at) in &self.realtime.last_command {
            if now.mono - at > self.settings.command_timeout {
                set(&mut controls, i, 0.0);
            }
        }
        let substeps = ((self.settings.period / self.sim.dt()).round() as u64).max(1);
        for _ in 0..substeps.min(self.settings.steps - self.sim.tick()) {
            self.step(&mut controls, now.mono, out)?;
        }
        self.sense_and_publish(now, out);
        Ok(())
    }

    /// The intruder sample into its link, and what has come out of it.
    fn sense_and_publish(&mut self, now: Now, out: &mut Vec<Action>) {
        let sighting = self.sighting(now.unix_ns);
        self.network.sense(self.run_time(now), sighting);
        self.publish_arrivals(now, out);
    }

    /// Every sample out of the emulated link, each with the poses of now.
    fn publish_arrivals(&mut self, now: Now, out: &mut Vec<Action>) {
        let at = self.run_time(now);
        let arriving = self.network.arriving_samples(at);
        if !arriving.is_empty() {
            let defenders = self.sim.defenders();
            self.realtime.poses.publish(self.sim.tick(), || defenders.iter().map(|d| d.position).collect());
        }
        for sighting in arriving {
            self.realtime.answers.published(sighting.first.tick, at);
            out.push(Action::World(sighting.world(self.poses())));
        }
    }
}
