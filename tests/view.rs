//! `perimeter view` in a real browser: a fleet of nine agents in a real-time run, the view
//! started mid-run, and headless Chromium driven over the DevTools protocol reading the page's
//! data attributes: nine defenders, an intruder that moves, an agent killed whose guard bar
//! turns dead and whose stretch is alarmed. `/state.json` is read with a plain HTTP GET, and the
//! page's screenshots are kept in the test's output (`$CARGO_TARGET_TMPDIR/view/`).
//!
//! Also: the loop's latency with the view and a client of its event stream against the same
//! fleet without them (as tests/watchers.rs measures other watchers).

mod kit;

use std::io::{BufRead, Read, Write};
use std::net::TcpStream;
use std::path::PathBuf;
use std::sync::Mutex;
use std::time::Duration;

use kit::browser::{Browser, Page};
use kit::*;
use serde_json::Value;

/// One fleet at a time: each runs in real time on the same cores.
static ONE_FLEET: Mutex<()> = Mutex::new(());

/// How much slower the loop may be with the view than without (p99 of sample to all commands).
const LATENCY_RATIO: f64 = 2.0;

/// The page's own event after each snapshot it draws.
const UPDATE: &str = "perimeter:update";

/// What the page shows, for the messages of a wait that timed out.
const SEEN: &str = r#"({
  defenders: [...document.querySelectorAll('[data-defender]')].map(e => e.dataset.defender + ':' + e.dataset.alive),
  sides: document.querySelectorAll('[data-side]:not([data-alarm])').length,
  alarms: [...document.querySelectorAll('[data-alarm]')].map(e => e.dataset.side + ':' + e.dataset.alarm),
  intruder: [...document.querySelectorAll('[data-intruder]')].map(e => [e.dataset.x, e.dataset.y]),
  updates: window.perimeterUpdates })"#;

/// `perimeter view SCENARIO --http 127.0.0.1:0` against `endpoint`, and the URL it serves.
fn start_view(endpoint: &str) -> (Proc, String) {
    let mut a = args(&["view", &scenario("paper.toml").to_string_lossy(), "--http", "127.0.0.1:0"]);
    a.extend(client_flags(endpoint));
    let mut view = Proc::spawn("view", bin(), &a);
    let line = view.wait_line(Duration::from_secs(30), |l| l.starts_with("view: http://"));
    let url = line.trim_start_matches("view: ").trim().to_string();
    (view, url)
}

/// `perimeter sim` on the paper scenario in real time for `seconds`, started (not awaited).
fn start_sim(endpoint: &str, seconds: u32) -> Proc {
    let mut a = args(&["sim", &scenario("paper.toml").to_string_lossy(), "--duration", &seconds.to_string()]);
    a.extend(args(&["--json"]));
    a.extend(client_flags(endpoint));
    Proc::spawn("sim", bin(), &a)
}

/// A plain HTTP/1.1 GET of `path` on the server of `url`: (status code, body).
fn http_get(url: &str, path: &str) -> (u16, String) {
    let host = url.trim_start_matches("http://").trim_end_matches('/');
    let mut stream = TcpStream::connect(host).unwrap_or_else(|e| panic!("connecting to {host}: {e}"));
    stream.set_read_timeout(Some(Duration::from_secs(10))).expect("a read timeout can be set");
    write!(stream, "GET {path} HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\n\r\n")
        .expect("the request is sent");
    let mut response = String::new();
    stream.read_to_string(&mut response).unwrap_or_else(|e| panic!("reading GET {path}: {e}"));
    let (head, body) = response.split_once("\r\n\r\n").unwrap_or_else(|| panic!("no HTTP head: {response}"));
    let code = head.split_whitespace().nth(1).and_then(|c| c.parse().ok());
    (code.unwrap_or_else(|| panic!("no status code: {head}")), body.to_string())
}

/// The lines of `/events` on the server of `url`, each read within 10 s.
fn event_lines(url: &str) -> std::io::Lines<std::io::BufReader<TcpStream>> {
    let host = url.trim_start_matches("http://").trim_end_matches('/');
    let mut stream = TcpStream::connect(host).unwrap_or_else(|e| panic!("connecting to {host}: {e}"));
    stream.set_read_timeout(Some(Duration::from_secs(10))).expect("a read timeout can be set");
    write!(stream, "GET /events HTTP/1.1\r\nHost: {host}\r\n\r\n").expect("the request is sent");
    std::io::BufReader::new(stream).lines()
}

/// The first server-sent event of `/events`, parsed: a client that connects gets the current
/// snapshot at once, without waiting for a change.
fn first_event(url: &str) -> Value {
    let data = event_lines(url)
        .find_map(|line| line.ok()?.strip_prefix("data: ").map(str::to_string))
        .unwrap_or_else(|| panic!("/events sent no event within 10 s"));
    serde_json::from_str(&data).unwrap_or_else(|e| panic!("an event is not JSON ({e}): {data}"))
}

/// `/state.json`, parsed.
fn state_json(url: &str) -> Value {
    let (code, body) = http_get(url, "/state.json");
    assert_eq!(code, 200, "GET /state.json: {body}");
    serde_json::from_str(&body).unwrap_or_else(|e| panic!("/state.json is not JSON ({e}): {body}"))
}

/// Where the test keeps its screenshots.
fn output_dir() -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("view");
    std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("cannot create {}: {e}", dir.display()));
    dir
}

/// Saves a screenshot of `page` as `name`, after checking it is a PNG of some substance.
fn keep_screenshot(browser: &mut Browser, page: &Page, name: &str) -> PathBuf {
    let png = browser.screenshot(page);
    assert!(
        png.starts_with(b"\x89PNG\r\n\x1a\n") && png.len() > 10_000,
        "not a real screenshot: {} bytes",
        png.len()
    );
    let path = output_dir().join(name);
    std::fs::write(&path, &png).unwrap_or_else(|e| panic!("cannot write {}: {e}", path.display()));
    eprintln!("screenshot: {}", path.display());
    path
}

/// The intruder's position as the page draws it.
fn intruder_on_page(browser: &mut Browser, page: &Page) -> Value {
    browser.evaluate(page, "(() => { const i = document.querySelector('[data-intruder]'); return i && [i.dataset.x, i.dataset.y]; })()")
}

#[test]
fn the_browser_shows_the_run_live_and_an_agent_killed() {
    let _turn = take_turn(&ONE_FLEET);
    let mut fleet = Fleet::start(RouterKind::Perimeter, &scenario("paper.toml"), &[]);
    let mut sim = start_sim(fleet.endpoint(), 90);
    wait_status(
        "the run to start",
        secs(60),
        ms(100),
        || status(fleet.endpoint()),
        |s| s["defenders"].as_array().is_some_and(|d| d.len() == 9 && d.iter().all(|d| d["h"].is_array())),
    );
    let (_view, url) = start_view(fleet.endpoint());
    let mut browser = Browser::start();
    let page = browser.open(&url);

    // A loaded machine may run a loop late (a `late` alarm, honestly raised); no stretch is
    // unguarded while every agent lives.
    let nine = "document.querySelectorAll('[data-defender][data-alive=\"true\"]').length === 9 \
        && document.querySelectorAll('[data-side]:not([data-alarm])').length === 5 \
        && document.querySelectorAll('[data-alarm=\"unguarded\"]').length === 0 \
        && document.querySelectorAll('[data-intruder]').length === 1";
    browser.wait_for(
        &page,
        "nine live defenders, five sides, nothing unguarded",
        UPDATE,
        nine,
        SEEN,
        secs(60),
    );
    let before = intruder_on_page(&mut browser, &page);
    let moved = format!(
        "(() => {{ const i = document.querySelector('[data-intruder]'); const p = [i.dataset.x, i.dataset.y]; \
           return JSON.stringify(p) !== {:?} && p; }})()",
        before.to_string()
    );
    let after = browser.wait_for(&page, "the intruder to move", UPDATE, &moved, SEEN, secs(10));
    eprintln!("intruder on the page: {before} then {after}");
    keep_screenshot(&mut browser, &page, "view-running.png");

    let state = state_json(&url);
    let defenders = state["defenders"].as_array().expect("defenders");
    assert_eq!(defenders.len(), 9, "{state}");
    for d in defenders {
        assert!(d["id"].is_string() && d["alive"] == true, "{d}");
        assert!(d["position"][0].is_f64() && d["h"][1].is_f64() && d["lease"]["epoch"].is_array(), "{d}");
    }
    assert!(state["intruders"][0]["position"][0].is_f64(), "{state}");
    assert!(state["run_time"].as_f64().is_some_and(|t| t > 0.0), "{state}");
    let unguarded = |state: &Value, side: &Value| {
        let alarms = state["alarms"].as_array().unwrap_or_else(|| panic!("an alarms array: {state}"));
        alarms.iter().any(|a| a["reason"] == "unguarded" && (side.is_null() || a["side"] == *side))
    };
    assert!(!unguarded(&state, &Value::Null), "{state}");
    let event = first_event(&url);
    assert_eq!(event["defenders"].as_array().map(Vec::len), Some(9), "the first event: {event}");
    let victim = &defenders[4];
    let (id, side) = (victim["id"].as_str().expect("an id"), victim["lease"]["side"].clone());

    fleet.agent(id).signal("KILL");
    let dead = format!(
        "document.querySelector('[data-defender=\"{id}\"][data-alive=\"false\"]') !== null \
         && document.querySelector('[data-alarm=\"unguarded\"][data-side=\"{side}\"]') !== null"
    );
    let what = format!("{id} dead and its side {side} unguarded");
    browser.wait_for(&page, &what, UPDATE, &dead, SEEN, secs(20));
    keep_screenshot(&mut browser, &page, "view-agent-killed.png");
    let state = state_json(&url);
    let victim =
        state["defenders"].as_array().and_then(|d| d.iter().find(|d| d["id"] == id)).expect("the victim");
    assert_eq!(victim["alive"], false, "{state}");
    assert!(unguarded(&state, &side), "{state}");
    assert!(sim.is_running(), "the run went on: {}", sim.stderr_tail());
}

/// Reads `/events` on another thread until `stop` is set; the number of events read.
fn read_events(
    url: &str,
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
) -> std::thread::JoinHandle<usize> {
    let lines = event_lines(url);
    std::thread::spawn(move || {
        let mut events = 0;
        for line in lines {
            let Ok(line) = line else { break };
            events += usize::from(line.starts_with("data: "));
            if stop.load(std::sync::atomic::Ordering::Relaxed) {
                break;
            }
        }
        events
    })
}

/// The view process is a watcher like any other: with it and a client reading its event
/// stream, the loop misses nothing and keeps its p99 within [`LATENCY_RATIO`] of the run
/// without. (The browser that draws the page is the operator's, on another machine in a
/// deployment; on these two cores its rendering competes with the loop for the CPU, which
/// docs/performance.md measures apart.)
#[test]
fn a_view_and_its_event_stream_do_not_delay_the_loop() {
    let _turn = take_turn(&ONE_FLEET);
    let fleet = Fleet::start(RouterKind::Perimeter, &scenario("paper.toml"), &[]);
    let alone = realtime_run(fleet.endpoint(), &paper(), "10");
    let (_view, url) = start_view(fleet.endpoint());
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let reader = read_events(&url, stop.clone());
    let watched = realtime_run(fleet.endpoint(), &paper(), "10");
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    let events = reader.join().expect("the event reader");
    for (what, report) in [("no view", &alone), ("view + event stream", &watched)] {
        eprintln!("{}", latency_summary(what, report));
    }
    assert!(events > 50, "the view streamed the run: {events} events");
    assert_eq!(watched["missed"], 0, "a crossing was missed with the view: {watched}");
    let (p99_alone, p99_watched) = (command_latency(&alone).1, command_latency(&watched).1);
    assert!(
        p99_watched <= LATENCY_RATIO * p99_alone,
        "p99 {:.2} ms with the view, more than {LATENCY_RATIO} x the {:.2} ms without",
        p99_watched * 1e3,
        p99_alone * 1e3
    );
}

#[test]
fn a_bad_address_is_refused_in_one_line() {
    let refused = |address: &str| cli(&["view", "--http", address, "--no-multicast-scouting"]);
    assert_refused("not an address", &refused("nowhere"), &["nowhere", "--http"]);
    let taken = std::net::TcpListener::bind("127.0.0.1:0").expect("a free port");
    let address = taken.local_addr().expect("an address").to_string();
    assert_refused("a port in use", &refused(&address), &["--http", &address, "cannot listen"]);
}
