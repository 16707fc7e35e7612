//! A real browser for the tests: headless Chromium driven over the DevTools protocol (CDP).
//!
//! Why CDP and not `--dump-dom`: a page with an event stream open never finishes loading, so
//! `--dump-dom` returns before any update arrives, and `--virtual-time-budget` never returns.
//! Over CDP a test opens the page, awaits DOM states on the page's own update events (a promise
//! with a deadline, evaluated in the page), and takes screenshots.
//!
//! One WebSocket to the browser; each page is a target attached in flat mode, so its commands
//! carry a `sessionId` on the same socket. A test that needs Chromium and cannot find it fails,
//! naming the package to install.

use std::net::TcpStream;
use std::path::Path;
use std::time::{Duration, Instant};

use base64::Engine;
use serde_json::{json, Value};
use tungstenite::{Message, WebSocket};

use super::poll::{poll, try_poll};
use super::{Proc, TempDir};

/// How long one DevTools command may take (beyond the wait it asks the page for).
const CALL_TIMEOUT: Duration = Duration::from_secs(30);
/// How long the browser may take to close.
const CLOSE_TIMEOUT: Duration = Duration::from_secs(10);
/// The browser window, and so the screenshots, in CSS pixels.
const WIDTH: u32 = 1400;
const HEIGHT: u32 = 860;

/// The Chromium to run: `$CHROMIUM`, else the first of Debian's names on `PATH`. Missing, the
/// test fails with what to install (`.ci/run` installs it).
pub fn chromium_path() -> String {
    if let Ok(path) = std::env::var("CHROMIUM") {
        return path;
    }
    let names = ["chromium-headless-shell", "chromium", "chromium-browser", "chrome-headless-shell"];
    let dirs: Vec<String> =
        std::env::var("PATH").unwrap_or_default().split(':').map(str::to_string).collect();
    let found =
        names.iter().flat_map(|n| dirs.iter().map(move |d| Path::new(d).join(n))).find(|p| p.is_file());
    found.map(|p| p.to_string_lossy().into_owned()).unwrap_or_else(|| {
        panic!(
            "no Chromium found (looked for {names:?} on PATH, and $CHROMIUM): install Debian's \
             `apt-get install -y chromium-headless-shell` (.ci/run does)"
        )
    })
}

/// A headless Chromium and the DevTools socket to it; killed on drop.
pub struct Browser {
    socket: WebSocket<TcpStream>,
    next_id: u64,
    proc: Proc,
    profile: TempDir,
}

impl Drop for Browser {
    /// Closes the browser and waits for it: Debian's `chromium` is a shell script that does not
    /// exec, so killing the [`Proc`] alone would leave the browser running. Whatever of it is
    /// still there after [`CLOSE_TIMEOUT`] is killed by its process id.
    fn drop(&mut self) {
        let request = json!({ "id": 0, "method": "Browser.close" }).to_string();
        let _ = self.socket.send(Message::text(request));
        let profile = self.profile.path().display().to_string();
        let gone = try_poll("Chromium to close", CLOSE_TIMEOUT, Duration::from_millis(50), || {
            let left = processes_with_arg(&profile);
            if left.is_empty() {
                Ok(())
            } else {
                Err(left)
            }
        });
        if let Err(timeout) = gone {
            for pid in timeout.last {
                let _ = std::process::Command::new("kill").args(["-KILL", &pid.to_string()]).status();
            }
        }
    }
}

/// The processes whose command line contains `needle` (this browser's profile directory).
fn processes_with_arg(needle: &str) -> Vec<u32> {
    let Ok(entries) = std::fs::read_dir("/proc") else { return Vec::new() };
    entries
        .filter_map(|e| e.ok()?.file_name().to_str()?.parse::<u32>().ok())
        .filter(|pid| {
            std::fs::read(format!("/proc/{pid}/cmdline"))
                .is_ok_and(|cmd| String::from_utf8_lossy(&cmd).contains(needle))
        })
        .collect()
}

/// A page (a target) of the browser.
pub struct Page {
    session: String,
}

impl Browser {
    /// Starts Chromium with a fresh profile and connects to its DevTools endpoint, which it
    /// prints on stderr (`--remote-debugging-port=0` picks a free port).
    pub fn start() -> Browser {
        let profile = TempDir::new("chromium");
        let args: Vec<String> = [
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--no-first-run",
            "--mute-audio",
            "--hide-scrollbars",
            "--disable-background-timer-throttling",
            "--disable-renderer-backgrounding",
            "--disable-backgrounding-occluded-windows",
            "--remote-debugging-address=127.0.0.1",
            "--remote-debugging-port=0",
            &format!("--window-size={WIDTH},{HEIGHT}"),
            &format!("--user-data-dir={}", profile.path().display()),
            "about:blank",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        let mut proc = Proc::spawn("chromium", &chromium_path(), &args);
        let url =
            poll("Chromium's DevTools endpoint", Duration::from_secs(60), Duration::from_millis(20), || {
                assert!(proc.is_running(), "Chromium exited: {}", proc.stderr_tail());
                devtools_url(&proc.stderr_text()).ok_or_else(|| proc.stderr_seen())
            });
        let socket = connect(&url);
        Browser { socket, next_id: 0, proc, profile }
    }

    /// Opens `url` in a new page. The page is created blank and then navigated: `Page.navigate`
    /// answers once the new document is committed, so what is evaluated next runs in it.
    pub fn open(&mut self, url: &str) -> Page {
        let blank = json!({ "url": "about:blank", "width": WIDTH, "height": HEIGHT });
        let target = self.call(None, "Target.createTarget", blank, Duration::ZERO);
        let target_id =
            target["targetId"].as_str().expect("Target.createTarget gives a targetId").to_string();
        let attach = json!({ "targetId": target_id, "flatten": true });
        let attached = self.call(None, "Target.attachToTarget", attach, Duration::ZERO);
        let session =
            attached["sessionId"].as_str().expect("Target.attachToTarget gives a sessionId").to_string();
        let navigated = self.call(Some(&session), "Page.navigate", json!({ "url": url }), Duration::ZERO);
        assert!(navigated.get("errorText").is_none(), "cannot open {url}: {navigated}");
        Page { session }
    }

    /// The value of `expression` in `page` (awaited if it is a promise); a thrown error fails
    /// the test with its message.
    pub fn evaluate(&mut self, page: &Page, expression: &str) -> Value {
        self.evaluate_awaiting(page, expression, Duration::ZERO)
    }

    /// [`Browser::evaluate`] of a promise that may take `wait` to settle.
    fn evaluate_awaiting(&mut self, page: &Page, expression: &str, wait: Duration) -> Value {
        let params = json!({ "expression": expression, "awaitPromise": true, "returnByValue": true });
        let reply = self.call(Some(&page.session), "Runtime.evaluate", params, wait);
        if let Some(exception) = reply.get("exceptionDetails") {
            let text = exception["exception"]["description"].as_str().or(exception["text"].as_str());
            panic!("{}", text.unwrap_or("the page threw"));
        }
        reply["result"]["value"].clone()
    }

    /// Waits until `condition` (a JavaScript expression) is truthy in `page`, checked now and at
    /// each of the page's `event`s, for at most `timeout`; its value. Past the deadline the test
    /// fails with `what` and the value of `seen` (an expression describing the page).
    pub fn wait_for(
        &mut self,
        page: &Page,
        what: &str,
        event: &str,
        condition: &str,
        seen: &str,
        timeout: Duration,
    ) -> Value {
        let ms = timeout.as_millis();
        let script = format!(
            r#"new Promise((resolve, reject) => {{
                 const probe = () => {{ try {{ return ({condition}); }} catch (e) {{ return null; }} }};
                 const now = probe();
                 if (now) {{ resolve(now); return; }}
                 const check = () => {{
                   const v = probe();
                   if (v) {{ clearTimeout(deadline); document.removeEventListener({event:?}, check); resolve(v); }}
                 }};
                 const deadline = setTimeout(() => {{
                   document.removeEventListener({event:?}, check);
                   let last; try {{ last = JSON.stringify({seen}); }} catch (e) {{ last = String(e); }}
                   reject(new Error("timed out after {ms} ms waiting for " + {what:?} + "; last seen: " + last));
                 }}, {ms});
                 document.addEventListener({event:?}, check);
               }})"#
        );
        self.evaluate_awaiting(page, &script, timeout)
    }

    /// A PNG of what `page` shows.
    pub fn screenshot(&mut self, page: &Page) -> Vec<u8> {
        let shot = self.call(
            Some(&page.session),
            "Page.captureScreenshot",
            json!({ "format": "png" }),
            Duration::ZERO,
        );
        let data = shot["data"].as_str().expect("Page.captureScreenshot gives data");
        base64::engine::general_purpose::STANDARD.decode(data).expect("the screenshot is base64")
    }

    /// Sends one DevTools command and returns its result, skipping the events that arrive in
    /// between. An error reply, a closed socket or no reply within [`CALL_TIMEOUT`] (plus the
    /// `wait` the command asks the page for) fails the test.
    fn call(&mut self, session: Option<&str>, method: &str, params: Value, wait: Duration) -> Value {
        self.next_id += 1;
        let id = self.next_id;
        let mut request = json!({ "id": id, "method": method, "params": params });
        if let Some(session) = session {
            request["sessionId"] = json!(session);
        }
        self.socket
            .send(Message::text(request.to_string()))
            .unwrap_or_else(|e| panic!("sending {method}: {e}"));
        let deadline = Instant::now() + CALL_TIMEOUT + wait;
        loop {
            assert!(Instant::now() < deadline, "no reply to {method} in time; {}", self.proc.stderr_tail());
            let text = match self.socket.read() {
                Ok(Message::Text(text)) => text,
                Ok(_) => continue,
                Err(tungstenite::Error::Io(e))
                    if matches!(e.kind(), std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut) =>
                {
                    continue
                }
                Err(e) => panic!("the DevTools socket failed during {method}: {e}"),
            };
            let reply: Value = serde_json::from_str(text.as_str()).expect("DevTools speaks JSON");
            if reply["id"] != id {
                continue;
            }
            if let Some(error) = reply.get("error") {
                panic!("{method} failed: {error}");
            }
            return reply["result"].clone();
        }
    }
}

/// The `ws://` URL of the `DevTools listening on ws://...` line of Chromium's stderr.
fn devtools_url(stderr: &str) -> Option<String> {
    let line = stderr.lines().find(|l| l.contains("DevTools listening on ws://"))?;
    line.split_whitespace().find(|w| w.starts_with("ws://")).map(str::to_string)
}

/// Connects to a DevTools WebSocket, with a short read timeout so that every read can be
/// checked against a deadline.
fn connect(url: &str) -> WebSocket<TcpStream> {
    let address = url.trim_start_matches("ws://").split('/').next().expect("ws://HOST:PORT/...");
    let stream = TcpStream::connect(address).unwrap_or_else(|e| panic!("connecting to {url}: {e}"));
    stream.set_read_timeout(Some(Duration::from_millis(200))).expect("a read timeout can be set");
    let (socket, _) =
        tungstenite::client(url, stream).unwrap_or_else(|e| panic!("the DevTools handshake at {url}: {e}"));
    socket
}
