//! Lockstep: tick by tick, on simulated time. Every tick's sample enters the emulated sample
//! link; at every control tick the newest sample the agents have is published with the poses
//! as tick `k`, and the bridge waits for every guarding defender's command for it, which then
//! crosses that defender's command link. Each step applies what each actuator holds.
//!
//! A tick whose commands are not all in at its deadline (`--tick-timeout`) is published
//! again, [`RETRIES`] times: a sample, a pose or a command may have been dropped on a link
//! that flapped, and an agent answers the same tick with the same command. After that the
//! missing defenders keep the commands they hold, and the tick counts as timed out.

use agents::alarms::raised_of;
use barrier::Raised;
use links::Setpoint;
use protocol::messages::{Command, IntruderSample};

use crate::{Action, Bridge, BridgeError, Now, Sighting};

/// How many times a lockstep tick is published again before the missing commands are held.
pub const RETRIES: usize = 2;

/// Where a lockstep run stands.
#[derive(Debug, Default)]
pub(crate) enum State {
    /// Not started, or between ticks.
    #[default]
    Idle,
    /// Waiting for the commands of a control tick.
    Asking(Asking),
    /// Waiting for the pace before the next tick (`--pace`).
    Pacing { until: f64 },
}

/// A control tick waiting for its commands.
#[derive(Debug)]
pub(crate) struct Asking {
    tick: u64,
    /// The samples asked, as published (the tick number and the stamp the agents age them by).
    asked: Sighting,
    /// The simulated time of the tick, s.
    now: f64,
    /// The commands in so far, by simulation index.
    answers: Vec<(usize, Answered)>,
    attempt: usize,
    /// When this attempt times out, on the bridge's clock.
    deadline: f64,
}

/// What the bridge keeps of an answer: the control, whether its agent marked it degraded, and
/// the alarms its agent raised with it.
#[derive(Debug, Clone, Copy)]
struct Answered {
    u: f64,
    degraded: bool,
    raised: Raised,
}

/// What a command is worth to a lockstep tick.
#[derive(Debug, PartialEq, Eq)]
pub(crate) enum Answer {
    /// It answers this tick's sample from this tick's pose.
    Counts,
    /// It answers this tick's sample, but from an older pose (this tick's was lost on the
    /// way): it is for another state; the tick waits, and a retry publishes the pose again.
    StalePose,
    /// A late answer to an earlier tick (or a retry's duplicate).
    OtherTick,
}

pub(crate) fn judge_answer(command: &Command, tick: u64) -> Answer {
    match (command.tick == tick, command.pose_tick == tick) {
        (true, true) => Answer::Counts,
        (true, false) => Answer::StalePose,
        (false, _) => Answer::OtherTick,
    }
}

impl Bridge {
    pub(crate) fn lockstep_start(&mut self, now: Now, out: &mut Vec<Action>) -> Result<(), BridgeError> {
        self.lockstep_run(now, out)
    }

    /// Runs the world as far as it can go at `now`: applies a tick whose commands are all in,
    /// steps, and asks the next control tick, until it must wait for commands, for the pace,
    /// or the run is over. (A loop, not recursion: a fleet with no guarding defender goes
    /// through the whole run in one call.)
    fn lockstep_run(&mut self, now: Now, out: &mut Vec<Action>) -> Result<(), BridgeError> {
        loop {
            match &mut self.lockstep {
                State::Asking(asking) => {
                    let suspect_due = self.roster.settle(now.mono, &mut self.sim);
                    let roster = &self.roster;
                    asking.answers.retain(|(i, _)| roster.is_guarding(*i));
                    if asking.answers.len() < roster.guarding_count() {
                        let wake = suspect_due.map_or(asking.deadline, |due| due.min(asking.deadline));
                        out.push(Action::WakeAt(wake));
                        return Ok(());
                    }
                    self.apply_tick(now, out)?;
                }
                State::Pacing { until } => {
                    if now.mono < *until {
                        out.push(Action::WakeAt(*until));
                        return Ok(());
                    }
                    self.lockstep = State::Idle;
                    self.next_tick(now, out, false)?;
                }
                State::Idle => {
                    if self.sim.tick() >= self.settings.steps {
                        // The state after the last step, so that a watcher (a recorder)
                        // sees every step's end; nobody waits for its answers.
                        let last = self.sighting(now.unix_ns);
                        let last = last.map(|s| IntruderSample { lockstep: true, ..s });
                        out.push(Action::World(last.world(self.poses())));
                        self.done(out);
                        return Ok(());
                    }
                    self.next_tick(now, out, true)?;
                }
            }
        }
    }

    /// Begins the current tick: waits for the pace (when `paced` and the tick is early),
    /// senses, and either asks a control tick or steps an ordinary one.
    fn next_tick(&mut self, now: Now, out: &mut Vec<Action>, paced: bool) -> Result<(), BridgeError> {
        let tick = self.sim.tick();
        if let (true, Some(pace), Some(started)) = (paced, self.settings.pace, self.started) {
            let until = started + tick as f64 * pace;
            if until > now.mono {
                self.lockstep = State::Pacing { until };
                return Ok(());
            }
        }
        let sim_now = self.sim.time();
        self.network.sense(sim_now, self.sighting(now.unix_ns));
        if tick % self.settings.steps_per_command != 0 {
            let mut controls = self.actuate(sim_now);
            return self.step(&mut controls, now.mono, out);
        }
        let sighting = self.network.newest_sample(sim_now).clone();
        // A sample the emulated link delayed is stamped as old as it is on the run's clock.
        let age_ns = ((sim_now - sighting.time()).max(0.0) * 1e9).round() as u64;
        let stamp_ns = now.unix_ns.saturating_sub(age_ns);
        let asked = sighting.map(|s| IntruderSample { tick, stamp_ns, lockstep: true, ..s });
        let deadline = now.mono + self.settings.tick_timeout;
        self.lockstep =
            State::Asking(Asking { tick, asked, now: sim_now, answers: Vec::new(), attempt: 0, deadline });
        self.ask(out);
        Ok(())
    }

    /// Publishes the asked sample of the tick in hand with the poses.
    fn ask(&self, out: &mut Vec<Action>) {
        if let State::Asking(asking) = &self.lockstep {
            out.push(Action::World(asking.asked.clone().world(self.poses())));
        }
    }

    pub(crate) fn lockstep_answer(
        &mut self,
        i: usize,
        command: &Command,
        now: Now,
        out: &mut Vec<Action>,
    ) -> Result<(), BridgeError> {
        if let State::Asking(asking) = &mut self.lockstep {
            if !asking.answers.iter().any(|(j, _)| *j == i) {
                match judge_answer(command, asking.tick) {
                    Answer::Counts => {
                        let raised = raised_of(&command.alarms);
                        asking
                            .answers
                            .push((i, Answered { u: command.u, degraded: command.degraded, raised }))
                    }
                    Answer::StalePose => self.stats.stale_pose_answers += 1,
                    Answer::OtherTick => {}
                }
            }
        }
        self.lockstep_run(now, out)
    }

    /// A wake-up: a tick whose deadline has passed is asked again, or, after [`RETRIES`],
    /// applied with the commands it has.
    pub(crate) fn lockstep_timer(&mut self, now: Now, out: &mut Vec<Action>) -> Result<(), BridgeError> {
        if let State::Asking(asking) = &mut self.lockstep {
            if now.mono >= asking.deadline {
                let roster = &self.roster;
                asking.answers.retain(|(i, _)| roster.is_guarding(*i));
                let missing = self.roster.guarding_count().saturating_sub(asking.answers.len());
                if asking.attempt < RETRIES {
                    asking.attempt += 1;
                    asking.deadline = now.mono + self.settings.tick_timeout;
                    let (tick, attempt) = (asking.tick, asking.attempt);
                    self.stats.tick_retries += 1;
                    tracing::warn!(
                        tick,
                        missing,
                        attempt,
                        "commands missing at the tick timeout; publishing the tick again"
                    );
                    self.ask(out);
                } else {
                    self.stats.tick_timeouts += 1;
                    self.stats.missing_commands += missing as u64;
                    tracing::warn!(
                        tick = asking.tick,
                        missing,
                        "commands still missing; holding the last ones"
                    );
                    self.apply_tick(now, out)?;
                }
            }
        }
        self.lockstep_run(now, out)
    }

    /// A change of the fleet may complete the tick in hand.
    pub(crate) fn lockstep_recheck(&mut self, now: Now, out: &mut Vec<Action>) -> Result<(), BridgeError> {
        self.lockstep_run(now, out)
    }

    /// Sends the tick's commands into their links (the missing ones keep what they hold) and
    /// steps.
    fn apply_tick(&mut self, now: Now, out: &mut Vec<Action>) -> Result<(), BridgeError> {
        let State::Asking(asking) = std::mem::take(&mut self.lockstep) else { return Ok(()) };
        let sample_time = asking.asked.time();
        for (i, Answered { u, degraded, raised }) in asking.answers {
            // The answer counted only if computed from the pose of this tick, where the
            // defender still is.
            let pose = self.sim.defenders().get(i).map(|d| d.position);
            let setpoint = Setpoint { computed_at: asking.now, sample_time, pose, degraded, u, raised };
            self.network.command(i, asking.now, setpoint);
        }
        let mut controls = self.actuate(asking.now);
        self.step(&mut controls, now.mono, out)
    }
}
