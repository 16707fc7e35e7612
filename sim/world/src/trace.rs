//! A decimated record of a run for the plots: every `stride`-th tick, the intruder's
//! position and each defender's position, barriers and control. The stride is chosen so that
//! a run of any length gives at most [`TARGET_SAMPLES`] samples (a 100,000-step run: 4,000).

use barrier::Vec2;

use crate::simulation::{Observation, Simulation};

/// The number of samples a trace aims at.
pub const TARGET_SAMPLES: u64 = 4_000;

/// One defender's series.
#[derive(Debug, Clone, PartialEq)]
pub struct DefenderTrace {
    pub id: String,
    /// `v_D`, for the control bounds.
    pub max_speed: f64,
    pub position: Vec<Vec2>,
    pub h_l: Vec<f64>,
    pub h_r: Vec<f64>,
    pub u: Vec<f64>,
}

/// The decimated series of one run; every series has one entry per sample.
#[derive(Debug, Clone, PartialEq)]
pub struct Trace {
    stride: u64,
    pub time: Vec<f64>,
    /// The first intruder's positions.
    pub intruder: Vec<Vec2>,
    /// Each further intruder's positions, in the run's order (empty with one intruder).
    pub others: Vec<Vec<Vec2>>,
    pub defenders: Vec<DefenderTrace>,
}

impl Trace {
    /// An empty trace for `sim`, sized for a run of `steps` ticks.
    pub fn new(sim: &Simulation, steps: u64) -> Self {
        let defenders = sim
            .defenders()
            .iter()
            .map(|d| DefenderTrace {
                id: d.id.clone(),
                max_speed: d.law.defender().v_d(),
                position: Vec::new(),
                h_l: Vec::new(),
                h_r: Vec::new(),
                u: Vec::new(),
            })
            .collect();
        Self {
            stride: steps.div_ceil(TARGET_SAMPLES).max(1),
            time: Vec::new(),
            intruder: Vec::new(),
            others: vec![Vec::new(); sim.intruder_ids().len() - 1],
            defenders,
        }
    }

    pub fn stride(&self) -> u64 {
        self.stride
    }

    pub fn len(&self) -> usize {
        self.time.len()
    }

    pub fn is_empty(&self) -> bool {
        self.time.is_empty()
    }

    /// Whether tick `tick` is one of the samples.
    pub fn samples(&self, tick: u64) -> bool {
        tick % self.stride == 0
    }

    /// Records the observation and the controls applied from it, if its tick is sampled.
    pub fn record(&mut self, observation: &Observation, controls: &[f64]) {
        if !self.samples(observation.tick) {
            return;
        }
        self.time.push(observation.time);
        self.intruder.push(observation.intruder);
        for (path, at) in self.others.iter_mut().zip(&observation.others) {
            path.push(*at);
        }
        for ((series, obs), u) in self.defenders.iter_mut().zip(&observation.defenders).zip(controls) {
            series.position.push(obs.position);
            series.h_l.push(obs.barriers.h_l);
            series.h_r.push(obs.barriers.h_r);
            series.u.push(*u);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::IntruderMotion;
    use crate::testing::{bottom_plan, square, v};
    use planner::MotionSpec;

    #[test]
    fn keeps_every_stride_th_tick() {
        let intruder = IntruderMotion::new(&MotionSpec::Still { position: v(2.0, -3.0) }).unwrap();
        let mut sim = Simulation::new(&square(), &bottom_plan(1.0), intruder, 1e-3).unwrap();
        let steps = 10 * TARGET_SAMPLES + 5;
        let mut trace = Trace::new(&sim, steps);
        assert_eq!(trace.stride(), 11);
        for _ in 0..steps {
            let (obs, u) = (sim.observe(), sim.law_controls());
            trace.record(&obs, &u);
            sim.advance(&u).unwrap();
        }
        assert_eq!(trace.len(), steps.div_ceil(11) as usize);
        assert!(trace.len() as u64 <= TARGET_SAMPLES);
        assert!((trace.time[1] - 11e-3).abs() < 1e-15);
        let d = &trace.defenders[0];
        assert_eq!(
            (d.position.len(), d.h_l.len(), d.h_r.len(), d.u.len()),
            (trace.len(), trace.len(), trace.len(), trace.len())
        );
        assert_eq!(d.max_speed, 8.5);
    }

    #[test]
    fn short_runs_keep_every_tick() {
        let intruder = IntruderMotion::new(&MotionSpec::Still { position: v(2.0, -3.0) }).unwrap();
        let sim = Simulation::new(&square(), &bottom_plan(1.0), intruder, 1e-3).unwrap();
        assert_eq!(Trace::new(&sim, 10).stride(), 1);
    }
}
