//! Network flags (and a defender id to forget) that cannot be right are refused before anything
//! opens: one line naming the flag and why, exit status 1, for every networked command. A
//! session that cannot open says why in its one line too.

mod kit;

use std::time::Duration;

use kit::{assert_refused, bin, cli, free_port, run, run_program, scenario, secs, TempDir};

#[test]
fn malformed_endpoints_and_values_are_refused_in_one_line() {
    let paper = scenario("paper.toml").to_string_lossy().into_owned();
    let dir = TempDir::new("cli-network");
    let broken = dir.write("zenoh.json5", "{ mode:\n").to_string_lossy().into_owned();
    let agent = "agent --id d1 --max-speed 8.5 --guard 0.5";
    let cases = [
        (
            "an endpoint without an address",
            "router --listen foo",
            &["--listen", "<protocol>/<address>", "foo"][..],
        ),
        (
            "a socket endpoint without a path",
            &format!("{agent} --connect unixsock-stream/"),
            &["--connect", "unixsock-stream/"],
        ),
        ("a mode Zenoh does not have", "status --cfg mode:\"bogus\"", &["--cfg", "unknown variant `bogus`"]),
        (
            "a --cfg without a colon",
            &format!("coordinator {paper} --cfg nocolon"),
            &["--cfg nocolon", "KEY:VALUE"],
        ),
        (
            "a configuration file that does not parse",
            &format!("router --config {broken}"),
            &["--config", "zenoh.json5: line 2, column"],
        ),
        ("a defender id that cannot be one", "forget d*5", &["\"d*5\" contains '*'"]),
        ("a timeout that is not positive", "forget d5 --timeout 0", &["--timeout", "positive"]),
    ];
    for (case, command, parts) in cases {
        let args: Vec<String> = command.split(' ').map(String::from).collect();
        let output = run(&args, secs(60));
        assert_refused(case, &output, parts);
        assert!(
            !output.stderr.contains("Json5Err") && !output.stderr.contains(".rs:"),
            "{case}: {}",
            output.stderr
        );
    }
}

/// Zenoh says why it could not connect only in a warning it logs; the one error line says it
/// (and no warning is printed before it).
#[test]
fn a_router_that_is_not_there_is_one_line_that_says_why() {
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    for command in [
        vec!["status", "--connect", &endpoint],
        vec!["agent", "--id", "d1", "--max-speed", "8.5", "--guard", "0.5", "--connect", &endpoint],
    ] {
        let output = cli(&command);
        assert_refused(
            command[0],
            &output,
            &["cannot open a Zenoh session", &endpoint, "Connection refused"],
        );
    }
}

/// With the log set to errors only, Zenoh's warnings are not printed, and the error line still
/// says why.
#[test]
fn a_quiet_log_still_says_why_a_session_cannot_open() {
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let args: Vec<String> = ["status", "--connect", &endpoint].iter().map(|s| s.to_string()).collect();
    let output = run_program(bin(), &args, &[("RUST_LOG", Some("error"))], Duration::from_secs(60));
    assert_refused("status", &output, &["cannot open a Zenoh session", &endpoint, "Connection refused"]);
}
