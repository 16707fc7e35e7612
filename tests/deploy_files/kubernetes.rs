//! The Kubernetes manifests of `deploy/k8s/`: consistent with each other, and every container's
//! command run by the real binary with the volumes its pod mounts.

use std::collections::BTreeMap;
use std::process::Command;

use serde_yaml::Value;

use super::{deploy, not_checked, strings, yaml_documents};
use crate::kit::{tool_works, TempDir};
use crate::launch::{expect_runs, Mount, Secrets};

fn kubernetes_objects() -> Vec<Value> {
    let kustomization = &yaml_documents(&deploy("k8s/kustomization.yaml"))[0];
    strings(&kustomization["resources"]).iter().flat_map(|r| yaml_documents(&deploy("k8s").join(r))).collect()
}

fn labels_match(selector: &Value, labels: &Value) -> bool {
    selector.as_mapping().is_some_and(|s| !s.is_empty() && s.iter().all(|(k, v)| labels.get(k) == Some(v)))
}

/// What each volume of a pod holds, as the docs' `kubectl create secret/configmap` make it.
fn pod_mounts(pod: &Value, container: &Value, secrets: &Secrets) -> Vec<Mount> {
    let volumes = pod["volumes"].as_sequence().cloned().unwrap_or_default();
    let mut mounts = Vec::new();
    for mount in container["volumeMounts"].as_sequence().cloned().unwrap_or_default() {
        let name = mount["name"].as_str().expect("a volume name");
        let target = mount["mountPath"].as_str().expect("a mountPath");
        let volume = volumes.iter().find(|v| v["name"].as_str() == Some(name));
        let volume = volume.unwrap_or_else(|| panic!("volume {name} is mounted but not declared"));
        let mount = if let Some(secret) = volume["secret"]["secretName"].as_str() {
            Mount::new(target, secrets.kubernetes_secret(secret))
        } else if volume["configMap"]["name"].as_str() == Some("perimeter-scenario") {
            let dir = TempDir::new("k8s-scenario");
            std::fs::copy(deploy("scenarios/paper-fleet.toml"), dir.join("scenario.toml")).expect("copy");
            Mount::of_temp_dir(target, dir)
        } else if volume["emptyDir"].is_mapping() {
            // Filled by the init container with the pod's own client file.
            Mount::of_temp_dir(target, secrets.own_credentials_dir("perimeter-agent-0"))
        } else {
            panic!("volume {name}: a kind this test does not know");
        };
        mounts.push(mount);
    }
    mounts
}

fn container_environment(container: &Value) -> Vec<(String, String)> {
    let mut env = Vec::new();
    for e in container["env"].as_sequence().cloned().unwrap_or_default() {
        let name = e["name"].as_str().expect("an env name").to_string();
        let value = match (e["value"].as_str(), e["valueFrom"]["fieldRef"]["fieldPath"].as_str()) {
            (Some(v), _) => v.to_string(),
            (None, Some("metadata.name")) => "perimeter-agent-0".to_string(),
            other => panic!("env {name}: {other:?}"),
        };
        env.push((name, value));
    }
    env
}

/// Kubernetes' `$(VAR)` expansion in command and args.
fn expand(arg: &str, env: &[(String, String)]) -> String {
    env.iter().fold(arg.to_string(), |a, (k, v)| a.replace(&format!("$({k})"), v))
}

#[test]
fn kubernetes_manifests_are_consistent_and_start_real_commands() {
    let objects = kubernetes_objects();
    let secrets = Secrets::new("k8s");
    let kinds: Vec<String> =
        objects.iter().map(|o| o["kind"].as_str().unwrap_or_default().to_string()).collect();
    for must in ["Namespace", "Deployment", "Service", "StatefulSet"] {
        assert!(kinds.iter().any(|k| k == must), "a {must} in {kinds:?}");
    }
    let workloads: Vec<&Value> =
        objects.iter().filter(|o| matches!(o["kind"].as_str(), Some("Deployment" | "StatefulSet"))).collect();
    let services: Vec<&Value> = objects.iter().filter(|o| o["kind"].as_str() == Some("Service")).collect();
    for o in &objects {
        assert!(
            o["apiVersion"].is_string() && o["metadata"]["name"].is_string(),
            "apiVersion and name: {o:?}"
        );
    }
    let mut ran = BTreeMap::new();
    for w in &workloads {
        let name = w["metadata"]["name"].as_str().expect("a name");
        let template = &w["spec"]["template"];
        assert!(
            labels_match(&w["spec"]["selector"]["matchLabels"], &template["metadata"]["labels"]),
            "{name}: selector"
        );
        let pod = &template["spec"];
        assert_eq!(pod["securityContext"]["runAsNonRoot"].as_bool(), Some(true), "{name}: non-root");
        assert_eq!(pod["securityContext"]["runAsUser"].as_u64(), Some(10001), "{name}: the image's user");
        let inits = pod["initContainers"].as_sequence().cloned().unwrap_or_default();
        for c in pod["containers"].as_sequence().expect("containers").iter().chain(&inits) {
            let sc = &c["securityContext"];
            assert_eq!(sc["allowPrivilegeEscalation"].as_bool(), Some(false), "{name}/{:?}", c["name"]);
            assert_eq!(sc["readOnlyRootFilesystem"].as_bool(), Some(true), "{name}/{:?}", c["name"]);
        }
        if w["kind"].as_str() == Some("StatefulSet") {
            let service = w["spec"]["serviceName"].as_str().expect("a StatefulSet names its service");
            let headless = services.iter().find(|s| s["metadata"]["name"].as_str() == Some(service));
            let headless = headless.unwrap_or_else(|| panic!("{name}: no Service {service}"));
            assert_eq!(headless["spec"]["clusterIP"].as_str(), Some("None"), "{service} is headless");
            let init = inits.first().expect("the agents' init container copies the pod's own credentials");
            let script = strings(&init["command"]).join(" ");
            assert!(
                script.contains("client-$(POD_NAME).json5") && script.contains("/run/perimeter/client.json5"),
                "{script}"
            );
        }
        for c in pod["containers"].as_sequence().expect("containers") {
            assert_eq!(c["image"].as_str(), Some("perimeter"), "{name}: the image kustomization.yaml sets");
            let env = container_environment(c);
            let mounts = pod_mounts(pod, c, &secrets);
            let args: Vec<String> = strings(&c["args"]).iter().map(|a| expand(a, &env)).collect();
            expect_runs(name, &args, &mounts, &env, &secrets);
            ran.insert(name.to_string(), args[0].clone());
            let probe = strings(&c["readinessProbe"]["exec"]["command"]);
            if let Some((program, args)) = probe.split_first() {
                assert_eq!(program, "perimeter", "{name}'s probe runs the binary");
                expect_runs(&format!("{name}'s readiness probe"), args, &mounts, &env, &secrets);
            }
        }
    }
    for s in &services {
        let selected = workloads
            .iter()
            .any(|w| labels_match(&s["spec"]["selector"], &w["spec"]["template"]["metadata"]["labels"]));
        assert!(selected, "Service {:?} selects a workload", s["metadata"]["name"]);
    }
    let roles: Vec<&str> = ran.values().map(String::as_str).collect();
    assert_eq!(roles, ["agent", "coordinator", "router"], "one workload per role: {ran:?}");
    if tool_works("kubectl", &["version", "--client"]) {
        let out = Command::new("kubectl").arg("kustomize").arg(deploy("k8s")).output().expect("kubectl runs");
        assert!(out.status.success(), "kubectl kustomize: {}", String::from_utf8_lossy(&out.stderr));
    } else {
        not_checked(
            "kubectl kustomize deploy/k8s",
            "kubectl is not installed; the manifests were parsed only",
        );
    }
}
