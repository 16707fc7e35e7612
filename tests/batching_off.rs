//! A site whose Zenoh configuration turns batching off
//! (`transport/link/tx/queue/batching/enabled: false`, a setting users reach for to cut
//! latency) still works: every process then runs Zenoh's default threads instead of one worker,
//! on which a message waiting for a free batch would block the thread that frees batches
//! (`src/net/threads.rs`). With one worker such a fleet never became ready: the plan's queries
//! went unanswered and Zenoh closed links.

mod kit;

use kit::lockstep::assert_same_report;
use kit::*;

const FLAGS: [&str; 4] = ["--dt", "0.001", "--duration", "4"];
const BATCHING_OFF: [&str; 2] = ["--cfg", "transport/link/tx/queue/batching/enabled:false"];

#[test]
fn lockstep_matches_offline_with_zenohs_batching_off() {
    let router = Router::start_with(RouterKind::Perimeter, free_port(), &args(&BATCHING_OFF));
    let net = |_: Member| {
        let mut flags = client_flags(&router.endpoint);
        flags.extend(args(&BATCHING_OFF));
        flags
    };
    let paper = scenario("paper.toml");
    let _crew = Crew::start(&paper, net, here, &[]);
    let mut sim = args(&["sim", &paper.to_string_lossy(), "--json", "--lockstep"]);
    sim.extend(args(&FLAGS));
    sim.extend(net(Member::Coordinator));
    let distributed = run(&sim, secs(240)).json("the sim bridge with batching off");

    let offline = offline_report(&paper, &FLAGS);
    assert!(offline["crossings"].as_u64().unwrap_or(0) > 0, "the run crosses the perimeter");
    assert_same_report(&distributed, &offline);
}
