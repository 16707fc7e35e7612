//! Running a deployment file's `perimeter` command on this host: the container paths it
//! names are mapped to the files a deployment mounts there (made here by the deployment's own
//! scripts, exactly as `docs/deploy.md` says), and only the network is replaced: a router
//! listens on a free local port, a client is pointed at a port where nothing listens.

use std::path::{Path, PathBuf};
use std::time::Duration;

use crate::kit::secured::run_script;
use crate::kit::{bin, free_udp_and_tcp_port, repo_root, Proc, TempDir};

/// The agents the Kubernetes StatefulSet's pods are, besides the paper's d1..d9.
const POD_AGENTS: &str =
    "perimeter-agent-0 perimeter-agent-1 perimeter-agent-2 perimeter-agent-3 perimeter-agent-4";

/// What `deploy/secrets/` holds after the documented commands: the PKI and credentials, the
/// router's configuration for the paths of a container, and every user's client file.
pub struct Secrets {
    pub dir: PathBuf,
    _tmp: TempDir,
}

impl Secrets {
    pub fn new(tag: &str) -> Secrets {
        let tmp = TempDir::new(tag);
        let dir = tmp.join("secrets");
        let d = dir.to_string_lossy().into_owned();
        let agents = format!("d1 d2 d3 d4 d5 d6 d7 d8 d9 {POD_AGENTS}");
        run_script("deploy/certs/make-dev-certs.sh", &["-o", &d, "--fleet", "--agents", &agents]);
        let router = format!("{d}/router.json5");
        run_script(
            "deploy/zenoh/make-router-config.sh",
            &["--certs", &d, "--path-prefix", "/etc/perimeter/certs", "-o", &router],
        );
        run_script("deploy/zenoh/make-client-configs.sh", &["--certs", &d, "--out", &format!("{d}/zenoh")]);
        Secrets { dir, _tmp: tmp }
    }

    pub fn users(&self) -> Vec<String> {
        let text = std::fs::read_to_string(self.dir.join("credentials.txt")).expect("credentials.txt");
        text.lines().filter_map(|l| l.split_once(':').map(|(u, _)| u.to_string())).collect()
    }

    pub fn client_file(&self, user: &str) -> PathBuf {
        self.dir.join("zenoh").join(format!("client-{user}.json5"))
    }

    /// The directory a Kubernetes Secret of `docs/deploy.md` mounts as.
    pub fn kubernetes_secret(&self, name: &str) -> PathBuf {
        match name {
            "perimeter-router" | "perimeter-ca" => self.dir.clone(),
            "perimeter-clients" => self.dir.join("zenoh"),
            other => panic!("docs/deploy.md makes no Secret {other}"),
        }
    }

    /// What the agents' init container leaves in the pod's memory volume: its own client file.
    pub fn own_credentials_dir(&self, pod: &str) -> TempDir {
        let dir = TempDir::new("own-credentials");
        std::fs::copy(self.client_file(pod), dir.join("client.json5")).expect("the pod has credentials");
        dir
    }
}

/// A file or directory a deployment puts at `target` inside the container (or host).
pub struct Mount {
    target: String,
    host: PathBuf,
    /// The temp dir that holds `host`, when the mount made one.
    _made: Option<TempDir>,
}

impl Mount {
    pub fn new(target: &str, host: PathBuf) -> Mount {
        Mount { target: target.trim_end_matches('/').to_string(), host, _made: None }
    }

    /// A mount of the temp dir `dir`, which lives as long as the mount.
    pub fn of_temp_dir(target: &str, dir: TempDir) -> Mount {
        let host = dir.path().to_path_buf();
        Mount { _made: Some(dir), ..Mount::new(target, host) }
    }
}

/// The host file behind container path `path`: the most specific mount, else what the image
/// itself carries (deploy/Dockerfile copies scenarios/ and the role templates).
fn resolve(path: &str, mounts: &[Mount]) -> Option<PathBuf> {
    let baked = [
        Mount::new("/etc/perimeter/scenarios", repo_root().join("scenarios")),
        Mount::new("/etc/perimeter/zenoh", repo_root().join("deploy/zenoh")),
    ];
    let mut best: Option<(&Mount, usize)> = None;
    for (m, rank) in mounts.iter().map(|m| (m, 1)).chain(baked.iter().map(|m| (m, 0))) {
        let matches = path == m.target || path.starts_with(&format!("{}/", m.target));
        let better = best.is_none_or(|(b, r)| (m.target.len(), rank) > (b.target.len(), r));
        if matches && better {
            best = Some((m, rank));
        }
    }
    let (m, _) = best?;
    let rest = path[m.target.len()..].trim_start_matches('/');
    let host = if rest.is_empty() { m.host.clone() } else { m.host.join(rest) };
    host.exists().then_some(host)
}

/// Runs `perimeter ARGS` as the deployment file would (paths mapped through `mounts`, with
/// `env`) and checks that it gets as far as the network: a router comes up, a client fails
/// only to open its Zenoh session.
pub fn expect_runs(
    what: &str,
    args: &[String],
    mounts: &[Mount],
    env: &[(String, String)],
    secrets: &Secrets,
) {
    let mut a: Vec<String> = args
        .iter()
        .map(|arg| {
            if arg.starts_with("/etc/") || arg.starts_with("/run/") {
                let host = resolve(arg, mounts)
                    .unwrap_or_else(|| panic!("{what}: {arg} is neither mounted nor in the image"));
                host.to_string_lossy().into_owned()
            } else {
                arg.clone()
            }
        })
        .collect();
    let subcommand = a.first().cloned().unwrap_or_else(|| panic!("{what}: no command"));
    let file = |name: &str| format!("{:?}", path_string(&secrets.dir.join(name)));
    if subcommand == "router" {
        // The container's paths inside router.json5, pointed at the same files here.
        for (key, name) in [
            ("transport/link/tls/root_ca_certificate", "ca.pem"),
            ("transport/link/tls/listen_certificate", "router.pem"),
            ("transport/link/tls/listen_private_key", "router.key"),
            ("transport/auth/usrpwd/dictionary_file", "credentials.txt"),
        ] {
            a.extend(["--cfg".into(), format!("{key}:{}", file(name))]);
        }
        a.extend(["--listen".into(), format!("quic/127.0.0.1:{}", free_udp_and_tcp_port())]);
    } else {
        a.extend(["--connect".into(), format!("quic/127.0.0.1:{}", free_udp_and_tcp_port())]);
        a.extend(["--cfg".into(), format!("transport/link/tls/root_ca_certificate:{}", file("ca.pem"))]);
    }
    let env: Vec<(&str, Option<&str>)> = env.iter().map(|(k, v)| (k.as_str(), Some(v.as_str()))).collect();
    let mut p = Proc::spawn_env(what, bin(), &a, &env);
    if subcommand == "router" {
        p.wait_line(Duration::from_secs(30), |l| l.contains("up, listening"));
        return;
    }
    let (code, _) = p.wait_exit(Duration::from_secs(60));
    let stderr = p.stderr_tail();
    let last = stderr.lines().last().unwrap_or_default();
    assert_eq!(
        code,
        Some(1),
        "{what}: `perimeter {}` should fail only for want of a router:\n{stderr}",
        args.join(" ")
    );
    assert!(
        last.starts_with("error: cannot open a Zenoh session"),
        "{what}: `perimeter {}` failed before the network:\n{stderr}",
        args.join(" ")
    );
}

fn path_string(p: &Path) -> String {
    p.to_string_lossy().into_owned()
}
