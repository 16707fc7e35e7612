//! Child processes that are always killed, and commands run to their end.

use std::io::{BufRead, BufReader};
use std::os::unix::process::CommandExt;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError};
use std::time::{Duration, Instant};

use serde_json::Value;

use super::logs::{line_with, tail};
use super::poll::{poll, try_poll, Text};
use super::{bin, TempDir};

/// How many lines of a process's stderr a failure message shows.
const TAIL_LINES: usize = 30;

/// A child process, killed (SIGKILL) and reaped on drop. Its stdout lines arrive on a channel;
/// its stderr is kept in a file (removed with the `Proc`) for the test and its failure messages.
/// It logs at `info` unless the test's environment or the caller sets `RUST_LOG`.
pub struct Proc {
    pub name: String,
    child: Child,
    lines: Receiver<String>,
    stderr_path: PathBuf,
    seen: Vec<String>,
    _logs: TempDir,
}

impl Proc {
    /// Starts `program args`.
    pub fn spawn(name: &str, program: &str, args: &[String]) -> Proc {
        Self::start(name, program, args, &[], &[])
    }

    /// Starts `program args` with the environment changed by `env`: `Some` sets a variable,
    /// `None` removes it.
    pub fn spawn_env(name: &str, program: &str, args: &[String], env: &[(&str, Option<&str>)]) -> Proc {
        Self::start(name, program, args, env, &[])
    }

    /// Starts `program args` behind `wrap` (e.g. `ip netns exec NS`, which execs it, so that the
    /// `Proc` is the program itself); with an empty `wrap`, as [`Proc::spawn`].
    pub fn spawn_wrapped(name: &str, program: &str, args: &[String], wrap: &[String]) -> Proc {
        Self::start(name, program, args, &[], wrap)
    }

    /// Starts `program args` behind `wrap` ([`Proc::spawn_wrapped`]) with the environment
    /// changed by `env` ([`Proc::spawn_env`]).
    pub fn start(
        name: &str,
        program: &str,
        args: &[String],
        env: &[(&str, Option<&str>)],
        wrap: &[String],
    ) -> Proc {
        let logs = TempDir::new("stderr");
        let stderr_path = logs.join(format!("{name}.log"));
        let stderr = std::fs::File::create(&stderr_path).expect("stderr file is creatable");
        let mut cmd = match wrap.split_first() {
            None => Command::new(program),
            Some((first, rest)) => {
                let mut cmd = Command::new(first);
                cmd.args(rest).arg(program);
                cmd
            }
        };
        cmd.args(args).stdin(Stdio::null()).stdout(Stdio::piped()).stderr(stderr);
        if std::env::var_os("RUST_LOG").is_none() {
            cmd.env("RUST_LOG", "info");
        }
        for (key, value) in env {
            match value {
                Some(value) => cmd.env(key, value),
                None => cmd.env_remove(key),
            };
        }
        // The kernel kills the child if the test process dies without dropping it (an abort,
        // a SIGKILL): a fleet left running would load the machine for every later test.
        // SAFETY: prctl(PR_SET_PDEATHSIG) is async-signal-safe and touches no memory of the
        // parent. Every Proc is spawned by the test's own thread, which outlives it.
        unsafe {
            cmd.pre_exec(|| {
                if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL) != 0 {
                    return Err(std::io::Error::last_os_error());
                }
                Ok(())
            });
        }
        let mut child = cmd.spawn().unwrap_or_else(|e| panic!("cannot start {program}: {e}"));
        let stdout = child.stdout.take().expect("stdout is piped");
        let (tx, lines) = mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines().map_while(Result::ok) {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        Proc { name: name.to_string(), child, lines, stderr_path, seen: Vec::new(), _logs: logs }
    }

    /// Whether the process is still running.
    pub fn is_running(&mut self) -> bool {
        matches!(self.child.try_wait(), Ok(None))
    }

    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// Waits for a stdout line matching `pred`, up to `timeout`.
    pub fn wait_line(&mut self, timeout: Duration, pred: impl Fn(&str) -> bool) -> String {
        let deadline = Instant::now() + timeout;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.lines.recv_timeout(left) {
                Ok(line) => {
                    self.seen.push(line.clone());
                    if pred(&line) {
                        return line;
                    }
                }
                Err(RecvTimeoutError::Timeout) => {
                    panic!(
                        "{}: no matching line within {timeout:?}; stderr tail:\n{}",
                        self.name,
                        self.stderr_tail()
                    )
                }
                Err(RecvTimeoutError::Disconnected) => {
                    panic!(
                        "{}: exited before a matching line; stderr tail:\n{}",
                        self.name,
                        self.stderr_tail()
                    )
                }
            }
        }
    }

    /// Waits for the process to exit, up to `timeout`, and returns (status code, all stdout).
    pub fn wait_exit(&mut self, timeout: Duration) -> (Option<i32>, String) {
        let child = &mut self.child;
        let exited = try_poll(&format!("{} to exit", self.name), timeout, Duration::from_millis(10), || {
            child.try_wait().expect("try_wait works").ok_or("still running")
        });
        let status = exited.unwrap_or_else(|t| panic!("{t}; stderr tail:\n{}", self.stderr_tail()));
        let rest: Vec<String> = self.lines.iter().collect();
        self.seen.extend(rest);
        (status.code(), self.seen.join("\n"))
    }

    /// Sends a signal (by name: `KILL`, `STOP`, ...) to the process.
    pub fn signal(&self, signal: &str) {
        let status = Command::new("kill")
            .args([format!("-{signal}"), self.child.id().to_string()])
            .status()
            .expect("kill runs");
        assert!(status.success(), "kill -{signal} {} failed", self.child.id());
    }

    /// Waits up to `timeout` for a line of the process's log (its stderr) that has every one of
    /// `needles` (a `key=value` needle as a whole field, other text anywhere: see
    /// [`has_all`](super::logs::has_all)); that line.
    pub fn wait_log(&self, needles: &[&str], timeout: Duration) -> String {
        self.wait_log_after(0, needles, timeout)
    }

    /// [`Proc::wait_log`] for a line after the first `from` bytes of the log (its length at an
    /// earlier moment, from [`Proc::stderr_text`]): what the process logged before does not count.
    pub fn wait_log_after(&self, from: usize, needles: &[&str], timeout: Duration) -> String {
        let what = format!("{}: a log line with {needles:?}", self.name);
        poll(&what, timeout, Duration::from_millis(20), || {
            let log = self.stderr_text();
            let new = log.get(from..).unwrap_or_default();
            line_with(new, needles).map(str::to_string).ok_or_else(|| Text(tail(new, TAIL_LINES)))
        })
    }

    /// Everything the process wrote on stderr so far.
    pub fn stderr_text(&self) -> String {
        std::fs::read_to_string(&self.stderr_path).unwrap_or_default()
    }

    /// The last lines of [`Proc::stderr_text`].
    pub fn stderr_tail(&self) -> String {
        tail(&self.stderr_text(), TAIL_LINES)
    }

    /// The stderr tail as a [`Text`], for a timeout's message.
    pub fn stderr_seen(&self) -> Text {
        Text(format!("{}'s stderr tail:\n{}", self.name, self.stderr_tail()))
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// What a command run to its end gave.
pub struct Output {
    /// The exit status; `None` when a signal ended it.
    pub code: Option<i32>,
    pub stdout: String,
    pub stderr: String,
}

impl Output {
    pub fn success(&self) -> bool {
        self.code == Some(0)
    }

    /// The last lines of stderr, for failure messages.
    pub fn stderr_tail(&self) -> String {
        tail(&self.stderr, TAIL_LINES)
    }

    /// Stdout as JSON, whatever the exit status (a report that also says "no" by its status,
    /// as `perimeter plan`'s exit 3).
    pub fn stdout_json(&self) -> Value {
        serde_json::from_str(&self.stdout)
            .unwrap_or_else(|e| panic!("stdout is not JSON ({e}): {}", self.stdout))
    }

    /// Stdout as JSON, once `what` exited 0; panics with its stderr otherwise.
    pub fn json(&self, what: &str) -> Value {
        assert!(self.success(), "{what} failed (exit {:?}): {}", self.code, self.stderr_tail());
        serde_json::from_str(&self.stdout)
            .unwrap_or_else(|e| panic!("{what} printed no JSON ({e}): {}", self.stdout))
    }
}

/// Checks a refused command line or input: exit 1, one line on stderr starting with `error: `
/// and containing every one of `parts`, nothing on stdout, no panic. `case` names the input in
/// the failure messages.
pub fn assert_refused(case: &str, output: &Output, parts: &[&str]) {
    let stderr = &output.stderr;
    assert_eq!(output.code, Some(1), "{case}: exit status {:?}, stderr {stderr}", output.code);
    assert!(!stderr.contains("panicked"), "{case}: panicked: {stderr}");
    assert_eq!(stderr.trim_end().lines().count(), 1, "{case}: stderr is not one line: {stderr}");
    assert!(stderr.starts_with("error: "), "{case}: {stderr}");
    for part in parts {
        assert!(stderr.contains(part), "{case}: expected {part:?} in {stderr}");
    }
    assert!(output.stdout.is_empty(), "{case}: printed a report: {}", output.stdout);
}

/// Runs `program args` (its environment changed by `env`, as [`Proc::spawn_env`]) to its end,
/// within `timeout`: past it, the process is killed and the test panics.
pub fn run_program(
    program: &str,
    args: &[String],
    env: &[(&str, Option<&str>)],
    timeout: Duration,
) -> Output {
    let name = std::path::Path::new(program).file_name().map_or(program.into(), |n| n.to_string_lossy());
    let mut p = Proc::spawn_env(&name, program, args, env);
    let (code, stdout) = p.wait_exit(timeout);
    Output { code, stdout, stderr: p.stderr_text() }
}

/// `perimeter ARGS` to its end within `timeout`, logging as every [`Proc`] does.
pub fn run(args: &[String], timeout: Duration) -> Output {
    run_program(bin(), args, &[], timeout)
}

/// `perimeter plan PATH [--json]`, as [`cli`] runs it.
pub fn plan(path: &std::path::Path, json: bool) -> Output {
    let path = path.to_string_lossy();
    cli(&[&["plan", path.as_ref()][..], if json { &["--json"] } else { &[] }].concat())
}

/// `perimeter ARGS` as a user types it: at the binary's own log level (`RUST_LOG` removed), so
/// that stderr holds only warnings and errors. It must end within five minutes.
pub fn cli(args: &[&str]) -> Output {
    let args: Vec<String> = args.iter().map(|s| s.to_string()).collect();
    run_program(bin(), &args, &[("RUST_LOG", None)], Duration::from_secs(300))
}

/// Whether `program args` runs and exits 0 (a tool that may be missing: `docker compose`,
/// `kubectl`).
pub fn tool_works(program: &str, args: &[&str]) -> bool {
    Command::new(program).args(args).output().is_ok_and(|o| o.status.success())
}
