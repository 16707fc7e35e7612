//! The systemd units of `deploy/systemd/`: each starts a real command as the unprivileged
//! `perimeter` user.

use std::process::Command;

use super::{deploy, not_checked};
use crate::kit::{bin, scenario, tool_works, TempDir};
use crate::launch::{expect_runs, Mount, Secrets};

/// `KEY=VALUE` settings of a unit's `[Service]` section, in order.
fn unit_settings(text: &str) -> Vec<(String, String)> {
    text.lines()
        .map(str::trim)
        .filter(|l| !l.starts_with('#') && !l.starts_with('[') && l.contains('='))
        .filter_map(|l| l.split_once('=').map(|(k, v)| (k.to_string(), v.to_string())))
        .collect()
}

#[test]
fn systemd_units_start_real_commands_as_an_unprivileged_user() {
    let secrets = Secrets::new("systemd");
    let units = ["perimeter-router.service", "perimeter-coordinator.service", "perimeter-agent@.service"];
    let verify_dir = TempDir::new("units");
    for unit in units {
        let text =
            std::fs::read_to_string(deploy("systemd").join(unit)).unwrap_or_else(|e| panic!("{unit}: {e}"));
        let text = text.replace("%i", "d1");
        let settings = unit_settings(&text);
        let get =
            |k: &str| settings.iter().filter(|(key, _)| key == k).map(|(_, v)| v.clone()).collect::<Vec<_>>();
        assert_eq!(get("User"), ["perimeter"], "{unit} runs as the perimeter user");
        let mut env: Vec<(String, String)> = get("Environment")
            .iter()
            .flat_map(|e| {
                e.split_whitespace()
                    .map(|kv| kv.split_once('=').expect("KEY=VALUE"))
                    .map(|(k, v)| (k.into(), v.into()))
                    .collect::<Vec<_>>()
            })
            .collect();
        if unit.starts_with("perimeter-agent") {
            // /etc/perimeter/agents/d1.env, as docs/deploy.md writes it.
            env.extend([
                ("PERIMETER_MAX_SPEED".into(), "8.5".into()),
                ("PERIMETER_GUARD".into(), "0.5".into()),
            ]);
        }
        let exec = get("ExecStart").pop().expect("an ExecStart");
        let words: Vec<String> = exec
            .split_whitespace()
            .map(|w| env.iter().fold(w.to_string(), |a, (k, v)| a.replace(&format!("${{{k}}}"), v)))
            .collect();
        assert_eq!(words[0], "/usr/local/bin/perimeter", "{unit} starts the installed binary");
        let mounts = [
            Mount::new("/etc/perimeter/certs", secrets.dir.clone()),
            Mount::new("/etc/perimeter/zenoh", secrets.dir.join("zenoh")),
            Mount::new("/etc/perimeter/scenario.toml", scenario("paper.toml")),
        ];
        expect_runs(unit, &words[1..], &mounts, &env, &secrets);
        let installed = if unit.contains('@') { unit.replace('@', "@d1") } else { unit.to_string() };
        std::fs::write(verify_dir.join(installed), text.replace("/usr/local/bin/perimeter", bin()))
            .expect("write the unit");
    }
    if tool_works("systemd-analyze", &["--version"]) {
        let out = Command::new("systemd-analyze")
            .arg("verify")
            .args(["perimeter-router.service", "perimeter-coordinator.service", "perimeter-agent@d1.service"])
            .current_dir(verify_dir.path())
            .output()
            .expect("systemd-analyze runs");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "systemd-analyze verify: {stderr}");
        assert!(!stderr.contains("Unknown key"), "systemd-analyze verify: {stderr}");
    } else {
        not_checked("systemd-analyze verify", "systemd-analyze is not installed; the units were parsed only");
    }
}
