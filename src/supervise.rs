//! Child processes that never outlive their parent: used by `perimeter demo` to run a router,
//! a coordinator, one agent per defender and the sim bridge as separate OS processes.
//!
//! Each child is started with `PR_SET_PDEATHSIG = SIGKILL`, so the kernel kills it if this
//! process dies for any reason, even `SIGKILL`; and [`Supervisor::stop_all`] stops the rest
//! politely first (SIGTERM, a grace period, then SIGKILL).

use std::path::Path;
use std::process::Stdio;
use std::time::Duration;

use anyhow::{anyhow, Context};
use tokio::process::{Child, Command};

/// A named child process.
pub struct Supervised {
    pub name: String,
    pub child: Child,
}

/// The children of one run, stopped together.
#[derive(Default)]
pub struct Supervisor {
    children: Vec<Supervised>,
}

impl Supervisor {
    /// Starts `program args`, its stderr appended to `log_dir/{name}.log`, its stdout piped
    /// when `capture` (else into the same log).
    pub fn spawn(
        &mut self,
        name: &str,
        program: &Path,
        args: &[String],
        log_dir: &Path,
        capture: bool,
    ) -> anyhow::Result<&mut Supervised> {
        let log_path = log_dir.join(format!("{name}.log"));
        let log = std::fs::File::create(&log_path)
            .with_context(|| format!("cannot create {}", log_path.display()))?;
        let stdout = if capture { Stdio::piped() } else { Stdio::from(log.try_clone().context("log file")?) };
        let mut command = Command::new(program);
        command.args(args).stdin(Stdio::null()).stdout(stdout).stderr(log).kill_on_drop(true);
        if crate::net::threads::chosen_here() {
            // Each child chooses its own threads: a router keeps Zenoh's default ones.
            command.env_remove(crate::net::threads::ZENOH_RUNTIME_ENV);
        }
        // SAFETY: prctl(PR_SET_PDEATHSIG) is async-signal-safe and touches no memory of the
        // parent; it only asks the kernel to SIGKILL the child when the parent dies.
        unsafe {
            command.pre_exec(|| {
                if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL) != 0 {
                    return Err(std::io::Error::last_os_error());
                }
                Ok(())
            });
        }
        let child =
            command.spawn().with_context(|| format!("cannot start {name} ({})", program.display()))?;
        tracing::info!(name, pid = child.id(), "started");
        self.children.push(Supervised { name: name.to_string(), child });
        Ok(self.children.last_mut().expect("just pushed"))
    }

    /// Stops every child still running: SIGTERM, up to `grace` to exit, then SIGKILL; and
    /// reaps them all.
    pub async fn stop_all(&mut self, grace: Duration) {
        for c in &self.children {
            if let Some(pid) = c.child.id() {
                // SAFETY: sending a signal to a child we started and have not reaped.
                unsafe {
                    libc::kill(pid as libc::pid_t, libc::SIGTERM);
                }
            }
        }
        let deadline = tokio::time::Instant::now() + grace;
        for c in &mut self.children {
            match tokio::time::timeout_at(deadline, c.child.wait()).await {
                Ok(Ok(status)) => tracing::debug!(name = c.name, %status, "stopped"),
                _ => {
                    tracing::warn!(name = c.name, "did not stop in time; killing");
                    let _ = c.child.kill().await;
                }
            }
        }
        self.children.clear();
    }
}

/// Waits until something accepts TCP connections on `addr`, up to `timeout`.
pub async fn wait_for_port(addr: std::net::SocketAddr, timeout: Duration) -> anyhow::Result<()> {
    let deadline = tokio::time::Instant::now() + timeout;
    loop {
        if tokio::net::TcpStream::connect(addr).await.is_ok() {
            return Ok(());
        }
        if tokio::time::Instant::now() >= deadline {
            return Err(anyhow!("nothing listens on {addr} after {timeout:?}"));
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}
