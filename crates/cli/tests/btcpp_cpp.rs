//! BehaviorTree.CPP conformance against the C++ library itself, with ports: trees exported by
//! `person-search plan` load unchanged (every port, the TreeNodesModel, the SubTree) in
//! BehaviorTree.CPP 4.10 built from the vendored source, with WaitForPerson, SearchPath and
//! ReturnTo registered as port-declaring nodes (`btcpp_cpp/main.cpp`), and ticking them with
//! scripted leaf outcomes gives the project's own executor's trace, status and tick count;
//! every input port is read with its declared type (the Nav2 PoseStamped and Path strings with
//! Nav2's conversion) and holds the exported value, and the found person's id and pose reach
//! `ReturnTo` and, through `<SubTree ID="PersonSearch">` (with `_autoremap` and through the
//! SubTree model's default remapping), the caller.
//!
//! BehaviorTree.CPP is built once from `../shared/vendor/BehaviorTree.CPP-4.10.0.tar.gz` into
//! `target/btcpp-4.10.0-<hash of the tarball>/` (about a minute on 2 free cores), the harness
//! into `target/btcpp-harness-<hash>/`; both are reused while their inputs are unchanged.
//! Needs `cmake`, `make` and a C++17 compiler; without them, or without the tarball, the test
//! prints SKIP. With `PERSON_SEARCH_REQUIRE_BTCPP_CPP` set (as `.ci/run` does) a missing tool
//! is a failure; a missing `../shared` still skips.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::PathBuf;
use std::process::Command;

use person_search_core::runtime::{Executor, Status};
use person_search_io::bt_xml::{NODE_MODELS, XmlNode, parse_path, parse_pose_stamped, read_tree};
use person_search_sim::execution::scripted::Script;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::btcpp::{leaf_names, status_name, to_scripted};
use crate::plan::small_world;
use crate::util::{assert_clean_failure, run, s};

const TARBALL: &str = "BehaviorTree.CPP-4.10.0.tar.gz";
const SOURCE_DIR: &str = "BehaviorTree.CPP-4.10.0";

/// Prints SKIP; a failure instead for a missing tool when `PERSON_SEARCH_REQUIRE_BTCPP_CPP` is
/// set (a missing `../shared` always skips, as the tests on shared data do).
fn skip(reason: &str, tool: bool) -> Option<PathBuf> {
    assert!(
        !tool || std::env::var_os("PERSON_SEARCH_REQUIRE_BTCPP_CPP").is_none(),
        "PERSON_SEARCH_REQUIRE_BTCPP_CPP is set but {reason}"
    );
    let _ = writeln!(std::io::stderr(), "SKIP btcpp C++ conformance: {reason}");
    None
}

/// FNV-1a, 64 bits: a cache key, not a security check.
fn fnv(parts: &[&[u8]]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for p in parts {
        for &b in p.iter().chain(&[0xff]) {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    }
    format!("{h:016x}")
}

fn target_dir() -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR").map_or_else(
        || PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../target"),
        PathBuf::from,
    )
}

fn tool_ok(cmd: &str) -> bool {
    Command::new(cmd)
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success())
}

fn sh(cmd: &mut Command, what: &str) -> Result<(), String> {
    let out = cmd.output().map_err(|e| format!("{what}: {e}"))?;
    if out.status.success() {
        Ok(())
    } else {
        let err = String::from_utf8_lossy(&out.stderr);
        let log = String::from_utf8_lossy(&out.stdout);
        let tail = |t: &str| t.lines().rev().take(30).collect::<Vec<_>>().join("\n");
        Err(format!("{what} failed:\n{}\n{}", tail(&log), tail(&err)))
    }
}

/// Builds (or reuses) BehaviorTree.CPP and the harness; the harness binary, or `None` after a
/// printed SKIP.
fn harness() -> Option<PathBuf> {
    let vendor = std::env::var_os("PERSON_SEARCH_VENDOR").map_or_else(
        || PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/vendor"),
        PathBuf::from,
    );
    let tarball = vendor.join(TARBALL);
    let Ok(bytes) = std::fs::read(&tarball) else {
        return skip(
            &format!("{} not found (set PERSON_SEARCH_VENDOR)", tarball.display()),
            false,
        );
    };
    for tool in ["cmake", "c++", "make"] {
        if !tool_ok(tool) {
            return skip(
                &format!("{tool} not found (apt-get install cmake g++ make)"),
                true,
            );
        }
    }
    let key = fnv(&[&bytes]);
    let target = target_dir();
    let lib = target.join(format!("btcpp-4.10.0-{key}"));
    if !lib.join("install/lib/cmake/behaviortree_cpp").is_dir() {
        let started = std::time::Instant::now();
        let tmp = target.join(format!("btcpp-4.10.0-{key}.tmp{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&tmp);
        std::fs::create_dir_all(&tmp).unwrap();
        let build = || -> Result<(), String> {
            sh(
                Command::new("tar")
                    .arg("xzf")
                    .arg(&tarball)
                    .arg("-C")
                    .arg(&tmp),
                "tar",
            )?;
            sh(
                Command::new("cmake")
                    .arg("-S")
                    .arg(tmp.join(SOURCE_DIR))
                    .arg("-B")
                    .arg(tmp.join("build"))
                    .args([
                        "-DCMAKE_BUILD_TYPE=Release",
                        "-DBTCPP_GROOT_INTERFACE=OFF",
                        "-DBTCPP_SQLITE_LOGGING=OFF",
                        "-DBTCPP_EXAMPLES=OFF",
                        "-DBTCPP_UNIT_TESTS=OFF",
                        "-DBTCPP_BUILD_TOOLS=OFF",
                        "-DBUILD_TESTING=OFF",
                    ])
                    .arg(format!(
                        "-DCMAKE_INSTALL_PREFIX={}",
                        tmp.join("install").display()
                    )),
                "cmake configure (BehaviorTree.CPP)",
            )?;
            sh(
                Command::new("cmake")
                    .arg("--build")
                    .arg(tmp.join("build"))
                    .args(["-j2"]),
                "cmake build (BehaviorTree.CPP)",
            )?;
            sh(
                Command::new("cmake")
                    .arg("--install")
                    .arg(tmp.join("build")),
                "cmake install (BehaviorTree.CPP)",
            )?;
            // The complete install appears at once (its CMake package is relocatable).
            let _ = std::fs::remove_dir_all(&lib);
            std::fs::create_dir_all(&lib).map_err(|e| e.to_string())?;
            std::fs::rename(tmp.join("install"), lib.join("install")).map_err(|e| e.to_string())
        };
        let r = build();
        let _ = std::fs::remove_dir_all(&tmp);
        if let Err(e) = r {
            let _ = std::fs::remove_dir_all(&lib);
            panic!("{e}");
        }
        let _ = writeln!(
            std::io::stderr(),
            "built BehaviorTree.CPP 4.10.0 into {} in {:.0} s",
            lib.display(),
            started.elapsed().as_secs_f64()
        );
    }
    let src = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/btcpp_cpp");
    let main = std::fs::read(src.join("main.cpp")).unwrap();
    let cmake = std::fs::read(src.join("CMakeLists.txt")).unwrap();
    let hkey = fnv(&[key.as_bytes(), &main, &cmake]);
    let hdir = target.join(format!("btcpp-harness-{hkey}"));
    let exe = hdir.join("btcpp_harness");
    if !exe.is_file() {
        let started = std::time::Instant::now();
        let build = hdir.join("build");
        let r = sh(
            Command::new("cmake")
                .arg("-S")
                .arg(&src)
                .arg("-B")
                .arg(&build)
                .arg("-DCMAKE_BUILD_TYPE=Release")
                .arg(format!(
                    "-DCMAKE_PREFIX_PATH={}",
                    lib.join("install").display()
                )),
            "cmake configure (harness)",
        )
        .and_then(|()| {
            sh(
                Command::new("cmake").arg("--build").arg(&build).arg("-j2"),
                "cmake build (harness)",
            )
        });
        if let Err(e) = r {
            panic!("{e}");
        }
        // The complete binary appears atomically.
        std::fs::rename(build.join("btcpp_harness"), &exe).unwrap();
        let _ = writeln!(
            std::io::stderr(),
            "built the BehaviorTree.CPP harness in {:.0} s",
            started.elapsed().as_secs_f64()
        );
    }
    Some(exe)
}

/// What one harness run printed.
#[derive(Debug, Default)]
struct HarnessRun {
    trace: Vec<String>,
    inputs: Vec<(String, String, String)>,
    found: Vec<String>,
    returned: Option<String>,
    caller: Option<String>,
    status: String,
    ticks: u64,
}

fn parse_run(stdout: &str) -> HarnessRun {
    let mut r = HarnessRun::default();
    for line in stdout.lines() {
        let (kind, rest) = line.split_once(' ').unwrap_or((line, ""));
        match kind {
            "trace" => r.trace.push(rest.to_string()),
            "input" => {
                let mut it = rest.splitn(3, ' ');
                let (a, b, c) = (it.next(), it.next(), it.next());
                r.inputs
                    .push((a.unwrap().into(), b.unwrap().into(), c.unwrap_or("").into()));
            }
            "found" => r.found.push(rest.to_string()),
            "return" => r.returned = Some(rest.to_string()),
            "caller" => r.caller = Some(rest.to_string()),
            "status" => r.status = rest.to_string(),
            "ticks" => r.ticks = rest.parse().unwrap(),
            _ => panic!("unexpected harness line {line:?}"),
        }
    }
    r
}

/// Equal field by field (`;`-separated): the same strings, or numbers within 1e-9.
fn same_value(exported: &str, read: &str) -> bool {
    let a: Vec<&str> = exported.split(';').collect();
    let b: Vec<&str> = read.split(';').collect();
    a.len() == b.len()
        && a.iter().zip(&b).all(|(x, y)| {
            x == y
                || matches!((x.parse::<f64>(), y.parse::<f64>()),
                    (Ok(u), Ok(v)) if (u - v).abs() <= 1e-9 * u.abs().max(1.0))
        })
}

fn leaf_ports(node: &XmlNode, out: &mut Vec<(String, Vec<(String, String)>)>) {
    match node {
        XmlNode::Sequence { children, .. } | XmlNode::Fallback { children, .. } => {
            for c in children {
                leaf_ports(c, out);
            }
        }
        XmlNode::Action { name, ports, .. } => {
            out.push((name.clone().unwrap_or_default(), ports.clone()));
        }
    }
}

/// The harness is strict: an undeclared port, a PoseStamped BehaviorTree.CPP cannot convert and
/// a frame id other than the expected one are errors.
fn refuses_what_it_should(exe: &std::path::Path, text: &str, dir: &std::path::Path) {
    let scripts = dir.join("empty_scripts.txt");
    std::fs::write(&scripts, "").unwrap();
    let goal = text.split("goal_pose=\"0;map;").nth(1).unwrap();
    let cases = [
        (
            text.replace(
                "<ReturnTo name=\"R_P0\"",
                "<ReturnTo name=\"R_P0\" speed=\"1\"",
            ),
            "map",
            "[speed]",
        ),
        (
            text.replace(
                &format!("goal_pose=\"0;map;{goal}"),
                &format!("goal_pose=\"map;{goal}"),
            ),
            "map",
            "can not be converted",
        ),
        (text.to_string(), "odom", "frame_id map"),
    ];
    for (k, (bad, frame, want)) in cases.into_iter().enumerate() {
        let path = dir.join(format!("bad_{k}.xml"));
        std::fs::write(&path, bad).unwrap();
        // Start every leaf: scripts all FAILURE, so each reads its inputs.
        let out = Command::new(exe)
            .args(["run", "direct", frame])
            .arg(&path)
            .arg(&scripts)
            .arg("1000")
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            !out.status.success() && err.contains(want),
            "case {k}: {err}"
        );
    }
}

#[test]
fn exported_trees_load_with_their_ports_and_tick_the_same_in_behaviortree_cpp() {
    let Some(exe) = harness() else {
        return;
    };
    // The harness declares exactly the exporter's ports (name, direction, type).
    let out = Command::new(&exe).arg("manifest").output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut theirs: Vec<String> = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(str::to_string)
        .collect();
    let mut ours: Vec<String> = NODE_MODELS
        .iter()
        .filter(|m| m.kind == "Action")
        .flat_map(|m| {
            m.ports.iter().map(move |p| {
                let dir = p.direction.tag().trim_end_matches("_port");
                format!("port {} {dir} {} {}", m.id, p.name, p.kind)
            })
        })
        .collect();
    theirs.sort();
    ours.sort();
    assert_eq!(
        theirs, ours,
        "harness ports vs the exporter's TreeNodesModel"
    );

    let dir = tempfile::tempdir().unwrap();
    let (map, model) = small_world(dir.path());
    let mut rng = ChaCha8Rng::seed_from_u64(13);
    let mut runs = 0;
    for (k, (at, frame)) in [("2,2", "map"), ("12,3", "odom"), ("5,8", "map")]
        .into_iter()
        .enumerate()
    {
        for strategy in ["psbt", "psbt-exact", "gm", "rnd", "nw", "w"] {
            let out = dir.path().join(format!("plan_{k}_{strategy}"));
            let r = run(&[
                "plan",
                "--map",
                s(&map),
                "--model",
                s(&model),
                "--at",
                at,
                "--strategy",
                strategy,
                "--frame-id",
                frame,
                "--out",
                s(&out),
            ]);
            assert_eq!(r.code, Some(0), "{r:?}");
            let tree_path = out.join("tree.xml");
            let text = std::fs::read_to_string(&tree_path).unwrap();
            let tree = read_tree(&text).unwrap();
            let mut names = Vec::new();
            leaf_names(&tree.root, &mut names);
            let mut ports = Vec::new();
            leaf_ports(&tree.root, &mut ports);
            if k == 0 && strategy == "psbt" {
                refuses_what_it_should(&exe, &text, dir.path());
            }
            for rep in 0..3 {
                let scripts: Vec<(String, Vec<Status>)> = names
                    .iter()
                    .map(|n| (n.clone(), Script::random(&mut rng, 0.35).statuses()))
                    .collect();
                let mut ex = Executor::new(to_scripted(&tree.root, &scripts));
                let mut trace = Vec::new();
                let status = ex.run(&mut trace, 1000, |_| {});
                let script_path = dir.path().join(format!("scripts_{k}_{strategy}_{rep}.txt"));
                let mut script_text = String::new();
                for (n, s) in &scripts {
                    let words: Vec<&str> = s.iter().map(|x| status_name(*x)).collect();
                    writeln!(script_text, "{n} {}", words.join(" ")).unwrap();
                }
                std::fs::write(&script_path, script_text).unwrap();
                for mode in ["direct", "autoremap", "model"] {
                    let case = format!("{strategy} at {at}, script {rep}, {mode}");
                    let out = Command::new(&exe)
                        .args(["run", mode, frame])
                        .arg(&tree_path)
                        .arg(&script_path)
                        .arg("1000")
                        .output()
                        .unwrap();
                    assert!(
                        out.status.success(),
                        "{case}: harness failed: {}",
                        String::from_utf8_lossy(&out.stderr)
                    );
                    let h = parse_run(&String::from_utf8(out.stdout).unwrap());
                    assert_eq!(h.trace, trace, "{case}");
                    assert_eq!(h.status, status_name(status), "{case}");
                    assert_eq!(h.ticks, ex.ticks(), "{case}");
                    // Every literal port of every started leaf was read, typed, as exported.
                    for (leaf, leaf_ports) in &ports {
                        if !trace.contains(&format!("+{leaf}")) {
                            continue;
                        }
                        for (port, value) in leaf_ports {
                            if value.starts_with('{') {
                                continue;
                            }
                            let read = h
                                .inputs
                                .iter()
                                .find(|(l, p, _)| l == leaf && p == port)
                                .unwrap_or_else(|| panic!("{case}: {leaf}.{port} was not read"));
                            assert!(
                                same_value(value, &read.2),
                                "{case}: {leaf}.{port}: exported {value:?}, read {:?}",
                                read.2
                            );
                        }
                    }
                    // The person found reaches ReturnTo and the caller.
                    let returning = trace.iter().position(|t| t == "+R_P0");
                    if let Some(i) = returning {
                        let finder = trace[i - 1].trim_start_matches('+');
                        assert_eq!(h.found, vec![finder.to_string()], "{case}");
                        let returned = h.returned.as_deref().unwrap();
                        assert!(
                            returned.starts_with(&format!("person@{finder} 0;{frame};")),
                            "{case}: {returned}"
                        );
                        if mode != "direct" && status == Status::Success {
                            assert_eq!(h.caller.as_deref(), Some(returned), "{case}");
                        } else {
                            assert_eq!(h.caller, None, "{case}");
                        }
                    } else {
                        assert!(h.found.is_empty() && h.returned.is_none(), "{case}");
                    }
                    runs += 1;
                }
            }
        }
    }
    assert_eq!(runs, 3 * 6 * 3 * 3);
}

#[test]
fn nav2_ports_hold_the_plan_and_bad_frame_ids_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let (map, model) = small_world(dir.path());
    let out = dir.path().join("plan");
    let r = run(&[
        "plan",
        "--map",
        s(&map),
        "--model",
        s(&model),
        "--at",
        "4,6",
        "--strategy",
        "psbt",
        "--frame-id",
        "robot_1/map",
        "--out",
        s(&out),
    ]);
    assert_eq!(r.code, Some(0), "{r:?}");
    let tree = read_tree(&std::fs::read_to_string(out.join("tree.xml")).unwrap()).unwrap();
    let mut leaves = Vec::new();
    leaf_ports(&tree.root, &mut leaves);
    let get = |ports: &[(String, String)], k: &str| -> String {
        ports.iter().find(|(n, _)| n == k).unwrap().1.clone()
    };
    let (mut waits, mut searches) = (0, 0);
    for (name, ports) in &leaves {
        assert_eq!(get(ports, "person_pose"), "{person_pose}", "{name}");
        assert_eq!(get(ports, "person_id"), "{person_id}", "{name}");
        let (pose_port, legacy) = match &name[..2] {
            "W_" => ("wait_pose", "pose"),
            _ => ("goal_pose", "goal"),
        };
        let p = parse_pose_stamped(&get(ports, pose_port)).unwrap();
        assert_eq!((p.stamp, p.frame_id.as_str()), (0, "robot_1/map"), "{name}");
        let xy_yaw: Vec<f64> = get(ports, legacy)
            .split(';')
            .map(|v| v.parse().unwrap())
            .collect();
        assert!(
            (p.position[0] - xy_yaw[0]).abs() < 1e-9 && (p.position[1] - xy_yaw[1]).abs() < 1e-9
        );
        let dyaw = (p.yaw() - xy_yaw[2]).sin().abs();
        assert!(dyaw < 1e-4, "{name}: PoseStamped and x;y;yaw disagree");
        if name.starts_with("W_") {
            waits += 1;
            // People are expected around x = 16 m: waits face that way.
            let x = p.position[0];
            if (x - 16.0).abs() > 1.0 {
                assert!(
                    p.yaw().cos() * (16.0 - x) > 0.0,
                    "{name} at x = {x} faces yaw {}",
                    p.yaw()
                );
            }
        } else if name.starts_with("S_") {
            searches += 1;
            let (frame, path) = parse_path(&get(ports, "path")).unwrap();
            assert_eq!(frame, "robot_1/map");
            assert!(path.len() >= 2, "{name}");
            let last = path.last().unwrap();
            let d = (last.position[0] - p.position[0]).hypot(last.position[1] - p.position[1]);
            assert!(d < 0.5, "{name}: the path ends {d} m from the goal");
            assert!((last.yaw() - p.yaw()).sin().abs() < 1e-4, "{name}");
        }
    }
    assert!(waits + searches >= 2, "{leaves:?}");
    for bad in ["a;b", "two words", "{map}", ""] {
        let r = run(&[
            "plan",
            "--map",
            s(&map),
            "--model",
            s(&model),
            "--at",
            "4,6",
            "--frame-id",
            bad,
            "--out",
            s(&dir.path().join("bad")),
        ]);
        assert_clean_failure(&r, &["--frame-id"]);
        assert!(!dir.path().join("bad").exists());
    }
}
