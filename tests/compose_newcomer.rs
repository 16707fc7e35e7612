//! The newcomer's deployment as docs/deploy.md prints it: the shell block of "The secured paper
//! fleet, from a checkout" is read from the page and run line by line, as typed, from the root
//! of a scratch checkout (the repository's `deploy/` copied without `secrets/` and `.env`, its
//! `scenarios/`), so that the `deploy/.env` and `deploy/secrets/` the commands make and read by
//! default are the test's own. `docker compose` is written as the compose tool this machine has.
//! Besides the page's words, `compose-up.sh` is given only what keeps the test apart from a
//! user's fleet and from other tests: its own project, the test image, and the router published
//! on 127.0.0.1 at a free port; `--down` the same project. The test then asserts that `--down`
//! exited 0 and left no container, network or volume of the project. Whatever fails, the
//! project is removed on drop.
//!
//! A second test counts the coordinator's, the agents' and the sim bridge's alarm lines while an
//! agent container is stopped and started again during a run: each alarm is logged once when
//! it is raised and once when it clears.
//!
//! One fleet at a time, as in tests/containers.rs. Without docker, its daemon or a compose tool,
//! the tests fail and say so.

// The container support of tests/containers.rs, of which these tests use a part.
#[path = "containers/docker.rs"]
#[allow(dead_code)]
mod docker;
#[path = "containers/fleet.rs"]
#[allow(dead_code)]
mod fleet;
mod kit;

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Mutex;
use std::time::Instant;

use fleet::*;
use kit::logs::tail;
use kit::{defenders_of, free_udp_and_tcp_port, leased, repo_root, run_program, secs, unguarded_alarms};
use kit::{Output, TempDir};

static ONE_FLEET: Mutex<()> = Mutex::new(());

/// The commands of the page's "from a checkout" block, without their comments.
fn documented_sequence() -> Vec<String> {
    let page = std::fs::read_to_string(repo_root().join("docs/deploy.md")).expect("docs/deploy.md");
    let (_, section) = page
        .split_once("### The secured paper fleet, from a checkout")
        .expect("docs/deploy.md has the section 'The secured paper fleet, from a checkout'");
    let block = section.split("```sh\n").nth(1).and_then(|b| b.split("```").next());
    let block = block.expect("the section opens with a ```sh block");
    block
        .lines()
        .map(|line| line.split(" #").next().unwrap_or_default().trim().to_string())
        .filter(|line| !line.is_empty())
        .collect()
}

/// Copies the files of directory `from` into `to`, but for the top-level names of `skip`.
fn copy_tree(from: &Path, to: &Path, skip: &[&str]) {
    std::fs::create_dir_all(to).expect("a directory in the scratch checkout");
    for entry in std::fs::read_dir(from).expect("a readable directory").map(|e| e.expect("an entry")) {
        let name = entry.file_name();
        if skip.iter().any(|s| name == *s) {
            continue;
        }
        let target = to.join(&name);
        if entry.file_type().expect("a file type").is_dir() {
            copy_tree(&entry.path(), &target, &[]);
        } else {
            std::fs::copy(entry.path(), &target).expect("a copied file");
        }
    }
}

/// A compose project of the test's own: whatever is left of it is removed on drop, also when
/// the test fails.
struct Project(String);

impl Drop for Project {
    fn drop(&mut self) {
        docker::remove_project(&self.0);
    }
}

/// What of compose project `project` the engine still has: its containers, networks and
/// volumes, by compose's project label.
fn leftovers(project: &str) -> Vec<String> {
    let filter = format!("label=com.docker.compose.project={project}");
    let mut left = Vec::new();
    for (kind, args) in [
        ("container", vec!["ps", "-aq", "--filter", &filter]),
        ("network", vec!["network", "ls", "-q", "--filter", &filter]),
        ("volume", vec!["volume", "ls", "-q", "--filter", &filter]),
    ] {
        left.extend(docker::docker_ok(&args).split_whitespace().map(|id| format!("{kind} {id}")));
    }
    left
}

#[test]
fn the_documented_compose_sequence_runs_and_down_leaves_nothing_of_the_project() {
    let _turn = kit::take_turn(&ONE_FLEET);
    let image = docker::test_image();
    let tool = docker::compose_tool().join(" ");
    let project = Project(format!("ptest{}xnewcomer", std::process::id()));
    let checkout = TempDir::new("newcomer");
    copy_tree(&repo_root().join("deploy"), &checkout.join("deploy"), &["secrets", ".env"]);
    std::os::unix::fs::symlink(repo_root().join("scenarios"), checkout.join("scenarios"))
        .expect("the scenarios in the scratch checkout");
    let port = free_udp_and_tcp_port().to_string();
    let own_fleet = format!("--project {} --image {image} --bind 127.0.0.1 --port {port}", project.0);

    let sequence = documented_sequence();
    assert_eq!(sequence.first().map(String::as_str), Some("deploy/compose-up.sh"), "{sequence:?}");
    assert_eq!(sequence.last().map(String::as_str), Some("deploy/compose-up.sh --down"), "{sequence:?}");
    assert!(sequence.iter().any(|l| l.contains("run --rm status")), "the page runs the status: {sequence:?}");
    let mut down: Option<Output> = None;
    for line in &sequence {
        let typed = match line.as_str() {
            "deploy/compose-up.sh" => format!("{line} {own_fleet}"),
            "deploy/compose-up.sh --down" => format!("{line} --project {}", project.0),
            _ => line.replacen("docker compose", &tool, 1),
        };
        let began = Instant::now();
        let script = format!("cd '{}' && {typed}", checkout.path().display());
        let out = run_program("bash", &["-c".to_string(), script], &[], secs(300));
        eprintln!("{typed}: exit {:?} after {:.1} s", out.code, began.elapsed().as_secs_f64());
        assert!(out.success(), "{typed}: exit {:?}\n{}\n{}", out.code, out.stdout, tail(&out.stderr, 40));
        if line.contains("run --rm sim") {
            let report = out.json(&typed);
            assert!(
                report["crossings"].as_u64() > Some(0),
                "{typed}: the run crosses the perimeter: {report}"
            );
            if line.contains("--lockstep") {
                // Every tick waits for every defender's command: nothing is missed.
                assert_eq!(report["missed"], 0, "{typed}: a crossing missed: {report}");
            }
        } else if line.contains("run --rm status") {
            let status = out.json(&typed);
            for (id, _, _) in defenders_of(&repo_root().join("scenarios/paper.toml")) {
                assert!(leased(&status, &id), "{typed}: {id} alive with an acknowledged lease: {status}");
            }
        } else if line.ends_with("--down") {
            down = Some(out);
        }
    }
    let down = down.expect("the page's last command is --down");
    let left = leftovers(&project.0);
    assert!(left.is_empty(), "compose-up.sh --down left {left:?}:\n{}", down.stderr);
}

/// Fails unless, for each alarm (its fields but `since` and `time`), the lines of `logs` that
/// say it was raised and cleared alternate, raised first: each change logged once. The number
/// of raises.
fn assert_logged_once_per_change(who: &str, logs: &str) -> usize {
    let mut state: BTreeMap<String, bool> = BTreeMap::new();
    let mut raises = 0;
    for line in logs.lines() {
        let (raised, rest) = match (line.split_once("alarm raised"), line.split_once("alarm cleared")) {
            (Some((_, rest)), _) => (true, rest),
            (None, Some((_, rest))) => (false, rest),
            (None, None) => continue,
        };
        let key: Vec<&str> =
            rest.split_whitespace().filter(|w| !w.starts_with("since=") && !w.starts_with("time=")).collect();
        let was = state.insert(key.join(" "), raised).unwrap_or(false);
        assert_ne!(
            was,
            raised,
            "{who} logged an alarm {} twice in a row: {line}",
            if raised { "raised" } else { "cleared" }
        );
        raises += usize::from(raised);
    }
    raises
}

/// The value of field `key` in a log line (`key=value`), "" when it has none.
fn field<'a>(line: &'a str, key: &str) -> &'a str {
    let prefix = format!("{key}=");
    line.split_whitespace().find_map(|w| w.strip_prefix(&prefix)).unwrap_or_default()
}

#[test]
fn each_alarm_is_logged_once_when_raised_and_once_when_cleared() {
    let _turn = kit::take_turn(&ONE_FLEET);
    let fleet = Fleet::up(Spec::default());
    let mut sim = fleet.start_sim(&paced("12"));
    sim.wait_started(secs(150));
    // Stopped (SIGTERM), d5 leaves at once; d4 and d6 cannot take over all of its stretch.
    let out = fleet.compose(&["stop", "d5"], secs(60));
    assert!(out.success(), "compose stop d5: {}", out.stderr);
    let (lost, _) = fleet.wait_status("part of d5's stretch alarmed", Instant::now(), secs(30), |s| {
        !unguarded_alarms(s).is_empty()
    });
    let out = fleet.compose(&["start", "d5"], secs(60));
    assert!(out.success(), "compose start d5: {}", out.stderr);
    let (back, _) = fleet.wait_status("d5 back and nothing unguarded", Instant::now(), secs(60), |s| {
        leased(s, "d5") && unguarded_alarms(s).is_empty()
    });
    assert!(sim.is_running(), "the run ended before d5 was back; make it longer: {back}");
    kit::poll("the run's end", secs(240), kit::ms(200), || if sim.is_running() { Err(()) } else { Ok(()) });
    let bridge = sim.stderr();
    let report = sim.report(secs(10));
    assert_eq!(report["missed_unexpected"], 0, "a miss on a stretch that was not alarmed: {report}");

    let coordinator = fleet.logs("coordinator");
    let raised = assert_logged_once_per_change("the coordinator", &coordinator);
    // Every unguarded stretch of d5's absence was raised once and cleared once.
    let unguarded = |message: &str| -> Vec<(String, String)> {
        let lines = coordinator.lines().filter(|l| l.contains(message) && field(l, "reason") == "unguarded");
        let mut keys: Vec<_> =
            lines.map(|l| (field(l, "side").to_string(), field(l, "defender").to_string())).collect();
        keys.sort();
        keys
    };
    let (up, down) = (unguarded("alarm raised"), unguarded("alarm cleared"));
    assert!(
        !up.is_empty(),
        "the coordinator logged the alarm it published ({lost}):\n{}",
        tail(&coordinator, 40)
    );
    assert_eq!(up, down, "each unguarded alarm raised once and cleared once:\n{}", tail(&coordinator, 60));
    eprintln!("the coordinator logged {raised} raises, {} of them unguarded, each once", up.len());
    for id in kit::paper_ids() {
        assert_logged_once_per_change(&id, &fleet.logs(&id));
    }
    assert_eq!(
        assert_logged_once_per_change("the sim bridge", &bridge),
        0,
        "the bridge logs no alarm of its own"
    );
}
