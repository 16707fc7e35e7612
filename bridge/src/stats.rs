//! What the bridge adds to the simulation report about its own clock and network: retries
//! and timeouts in lockstep, lag and the sample-to-commands latency in real time, the fleet's
//! changes, and what the emulated links did.

use serde::Serialize;

use crate::network::NetworkReport;

/// How the bridge keeps time.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// Tick by tick: every tick waits for every guarding defender's command.
    #[default]
    Lockstep,
    /// On the wall clock, with a zero-order hold of the latest commands.
    Realtime,
}

impl std::fmt::Display for Mode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Mode::Lockstep => "lockstep",
            Mode::Realtime => "realtime",
        })
    }
}

/// What the bridge adds to the simulation report about its own clock.
#[derive(Debug, Clone, Default, Serialize)]
pub struct BridgeStats {
    pub mode: Mode,
    /// Lockstep ticks published again because some command did not arrive in time.
    pub tick_retries: u64,
    /// Lockstep ticks at which some command was still missing after every retry.
    pub tick_timeouts: u64,
    /// Commands that were missing at those ticks (the last command was held instead).
    pub missing_commands: u64,
    /// Lockstep answers refused because they were computed from an older pose than the one
    /// published for their tick (that pose was lost on the way).
    pub stale_pose_answers: u64,
    /// Real time: how far the simulation fell behind the wall clock at the end, s.
    pub lag: f64,
    /// Real time: from publishing an intruder sample to holding every defender's command for
    /// it, s (median, 99th percentile, maximum), over the samples every defender answered.
    pub command_latency: Option<Latency>,
    /// Real time: samples that some defender never answered (it answered a newer one).
    pub unanswered_samples: u64,
    /// Wall-clock seconds the run took.
    pub wall_time: f64,
    /// Undecodable messages received.
    pub dropped: u64,
    /// Commands the agents flagged as degraded (stale or over-budget samples, no pose): not
    /// under the guaranteed law.
    pub degraded_commands: u64,
    /// Joins, switches, departures and returns during the run.
    pub changes: Vec<crate::roster::Change>,
    /// The emulated links between the world and the agents.
    pub network: Option<NetworkReport>,
}

/// Percentiles of a latency, s.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct Latency {
    pub p50: f64,
    pub p99: f64,
    pub max: f64,
    pub samples: usize,
}

impl Latency {
    pub fn of(mut values: Vec<f64>) -> Option<Latency> {
        if values.is_empty() {
            return None;
        }
        values.sort_by(f64::total_cmp);
        let at = |q: f64| values[((values.len() - 1) as f64 * q).round() as usize];
        Some(Latency { p50: at(0.5), p99: at(0.99), max: at(1.0), samples: values.len() })
    }
}

/// Real time: when each recent sample was published (on the bridge's clock, s) and how many
/// defenders have answered it.
#[derive(Debug, Default)]
pub struct Answers {
    pending: std::collections::VecDeque<(u64, f64, usize)>,
    latencies: Vec<f64>,
    unanswered: u64,
}

impl Answers {
    pub fn published(&mut self, tick: u64, now: f64) {
        self.pending.push_back((tick, now, 0));
    }

    /// Counts an answer to `tick` that arrived at `arrived`; when all `n` defenders have
    /// answered, its latency is kept and older samples still pending are counted as
    /// unanswered.
    pub fn answered(&mut self, tick: u64, arrived: f64, n: usize) {
        let Some(pos) = self.pending.iter().position(|(t, _, _)| *t == tick) else { return };
        self.pending[pos].2 += 1;
        if self.pending[pos].2 >= n {
            let (_, at, _) = self.pending[pos];
            self.latencies.push((arrived - at).max(0.0));
            self.unanswered += pos as u64;
            self.pending.drain(..=pos);
        }
    }

    /// The latency percentiles, and how many samples some defender never answered.
    pub fn finish(self) -> (Option<Latency>, u64) {
        let unanswered = self.unanswered + self.pending.len() as u64;
        (Latency::of(self.latencies), unanswered)
    }
}
