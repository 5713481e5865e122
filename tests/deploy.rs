//! The cluster recipes of `deploy/`, checked offline.
//!
//! Kubernetes: `kubectl apply --dry-run=client` needs an API server for its schema, so the
//! manifests are validated here against the fields of the Kubernetes API objects they use
//! (`v1` PersistentVolumeClaim, `batch/v1` Job, pod template, container, volume): every key
//! must be one the API defines for that object, with a value of its type, names must be
//! DNS labels, mounts must name volumes that exist, the volume must be the claim of
//! `pvc.yaml`, and the render Job must be Indexed with `completions` equal to its PARTS. Then
//! the containers' commands are run as the pods would run them (JOB_COMPLETION_INDEX 0..N,
//! /work a temporary directory, /opt/lancer/scenes the repository's scenes) and the merged
//! image must be the single render's, byte for byte. The Slurm scripts are run the same way
//! with SLURM_ARRAY_TASK_ID (`deploy/slurm/test-local.sh` runs them on a real Slurm).

mod common;

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use yaml_rust2::{Yaml, YamlLoader};

fn load(name: &str) -> Yaml {
    let path = common::repo(&format!("deploy/kubernetes/{name}"));
    let text = std::fs::read_to_string(&path).unwrap();
    let mut docs = YamlLoader::load_from_str(&text).unwrap();
    assert_eq!(docs.len(), 1, "{name}: one object per file");
    docs.remove(0)
}

/// The keys of a mapping, each checked against `allowed`; returns the mapping.
fn keys<'a>(y: &'a Yaml, what: &str, allowed: &[&str]) -> &'a yaml_rust2::yaml::Hash {
    let map = y
        .as_hash()
        .unwrap_or_else(|| panic!("{what}: not a mapping: {y:?}"));
    for k in map.keys() {
        let k = k
            .as_str()
            .unwrap_or_else(|| panic!("{what}: key {k:?} is not a string"));
        assert!(
            allowed.contains(&k),
            "{what}: `{k}` is not a field of the API object"
        );
    }
    map
}

fn string<'a>(y: &'a Yaml, what: &str) -> &'a str {
    y.as_str()
        .unwrap_or_else(|| panic!("{what}: expected a string, got {y:?}"))
}

fn list<'a>(y: &'a Yaml, what: &str) -> &'a Vec<Yaml> {
    y.as_vec()
        .unwrap_or_else(|| panic!("{what}: expected a list, got {y:?}"))
}

/// RFC 1123 label: what Kubernetes requires of container, volume and object names.
fn dns_label(s: &str, what: &str) {
    let ok = !s.is_empty()
        && s.len() <= 63
        && s.bytes()
            .all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'-')
        && !s.starts_with('-')
        && !s.ends_with('-');
    assert!(ok, "{what}: `{s}` is not a DNS label");
}

fn object<'a>(y: &'a Yaml, api: &str, kind: &str, what: &str) -> &'a str {
    keys(y, what, &["apiVersion", "kind", "metadata", "spec"]);
    assert_eq!(string(&y["apiVersion"], what), api, "{what}: apiVersion");
    assert_eq!(string(&y["kind"], what), kind, "{what}: kind");
    keys(
        &y["metadata"],
        what,
        &["name", "labels", "annotations", "namespace"],
    );
    let name = string(&y["metadata"]["name"], what);
    dns_label(name, what);
    name
}

fn quantity(y: &Yaml, what: &str) {
    let s = string(y, what);
    let digits = s.trim_end_matches(|c: char| c.is_ascii_alphabetic());
    let unit = &s[digits.len()..];
    assert!(
        digits.parse::<f64>().is_ok() && ["", "m", "Ki", "Mi", "Gi", "Ti"].contains(&unit),
        "{what}: `{s}` is not a quantity"
    );
}

/// A container as the test runs it: its name, command and environment.
type Container = (String, Vec<String>, HashMap<String, String>);

/// A Job's pod template; returns each container's (name, command, env).
fn pod_template(y: &Yaml, claim: &str, what: &str) -> Vec<Container> {
    keys(y, what, &["metadata", "spec"]);
    let spec = &y["spec"];
    keys(
        spec,
        what,
        &[
            "restartPolicy",
            "containers",
            "volumes",
            "initContainers",
            "nodeSelector",
        ],
    );
    let restart = string(&spec["restartPolicy"], what);
    assert!(
        ["Never", "OnFailure"].contains(&restart),
        "{what}: a Job's restartPolicy"
    );
    let mut volumes = Vec::new();
    for v in list(&spec["volumes"], what) {
        keys(v, what, &["name", "persistentVolumeClaim", "emptyDir"]);
        let name = string(&v["name"], what);
        dns_label(name, what);
        keys(
            &v["persistentVolumeClaim"],
            what,
            &["claimName", "readOnly"],
        );
        assert_eq!(
            string(&v["persistentVolumeClaim"]["claimName"], what),
            claim
        );
        volumes.push(name.to_string());
    }
    let mut out = Vec::new();
    for c in list(&spec["containers"], what) {
        keys(
            c,
            what,
            &[
                "name",
                "image",
                "command",
                "args",
                "env",
                "resources",
                "volumeMounts",
            ],
        );
        let name = string(&c["name"], what);
        dns_label(name, what);
        assert!(!string(&c["image"], what).is_empty());
        let command: Vec<String> = list(&c["command"], what)
            .iter()
            .map(|a| string(a, what).to_string())
            .collect();
        let mut env = HashMap::new();
        if !c["env"].is_badvalue() {
            for e in list(&c["env"], what) {
                keys(e, what, &["name", "value", "valueFrom"]);
                env.insert(
                    string(&e["name"], what).to_string(),
                    string(&e["value"], what).to_string(),
                );
            }
        }
        keys(&c["resources"], what, &["requests", "limits"]);
        for (k, v) in keys(&c["resources"]["requests"], what, &["cpu", "memory"]) {
            quantity(v, &format!("{what} {k:?}"));
        }
        for m in list(&c["volumeMounts"], what) {
            keys(m, what, &["name", "mountPath", "readOnly", "subPath"]);
            assert!(volumes.contains(&string(&m["name"], what).to_string()));
            assert!(string(&m["mountPath"], what).starts_with('/'));
        }
        out.push((name.to_string(), command, env));
    }
    out
}

fn job(y: &Yaml, claim: &str, what: &str) -> (i64, Vec<Container>) {
    object(y, "batch/v1", "Job", what);
    let spec = &y["spec"];
    keys(
        spec,
        what,
        &[
            "completionMode",
            "completions",
            "parallelism",
            "backoffLimit",
            "backoffLimitPerIndex",
            "template",
            "ttlSecondsAfterFinished",
        ],
    );
    let completions = spec["completions"]
        .as_i64()
        .expect("completions: an integer");
    assert!(completions >= 1);
    for k in ["parallelism", "backoffLimit", "backoffLimitPerIndex"] {
        assert!(
            spec[k].is_badvalue() || spec[k].as_i64().is_some_and(|v| v >= 0),
            "{what}: {k}"
        );
    }
    if !spec["completionMode"].is_badvalue() {
        assert!(["NonIndexed", "Indexed"].contains(&string(&spec["completionMode"], what)));
    }
    (completions, pod_template(&spec["template"], claim, what))
}

/// Runs a container command (`sh -c SCRIPT`) as its pod would: `lancer` on PATH, /work and
/// /opt/lancer/scenes mapped into `root`.
fn run_pod(command: &[String], env: &HashMap<String, String>, root: &Path, bin: &Path) {
    assert_eq!(
        &command[..2],
        ["sh", "-c"],
        "the commands run a shell script"
    );
    // The scenes' path last: it may itself hold "/work".
    let script = command[2]
        .replace("/opt/lancer/scenes", "\u{0}scenes")
        .replace("/work", root.to_str().unwrap())
        .replace("\u{0}scenes", common::repo("scenes").to_str().unwrap());
    let path = format!(
        "{}:{}",
        bin.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let o = Command::new("sh")
        .args(["-c", &script])
        .envs(env)
        .env("PATH", path)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "{script}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// A directory holding `lancer`, a link to the binary under test.
fn lancer_on_path(dir: &Path) -> PathBuf {
    let bin = dir.join("bin");
    std::fs::create_dir_all(&bin).unwrap();
    std::os::unix::fs::symlink(env!("CARGO_BIN_EXE_lancer"), bin.join("lancer")).unwrap();
    bin
}

#[test]
fn kubernetes_manifests_are_valid_and_their_commands_merge_to_the_single_render() {
    let pvc = load("pvc.yaml");
    let claim = object(&pvc, "v1", "PersistentVolumeClaim", "pvc.yaml");
    keys(
        &pvc["spec"],
        "pvc.yaml",
        &["accessModes", "resources", "storageClassName"],
    );
    let modes: Vec<&str> = list(&pvc["spec"]["accessModes"], "pvc.yaml")
        .iter()
        .map(|m| string(m, "pvc.yaml"))
        .collect();
    assert!(
        modes.contains(&"ReadWriteMany"),
        "pods on several nodes share it"
    );
    keys(&pvc["spec"]["resources"], "pvc.yaml", &["requests"]);
    quantity(
        &pvc["spec"]["resources"]["requests"]["storage"],
        "pvc.yaml storage",
    );

    let render = load("render-job.yaml");
    assert_eq!(
        string(&render["spec"]["completionMode"], "render"),
        "Indexed"
    );
    let (completions, containers) = job(&render, claim, "render-job.yaml");
    let [(_, render_command, render_env)] = &containers[..] else {
        panic!("one render container")
    };
    assert_eq!(
        render_env["PARTS"],
        completions.to_string(),
        "completions = PARTS"
    );
    let merge = load("merge-job.yaml");
    let (one, containers) = job(&merge, claim, "merge-job.yaml");
    assert_eq!(one, 1);
    let [(_, merge_command, merge_env)] = &containers[..] else {
        panic!("one merge container")
    };

    let dir = tempfile::tempdir().unwrap();
    let bin = lancer_on_path(dir.path());
    let work = dir.path().join("work");
    std::fs::create_dir(&work).unwrap();
    for index in 0..completions {
        let mut env = render_env.clone();
        env.insert("JOB_COMPLETION_INDEX".into(), index.to_string());
        run_pod(render_command, &env, &work, &bin);
    }
    run_pod(merge_command, merge_env, &work, &bin);
    let single = dir.path().join("single.png");
    let o = Command::new(env!("CARGO_BIN_EXE_lancer"))
        .args([
            "render",
            common::repo("scenes/seed-room.toml").to_str().unwrap(),
            "-o",
        ])
        .arg(&single)
        .output()
        .unwrap();
    assert!(o.status.success());
    assert_eq!(
        std::fs::read(work.join("out/seed-room.png")).unwrap(),
        std::fs::read(&single).unwrap(),
        "the merged image is the single render's"
    );
}

/// The Slurm array task and merge job scripts, run as Slurm runs them (without Slurm).
#[test]
fn slurm_scripts_split_and_merge_to_the_single_render() {
    let dir = tempfile::tempdir().unwrap();
    let bin = lancer_on_path(dir.path());
    let parts = dir.path().join("parts");
    std::fs::create_dir(&parts).unwrap();
    let scene = common::repo("scenes/seed-room-glossy.toml");
    let flags = ["--width", "96", "--height", "64", "--spp", "2"];
    let script = |name: &str| common::repo(&format!("deploy/slurm/{name}"));
    let count = 3;
    for task in 0..count {
        let o = Command::new(script("render-array.sbatch"))
            .arg(&scene)
            .arg(&parts)
            .arg(count.to_string())
            .args(flags)
            .env("SLURM_ARRAY_TASK_ID", task.to_string())
            .env("LANCER", bin.join("lancer"))
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let merged = dir.path().join("merged.png");
    let run_merge = || {
        Command::new(script("merge.sbatch"))
            .arg(&parts)
            .arg(&merged)
            .env("LANCER", bin.join("lancer"))
            .output()
            .unwrap()
    };
    assert!(run_merge().status.success());
    let single = dir.path().join("single.png");
    let o = Command::new(env!("CARGO_BIN_EXE_lancer"))
        .arg("render")
        .arg(&scene)
        .arg("-o")
        .arg(&single)
        .args(flags)
        .output()
        .unwrap();
    assert!(o.status.success());
    assert_eq!(
        std::fs::read(&merged).unwrap(),
        std::fs::read(&single).unwrap()
    );
    // A lost part: the merge job fails and leaves the earlier image alone.
    std::fs::remove_file(parts.join("part-1.exr")).unwrap();
    std::fs::remove_file(&merged).unwrap();
    let o = run_merge();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("missing"));
    assert!(!merged.exists());
}
