//! What N defenders cost on one machine: generated rings (`kit::ring_scenario`) of 9, 27 and
//! 81 sides, one agent process per side, through one `perimeter router`. For each N:
//!
//! - first, the baseline of the same N in the same run (`raw_zenoh`): raw Zenoh of the loop's
//!   shape, one publisher, N echo processes answering, through the same routers, back to back
//!   and paced at the ring's 20 ms period; the loop's figures below are also given as ratios
//!   to it (a lockstep tick to the round's median, real time to the paced round's p50 and p99);
//! - lockstep ticks per second (`perimeter sim --lockstep`, 2 s of run time at dt 1 ms);
//! - real time at the ring's 20 ms period for 10 s: sample-to-all-commands p50 and p99, missed
//!   crossings, and the router's CPU (its `/proc` user + system time over the run's wall time);
//! - the agents' resident memory (`VmRSS`), median and largest, and their proportional set
//!   size (`Pss` of `smaps_rollup`, which divides each shared page, the program's text above
//!   all, among the processes that map it) and the anonymous part of it (heap and stacks): what
//!   one more agent costs.
//!
//! What a larger site would do, one router per group of agents, is measured with
//! `SCALE_ROUTERS=1,3`: each size again with three `perimeter router`s meshed (the second and
//! third connect to the first), the agents spread over them in turn, the coordinator and the
//! bridge on the first; the router CPU is then the sum of the three.
//!
//! It prints a table and writes `scale.svg` (ticks per second and p99 latency against N, one
//! router) into `SCALE_SVG_DIR` (default `target/`). `SCALE_SIZES=9,27` chooses the sizes. Run
//! with `cargo bench --bench scale`.

#[path = "../tests/kit/mod.rs"]
mod kit;
#[path = "raw_zenoh/mod.rs"]
mod raw_zenoh;
/// The thread layout of the project's processes, which the baseline's processes share.
#[path = "../src/net/threads.rs"]
#[allow(dead_code)]
mod threads;

use std::path::PathBuf;
use std::time::{Duration, Instant};

use kit::{args, client_flags, defenders_of, free_port, here, ring_scenario, run, wait_all_leased};
use kit::{Crew, Member, Router, RouterKind, TempDir};
use plotters::prelude::*;
use raw_zenoh::{baseline, Topology};
use serde_json::Value;

/// The ring's real-time period, s (`kit::ring_scenario`'s).
const PERIOD: f64 = 0.02;

/// Rounds of the baseline: back to back, and paced at [`PERIOD`].
const ROUNDS: usize = 1000;
const PACED_ROUNDS: usize = 250;

struct Row {
    n: usize,
    routers: usize,
    /// The raw round of the same N: back to back (median), and paced (p50, p99), ms.
    round_ms: f64,
    paced_p50_ms: f64,
    paced_p99_ms: f64,
    ticks_per_s: f64,
    p50_ms: f64,
    p99_ms: f64,
    missed: u64,
    /// Misses no alarm announced beforehand (`missed_unexpected`): there must be none.
    unannounced: u64,
    crossings: u64,
    router_cpu: f64,
    rss_median_mb: f64,
    rss_max_mb: f64,
    pss_median_mb: f64,
    anon_median_mb: f64,
}

fn main() {
    if std::env::var_os("RUST_LOG").is_none() {
        std::env::set_var("RUST_LOG", "warn");
    }
    threads::zenoh_runtime(None);
    if raw_zenoh::serve_echo_if_asked() {
        return;
    }
    let (sizes, routers) = (numbers("SCALE_SIZES", "9,27,81"), numbers("SCALE_ROUTERS", "1"));
    println!("| N | routers | raw round (ms): back to back / paced 20 ms p50 / p99 | lockstep ticks/s (tick / raw round) | real time 20 ms p50 / p99 (ms) (/ paced raw round) | missed / crossings | router CPU | agent RSS median / max (MB) | agent PSS / anonymous, median (MB) |");
    println!("|---|---|---|---|---|---|---|---|---|");
    let rows: Vec<Row> = sizes.iter().flat_map(|&n| routers.iter().map(move |&r| measure(n, r))).collect();
    let dir = std::env::var_os("SCALE_SVG_DIR").map_or_else(|| PathBuf::from("target"), PathBuf::from);
    let svg = dir.join("scale.svg");
    let one_router: Vec<&Row> = rows.iter().filter(|r| r.routers == 1).collect();
    plot(&svg, &one_router).expect("the plot is written");
    println!("plot: {}", svg.display());
}

/// A comma-separated list of numbers from the environment variable `name`, else `default`.
fn numbers(name: &str, default: &str) -> Vec<usize> {
    std::env::var(name)
        .unwrap_or_else(|_| default.into())
        .split(',')
        .map(|s| s.trim().parse().unwrap_or_else(|_| panic!("{name}: a list of numbers")))
        .collect()
}

/// `count` routers meshed on this host, each on a free port, every one after the first
/// connected to the first; the first first.
fn mesh(count: usize) -> Vec<Router> {
    let first = Router::start(RouterKind::Perimeter);
    let to_first = args(&["--connect", &first.endpoint]);
    let others: Vec<Router> =
        (1..count).map(|_| Router::start_with(RouterKind::Perimeter, free_port(), &to_first)).collect();
    std::iter::once(first).chain(others).collect()
}

fn measure(n: usize, routers: usize) -> Row {
    let dir = TempDir::new("scale-bench");
    let ring = dir.write(&format!("ring-{n}.toml"), &ring_scenario(n));
    let mesh = mesh(routers);
    let first = &mesh[0];
    let endpoints: Vec<&str> = mesh.iter().map(|r| r.endpoint.as_str()).collect();
    let ids: Vec<String> = defenders_of(&ring).into_iter().map(|(id, _, _)| id).collect();
    // The baseline first, on the same routers, its echoes spread over them as the agents are.
    let runtime = raw_zenoh::runtime();
    let percentiles = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        (v[v.len() / 2] * 1e3, v[(v.len() * 99) / 100] * 1e3)
    };
    let back_to_back = runtime.block_on(baseline(Topology::Router, &endpoints, n, ROUNDS, None));
    let every = Some(Duration::from_secs_f64(PERIOD));
    let paced = runtime.block_on(baseline(Topology::Router, &endpoints, n, PACED_ROUNDS, every));
    if back_to_back.re_asked + paced.re_asked > 0 {
        println!(
            "N = {n}: {} baseline rounds asked again after a dropped answer (not timed)",
            back_to_back.re_asked + paced.re_asked
        );
    }
    let (round_ms, _) = percentiles(back_to_back.times);
    let (paced_p50_ms, paced_p99_ms) = percentiles(paced.times);
    let endpoint_of = |member: Member| match member {
        Member::Agent(id) => endpoints[ids.iter().position(|i| i == id).unwrap_or(0) % endpoints.len()],
        Member::Coordinator => endpoints[0],
    };
    let crew = Crew::start(&ring, |member| client_flags(endpoint_of(member)), here, &[]);
    wait_all_leased(&first.endpoint, n, Duration::from_secs(300));
    let sim = |flags: &[&str]| -> Value {
        let mut a = args(&["sim", &ring.to_string_lossy(), "--json"]);
        a.extend(args(flags));
        a.extend(client_flags(&first.endpoint));
        run(&a, Duration::from_secs(600)).json("perimeter sim")
    };
    let lockstep = sim(&["--lockstep", "--dt", "0.001", "--duration", "2"]);
    let ticks_per_s = lockstep["steps"].as_f64().expect("steps")
        / lockstep["bridge"]["wall_time"].as_f64().expect("wall time");
    let routers_cpu = || mesh.iter().map(|r| cpu_seconds(r.proc.pid())).sum::<f64>();
    let (cpu_before, wall_before) = (routers_cpu(), Instant::now());
    let realtime = sim(&["--period", &PERIOD.to_string(), "--duration", "10"]);
    let router_cpu = (routers_cpu() - cpu_before) / wall_before.elapsed().as_secs_f64();
    let latency = &realtime["bridge"]["command_latency"];
    let agents_mb = |file: &str, field: &str| -> Vec<f64> {
        let mut mb: Vec<f64> = crew.agents.iter().map(|a| memory_mb(a.pid(), file, field)).collect();
        mb.sort_by(f64::total_cmp);
        mb
    };
    let rss = agents_mb("status", "VmRSS:");
    let (pss, anon) = (agents_mb("smaps_rollup", "Pss:"), agents_mb("smaps_rollup", "Pss_Anon:"));
    let row = Row {
        n,
        routers,
        round_ms,
        paced_p50_ms,
        paced_p99_ms,
        ticks_per_s,
        p50_ms: latency["p50"].as_f64().unwrap_or(f64::NAN) * 1e3,
        p99_ms: latency["p99"].as_f64().unwrap_or(f64::NAN) * 1e3,
        missed: realtime["missed"].as_u64().unwrap_or(0),
        unannounced: realtime["missed_unexpected"].as_u64().unwrap_or(0),
        crossings: realtime["crossings"].as_u64().unwrap_or(0),
        router_cpu,
        rss_median_mb: rss[rss.len() / 2],
        rss_max_mb: rss[rss.len() - 1],
        pss_median_mb: pss[pss.len() / 2],
        anon_median_mb: anon[anon.len() / 2],
    };
    println!(
        "| {} | {} | {:.2} / {:.2} / {:.2} | {:.0} ({:.2}x) | {:.1} / {:.1} ({:.2}x / {:.2}x) | {} ({} unannounced) / {} | {:.0} % | {:.1} / {:.1} | {:.1} / {:.1} |",
        row.n,
        row.routers,
        row.round_ms,
        row.paced_p50_ms,
        row.paced_p99_ms,
        row.ticks_per_s,
        1e3 / row.ticks_per_s / row.round_ms,
        row.p50_ms,
        row.p99_ms,
        row.p50_ms / row.paced_p50_ms,
        row.p99_ms / row.paced_p99_ms,
        row.missed,
        row.unannounced,
        row.crossings,
        100.0 * row.router_cpu,
        row.rss_median_mb,
        row.rss_max_mb,
        row.pss_median_mb,
        row.anon_median_mb
    );
    row
}

/// User + system CPU time of a process, s (`/proc/PID/stat` fields 14 and 15, in clock ticks).
fn cpu_seconds(pid: u32) -> f64 {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).expect("the router's /proc stat");
    let after_name = stat.rsplit(')').next().expect("a stat line");
    let fields: Vec<&str> = after_name.split_whitespace().collect();
    let ticks = |i: usize| fields[i].parse::<f64>().expect("a clock-tick count");
    // SAFETY: sysconf only reads a constant of the system.
    let per_second = unsafe { libc::sysconf(libc::_SC_CLK_TCK) } as f64;
    // Fields 14 and 15 of the line are the 12th and 13th after the name.
    (ticks(11) + ticks(12)) / per_second
}

/// One memory figure of a process, MB: the `field` line (in kB) of `/proc/PID/{file}`.
fn memory_mb(pid: u32, file: &str, field: &str) -> f64 {
    let text = std::fs::read_to_string(format!("/proc/{pid}/{file}")).expect("an agent's /proc file");
    let line = text.lines().find(|l| l.starts_with(field)).expect("the memory field");
    let kb: f64 = line.split_whitespace().nth(1).and_then(|v| v.parse().ok()).expect("a size in kB");
    kb / 1024.0
}

fn plot(path: &std::path::Path, rows: &[&Row]) -> Result<(), Box<dyn std::error::Error>> {
    let root = SVGBackend::new(path, (900, 360)).into_drawing_area();
    root.fill(&WHITE)?;
    let (left, right) = root.split_horizontally(450);
    let n_max = rows.iter().map(|r| r.n).max().unwrap_or(1) as f64 * 1.05;
    let series = |area: &DrawingArea<SVGBackend, _>, title: &str, unit: &str, values: Vec<(f64, f64)>| {
        let top = values.iter().map(|v| v.1).fold(0.0, f64::max) * 1.15;
        let mut chart = ChartBuilder::on(area)
            .caption(title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(56)
            .build_cartesian_2d(0.0..n_max, 0.0..top.max(1e-9))?;
        chart.configure_mesh().x_desc("agent processes N").y_desc(unit).draw()?;
        chart.draw_series(LineSeries::new(values.clone(), &BLUE))?;
        chart.draw_series(values.iter().map(|&p| Circle::new(p, 4, BLUE.filled())))?;
        Ok::<_, Box<dyn std::error::Error>>(())
    };
    series(&left, "lockstep", "ticks / s", rows.iter().map(|r| (r.n as f64, r.ticks_per_s)).collect())?;
    series(
        &right,
        "real time, 20 ms period",
        "p99 sample -> all commands, ms",
        rows.iter().map(|r| (r.n as f64, r.p99_ms)).collect(),
    )?;
    root.present()?;
    Ok(())
}
