//! `arlpipe sim` end to end: the files it writes, and exit code 2 with a clear message for
//! bad input.

use std::process::Command;

fn arlpipe(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_arlpipe")).args(args).output().expect("arlpipe runs")
}

#[test]
fn sim_writes_frames_observations_gif_csv_and_map() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("po2");
    let o = arlpipe(&[
        "sim", "--benchmark", "po", "--task", "2", "--policy", "scripted", "--episodes", "2", "--seed", "5",
        "--max-steps", "4", "--out", out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for e in 1..=2 {
        for f in [format!("ep{e}.gif"), format!("ep{e}_map.png"), format!("ep{e}/camera_000.png"), format!("ep{e}/obs_004.png")] {
            assert!(out.join(&f).is_file(), "missing {f}");
        }
        let png = std::fs::read(out.join(format!("ep{e}/obs_000.png"))).unwrap();
        assert_eq!(&png[1..4], b"PNG");
    }
    let csv = std::fs::read_to_string(out.join("rewards.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().collect();
    assert_eq!(rows[0], "episode,step,action,reward,return,terminal,x,y,yaw");
    assert_eq!(rows.len(), 1 + 2 * 4, "4 steps per episode");
    assert!(rows[1].starts_with("1,1,"));
}

#[test]
fn sim_bad_input_exits_2_and_names_the_choices() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let cases: [(&[&str], &str); 5] = [
        (&["sim", "--benchmark", "gazebo", "--out", out], "lf, po, rp"),
        (&["sim", "--benchmark", "po", "--task", "5", "--out", out], "1..=4"),
        (&["sim", "--benchmark", "po", "--task", "0", "--out", out], "1..=4"),
        (&["sim", "--benchmark", "rp", "--param", "speed_scale=-1", "--out", out], "speed_scale"),
        (&["sim", "--benchmark", "lf", "--policy", "clever", "--out", out], "scripted, random"),
    ];
    for (args, needle) in cases {
        let o = arlpipe(args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
    }
    let o = arlpipe(&["sim", "--benchmark", "lf", "--param", "camera_sise=100", "--out", out]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("camera_sise"));
}

#[test]
fn sim_help_lists_only_its_own_flags_and_cache_flags_work_before_or_after_a_verb() {
    let help = String::from_utf8_lossy(&arlpipe(&["sim", "--help"]).stdout).into_owned();
    assert!(help.contains("--benchmark") && !help.contains("--cache") && !help.contains("--reports"), "{help}");
    let help = String::from_utf8_lossy(&arlpipe(&["status", "--help"]).stdout).into_owned();
    assert!(help.contains("--cache"), "{help}");
    // the same cache named before the verb, after it, or by the environment
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("toy.yaml");
    std::fs::write(&file, "name: t\nbenchmarks: [toy]\nseeds: [1]\ndefaults: {tasks: 1}\nmethods:\n  sum: {kind: toy_sum}\nreports: []\n").unwrap();
    let (f, cache) = (file.to_str().unwrap(), dir.path().join("c"));
    let c = cache.to_str().unwrap();
    let o = arlpipe(&["--cache", c, "run", f]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for args in [vec!["plan", f, "--cache", c], vec!["--cache", "elsewhere", "plan", f, "--cache", c]] {
        let o = arlpipe(&args);
        let out = String::from_utf8_lossy(&o.stdout).into_owned();
        assert!(o.status.success() && out.contains("cached") && !out.contains("to run"), "{args:?}: {out}");
    }
    let o = Command::new(env!("CARGO_BIN_EXE_arlpipe")).args(["plan", f]).env("ARLPIPE_CACHE", c).output().unwrap();
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(o.status.success() && !out.contains("to run"), "{out}");
}

/// The yaw change of every non-terminal step after the first of each episode of
/// `rewards.csv`, with the step's action.
fn turns_of(csv: &str) -> Vec<(usize, f32)> {
    let rows: Vec<Vec<String>> = csv.lines().skip(1).map(|l| l.split(',').map(str::to_string).collect()).collect();
    let mut out = Vec::new();
    for w in rows.windows(2) {
        let (prev, row) = (&w[0], &w[1]);
        if prev[0] != row[0] || row[5] == "1" {
            continue;
        }
        let yaw = |r: &Vec<String>| r[8].parse::<f32>().unwrap();
        let d = (yaw(row) - yaw(prev) + std::f32::consts::PI).rem_euclid(std::f32::consts::TAU) - std::f32::consts::PI;
        out.push((row[2].parse().unwrap(), d));
    }
    out
}

#[test]
fn sim_shows_every_turning_action_turning_3_8_degrees_per_step_and_max_turn_rate_0_lifts_it() {
    let dir = tempfile::tempdir().unwrap();
    // (benchmark, its turning actions, the turn per step without a limit)
    for (bench, turning, unlimited) in [("po", &[1usize, 2][..], 0.593f32), ("lf", &[0, 1, 3, 4][..], 0.111)] {
        for param in ["max_turn_rate=1", "max_turn_rate=0"] {
            let out = dir.path().join(format!("{bench}-{param}"));
            let o = arlpipe(&[
                "sim", "--benchmark", bench, "--policy", "random", "--episodes", "3", "--seed", "3", "--max-steps", "30",
                "--param", param, "--out", out.to_str().unwrap(),
            ]);
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            let turns = turns_of(&std::fs::read_to_string(out.join("rewards.csv")).unwrap());
            let turned: Vec<f32> = turns.iter().filter(|(a, _)| turning.contains(a)).map(|(_, d)| d.abs()).collect();
            assert!(turned.len() >= 5, "{bench}: {} turning steps", turned.len());
            for d in &turned {
                if param.ends_with("=1") {
                    // 1 rad/s for 1/15 s: 3.82°, whatever the wheel speeds ask for
                    assert!((d - 1.0 / 15.0).abs() < 3e-4, "{bench}: a turning step turned {}°", d.to_degrees());
                } else if bench == "po" {
                    assert!((d - unlimited).abs() < 0.01, "{bench} without a limit: {}°", d.to_degrees());
                } else {
                    // LF's soft turns (6.4°) and hard ones (19.1°)
                    assert!(*d > unlimited - 0.01, "{bench} without a limit: {}°", d.to_degrees());
                }
            }
            for (a, d) in &turns {
                if !turning.contains(a) {
                    assert!(d.abs() < 3e-4, "{bench}: action {a} turned {d} rad");
                }
            }
        }
    }
}
