//! Robots of limited acceleration in containers: `scenarios/accel-40.toml`'s fleet brought up
//! by `deploy/compose-up.sh`, each agent container told its robot's `max_accel` from the
//! scenario, agents speaking postcard, and the sim bridge in a container of its own as the only
//! driver. In lockstep nothing is late, so the bridge publishes no lateness: what it sends the
//! agents is the world (the intruder's sample and the poses), nothing else.
//!
//! On robots of the declared 40 m/s² nothing is missed or raised; on robots the bridge limits to
//! 15 m/s² (the plan says 40) the agents find their robots not following and raise the alarm,
//! the coordinator holds it on their stretches (`status`, through the secured router's access
//! control), and no miss goes unannounced.
//!
//! Without docker, its daemon or a compose tool the test fails and says so.

// The container support of tests/containers.rs, of which this test uses a part.
#[path = "containers/docker.rs"]
#[allow(dead_code)]
mod docker;
#[path = "containers/fleet.rs"]
#[allow(dead_code)]
mod fleet;
mod kit;

use std::time::Instant;

use fleet::*;
use kit::{alarms, episode_reasons, scenario, secs};

#[test]
fn acceleration_limited_robots_in_containers_are_watched_by_their_own_agents() {
    let accel = scenario("accel-40.toml");
    let fleet = Fleet::up(Spec { scenario: Some(accel.clone()), ..Spec::default() });
    let env = docker::docker_ok(&["inspect", "--format", "{{json .Config.Env}}", &fleet.container("a1")]);
    assert!(env.contains("PERIMETER_MAX_ACCEL=40.0"), "the agent's container knows its robot: {env}");

    // Robots of the declared 40 m/s² first: a run after the weak one would start with their
    // alarms still standing (they clear only once the robots follow again, inside their sets).
    let report = fleet.start_sim(&[&paced("4")[..], &["--robot-accel", "40"]].concat()).report(secs(240));
    assert!(report["crossings"].as_u64() > Some(0), "the intruder crosses");
    assert_eq!(report["missed"], 0, "{report}");
    assert_eq!(report["alarms"], serde_json::json!([]), "robots that follow raise nothing");

    let mut weak = fleet.start_sim(&[&paced("6")[..], &["--robot-accel", "15"]].concat());
    weak.wait_started(secs(150));
    let (held, took) = fleet.wait_status("the agents' not_following alarms", Instant::now(), secs(60), |s| {
        alarms(s).iter().any(|a| a["reason"] == "not_following" && a["defender"].is_string())
    });
    eprintln!(
        "robots at 15 m/s^2 under a plan for 40: the coordinator holds not_following {:.1} s into the run",
        took.as_secs_f64()
    );
    let raised =
        held["defenders"].as_array().expect("defenders").iter().any(|d| {
            d["raised"].as_array().is_some_and(|r| r.iter().any(|a| a["reason"] == "not_following"))
        });
    assert!(raised, "the status names the agent's own alarm: {held}");
    let report = weak.report(secs(240));
    assert_eq!(report["late"], serde_json::json!([]), "nothing was late: no lateness was published");
    assert_eq!(report["missed_unexpected"], 0, "every miss under an alarm: {report}");
    assert!(
        episode_reasons(&report).contains(&"not_following".to_string()),
        "{:?}",
        episode_reasons(&report)
    );
}
