//! Assignments that change during a run. The distributed runtime's sim bridge adds a defender
//! when a spare agent is given a stretch, switches one to a new stretch when the coordinator
//! re-plans, and retires one whose agent was lost (its body stays where it is, guarding
//! nothing). Indices never change, so crossings keep naming the right defender.

use barrier::{Law, Vec2};

use super::Simulation;
use judge::oracle::Guard;
use judge::stats::DefenderStats;

impl Simulation {
    /// The oracles' guards (every intruder's oracle has the same).
    fn guards(&self) -> &[Guard] {
        self.referee.guards()
    }

    /// The index of the defender called `id`.
    pub fn index_of(&self, id: &str) -> Option<usize> {
        self.defenders.iter().position(|d| d.id == id)
    }

    /// A new defender at rest at `position`, under `law`, on `side`; returns its index.
    pub fn add_defender(&mut self, id: String, side: usize, law: &Law, position: Vec2) -> usize {
        // A defender added at run time follows the first intruder (the runtime plans one layer).
        let defender = super::Defender::at_rest(id, law, position);
        let law = defender.law;
        let paper = law.barriers(&position, &self.intruders_at[0]);
        let barriers = defender.law_barriers(paper);
        self.defenders.push(defender);
        self.paper.push(paper);
        self.follows.push(0);
        self.barriers.push(barriers);
        self.referee.statistics_mut().defenders.push(DefenderStats {
            min_h: barriers.min(),
            max_u_ratio: 0.0,
            interceptions: 0,
        });
        let mut guards = self.guards().to_vec();
        guards.push(Guard { side, stretch: *law.segment(), s: law.defender().s() });
        self.set_guards(guards);
        self.defenders.len() - 1
    }

    /// Defender `index` switches to `law` on `side`, from where it stands, as fast as it
    /// moves (projected on its new stretch's direction).
    pub fn reassign(&mut self, index: usize, side: usize, law: &Law) {
        let followed = self.followed_position(index);
        let Some(defender) = self.defenders.get_mut(index) else { return };
        let along = defender.law.segment().unit().dot(&law.nominal().segment().unit());
        defender.velocity *= along;
        defender.law = *law.nominal();
        defender.max_accel = law.max_accel();
        let law = defender.law;
        self.paper[index] = law.barriers(&defender.position, &followed);
        self.barriers[index] = defender.law_barriers(self.paper[index]);
        let mut guards = self.guards().to_vec();
        guards[index] = Guard { side, stretch: *law.segment(), s: law.defender().s() };
        self.set_guards(guards);
    }

    /// Defender `index` guards nothing from now on; returns its statistics up to now (what
    /// its record should stay at: from now on its barriers say nothing).
    pub fn retire(&mut self, index: usize) -> Option<DefenderStats> {
        let defender = self.defenders.get(index)?;
        let mut guards = self.guards().to_vec();
        guards[index] = Guard::unassigned(defender.law.defender().s(), defender.position);
        self.set_guards(guards);
        self.referee.statistics().defenders.get(index).copied()
    }

    /// Puts back the statistics of defender `index` as they were when it was retired, so that
    /// its record covers only the time it guarded.
    pub fn restore_stats(&mut self, index: usize, stats: DefenderStats) {
        if let Some(s) = self.referee.statistics_mut().defenders.get_mut(index) {
            *s = stats;
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::motion::IntruderMotion;
    use crate::simulation::Simulation;
    use crate::testing::{bottom_plan, square, v};
    use barrier::Law;
    use planner::MotionSpec;

    fn crossing_sim() -> Simulation {
        // Straight up through the bottom side at x = 3.5, crossing at t = 0.3 s.
        let points = vec![v(3.5, -3.0), v(3.5, 2.0)];
        let intruder =
            IntruderMotion::new(&MotionSpec::Waypoints { points, speed: 10.0, repeat: false }).unwrap();
        Simulation::new(&square(), &bottom_plan(2.0), intruder, 1e-3).unwrap()
    }

    fn run(sim: &mut Simulation, steps: usize) {
        for _ in 0..steps {
            let u = sim.law_controls();
            sim.advance(&u).unwrap();
        }
    }

    #[test]
    fn a_retired_defender_neither_covers_nor_intercepts() {
        let mut sim = crossing_sim();
        let stats = sim.retire(0).expect("defender 0 exists");
        run(&mut sim, 500);
        let crossing = sim.crossings()[0];
        assert!(crossing.defender.is_none() && !crossing.covered, "{crossing:?}");
        assert_eq!(stats.interceptions, 0);
    }

    #[test]
    fn an_added_defender_guards_its_stretch() {
        let mut sim = crossing_sim();
        let law = Law::Nominal(sim.defenders()[0].law);
        let position = sim.defenders()[0].position;
        sim.retire(0);
        let index = sim.add_defender("spare".into(), 0, &law, position);
        assert_eq!(sim.index_of("spare"), Some(index));
        run(&mut sim, 500);
        assert_eq!(sim.crossings()[0].defender, Some(index));
    }

    #[test]
    fn a_reassigned_defender_acts_under_its_new_law() {
        let mut sim = crossing_sim();
        let law = Law::Nominal(sim.defenders()[0].law);
        sim.reassign(0, 0, &law);
        run(&mut sim, 500);
        assert_eq!(sim.crossings()[0].defender, Some(0));
    }
}
