//! The Docker engine and the compose tool, driven through their command lines, with a deadline
//! on every command; the test image; and the clean-up of what a test made.
//!
//! Everything a test makes is named after the test process: images `perimeter-test:{pid}`,
//! compose projects `ptest{pid}x{n}` (their containers and networks carry compose's project
//! label). A fleet removes its containers and network on drop ([`crate::fleet::Fleet`]), the image
//! goes when the test process exits, and whatever a test process killed before it could clean
//! up is removed by the next one ([`reap_leftovers`]).
//!
//! Where docker, its daemon or a compose tool is missing, the tests fail and say what is
//! missing: they never pass without having run.

use std::path::Path;
use std::process::Command;
use std::sync::OnceLock;
use std::time::Duration;

use crate::kit::{args, bin, repo_root, run_program, tool_works, Output};

/// The compose command line this machine has: `docker compose` (v2) or `docker-compose` (1.29,
/// Debian 12's package), the way `deploy/compose-up.sh` picks it.
pub fn compose_tool() -> &'static [String] {
    static TOOL: OnceLock<Vec<String>> = OnceLock::new();
    TOOL.get_or_init(|| {
        require_docker();
        if tool_works("docker", &["compose", "version"]) {
            vec!["docker".into(), "compose".into()]
        } else if tool_works("docker-compose", &["version"]) {
            vec!["docker-compose".into()]
        } else {
            panic!(
                "neither `docker compose` nor `docker-compose` is installed: the container tests need one \
                 (Debian: apt-get install docker-compose)"
            )
        }
    })
}

/// Fails the test, saying what is missing, unless the docker client runs and reaches a daemon.
/// The first call also removes what dead test processes left behind.
pub fn require_docker() {
    static CHECKED: OnceLock<()> = OnceLock::new();
    CHECKED.get_or_init(|| {
        let out = Command::new("docker").args(["info", "--format", "{{.ServerVersion}}"]).output();
        match out {
            Err(e) => {
                panic!("docker is not installed (cannot run `docker`: {e}): the container tests need it")
            }
            Ok(o) if !o.status.success() => panic!(
                "the Docker daemon is not reachable, and the container tests need it: docker info: {}",
                String::from_utf8_lossy(&o.stderr).trim()
            ),
            Ok(_) => {}
        }
        reap_leftovers();
    });
}

/// `docker ARGS` within `timeout`.
pub fn docker(docker_args: &[&str], timeout: Duration) -> Output {
    run_program("docker", &args(docker_args), &[], timeout)
}

/// `docker ARGS`, which must succeed within 60 s: its stdout, trimmed.
pub fn docker_ok(args: &[&str]) -> String {
    let out = docker(args, Duration::from_secs(60));
    assert!(out.success(), "docker {}: {}", args.join(" "), out.stderr.trim());
    out.stdout.trim().to_string()
}

/// The image of the binary under test, built once per test process by `deploy/build-image.sh`
/// (the registry-free build users run) and removed when the process exits.
pub fn test_image() -> &'static str {
    static IMAGE: OnceLock<String> = OnceLock::new();
    IMAGE.get_or_init(|| {
        require_docker();
        let tag = format!("perimeter-test:{}", std::process::id());
        let script = repo_root().join("deploy/build-image.sh").to_string_lossy().into_owned();
        let out = run_program(
            "bash",
            &args(&[&script, "--tag", &tag, "--binary", bin()]),
            &[],
            Duration::from_secs(300),
        );
        assert!(out.success(), "deploy/build-image.sh: {}", out.stderr);
        eprintln!("{}", out.stdout.trim());
        // SAFETY: atexit(3) registers a plain `extern "C"` function that takes no arguments.
        unsafe { libc::atexit(remove_test_image) };
        tag
    })
}

/// Removes this process's test image (registered with atexit: the test harness exits normally
/// also when tests fail).
extern "C" fn remove_test_image() {
    let tag = format!("perimeter-test:{}", std::process::id());
    let _ = Command::new("docker").args(["rmi", "--force", &tag]).output();
}

/// The compose project name of the `n`-th fleet of this process.
pub fn project_name(n: usize) -> String {
    format!("ptest{}x{n}", std::process::id())
}

/// The test process a project or image name belongs to.
fn owner_pid(name: &str) -> Option<u32> {
    let rest = name.strip_prefix("ptest").or_else(|| name.strip_prefix("perimeter-test:"))?;
    rest.split('x').next()?.parse().ok()
}

fn alive(pid: u32) -> bool {
    Path::new(&format!("/proc/{pid}")).exists()
}

/// Removes the containers, networks and images of test processes that are gone.
pub fn reap_leftovers() {
    let lines = |args: &[&str]| -> Vec<String> {
        docker(args, Duration::from_secs(60)).stdout.lines().map(str::to_string).collect()
    };
    let dead = |name: &str| owner_pid(name).is_some_and(|pid| pid != std::process::id() && !alive(pid));
    let label = "{{.Label \"com.docker.compose.project\"}}";
    let mut projects: Vec<String> =
        lines(&["ps", "-a", "--filter", "label=com.docker.compose.project", "--format", label]);
    projects.extend(lines(&[
        "network",
        "ls",
        "--filter",
        "label=com.docker.compose.project",
        "--format",
        label,
    ]));
    projects.sort();
    projects.dedup();
    for project in projects.iter().filter(|p| dead(p)) {
        eprintln!("removing what a dead test process left: compose project {project}");
        remove_project(project);
    }
    for image in lines(&["images", "perimeter-test", "--format", "{{.Repository}}:{{.Tag}}"]) {
        if dead(&image) {
            eprintln!("removing what a dead test process left: image {image}");
            let _ = docker(&["rmi", "--force", &image], Duration::from_secs(60));
        }
    }
}

/// Removes every container (paused ones too), network and volume of compose project `project`.
pub fn remove_project(project: &str) {
    let filter = format!("label=com.docker.compose.project={project}");
    let ids = |args: &[&str]| -> Vec<String> {
        docker(args, Duration::from_secs(60)).stdout.split_whitespace().map(str::to_string).collect()
    };
    let containers = ids(&["ps", "-aq", "--filter", &filter]);
    if !containers.is_empty() {
        // A paused container is unpaused first: not every engine removes one.
        let paused = ids(&["ps", "-q", "--filter", &filter, "--filter", "status=paused"]);
        if !paused.is_empty() {
            let mut a = vec!["unpause"];
            a.extend(paused.iter().map(String::as_str));
            let _ = docker(&a, Duration::from_secs(60));
        }
        let mut a = vec!["rm", "--force", "--volumes"];
        a.extend(containers.iter().map(String::as_str));
        let _ = docker(&a, Duration::from_secs(120));
    }
    for network in ids(&["network", "ls", "-q", "--filter", &filter]) {
        let _ = docker(&["network", "rm", &network], Duration::from_secs(60));
    }
    for volume in ids(&["volume", "ls", "-q", "--filter", &filter]) {
        let _ = docker(&["volume", "rm", "--force", &volume], Duration::from_secs(60));
    }
}
