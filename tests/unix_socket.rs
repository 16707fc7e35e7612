//! The processes of one host over a Unix socket (`unixsock-stream/PATH`) beside TCP: the
//! router listens on both, each process takes either, and the lockstep run still gives the
//! offline simulator's report. A socket links processes of one host with less of the kernel's
//! work than loopback TCP (docs/performance.md); processes on other hosts keep TCP.

mod kit;

use kit::lockstep::assert_same_report;
use kit::*;

const FLAGS: [&str; 4] = ["--dt", "0.001", "--duration", "10"];

#[test]
fn lockstep_matches_offline_over_a_unix_socket_beside_tcp() {
    let dir = TempDir::new("unix-socket");
    let socket = dir.join("router.sock");
    let unix = format!("unixsock-stream/{}", socket.display());
    let port = free_port();
    let tcp = format!("tcp/127.0.0.1:{port}");
    let listen = args(&["--listen", &unix, "--listen", &tcp, "--no-multicast-scouting"]);
    let _router = RouterKind::Perimeter.spawn(&listen, &[]);
    wait_unix_socket(&socket, secs(20));
    wait_port(port, secs(20));

    // Four agents over TCP, as if on other hosts; the coordinator, the other agents and the
    // bridge over the socket. An agent that could not connect would leave its stretch
    // unguarded, and the report would differ.
    let over_tcp =
        |member: Member| matches!(member, Member::Agent(id) if ["d2", "d4", "d6", "d8"].contains(&id));
    let paper = scenario("paper.toml");
    let net = |member: Member| client_flags(if over_tcp(member) { &tcp } else { &unix });
    let _crew = Crew::start(&paper, net, here, &[]);
    let mut sim = args(&["sim", &paper.to_string_lossy(), "--json", "--lockstep"]);
    sim.extend(args(&FLAGS));
    sim.extend(client_flags(&unix));
    let distributed = run(&sim, secs(240)).json("the sim bridge over the Unix socket");

    let offline = offline_report(&paper, &FLAGS);
    assert!(offline["crossings"].as_u64().unwrap_or(0) > 0, "the paper run crosses the perimeter");
    assert_same_report(&distributed, &offline);
}

#[test]
fn a_router_that_cannot_make_its_socket_says_why() {
    let dir = TempDir::new("unix-socket-bad");
    let socket = dir.join("no-such-dir/router.sock");
    let endpoint = format!("unixsock-stream/{}", socket.display());
    let output = cli(&["router", "--listen", &endpoint, "--no-multicast-scouting"]);
    assert_refused("a socket in a missing directory", &output, &["no-such-dir/router.sock", "No such file"]);
    assert!(!output.stderr.contains(".rs:"), "the error names no place in Zenoh's source: {}", output.stderr);
}
