//! Routers: the stock `zenohd` and `perimeter router`.

use std::path::Path;
use std::time::Duration;

use super::net::{free_port, wait_port};
use super::{bin, Proc};

/// Which router a test runs against.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RouterKind {
    /// The stock `zenohd` 1.10.2 (installed by `.ci/run`).
    Zenohd,
    /// `perimeter router`.
    Perimeter,
}

impl RouterKind {
    /// Starts a router of this kind with `args` (its listeners, configuration and so on), behind
    /// `wrap` (see [`Proc::spawn_wrapped`]). It does not wait for the router to listen.
    pub fn spawn(self, args: &[String], wrap: &[String]) -> Proc {
        match self {
            RouterKind::Zenohd => Proc::spawn_wrapped("zenohd", &zenohd_path(), args, wrap),
            RouterKind::Perimeter => {
                let full: Vec<String> = std::iter::once("router".to_string()).chain(args.to_vec()).collect();
                // A router chooses its own threads (`src/net/threads.rs`), whatever layout the
                // process starting it runs (the distributed bench's is one worker).
                Proc::start("router", bin(), &full, &[("ZENOH_RUNTIME", None)], wrap)
            }
        }
    }
}

/// A running router on 127.0.0.1 and the endpoint clients connect to.
pub struct Router {
    pub proc: Proc,
    pub endpoint: String,
    pub port: u16,
}

impl Router {
    /// A router of `kind` on a free port, multicast scouting off, once it accepts connections.
    pub fn start(kind: RouterKind) -> Router {
        Router::start_on(kind, free_port())
    }

    /// The same on `port` (a restarted router takes its predecessor's).
    pub fn start_on(kind: RouterKind, port: u16) -> Router {
        Router::start_with(kind, port, &[])
    }

    /// The same on `port`, with `extra` flags (`--connect` to another router, for a mesh).
    pub fn start_with(kind: RouterKind, port: u16, extra: &[String]) -> Router {
        let endpoint = format!("tcp/127.0.0.1:{port}");
        let mut args = vec!["--listen".to_string(), endpoint.clone(), "--no-multicast-scouting".to_string()];
        args.extend_from_slice(extra);
        let proc = kind.spawn(&args, &[]);
        wait_port(port, Duration::from_secs(20));
        Router { proc, endpoint, port }
    }
}

/// Where `zenohd` is: `$ZENOHD`, then `PATH`, then `~/.cargo/bin`. A test that needs it fails
/// with this message when it is missing; it never passes silently.
pub fn zenohd_path() -> String {
    if let Ok(p) = std::env::var("ZENOHD") {
        return p;
    }
    let candidates = std::env::var("PATH")
        .unwrap_or_default()
        .split(':')
        .map(|d| Path::new(d).join("zenohd"))
        .chain(std::env::var("HOME").ok().map(|h| Path::new(&h).join(".cargo/bin/zenohd")))
        .collect::<Vec<_>>();
    candidates.into_iter().find(|p| p.is_file()).map(|p| p.to_string_lossy().into_owned()).expect(
        "zenohd 1.10.2 is not installed: run `cargo install zenohd --version 1.10.2 --locked` (.ci/run does)",
    )
}
