//! What the bridge adds to the simulation report about its own clock and network: retries
//! and timeouts in lockstep, lag and the sample-to-commands latency in real time, the fleet's
//! changes, and what the emulated links did.

use std::time::Instant;

use serde::Serialize;

use super::network::NetworkReport;

/// What the bridge adds to the simulation report about its own clock.
#[derive(Debug, Clone, Default, Serialize)]
pub struct BridgeStats {
    pub mode: &'static str,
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
    pub changes: Vec<super::roster::Change>,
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

/// When each recent sample was published and how many defenders have answered it.
#[derive(Default)]
pub struct Answers {
    pub pending: std::collections::VecDeque<(u64, Instant, usize)>,
    pub latencies: Vec<f64>,
    pub unanswered: u64,
}

impl Answers {
    pub fn published(&mut self, tick: u64) {
        self.pending.push_back((tick, Instant::now(), 0));
    }

    /// Counts an answer to `tick`; when all `n` defenders have answered, its latency is kept
    /// and older samples still pending are counted as unanswered.
    pub fn answered(&mut self, tick: u64, arrived: Instant, n: usize) {
        let Some(pos) = self.pending.iter().position(|(t, _, _)| *t == tick) else { return };
        self.pending[pos].2 += 1;
        if self.pending[pos].2 == n {
            let (_, at, _) = self.pending[pos];
            self.latencies.push(arrived.saturating_duration_since(at).as_secs_f64());
            self.unanswered += pos as u64;
            self.pending.drain(..=pos);
        }
    }
}
