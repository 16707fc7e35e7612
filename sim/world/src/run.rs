//! The offline simulator: the world stepped under the law computed in the same process,
//! `loop { observe; u = law(observation); advance(u) }`, deterministic and as fast as the
//! machine allows: intruders that do not react to the defenders are stepped ahead of them on a
//! second thread ([`crate::ahead`]), with the same result to the last bit. Each defender
//! computes its setpoint on board, as its agent would ([`crate::aboard`]), and raises the
//! alarms its monitors find; a miss under one is expected.

use barrier::Polygon;
use planner::Plan;

use crate::aboard::Crew;
use crate::ahead::Ahead;
use crate::motion::IntruderMotion;
use crate::simulation::{SimError, Simulation};
use crate::trace::Trace;
use judge::oracle::{Crossing, Standing};
use judge::report::Report;

/// How long to simulate and with which step, and the robots' acceleration when the run
/// imposes one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunSettings {
    duration: f64,
    dt: f64,
    robot_accel: Option<f64>,
}

impl RunSettings {
    /// Both positive and finite, and `dt <= duration`.
    pub fn new(duration: f64, dt: f64) -> Result<Self, SimError> {
        if !(duration.is_finite() && duration > 0.0) {
            return Err(SimError::BadDuration(duration));
        }
        if !(dt.is_finite() && dt > 0.0) {
            return Err(SimError::BadStep(dt));
        }
        if dt > duration {
            return Err(SimError::StepLongerThanRun { dt, duration });
        }
        Ok(Self { duration, dt, robot_accel: None })
    }

    /// The same run on robots that change their speed at most at `accel` m/s^2 (D1),
    /// whatever the plan declares: a limit the plan does not know (`None`: as declared).
    pub fn with_robot_accel(self, accel: Option<f64>) -> Self {
        Self { robot_accel: accel, ..self }
    }

    /// The robots' acceleration the run imposes, if any.
    pub fn robot_accel(&self) -> Option<f64> {
        self.robot_accel
    }

    pub fn duration(&self) -> f64 {
        self.duration
    }

    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// The number of steps that covers the duration: `duration / dt`, rounded when it is
    /// an integer up to rounding error, else rounded up.
    pub fn steps(&self) -> u64 {
        let ratio = self.duration / self.dt;
        let nearest = ratio.round();
        if (ratio - nearest).abs() <= 1e-9 * nearest {
            nearest as u64
        } else {
            ratio.ceil() as u64
        }
    }
}

/// What an offline run produces.
#[derive(Debug, Clone)]
pub struct Outcome {
    pub report: Report,
    pub trace: Trace,
}

/// Simulates `plan` against `intruder` on `polygon` with each assignment's law, on robots of
/// the acceleration the plan declares, or that `settings` imposes (a limit the plan does not
/// know). `progress(done, total)` is called about a hundred times along the way.
pub fn run_offline(
    polygon: &Polygon,
    plan: &Plan,
    intruder: IntruderMotion,
    settings: RunSettings,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Outcome, SimError> {
    let first = vec![(planner::scenario::FIRST_INTRUDER.to_string(), intruder)];
    run_offline_against(polygon, plan, first, settings, progress)
}

/// [`run_offline`] against several intruders at once, each with its id, the first first
/// ([`Simulation::with_intruders`]: layer `j` of the plan follows intruder `j`).
pub fn run_offline_against(
    polygon: &Polygon,
    plan: &Plan,
    intruders: Vec<(String, IntruderMotion)>,
    settings: RunSettings,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Outcome, SimError> {
    let sim = Simulation::with_intruders(polygon, plan, intruders, settings.dt)?
        .with_robot_accel(settings.robot_accel);
    run(sim, Crew::new(plan, settings.robot_accel), settings, progress)
}

fn run(
    mut sim: Simulation,
    mut crew: Crew,
    settings: RunSettings,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Outcome, SimError> {
    let steps = settings.steps();
    let mut trace = Trace::new(&sim, steps);
    if sim.intruders_watch_defenders() {
        step_all(&mut sim, &mut crew, &mut trace, steps, progress, |sim, controls, standing| {
            sim.advance_with(controls, standing)
        })?;
    } else {
        std::thread::scope(|scope| {
            let (mut ahead, stepper) = Ahead::start(scope, &sim, steps);
            step_all(
                &mut sim,
                &mut crew,
                &mut trace,
                steps,
                progress,
                |sim, controls, standing| match ahead.next_tick() {
                    Some(intruders) => sim.advance_to(controls, standing, intruders),
                    None => Err(SimError::IntruderThreadStopped),
                },
            )?;
            drop(ahead);
            let motions = stepper.join().map_err(|_| SimError::IntruderThreadStopped)?;
            sim.set_motions(motions);
            Ok(())
        })?;
    }
    Ok(Outcome { report: sim.report(settings.duration), trace })
}

/// `loop { observe; u = law(observation); advance(u) }` for `steps` ticks, `advance` moving
/// the world by one.
fn step_all(
    sim: &mut Simulation,
    crew: &mut Crew,
    trace: &mut Trace,
    steps: u64,
    progress: &mut dyn FnMut(u64, u64),
    mut advance: impl FnMut(&mut Simulation, &[f64], &[Standing]) -> Result<Vec<Crossing>, SimError>,
) -> Result<(), SimError> {
    let every = (steps / 100).max(1);
    let (mut controls, mut standing) = (Vec::new(), Vec::new());
    for tick in 0..steps {
        crew.command(sim, &mut controls, &mut standing);
        if trace.samples(tick) {
            trace.record(&sim.observe(), &controls);
        }
        for crossing in advance(sim, &controls, &standing)? {
            tracing::debug!(
                time = crossing.time,
                side = crossing.side,
                intruder = crossing.intruder,
                intercepted = crossing.defender.is_some(),
                "crossing"
            );
        }
        if (tick + 1) % every == 0 {
            progress(tick + 1, steps);
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::{bottom_plan, square, v};
    use planner::MotionSpec;

    #[test]
    fn validates_duration_and_step() {
        assert_eq!(RunSettings::new(0.0, 0.1), Err(SimError::BadDuration(0.0)));
        assert!(matches!(RunSettings::new(f64::NAN, 0.1), Err(SimError::BadDuration(_))));
        assert_eq!(RunSettings::new(1.0, -0.1), Err(SimError::BadStep(-0.1)));
        assert!(matches!(RunSettings::new(1.0, 2.0), Err(SimError::StepLongerThanRun { .. })));
        assert!(RunSettings::new(1.0, 1.0).is_ok());
    }

    #[test]
    fn step_counts_cover_the_duration() {
        assert_eq!(RunSettings::new(10.0, 1e-4).unwrap().steps(), 100_000);
        assert_eq!(RunSettings::new(0.3, 0.1).unwrap().steps(), 3);
        assert_eq!(RunSettings::new(1.0, 0.3).unwrap().steps(), 4);
    }

    #[test]
    fn an_offline_run_reports_and_traces() {
        let points = vec![v(3.5, -3.0), v(3.5, 2.0)];
        let intruder =
            IntruderMotion::new(&MotionSpec::Waypoints { points, speed: 10.0, repeat: false }).unwrap();
        let settings = RunSettings::new(0.5, 1e-4).unwrap();
        let mut calls = Vec::new();
        let outcome = run_offline(&square(), &bottom_plan(2.0), intruder, settings, &mut |done, total| {
            calls.push((done, total))
        })
        .unwrap();
        assert_eq!(outcome.report.steps, 5_000);
        assert_eq!((outcome.report.crossings, outcome.report.intercepted), (1, 1));
        assert_eq!(calls.len(), 100);
        assert_eq!(calls.last(), Some(&(5_000, 5_000)));
        assert_eq!(outcome.trace.len(), 5_000 / outcome.trace.stride() as usize);
    }

    /// The crew skips the velocity estimate of robots that follow by construction (module
    /// documentation of `crate::aboard`): the report, alarms included, is the full crew's, for
    /// the paper's fleet and for a defender that starts outside its safe set (whose `outside`
    /// alarm the shortcut must raise the same).
    #[test]
    fn the_shortcut_of_robots_that_follow_gives_the_full_crews_report() {
        use crate::testing::{paper_intruder, paper_plan, paper_polygon};
        let settings = RunSettings::new(3.0, 1e-3).unwrap();
        let both = |polygon: &barrier::Polygon, plan: &Plan, motion: &MotionSpec| {
            let world =
                || Simulation::new(polygon, plan, IntruderMotion::new(motion).unwrap(), 1e-3).unwrap();
            let short = run(world(), Crew::new(plan, None), settings, &mut |_, _| {}).unwrap().report;
            let full = run(world(), Crew::estimating(plan), settings, &mut |_, _| {}).unwrap().report;
            assert_eq!(short, full);
            short
        };
        let paper = both(&paper_polygon(), &paper_plan(), &paper_intruder());
        assert!(paper.crossings > 0 && paper.alarms.is_empty(), "{paper}");
        let far = bottom_plan(0.5);
        let dash =
            MotionSpec::Waypoints { points: vec![v(3.9, -3.0), v(3.9, 2.0)], speed: 10.0, repeat: false };
        let late = both(&square(), &far, &dash);
        assert!(late.missed > 0 && !late.alarms.is_empty() && late.missed_unexpected == 0, "{late}");
    }

    /// Fig. 2 for 10 s at the contract's default step: the paper's claims, checked by the
    /// oracle.
    #[test]
    fn the_papers_scenario_is_defended() {
        use crate::testing::{paper_intruder, paper_plan, paper_polygon};
        let (polygon, plan) = (paper_polygon(), paper_plan());
        let intruder = IntruderMotion::new(&paper_intruder()).unwrap();
        let outcome =
            run_offline(&polygon, &plan, intruder, RunSettings::new(10.0, 1e-4).unwrap(), &mut |_, _| {})
                .unwrap();
        let report = &outcome.report;
        assert!(report.initially_safe);
        assert!(report.crossings > 0);
        assert_eq!(report.missed, 0, "{report}");
        for d in &report.defenders {
            assert!(d.min_h >= 0.0 && d.max_u_ratio <= 1.0, "{d:?}");
        }
        assert!((report.max_intruder_speed - 10.0).abs() < 1e-6, "{}", report.max_intruder_speed);
    }

    /// `perimeter simulate scenarios/paper.toml`, pinned: the report of the simulator as it
    /// was before its hot loop was made fast (the straightforward RK4 with two libm calls per
    /// evaluation, fresh vectors every step). Faster code may round differently, never more:
    /// the same crossings at the same instants and points, by the same defenders, and every
    /// `min_h` and `max_u_ratio` equal to within `TOLERANCE`. (Rounding moved them by up to
    /// 7e-14: `u = v_D (1 - γ h)` multiplies the barriers' rounding by `γ`, up to 173.) The
    /// intruder's top speed is a difference quotient over one step, `|Δx_A| / dt`: rounding of
    /// 1e-14 m in the positions shows as 1e-10 m/s in it, hence `SPEED_TOLERANCE`.
    #[test]
    fn the_paper_run_reports_what_it_reported_before_it_was_made_fast() {
        const TOLERANCE: f64 = 1e-12;
        const SPEED_TOLERANCE: f64 = 1e-9;
        let text = include_str!("../../../scenarios/paper.toml");
        let scenario =
            planner::Scenario::parse(text, "scenarios/paper.toml").expect("the paper's scenario parses");
        let plan = planner::plan::plan(&scenario).expect("the paper's scenario plans");
        let intruder = IntruderMotion::new(scenario.motion.as_ref().expect("it has a motion")).unwrap();
        let settings = RunSettings::new(scenario.sim.duration, scenario.sim.dt).unwrap();
        let report =
            run_offline(&scenario.polygon, &plan, intruder, settings, &mut |_, _| {}).unwrap().report;

        assert_eq!(report.steps, 100_000);
        assert!(report.initially_safe);
        assert_eq!((report.crossings, report.intercepted, report.missed), (14, 14, 0));
        assert_eq!((report.missed_expected, report.missed_unexpected), (0, 0));
        assert!(
            (report.max_intruder_speed - 10.000000000120702).abs() < SPEED_TOLERANCE,
            "{}",
            report.max_intruder_speed
        );
        // defender, min_h, max_u_ratio, interceptions: in the plan's order.
        let defenders = [
            ("d1", 4.085255021879508e-06, 0.9992934985106645, 3),
            ("d2", 8.661530230208436e-05, 0.9877017394214853, 1),
            ("d3", 3.271959779010958e-05, 0.9953542373119758, 2),
            ("d4", 0.00010428775573725901, 0.9884008108856279, 0),
            ("d5", 4.65386605411483e-05, 0.9948238341027653, 1),
            ("d6", 0.0012784554650589613, 0.8578070054733806, 0),
            ("d9", 0.00047373438592848705, 0.9337448868949366, 1),
            ("d8", 7.090080567062618e-05, 0.9928383081616701, 3),
            ("d7", 0.0001603737515069037, 0.9906488192200591, 3),
        ];
        assert_eq!(report.defenders.len(), defenders.len());
        for (d, (id, min_h, max_u_ratio, interceptions)) in report.defenders.iter().zip(defenders) {
            assert_eq!((d.defender.as_str(), d.interceptions), (id, interceptions), "{d:?}");
            assert!((d.min_h - min_h).abs() < TOLERANCE, "{id}: min_h {} was {min_h}", d.min_h);
            assert!(
                (d.max_u_ratio - max_u_ratio).abs() < TOLERANCE,
                "{id}: max_u_ratio {} was {max_u_ratio}",
                d.max_u_ratio
            );
        }
        // time, point, side, direction, interceptor.
        use judge::oracle::Direction::{In, Out};
        let crossings = [
            (0.6770188358109839, [-3.445744891197568, 4.458802406466458], 4, In, "d7"),
            (0.8975216203193481, [-4.440600665630931, 2.495193343306496], 0, Out, "d1"),
            (1.8978698109707028, [0.170154148025797, 0.0], 1, In, "d3"),
            (2.470325884672892, [3.660852928512128, 4.520898719138239], 3, Out, "d8"),
            (3.417019264305413, [0.7619377210759173, 3.6840543716315906], 3, In, "d8"),
            (3.8993609000203557, [-2.3511941395688165, 0.0], 1, Out, "d2"),
            (4.608515986583437, [-3.6244508527889274, 1.0815805158736307], 0, In, "d1"),
            (4.957412969987886, [-1.6140769161583108, 3.9300456537720003], 4, Out, "d7"),
            (5.983176725291346, [4.93685526856755, 4.8892486946537375], 3, In, "d9"),
            (6.529613582548355, [2.6459097728930923, 0.0], 1, Out, "d3"),
            (7.751833023807007, [-4.971168600307264, 3.4141638882745964], 0, In, "d1"),
            (7.895313580716025, [-4.694024573582219, 4.819149543778846], 4, Out, "d7"),
            (8.98010531465919, [3.445744896006495, 4.458802407854675], 3, In, "d8"),
            (9.200608098650363, [4.440600668604331, 2.495193348456576], 2, Out, "d5"),
        ];
        assert_eq!(report.crossing_events.len(), crossings.len());
        for (c, (time, point, side, direction, by)) in report.crossing_events.iter().zip(crossings) {
            let at = (c.side, c.direction, c.defender.as_deref(), c.covered, c.late);
            assert_eq!(at, (side, direction, Some(by), true, false), "{c:?}");
            assert!((c.time - time).abs() < TOLERANCE, "crossing at {} was at {time}", c.time);
            let moved = (c.point[0] - point[0]).hypot(c.point[1] - point[1]);
            assert!(moved < TOLERANCE, "crossing at {:?} was at {point:?}", c.point);
        }
    }
}
