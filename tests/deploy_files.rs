//! The deployment files of `deploy/`, checked without a container engine or a cluster: the
//! Dockerfile, `compose.yaml`, the Kubernetes manifests and the systemd units are parsed, and
//! every `perimeter` command they start is run by the real binary, with the files they mount
//! made by the deployment's own scripts. A client command must get as far as opening its
//! Zenoh session (so its flags, its scenario and its configuration files were all accepted)
//! and fail only there, for want of a router; a router command must come up.
//!
//! Where the tools exist, `docker compose config`, `kubectl kustomize` and `systemd-analyze
//! verify` check the files too; where one is missing, the test's output says which check was
//! not run (`NOT CHECKED`). CI installs docker-compose and systemd (`.ci/run`); it does not
//! install kubectl, since Debian's (`kubernetes-client`) is too old for the kustomization's
//! `labels`.

mod kit;
#[path = "deploy_files/kubernetes.rs"]
mod kubernetes;
#[path = "deploy_files/launch.rs"]
mod launch;
#[path = "deploy_files/systemd.rs"]
mod systemd;

use std::path::{Path, PathBuf};
use std::process::Command;

use kit::secured::run_script;
use kit::{bin, repo_root, run_program, tool_works, TempDir};
use launch::{expect_runs, Mount, Secrets};
use serde_yaml::Value;

fn deploy(path: &str) -> PathBuf {
    repo_root().join("deploy").join(path)
}

fn yaml_documents(path: &Path) -> Vec<Value> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut docs = Vec::new();
    for doc in serde_yaml::Deserializer::from_str(&text) {
        let mut value: Value = serde::Deserialize::deserialize(doc)
            .unwrap_or_else(|e| panic!("{}: not YAML: {e}", path.display()));
        // Twice: a merged anchor may itself merge another (compose.yaml's x-client).
        for _ in 0..2 {
            value.apply_merge().unwrap_or_else(|e| panic!("{}: bad merge key: {e}", path.display()));
        }
        if !value.is_null() {
            docs.push(value);
        }
    }
    docs
}

/// Says, in the test's output, that `check` was not run and why. Written to the process's
/// stderr itself rather than through `eprintln!`, which the test harness keeps to itself for a
/// test that passes: a check left out must show.
fn not_checked(check: &str, why: &str) {
    let line = format!("deploy_files: NOT CHECKED: {check}: {why}\n");
    let _ = std::io::Write::write_all(&mut std::io::stderr(), line.as_bytes());
}

fn strings(v: &Value) -> Vec<String> {
    v.as_sequence()
        .map(|s| s.iter().filter_map(|x| x.as_str().map(str::to_string)).collect())
        .unwrap_or_default()
}

// ---------------------------------------------------------------- Dockerfile

/// deploy/Dockerfile's instructions, continuation lines joined: (INSTRUCTION, arguments).
fn dockerfile() -> Vec<(String, String)> {
    dockerfile_at("Dockerfile")
}

/// The instructions of the Dockerfile `deploy/{name}`.
fn dockerfile_at(name: &str) -> Vec<(String, String)> {
    let text = std::fs::read_to_string(deploy(name)).unwrap_or_else(|e| panic!("deploy/{name}: {e}"));
    let mut out = Vec::new();
    let mut current = String::new();
    for line in text.lines().filter(|l| !l.trim_start().starts_with('#')) {
        let line = line.trim_end();
        match line.strip_suffix('\\') {
            Some(head) => current.push_str(head),
            None => {
                current.push_str(line);
                if let Some((op, rest)) = current.trim().split_once(char::is_whitespace) {
                    out.push((op.to_uppercase(), rest.trim().to_string()));
                }
                current.clear();
            }
        }
    }
    out
}

#[test]
fn the_image_builds_in_two_stages_and_runs_the_binary_unprivileged_with_a_health_check() {
    let instructions = dockerfile();
    let stages: Vec<usize> =
        instructions.iter().enumerate().filter(|(_, (op, _))| op == "FROM").map(|(i, _)| i).collect();
    assert!(stages.len() >= 2, "a multi-stage build: {stages:?}");
    let runtime = &instructions[*stages.last().expect("a stage")..];
    let last = |op: &str| runtime.iter().rev().find(|(o, _)| o == op).map(|(_, a)| a.clone());
    let entrypoint: Vec<String> =
        serde_json::from_str(&last("ENTRYPOINT").expect("an ENTRYPOINT")).expect("ENTRYPOINT in exec form");
    assert_eq!(entrypoint, ["/usr/local/bin/perimeter"], "the binary is the entrypoint");
    let user = last("USER").expect("a USER");
    assert!(!["root", "0", "0:0"].contains(&user.as_str()), "the runtime user is not root: {user}");
    assert_eq!(user, "10001:10001", "the uid the manifests' securityContext and docs expect");
    let health = last("HEALTHCHECK").expect("a HEALTHCHECK");
    assert!(health.contains("CMD"), "{health}");
    assert!(last("EXPOSE").is_some_and(|e| e.contains("7447")), "the router's port is exposed");
    let build = instructions[..*stages.last().expect("a stage")]
        .iter()
        .find(|(op, a)| op == "RUN" && a.contains("cargo build"));
    let build = build.expect("the build stage compiles the binary").1.clone();
    assert!(
        build.contains("--release") && build.contains("--locked") && build.contains("--bin perimeter"),
        "{build}"
    );
    assert!(
        runtime.iter().any(|(op, a)| op == "COPY"
            && a.contains("--from=build")
            && a.ends_with("/usr/local/bin/perimeter")),
        "the runtime stage gets the binary from the build stage"
    );
    for (_, args) in runtime.iter().filter(|(op, a)| op == "COPY" && !a.contains("--from")) {
        let source = args.split_whitespace().next().expect("a COPY source");
        let pattern = source.trim_end_matches('/');
        let found = match pattern.strip_suffix("*.json5") {
            Some(dir) => std::fs::read_dir(repo_root().join(dir.trim_end_matches("client-"))).is_ok(),
            None => repo_root().join(pattern).exists(),
        };
        assert!(found, "COPY source {source} exists in the repository");
    }
    let ignore = std::fs::read_to_string(deploy("Dockerfile.dockerignore")).expect("Dockerfile.dockerignore");
    for must in ["target/", "deploy/secrets/"] {
        assert!(ignore.lines().any(|l| l.trim() == must), "the build context leaves out {must}");
    }
}

/// The image `deploy/build-image.sh` builds without a registry (FROM scratch, from local parts)
/// has the interface of the two-stage one: same user, entrypoint, ports, health check, default
/// command, and it pulls nothing.
#[test]
fn the_registry_free_image_has_the_interface_of_the_two_stage_one() {
    let interface = |instructions: &[(String, String)]| -> Vec<(String, String)> {
        let last_from = instructions.iter().rposition(|(op, _)| op == "FROM").expect("a FROM");
        let keep = ["USER", "WORKDIR", "EXPOSE", "HEALTHCHECK", "ENTRYPOINT", "CMD"];
        instructions[last_from..].iter().filter(|(op, _)| keep.contains(&op.as_str())).cloned().collect()
    };
    let scratch = dockerfile_at("Dockerfile.scratch");
    assert_eq!(
        interface(&scratch),
        interface(&dockerfile()),
        "deploy/Dockerfile.scratch vs deploy/Dockerfile"
    );
    let froms: Vec<&str> = scratch.iter().filter(|(op, _)| op == "FROM").map(|(_, a)| a.as_str()).collect();
    assert_eq!(froms, ["scratch"], "nothing to pull");
    let text = std::fs::read_to_string(deploy("Dockerfile.scratch")).expect("Dockerfile.scratch");
    assert!(
        !text.lines().any(|l| l.starts_with("# syntax=")),
        "a syntax line makes BuildKit pull a frontend"
    );
    let script = std::fs::read_to_string(deploy("build-image.sh")).expect("deploy/build-image.sh");
    assert!(script.contains("Dockerfile.scratch") && script.contains("ldd"), "build-image.sh builds it");
}

// ---------------------------------------------------------------- compose

/// `${NAME:-default}` and `${NAME}` of compose's interpolation, with the defaults.
fn interpolate(text: &str) -> String {
    let mut out = String::new();
    let mut rest = text;
    while let Some(start) = rest.find("${") {
        out.push_str(&rest[..start]);
        let end = rest[start..].find('}').expect("a closed ${...}") + start;
        let inner = &rest[start + 2..end];
        out.push_str(inner.split_once(":-").map_or("", |(_, default)| default));
        rest = &rest[end + 1..];
    }
    out + rest
}

/// A compose service's bind mounts, sources resolved against `deploy/` and the secrets.
fn compose_mounts(service: &Value, secrets: &Secrets) -> Vec<Mount> {
    strings(&service["volumes"])
        .iter()
        .map(|v| {
            let v = interpolate(v);
            let mut parts = v.split(':');
            let (source, target) = (parts.next().expect("a source"), parts.next().expect("a target"));
            let host = match source.strip_prefix("./secrets") {
                Some(rest) => secrets.dir.join(rest.trim_start_matches('/')),
                None => deploy(source),
            };
            Mount::new(target, host)
        })
        .collect()
}

fn compose_environment(service: &Value) -> Vec<(String, String)> {
    service["environment"]
        .as_mapping()
        .map(|m| {
            m.iter()
                .filter_map(|(k, v)| {
                    let value =
                        v.as_str().map(str::to_string).or_else(|| v.as_f64().map(|f| f.to_string()))?;
                    Some((k.as_str()?.to_string(), interpolate(&value)))
                })
                .collect()
        })
        .unwrap_or_default()
}

#[test]
fn compose_services_start_real_commands_with_the_files_they_mount() {
    let path = deploy("compose.yaml");
    let docs = yaml_documents(&path);
    let services = docs[0]["services"].as_mapping().expect("compose.yaml has services").clone();
    let names: Vec<&str> = services.keys().filter_map(|k| k.as_str()).collect();
    for must in ["router", "coordinator", "agent", "sim", "status"] {
        assert!(names.contains(&must), "service {must} in {names:?}");
    }
    let router = &docs[0]["services"]["router"];
    assert_eq!(router["build"]["dockerfile"].as_str(), Some("deploy/Dockerfile"));
    assert_eq!(router["build"]["context"].as_str(), Some(".."));
    let agent = &docs[0]["services"]["agent"];
    for fixed in ["container_name", "hostname", "ports"] {
        assert!(agent[fixed].is_null(), "the agent service sets {fixed}: it could not be scaled");
    }
    assert!(
        !strings(&agent["command"]).iter().any(|a| a == "--id"),
        "scaled agents take their hostname as id"
    );

    let secrets = Secrets::new("compose");
    for (name, service) in &services {
        let name = name.as_str().expect("a service name");
        assert!(
            interpolate(service["image"].as_str().unwrap_or_default()).starts_with("perimeter"),
            "{name}'s image"
        );
        let mounts = compose_mounts(service, &secrets);
        let mut env = compose_environment(service);
        if name == "agent" {
            env.push(("HOSTNAME".into(), "3f2a9c81d0e4".into())); // what a container sets
        }
        // The tools (sim, status) carry their whole command line as the entrypoint, so that
        // `run --rm sim ARGS` adds ARGS; the image's entrypoint is the binary.
        let entrypoint = strings(&service["entrypoint"]);
        if !entrypoint.is_empty() {
            assert_eq!(entrypoint[0], "perimeter", "{name}'s entrypoint runs the binary");
            assert_eq!(
                service["command"].as_sequence().map(Vec::len),
                Some(0),
                "{name}: no default arguments"
            );
        }
        let command: Vec<String> =
            entrypoint.iter().skip(1).chain(&strings(&service["command"])).map(|a| interpolate(a)).collect();
        expect_runs(&format!("compose service {name}"), &command, &mounts, &env, &secrets);
        let health = strings(&service["healthcheck"]["test"]);
        match health.split_first().map(|(k, r)| (k.as_str(), r)) {
            Some(("CMD", [program, args @ ..])) if program == "perimeter" => {
                let args: Vec<String> = args.iter().map(|a| interpolate(a)).collect();
                let what = format!("compose service {name}'s health check");
                expect_runs(&what, &args, &mounts, &env, &secrets);
            }
            Some(("CMD", [program, args @ ..])) => {
                assert_eq!(program, "/bin/bash", "{name}'s health check: the binary or the image's bash");
                assert_eq!(name, "router", "only the router probes its own port");
                assert_eq!(args.join(" "), "-c exec 3<>/dev/tcp/127.0.0.1/7447", "{name}'s probe");
            }
            Some(other) => panic!("{name}'s health check: {other:?}"),
            None => {}
        }
    }
    // Debian 12's docker-compose 1.29 refuses keys newer than it (a top-level `name:`, `include:`).
    let known = ["services", "networks", "volumes", "secrets", "configs"];
    for key in docs[0].as_mapping().expect("a mapping").keys().filter_map(|k| k.as_str()) {
        assert!(known.contains(&key) || key.starts_with("x-"), "top-level key {key} in compose.yaml");
    }
    let mut checked = false;
    for (program, args) in [("docker", &["compose"][..]), ("docker-compose", &[][..])] {
        let version: Vec<&str> = args.iter().copied().chain(["version"]).collect();
        if !tool_works(program, &version) {
            continue;
        }
        let out = Command::new(program).args(args).arg("-f").arg(&path).args(["config", "--quiet"]).output();
        let out = out.unwrap_or_else(|e| panic!("{program} runs: {e}"));
        assert!(out.status.success(), "{program} config: {}", String::from_utf8_lossy(&out.stderr));
        checked = true;
    }
    if !checked {
        not_checked(
            "docker compose config",
            "neither docker compose nor docker-compose is installed; compose.yaml was parsed only",
        );
    }
}

// ---------------------------------------------------------------- Zenoh configurations

#[test]
fn the_router_config_is_quic_and_tls_login_and_default_deny_with_one_policy_per_user() {
    let secrets = Secrets::new("acl");
    let text = std::fs::read_to_string(secrets.dir.join("router.json5")).expect("router.json5");
    let config: serde_json::Value = json5::from_str(&text).expect("router.json5 is JSON5");
    assert_eq!(config["mode"], "router");
    let texts = |v: &serde_json::Value| -> Vec<String> {
        v.as_array().into_iter().flatten().filter_map(|e| e.as_str().map(str::to_string)).collect()
    };
    let endpoints = texts(&config["listen"]["endpoints"]);
    assert_eq!(endpoints, ["quic/0.0.0.0:7447", "tls/0.0.0.0:7447"], "the clients' QUIC, and TLS for probes");
    for subject in config["access_control"]["subjects"].as_array().expect("subjects") {
        assert_eq!(texts(&subject["link_protocols"]), ["quic", "tls"], "only encrypted links: {subject}");
    }
    assert!(config["transport"]["auth"]["usrpwd"]["dictionary_file"].is_string());
    let acl = &config["access_control"];
    assert_eq!((acl["enabled"].as_bool(), acl["default_permission"].as_str()), (Some(true), Some("deny")));
    let users = secrets.users();
    let policies = acl["policies"].as_array().expect("policies");
    assert_eq!(policies.len(), users.len(), "one policy per user of credentials.txt");
    let rules = acl["rules"].as_array().expect("rules");
    let rule = |id: &str| rules.iter().find(|r| r["id"] == id).unwrap_or_else(|| panic!("rule {id}"));
    for r in rules {
        assert_eq!(r["permission"], "allow", "only allow rules under default deny: {r}");
    }
    // What each role may put, and nothing else.
    let puts = |user: &str| -> Vec<String> {
        let policy = policies.iter().find(|p| p["id"] == user).unwrap_or_else(|| panic!("policy {user}"));
        let mut keys = Vec::new();
        for id in policy["rules"].as_array().expect("rule ids") {
            let r = rule(id.as_str().expect("an id"));
            if r["flows"] == serde_json::json!(["ingress"])
                && r["messages"].as_array().is_some_and(|m| m.iter().any(|m| m == "put"))
            {
                keys.extend(
                    r["key_exprs"]
                        .as_array()
                        .expect("keys")
                        .iter()
                        .map(|k| k.as_str().expect("a key").to_string()),
                );
            }
        }
        keys
    };
    let p = "perimeter/default";
    assert_eq!(puts("tracker"), [format!("{p}/intruder")]);
    assert_eq!(puts("coordinator"), [format!("{p}/lease/*"), format!("{p}/plan"), format!("{p}/alarms")]);
    assert!(
        puts("sim").contains(&format!("{p}/intruder")) && !puts("sim").iter().any(|k| k.contains("lease"))
    );
    assert_eq!(puts("observer"), Vec::<String>::new());
    assert_eq!(
        puts("d1"),
        [
            format!("{p}/agent/d1/announce"),
            format!("{p}/agent/d1/ack"),
            format!("{p}/agent/d1/command"),
            format!("{p}/agent/d1/alarms")
        ]
    );
    // Zenoh itself accepts every file the scripts write.
    for file in
        std::iter::once(secrets.dir.join("router.json5")).chain(users.iter().map(|u| secrets.client_file(u)))
    {
        zenoh::Config::from_file(&file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
    }
}

/// A router of a mesh (`make-router-config.sh --connect`, as `compose-up.sh --routers N` makes
/// it): it dials the other router and logs in there as `router`; it gives the router role to a
/// peer that logged in as `router` (links it accepts) or whose certificate, checked against the
/// CA, is the routers' own (links it opened, where no login comes back); no agent may take that
/// name.
#[test]
fn a_mesh_router_logs_in_to_the_others_and_admits_them_by_login_or_certificate() {
    let tmp = TempDir::new("mesh");
    let dir = tmp.join("secrets");
    let d = dir.to_string_lossy().into_owned();
    run_script("deploy/certs/make-dev-certs.sh", &["-o", &d, "--mesh", "--host", "perimeter-router-2"]);
    let file = dir.join("router-2.json5");
    let out = file.to_string_lossy().into_owned();
    let peer = "quic/perimeter-router:7447";
    run_script("deploy/zenoh/make-router-config.sh", &["--certs", &d, "--connect", peer, "-o", &out]);
    let config: serde_json::Value =
        json5::from_str(&std::fs::read_to_string(&file).expect("router-2.json5")).expect("JSON5");
    assert_eq!(config["connect"]["endpoints"], serde_json::json!([peer]));
    let password = std::fs::read_to_string(dir.join("credentials.txt"))
        .expect("credentials.txt")
        .lines()
        .find_map(|l| l.strip_prefix("router:").map(str::to_string))
        .expect("--mesh makes the router user");
    let login = &config["transport"]["auth"]["usrpwd"];
    assert_eq!(
        (login["user"].as_str(), login["password"].as_str()),
        (Some("router"), Some(password.as_str()))
    );
    let acl = &config["access_control"];
    let policy = acl["policies"].as_array().expect("policies").iter().find(|p| p["id"] == "router");
    let policy = policy.expect("a router policy");
    assert_eq!(policy["subjects"], serde_json::json!(["router", "router-peer"]));
    let peer_subject =
        acl["subjects"].as_array().expect("subjects").iter().find(|s| s["id"] == "router-peer");
    let cn = peer_subject.expect("the router-peer subject")["cert_common_names"].clone();
    let subject = Command::new("openssl")
        .args(["x509", "-noout", "-subject", "-in"])
        .arg(dir.join("router.pem"))
        .output()
        .expect("openssl runs");
    let subject = String::from_utf8_lossy(&subject.stdout).into_owned();
    let name = cn[0].as_str().expect("a common name");
    assert!(
        subject.trim_end().ends_with(&format!("CN = {name}")),
        "router.pem is {subject}; the ACL admits {cn}"
    );
    zenoh::Config::from_file(&file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
    // No agent may be called after the routers' certificate, nor after the router role.
    for id in ["perimeter-router", "router"] {
        let out = Command::new("bash")
            .arg(deploy("certs/make-dev-certs.sh"))
            .args(["-o", &d, "--agents", id])
            .output()
            .expect("bash runs");
        assert!(!out.status.success(), "agent id {id} accepted");
        assert!(
            String::from_utf8_lossy(&out.stderr).contains("reserved"),
            "{id}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
}

#[test]
fn an_agent_without_an_id_takes_its_hostname_and_says_so_when_there_is_none() {
    let run = |hostname: Option<&str>| {
        let a = kit::args(&["agent", "--max-speed", "8.5", "--guard", "0.5", "--connect", "tcp/127.0.0.1:1"]);
        let env = [("HOSTNAME", hostname), ("PERIMETER_AGENT_ID", None), ("RUST_LOG", None)];
        let out = run_program(bin(), &a, &env, std::time::Duration::from_secs(60));
        (out.code, out.stderr.lines().last().unwrap_or_default().to_string())
    };
    let (code, err) = run(None);
    assert_eq!(code, Some(1));
    assert!(err.contains("--id is required"), "{err}");
    let (code, err) = run(Some("not/a name"));
    assert_eq!(code, Some(1));
    assert!(err.contains("--id \"not/a name\""), "{err}");
    let (code, err) = run(Some("3f2a9c81d0e4"));
    assert_eq!(code, Some(1));
    assert!(err.starts_with("error: cannot open a Zenoh session"), "the id was accepted: {err}");
}
