//! What the coordinator plans for its roster, and how the fleet heals.
//!
//! Before the fleet is deployed the plan is the planner's for the roster: a **fresh start**.
//! Once deployed, every re-plan (a defender lost, back, joining, a coordinator taking charge)
//! computes two plans: the re-plan that keeps every defender where it stands and stretches
//! neighbours over a lost one's stretch (`replan`), and the plan a fresh start of the same
//! roster would make. It takes the fresh start's whenever the fleet can reach it
//! ([`Coordinator::heals_to`]): every defender is on the side the fresh plan gives it, and the
//! fresh plan covers at least as much. So when the faults end (the lost are back, or an
//! operator's spare stands where a fresh start would put it), the next re-plan is the plan of
//! a fresh start, margins and all, and safe switching (`switching`) moves each defender to it
//! as soon as doing so keeps the guarantee.

use barrier::{DefenderParams, Segment};
use planner::plan::{plan_layers, Plan, PlanError, Request};
use planner::DefenderSpec;
use protocol::DefenderId;

use crate::coverage;
use crate::member::{Member, Params};
use crate::replan::{self, Holder, Replan};
use crate::Coordinator;

/// Distance (m) within which a defender's pose lies on a side's line: far above the rounding
/// of a pose integrated along the side, far below any stretch.
const ON_SIDE: f64 = 1e-6;

/// A plannable member with its validated parameters.
type Rostered<'a> = (&'a DefenderId, &'a Member, DefenderParams);

impl Coordinator {
    /// The plan for the current roster at `now` (the coordinator's clock): before deployment
    /// the plan of a fresh start; once deployed, that same plan where it heals the fleet
    /// ([`Coordinator::heals_to`]), else the re-plan that keeps everyone where it stands.
    pub(crate) fn make_plan(&self, now: f64) -> Result<Replan, PlanError> {
        let roster = self.roster();
        let fresh = self.fresh_plan(&roster);
        if !roster.iter().any(|(_, m, _)| m.deployed()) {
            return fresh.map(|plan| Replan { plan, unfit: Vec::new() });
        }
        let stretched = self.stretched_plan(&roster, now);
        match fresh {
            Ok(fresh) if self.heals_to(&fresh, stretched.as_ref().ok().map(|s| &s.plan), &roster, now) => {
                Ok(Replan { plan: fresh, unfit: Vec::new() })
            }
            _ => stretched,
        }
    }

    /// The plan a fresh start of the roster would make: the scenario's placements, the
    /// planner's allocation for the rest.
    fn fresh_plan(&self, roster: &[Rostered]) -> Result<Plan, PlanError> {
        let fleet = self.scenario_fleet(roster);
        plan_layers(&Request {
            polygon: &self.scenario.polygon,
            limits: &self.scenario.limits,
            fleet: &fleet,
            intruders: &self.layers.positions(),
            control: self.scenario.control,
            layering: self.scenario.layering(),
        })
    }

    /// Whether the fleet can go back to `fresh`, the plan of a fresh start:
    /// - it puts every deployed defender on the side and in the layer where it stands (a
    ///   defender cannot leave its side's line);
    /// - it leaves no more of the perimeter uncovered than the defenders that hold stretches
    ///   cover in `stretched`, the re-plan that keeps them where they stand (its spares are
    ///   not counted: it may place a spare on a side the spare does not stand on), or than
    ///   the stretches planned and held now, whichever covers more;
    /// - it stretches no defender whose loop is measured beyond a lease that tolerates it.
    fn heals_to(&self, fresh: &Plan, stretched: Option<&Plan>, roster: &[Rostered], now: f64) -> bool {
        let holds = |name: &str| {
            roster.iter().any(|(id, m, _)| id.as_str() == name && m.deployed() && m.stands_on().is_some())
        };
        // The better of the re-plan and what the defenders hold or are planned to hold now (a
        // returning one tells its lease before it has a target).
        let now_unheld = self.unheld_by_targets(fresh.layers);
        let before = stretched.map_or(now_unheld, |s| self.unheld_length(s, holds).min(now_unheld));
        if self.unheld_length(fresh, |_| true) > before + 1e-9 {
            return false;
        }
        roster.iter().all(|(id, m, _)| {
            let Some(a) = fresh.assignments.iter().find(|a| a.defender == id.as_str()) else {
                return !m.deployed();
            };
            let stands = match m.stands_on() {
                Some((side, layer)) => side == a.side && layer == a.layer,
                None => m
                    .position()
                    .is_none_or(|at| self.scenario.polygon.side(a.side).distance_to(&at) <= ON_SIDE),
            };
            let longer = m.stretch_length().is_none_or(|held| a.law.length() > held + 1e-9);
            let fits =
                !longer || m.measured.need(now).is_none_or(|need| a.tolerance().admits(need.age, need.hold));
            !m.deployed() || stands && fits
        })
    }

    /// The length of the perimeter, summed over `plan`'s complete layers, that no assignment of
    /// a defender `counted` covers, m.
    fn unheld_length(&self, plan: &Plan, counted: impl Fn(&str) -> bool) -> f64 {
        let stretches: Vec<(usize, usize, Segment)> = plan
            .assignments
            .iter()
            .filter(|a| counted(&a.defender))
            .map(|a| (a.layer, a.side, *a.law.segment()))
            .collect();
        coverage::unheld_length(&self.scenario.polygon, plan.layers, &stretches)
    }

    /// The length of the perimeter, summed over `layers` complete layers, that no member's
    /// current target covers, nor the lease a live member holds, m.
    fn unheld_by_targets(&self, layers: usize) -> f64 {
        let targets = self.members.values().filter_map(|m| m.target.as_ref().map(|t| &t.grant));
        let held = self
            .members
            .values()
            .filter(|m| m.token_present())
            .filter_map(|m| m.held.as_ref()?.grant.as_ref());
        let stretches: Vec<(usize, usize, Segment)> = targets
            .chain(held)
            .map(|g| {
                let (side, segment) = coverage::stretch_of(g);
                (g.layer as usize, side, segment)
            })
            .collect();
        coverage::unheld_length(&self.scenario.polygon, layers, &stretches)
    }

    /// The re-plan that keeps every deployed defender on its side and stretches neighbours
    /// over what the lost left (`replan`).
    fn stretched_plan(&self, roster: &[Rostered], now: f64) -> Result<Replan, PlanError> {
        let limits = &self.scenario.limits;
        let polygon = &self.scenario.polygon;
        let intruders = self.layers.positions();
        let (control, layering) = (self.scenario.control, self.scenario.layering());
        let holders: Vec<Holder> = roster
            .iter()
            .map(|(id, m, params)| Holder {
                id: id.to_string(),
                params: *params,
                max_accel: m.params.and_then(|p| p.max_accel),
                stretch: m.standing().map(|(side, _, segment)| (side, segment)),
                layer: m.standing().map_or(0, |(_, layer, _)| layer),
                placement: self
                    .scenario
                    .defenders
                    .iter()
                    .find(|d| d.id == id.as_str())
                    .and_then(|d| d.placement),
                need: m.measured.need(now),
            })
            .collect();
        replan::replan(polygon, limits, &holders, &self.released, &intruders, control, layering)
    }

    /// The plannable members with their validated parameters, in id order.
    fn roster(&self) -> Vec<Rostered<'_>> {
        self.members
            .iter()
            .filter(|(_, m)| m.plannable())
            .filter_map(|(id, m)| {
                let Params { max_speed: v_d, guard: s, .. } = m.params?;
                match DefenderParams::new(v_d, s, &self.scenario.limits) {
                    Ok(p) => Some((id, m, p)),
                    Err(err) => {
                        tracing::warn!(defender = %id, error = %err, "announced parameters unusable; not planned");
                        None
                    }
                }
            })
            .collect()
    }

    /// The roster as the planner's fleet before deployment: the scenario's defenders in file
    /// order with their placements, then the others by id.
    fn scenario_fleet(&self, roster: &[Rostered]) -> Vec<DefenderSpec> {
        let named = |id: &DefenderId| self.scenario.defenders.iter().find(|d| d.id == id.as_str());
        let mut fleet: Vec<DefenderSpec> = self
            .scenario
            .defenders
            .iter()
            .filter_map(|d| roster.iter().find(|(id, _, _)| id.as_str() == d.id))
            .map(|(id, m, params)| DefenderSpec {
                id: id.to_string(),
                params: *params,
                placement: named(id).and_then(|d| d.placement),
                max_accel: m.params.and_then(|p| p.max_accel),
            })
            .collect();
        fleet.extend(roster.iter().filter(|(id, _, _)| named(id).is_none()).map(|(id, m, params)| {
            DefenderSpec {
                id: id.to_string(),
                params: *params,
                placement: None,
                max_accel: m.params.and_then(|p| p.max_accel),
            }
        }));
        fleet
    }
}
