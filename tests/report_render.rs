//! Reports rendered from a small synthetic `ReportInput`: every table cell and figure file is
//! there, PNGs are real images of the expected size, LaTeX compiles (where pdflatex is
//! installed), missing cells are marked missing, names the data lacks are errors naming what
//! exists, and the same input gives the same bytes.

use arlpipe::report::{
    EvalRecord, ImageGrid, ImagesSpec, PnmLayout, PnmTableSpec, ReportError, ReportInput, ReportSpec, SummaryTableSpec,
    TrainEpisode, render,
};
use std::collections::BTreeMap;
use std::path::Path;

const N: usize = 3;
const SEEDS: [u64; 2] = [1, 2];
const BENCHES: [&str; 2] = ["po", "lf"];

/// The synthetic grid: ddqn-er with M ∈ {1000, 5000} and arl without a grid.
fn series() -> Vec<(&'static str, BTreeMap<String, serde_json::Value>)> {
    let m = |v: u64| BTreeMap::from([("M".to_string(), serde_json::json!(v))]);
    vec![("ddqn-er", m(1000)), ("ddqn-er", m(5000)), ("arl", BTreeMap::new())]
}

/// P[m][n] of one run, chosen so that tasks are forgotten (values fall along a row).
fn value(bench: usize, series: usize, seed: u64, m: usize, n: usize) -> f64 {
    10.0 * m as f64 - 2.0 * (n - m) as f64 + series as f64 * 1.5 + bench as f64 * 0.25 + seed as f64 * 0.5
}

fn input() -> ReportInput {
    let mut evals = Vec::new();
    let mut train = Vec::new();
    for (b, bench) in BENCHES.iter().enumerate() {
        for (s, (method, params)) in series().into_iter().enumerate() {
            for seed in SEEDS {
                for n in 1..=N {
                    for m in 1..=n {
                        evals.push(EvalRecord {
                            benchmark: bench.to_string(),
                            method: method.to_string(),
                            params: params.clone(),
                            seed,
                            trained_task: n,
                            eval_task: m,
                            mean_return: value(b, s, seed, m, n),
                            episodes: 25,
                            run_id: format!("{bench}{s}{seed}{m}{n}{}", "0".repeat(59)),
                            reference: false,
                        });
                    }
                    for e in 0..10u64 {
                        train.push(TrainEpisode {
                            benchmark: bench.to_string(),
                            method: method.to_string(),
                            params: params.clone(),
                            seed,
                            task: n,
                            end_step: (n as u64 - 1) * 100 + (e + 1) * 10,
                            episode_return: (e as f64) * 0.3 + s as f64 - seed as f64 * 0.2,
                        });
                    }
                }
            }
        }
    }
    let grid = |label: &str, count: usize, channels: usize, shade: f32| ImageGrid {
        benchmark: "po".into(),
        method: "arl".into(),
        params: BTreeMap::new(),
        seed: 1,
        label: label.into(),
        height: 4,
        width: 5,
        channels,
        images: (0..count).map(|i| (0..4 * 5 * channels).map(|k| ((i + k) as f32 * shade) % 1.0).collect()).collect(),
    };
    ReportInput {
        pipeline_name: "synthetic".into(),
        pipeline_text: "name: synthetic\nbenchmarks: [po, lf]\n".into(),
        fingerprints: vec![("report".into(), "ab".repeat(32))],
        evals,
        train_episodes: train,
        centroids: vec![grid("after babbling", 9, 3, 0.07), grid("after task 1", 9, 3, 0.11)],
        top_td: vec![grid("wake phase 1", 6, 1, 0.05)],
        seeds: Vec::new(),
        declared: Vec::new(),
        task_names: [("po".to_string(), vec!["red · heavy".to_string(), "blue · light".to_string()])].into_iter().collect(),
        stage_costs: vec![arlpipe::report::StageCost {
            kind: "train".into(),
            benchmark: "po".into(),
            method_kind: "ddqn".into(),
            wall_seconds: 11.7,
            cpu_seconds: Some(11.5),
            flops: Some(700_000_000_000),
            yardstick_gflops: Some(112.0),
            bytes: None,
            memory_seconds: None,
        }],
        task_costs: BENCHES
            .iter()
            .flat_map(|b| {
                (1..=N).flat_map(move |task| {
                    SEEDS.iter().map(move |&seed| arlpipe::report::TaskCost {
                        benchmark: b.to_string(),
                        method: "arl".into(),
                        params: BTreeMap::new(),
                        seed,
                        task,
                        wall_seconds: 120.0 + task as f64,
                        cpu_seconds: Some(119.0),
                        memory_bytes: 29_000_000,
                    })
                })
            })
            .collect(),
        ..Default::default()
    }
}

fn all_specs() -> Vec<ReportSpec> {
    vec![
        ReportSpec::PnmTable(PnmTableSpec { group_by: vec!["benchmark".into(), "M".into()], ..Default::default() }),
        ReportSpec::PnmTable(PnmTableSpec {
            name: Some("pnm-stacked".into()),
            layout: PnmLayout::Stacked,
            ..Default::default()
        }),
        ReportSpec::SummaryTable(SummaryTableSpec::default()),
        ReportSpec::Curves(Default::default()),
        ReportSpec::Heatmaps(Default::default()),
        ReportSpec::Centroids(ImagesSpec::default()),
        ReportSpec::TopTd(ImagesSpec::default()),
        ReportSpec::TaskCosts(Default::default()),
    ]
}

fn mean_std(v: &[f64]) -> (f64, f64) {
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (v.len() - 1) as f64;
    (mean, var.sqrt())
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// The `width` and `height` of an SVG's root element.
fn svg_size(svg: &str) -> (f32, f32) {
    let attr = |name: &str| -> f32 {
        let at = svg.find(&format!("{name}=\"")).unwrap_or_else(|| panic!("no {name} in the SVG")) + name.len() + 2;
        svg[at..].split('"').next().unwrap().parse().unwrap()
    };
    (attr("width"), attr("height"))
}

/// (width, height, distinct colours) of a PNG.
fn png_info(p: &Path) -> (u32, u32, usize) {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(p).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    let px = info.color_type.samples();
    let mut colours: Vec<&[u8]> = buf[..info.buffer_size()].chunks(px).collect();
    colours.sort_unstable();
    colours.dedup();
    (info.width, info.height, colours.len())
}

#[test]
fn report_contains_every_table_cell_and_every_figure_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("synthetic");
    let paths = render(&all_specs(), &input(), &out).unwrap();
    if let Ok(keep) = std::env::var("REPORT_TEST_OUT") {
        // For looking at the output: REPORT_TEST_OUT=/tmp/look cargo test --release --test report_render
        render(&all_specs(), &input(), Path::new(&keep)).unwrap();
    }
    for p in &paths {
        assert!(p.is_file(), "{} was returned but not written", p.display());
    }
    let names: Vec<String> = paths.iter().map(|p| p.file_name().unwrap().to_string_lossy().to_string()).collect();
    let mut expected: Vec<String> = vec![];
    for stem in ["pnm-M", "pnm-stacked", "summary"] {
        expected.extend(["md", "csv", "tex"].map(|e| format!("{stem}.{e}")));
    }
    for b in BENCHES {
        for kind in ["curves", "heatmap"] {
            expected.extend(["png", "svg", "pdf"].map(|e| format!("{kind}-{b}.{e}")));
        }
    }
    expected.extend(["png", "svg", "pdf"].map(|e| format!("centroids-po-arl-seed1.{e}")));
    expected.extend(["png", "svg", "pdf"].map(|e| format!("top-td-po-arl-seed1.{e}")));
    for b in BENCHES {
        expected.extend(["png", "svg", "pdf"].map(|e| format!("task-costs-{b}.{e}")));
    }
    expected.push("task-costs.csv".into());
    expected.push("report.pdf".into());
    for e in &expected {
        assert!(names.contains(e), "{e} missing from {names:?}");
    }
    assert_eq!(names.last().map(String::as_str), Some("report.pdf"));
    // One CSV row per train stage of the time-per-task figure.
    let task_csv = read(&out.join("task-costs.csv"));
    assert_eq!(task_csv.lines().count(), 1 + BENCHES.len() * N * SEEDS.len(), "{task_csv}");
    assert!(task_csv.lines().next().unwrap().contains("wall_seconds") && task_csv.contains(",123.0,"), "{task_csv}");

    // Every P[m][n] cell of the Table 1 layout (ddqn-er boxes by M), as mean ± std.
    let md = read(&out.join("pnm-M.md"));
    let csv = read(&out.join("pnm-M.csv"));
    let stacked = read(&out.join("pnm-stacked.md"));
    let tex = read(&out.join("pnm-M.tex"));
    // ARL has no M: the caption names it instead of dropping it silently.
    assert!(md.contains("not shown, lacking a group_by key: arl (no M)"), "{md}");
    for (b, bench) in BENCHES.iter().enumerate() {
        for (s, (method, params)) in series().into_iter().enumerate() {
            for n in 1..=N {
                for m in 1..=n {
                    let v: Vec<f64> = SEEDS.iter().map(|&seed| value(b, s, seed, m, n)).collect();
                    let (mean, sd) = mean_std(&v);
                    let text = format!("{mean:.2} ± {sd:.2}");
                    assert!(stacked.contains(&text), "{bench} {method} P[{m}][{n}] = {text} not in the stacked table");
                    if let Some(mv) = params.get("M") {
                        assert!(md.contains(&text), "{bench} {method} M={mv} P[{m}][{n}] = {text} not in pnm-M.md");
                        assert!(tex.contains(&format!("{mean:.2} $\\pm$ {sd:.2}")), "{text} not in pnm-M.tex");
                        let row = csv
                            .lines()
                            .find(|l| l.starts_with(&format!("{bench},{method},{mv},{m},{n},")))
                            .unwrap_or_else(|| panic!("no CSV row for {bench} {method} M={mv} P[{m}][{n}]"));
                        let got: f64 = row.split(',').nth(5).unwrap().parse().unwrap();
                        assert!((got - mean).abs() < 1e-9, "CSV mean {got} ≠ {mean}");
                        assert!(row.ends_with(",2,2"), "CSV row {row} should count 2 of 2 seeds");
                    }
                }
            }
        }
    }
    let body: String = md.lines().filter(|l| l.starts_with('|')).collect();
    assert!(!body.contains("arl"), "arl has no M and must not be in a table grouped by M");
    // Boxes by method: arl's block (no grid) has no ddqn-er box, which is not "missing".
    assert!(!stacked.contains("missing"), "{stacked}");
    let arl_block = stacked.lines().filter(|l| l.contains("| arl |")).count();
    assert_eq!(arl_block, BENCHES.len(), "one arl box per benchmark: {stacked}");
    assert!(md.contains("| - |"), "cells with m > n print as -");

    // Table 2: P and F of every series, computed here by hand from the definitions.
    let summary = read(&out.join("summary.md"));
    for (b, bench) in BENCHES.iter().enumerate() {
        for (s, (method, _)) in series().into_iter().enumerate() {
            let p: Vec<f64> = SEEDS
                .iter()
                .map(|&seed| (1..=N).map(|m| value(b, s, seed, m, N)).sum::<f64>() / N as f64)
                .collect();
            let f: Vec<f64> = SEEDS
                .iter()
                .map(|&seed| {
                    (1..N)
                        .map(|m| {
                            let best = (m..N).map(|n| value(b, s, seed, m, n)).fold(f64::MIN, f64::max);
                            best - value(b, s, seed, m, N)
                        })
                        .sum::<f64>()
                        / (N - 1) as f64
                })
                .collect();
            for (name, v) in [("P", p), ("F", f)] {
                let (mean, sd) = mean_std(&v);
                assert!(summary.contains(&format!("{mean:.2} ± {sd:.2}")), "{bench} {method} {name} {mean:.2} not in summary");
            }
        }
    }
    // Best P per benchmark is bold: arl has the highest values by construction.
    assert!(summary.lines().any(|l| l.starts_with("| arl |") && l.contains("**")), "{summary}");
    // F is the same for every series by construction: a tie bolds nothing.
    let row = summary.lines().find(|l| l.starts_with("| ddqn-er (M=1000) |")).unwrap();
    assert!(!row.contains("**"), "neither best P nor a strict best F: {row}");

    // Figures: PNGs at 300 dpi of their SVG's printed size (1 unit = 1/96 inch) with real
    // content; SVGs are SVG.
    for b in BENCHES {
        let (w, h, colours) = png_info(&out.join(format!("curves-{b}.png")));
        assert_eq!((w, h), (3125, 1875), "the 1000×600 figure at 300/96");
        assert!(colours > 20, "curves-{b}.png has only {colours} colours");
        let (w, h, colours) = png_info(&out.join(format!("heatmap-{b}.png")));
        let (sw, sh) = svg_size(&read(&out.join(format!("heatmap-{b}.svg"))));
        assert_eq!((w, h), ((sw * 3.125).ceil() as u32, (sh * 3.125).ceil() as u32));
        assert!(colours > 20, "heatmap-{b}.png has only {colours} colours");
        for kind in ["curves", "heatmap"] {
            assert!(read(&out.join(format!("{kind}-{b}.svg"))).contains("<svg"));
        }
    }
    let (w, h, colours) = png_info(&out.join("centroids-po-arl-seed1.png"));
    assert!(w > 200 && h > 100, "centroids figure is {w}×{h}");
    assert!(colours > 20, "centroids figure has only {colours} colours");
    assert!(read(&out.join("centroids-po-arl-seed1.svg")).contains("data:image/png;base64"));
    let pdf = std::fs::read(out.join("report.pdf")).unwrap();
    assert!(pdf.starts_with(b"%PDF-") && pdf.len() > 10_000, "report.pdf is {} bytes", pdf.len());
}

#[test]
fn missing_cells_render_as_missing_never_zero() {
    let mut inp = input();
    // Drop P[1][2] of ddqn-er M=5000 on po for both seeds, and P[2][3] for seed 2 only.
    inp.evals.retain(|r| {
        let target = r.benchmark == "po" && r.method == "ddqn-er" && r.params.get("M") == Some(&serde_json::json!(5000));
        !(target && ((r.eval_task, r.trained_task) == (1, 2) || (r.seed == 2 && (r.eval_task, r.trained_task) == (2, 3))))
    });
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r");
    let specs = vec![
        ReportSpec::PnmTable(PnmTableSpec { group_by: vec!["benchmark".into(), "M".into()], ..Default::default() }),
        ReportSpec::SummaryTable(SummaryTableSpec::default()),
    ];
    render(&specs, &inp, &out).unwrap();
    let csv = read(&out.join("pnm-M.csv"));
    let row = csv.lines().find(|l| l.starts_with("po,ddqn-er,5000,1,2,")).expect("the missing cell keeps its CSV row");
    assert_eq!(row, "po,ddqn-er,5000,1,2,,,0,2", "a missing cell has an empty mean and 0 seeds");
    let partial = csv.lines().find(|l| l.starts_with("po,ddqn-er,5000,2,3,")).unwrap();
    assert!(partial.ends_with(",,1,2"), "one seed left: no std, 1 of 2 seeds: {partial}");
    let expected = value(0, 1, 1, 2, 3);
    let got: f64 = partial.split(',').nth(5).unwrap().parse().unwrap();
    assert_eq!(got, expected, "{partial} should hold seed 1's value");

    let md = read(&out.join("pnm-M.md"));
    assert!(md.contains("*missing*"), "{md}");
    assert!(md.contains(&format!("{expected:.2} (n=1)")), "a partial cell says how many seeds it has");
    // Row m=1 of the po block (its tasks are named): box M=5000 columns n=1..3 are
    // [value, missing, value].
    let line = md.lines().find(|l| l.starts_with("| ddqn-er | 1 red · heavy |")).unwrap();
    let cells: Vec<&str> = line.trim_matches('|').split('|').map(str::trim).collect();
    assert_eq!(cells[2 + N + 1], "*missing*", "{line}");
    assert_ne!(cells[2 + N], "*missing*");

    // F of that series needs P[1][2] for every seed: missing; P needs only the last column.
    let summary = read(&out.join("summary.csv"));
    let f = summary.lines().find(|l| l.starts_with("po,ddqn-er,5000,F,")).unwrap();
    assert_eq!(f, "po,ddqn-er,5000,F,,,0,2");
    let p = summary.lines().find(|l| l.starts_with("po,ddqn-er,5000,P,")).unwrap();
    assert!(p.ends_with(",1,2"), "seed 2 lacks P[2][3], so P has one seed: {p}");
    let md = read(&out.join("summary.md"));
    let line = md.lines().find(|l| l.starts_with("| ddqn-er (M=5000) |")).unwrap();
    assert!(line.contains("*missing*"), "{line}");
    assert!(!line.contains("| 0.00 |"), "{line}");
}

#[test]
fn names_the_data_lacks_are_errors_naming_what_exists() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r");
    let inp = input();
    let err = |spec: ReportSpec| render(&[spec], &inp, &out).unwrap_err().to_string();

    let e = err(ReportSpec::SummaryTable(SummaryTableSpec { metrics: vec!["P".into(), "Q".into()], ..Default::default() }));
    assert!(e.contains("metric `Q`") && e.contains("P, F"), "{e}");
    let e = err(ReportSpec::PnmTable(PnmTableSpec { group_by: vec!["benchmark".into(), "chi".into()], ..Default::default() }));
    assert!(e.contains("parameter `chi`") && e.contains("benchmark, method, M"), "{e}");
    let e = err(ReportSpec::Heatmaps(arlpipe::report::HeatmapsSpec { benchmarks: vec!["rp".into()], ..Default::default() }));
    assert!(e.contains("benchmark `rp`") && e.contains("po, lf"), "{e}");
    let e = err(ReportSpec::Curves(arlpipe::report::CurvesSpec { methods: vec!["ddqn-per".into()], ..Default::default() }));
    assert!(e.contains("method `ddqn-per`") && e.contains("ddqn-er, arl"), "{e}");
    let e = err(ReportSpec::Centroids(ImagesSpec { seeds: vec![7], ..Default::default() }));
    assert!(e.contains("seed `7`") && e.contains(": 1"), "{e}");
    assert!(!out.exists(), "a failed render writes nothing");

    let two = [ReportSpec::SummaryTable(Default::default()), ReportSpec::SummaryTable(Default::default())];
    assert!(matches!(render(&two, &inp, &out), Err(ReportError::DuplicateName { first: 0, second: 1, .. })));
}

#[test]
fn report_entries_parse_from_yaml_with_valid_kinds_named() {
    let yaml = "- {kind: pnm_table, group_by: [benchmark, chi], layout: paper}\n\
                - {kind: summary_table, metrics: [P, F]}\n\
                - {kind: curves}\n- {kind: heatmaps}\n- {kind: centroids}\n- {kind: top_td, max_images: 60}\n";
    let specs: Vec<ReportSpec> = serde_saphyr::from_str(yaml).unwrap();
    assert_eq!(specs.len(), 6);
    assert_eq!(
        specs[0],
        ReportSpec::PnmTable(PnmTableSpec { group_by: vec!["benchmark".into(), "chi".into()], ..Default::default() })
    );
    assert!(matches!(&specs[5], ReportSpec::TopTd(s) if s.max_images == 60));
    let e = serde_saphyr::from_str::<Vec<ReportSpec>>("- {kind: pnm_tabel}\n").unwrap_err().to_string();
    assert!(e.contains("pnm_table") && e.contains("top_td"), "{e}");
    let e = serde_saphyr::from_str::<Vec<ReportSpec>>("- {kind: curves, bin: 3}\n").unwrap_err().to_string();
    assert!(e.contains("bin"), "{e}");
}

#[test]
fn same_input_gives_same_bytes_and_replaces_the_old_report() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    std::fs::create_dir(&b).unwrap();
    std::fs::write(b.join("stale.md"), "old").unwrap();
    let pa = render(&all_specs(), &input(), &a).unwrap();
    let pb = render(&all_specs(), &input(), &b).unwrap();
    assert!(!b.join("stale.md").exists(), "the old report is replaced as a whole");
    for (x, y) in pa.iter().zip(&pb) {
        assert_eq!(x.file_name(), y.file_name());
        assert!(std::fs::read(x).unwrap() == std::fs::read(y).unwrap(), "{} differs between renders", x.display());
    }
    // A failing render leaves the previous report in place.
    let bad = [ReportSpec::PnmTable(PnmTableSpec { group_by: vec!["nope".into()], ..Default::default() })];
    assert!(render(&bad, &input(), &b).is_err());
    assert!(b.join("report.pdf").exists());
    let leftovers: Vec<_> = std::fs::read_dir(dir.path()).unwrap().flatten().filter(|e| e.file_name().to_string_lossy().starts_with('.')).collect();
    assert!(leftovers.is_empty(), "temporary directories left behind: {leftovers:?}");
}

#[test]
fn latex_tables_compile_where_pdflatex_is_installed() {
    let Ok(status) = std::process::Command::new("pdflatex").arg("--version").output() else {
        eprintln!("skipped: pdflatex is not installed (apt-get install texlive-latex-recommended to run this check)");
        return;
    };
    assert!(status.status.success());
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r");
    render(&all_specs(), &input(), &out).unwrap();
    for stem in ["pnm-M", "pnm-stacked", "summary"] {
        let doc = format!(
            "\\documentclass{{article}}\\usepackage[T1]{{fontenc}}\\usepackage[utf8]{{inputenc}}\\usepackage{{booktabs,graphicx}}\n\\begin{{document}}\n\\input{{{stem}.tex}}\n\\end{{document}}\n"
        );
        let main = out.join(format!("main-{stem}.tex"));
        std::fs::write(&main, doc).unwrap();
        let run = std::process::Command::new("pdflatex")
            .args(["-interaction=nonstopmode", "-halt-on-error"])
            .arg(main.file_name().unwrap())
            .current_dir(&out)
            .output()
            .unwrap();
        assert!(run.status.success(), "{stem}.tex does not compile:\n{}", String::from_utf8_lossy(&run.stdout));
    }
}

/// Wall time of a report of the size of `paper-main.yaml` plus Figs. 6-7: 3 benchmarks,
/// 10 methods and grid points, 3 seeds, N = 4 (900 eval cells), 72,000 training episodes,
/// 9 runs × 5 centroid grids of 324 images, 9 × 4 grids of 60 top-|TD| samples.
/// `cargo test --release --test report_render -- --ignored --nocapture`
#[test]
#[ignore = "timing, run by hand"]
fn paper_sized_report_timing() {
    let n = 4;
    let mut inp = ReportInput { pipeline_name: "paper-main".into(), ..Default::default() };
    let mut series: Vec<(&str, BTreeMap<String, serde_json::Value>)> = Vec::new();
    for method in ["ddqn-er", "ddqn-per"] {
        for m in [1000, 5000, 15000, 50000] {
            series.push((method, BTreeMap::from([("M".to_string(), serde_json::json!(m))])));
        }
    }
    series.push(("ddqn-sft", BTreeMap::new()));
    series.push(("arl", BTreeMap::new()));
    for (b, bench) in ["po", "lf", "rp"].iter().enumerate() {
        let (h, w) = if *bench == "lf" { (12, 100) } else { (20, 20) };
        for (s, (method, params)) in series.iter().enumerate() {
            for seed in 1..=3u64 {
                for t in 1..=n {
                    for m in 1..=t {
                        inp.evals.push(EvalRecord {
                            benchmark: bench.to_string(),
                            method: method.to_string(),
                            params: params.clone(),
                            seed,
                            trained_task: t,
                            eval_task: m,
                            mean_return: value(b, s, seed, m, t),
                            episodes: 25,
                            run_id: format!("{:064x}", inp.evals.len()),
                            reference: false,
                        });
                    }
                    for e in 0..200u64 {
                        inp.train_episodes.push(TrainEpisode {
                            benchmark: bench.to_string(),
                            method: method.to_string(),
                            params: params.clone(),
                            seed,
                            task: t,
                            end_step: (t as u64 - 1) * 5000 + (e + 1) * 25,
                            episode_return: ((e * 7 + seed * 3) % 11) as f64 * 0.5 + s as f64,
                        });
                    }
                }
                if *method == "arl" {
                    let grid = |label: String, count: usize| ImageGrid {
                        benchmark: bench.to_string(),
                        method: "arl".into(),
                        params: BTreeMap::new(),
                        seed,
                        label,
                        height: h,
                        width: w,
                        channels: 3,
                        images: (0..count).map(|i| (0..h * w * 3).map(|k| ((i * 31 + k) % 97) as f32 / 97.0).collect()).collect(),
                    };
                    inp.centroids.push(grid("after babbling".into(), 324));
                    for t in 1..=n {
                        inp.centroids.push(grid(format!("after task {t}"), 324));
                        inp.top_td.push(grid(format!("wake phase 1 of task {t}"), 60));
                    }
                }
            }
        }
    }
    let specs = vec![
        ReportSpec::PnmTable(PnmTableSpec { group_by: vec!["benchmark".into(), "M".into()], ..Default::default() }),
        ReportSpec::SummaryTable(SummaryTableSpec::default()),
        ReportSpec::Curves(Default::default()),
        ReportSpec::Heatmaps(Default::default()),
        ReportSpec::Centroids(ImagesSpec::default()),
        ReportSpec::TopTd(ImagesSpec { max_images: 60, ..Default::default() }),
    ];
    let dir = tempfile::tempdir().unwrap();
    let out = match std::env::var("REPORT_TEST_OUT") {
        Ok(keep) => std::path::PathBuf::from(keep),
        Err(_) => dir.path().join("paper-main"),
    };
    let start = std::time::Instant::now();
    let paths = render(&specs, &inp, &out).unwrap();
    let secs = start.elapsed().as_secs_f64();
    let bytes: u64 = paths.iter().map(|p| std::fs::metadata(p).unwrap().len()).sum();
    let pdf = std::fs::metadata(out.join("report.pdf")).unwrap().len();
    println!("paper-sized report: {} files, {:.1} MB in all, report.pdf {:.1} MB, {secs:.2} s", paths.len(), bytes as f64 / 1e6, pdf as f64 / 1e6);
    assert!(paths.len() > 40);
}

#[test]
fn entries_whose_data_is_absent_are_skipped_and_the_rest_renders() {
    let mut inp = input();
    inp.centroids.clear();
    inp.train_episodes.clear();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r");
    let specs = [
        ReportSpec::Centroids(ImagesSpec::default()),
        ReportSpec::Curves(Default::default()),
        ReportSpec::TopTd(ImagesSpec::default()),
    ];
    let paths = render(&specs, &inp, &out).unwrap();
    let names: Vec<String> = paths.iter().map(|p| p.file_name().unwrap().to_string_lossy().to_string()).collect();
    assert_eq!(names, ["top-td-po-arl-seed1.png", "top-td-po-arl-seed1.svg", "top-td-po-arl-seed1.pdf", "costs.md", "costs.csv", "costs.tex", "report.pdf"]);
    // the costs table sums what the stages took
    assert!(read(&out.join("costs.md")).contains("| train | po | ddqn | 1 | 11.7 s | 11.7 s | 11.5 s |"));
}

#[test]
fn a_grid_point_that_has_not_run_shows_as_missing_in_its_box() {
    let mut inp = input();
    inp.evals.retain(|r| !(r.benchmark == "lf" && r.params.get("M") == Some(&serde_json::json!(1000))));
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r");
    let spec = ReportSpec::PnmTable(PnmTableSpec { group_by: vec!["benchmark".into(), "M".into()], ..Default::default() });
    render(&[spec], &inp, &out).unwrap();
    let md = read(&out.join("pnm-M.md"));
    let lf = md.split("| **lf** |").nth(1).expect("an lf section");
    let first = lf.lines().find(|l| l.starts_with("| ddqn-er | 1 |")).unwrap();
    let cells: Vec<&str> = first.trim_matches('|').split('|').map(str::trim).collect();
    assert_eq!(&cells[2..2 + N], ["*missing*"; N], "{first}");
    assert!(cells[2 + N].contains('±'), "the M=5000 box still has values: {first}");
}

#[test]
fn cells_averaging_fewer_seeds_than_the_pipeline_runs_say_so() {
    // The data has seeds 1 and 2; the pipeline declares a third that has not run.
    let mut inp = input();
    inp.seeds = vec![1, 2, 3];
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r");
    render(&[ReportSpec::SummaryTable(SummaryTableSpec::default())], &inp, &out).unwrap();
    let csv = read(&out.join("summary.csv"));
    let row = csv.lines().nth(1).unwrap();
    assert!(row.ends_with(",2,3"), "2 of 3 seeds: {row}");
    assert!(read(&out.join("summary.md")).contains("(n=2)"), "{}", read(&out.join("summary.md")));
    // Without the declaration, 2 seeds are complete.
    inp.seeds.clear();
    render(&[ReportSpec::SummaryTable(SummaryTableSpec::default())], &inp, &out).unwrap();
    assert!(read(&out.join("summary.csv")).lines().nth(1).unwrap().ends_with(",2,2"));
}

/// Means over `SEEDS` of every P[m][n] cell of benchmark `b`, all series.
fn cell_means(b: usize) -> Vec<f64> {
    let mut out = Vec::new();
    for s in 0..series().len() {
        for n in 1..=N {
            for m in 1..=n {
                out.push(SEEDS.iter().map(|&seed| value(b, s, seed, m, n)).sum::<f64>() / SEEDS.len() as f64);
            }
        }
    }
    out
}

#[test]
fn heat_maps_have_a_colour_bar_with_its_scale_task_names_300_dpi_and_a_pdf_of_their_own() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r");
    let paths = render(&[ReportSpec::Heatmaps(Default::default())], &input(), &out).unwrap();
    let svg = read(&out.join("heatmap-po.svg"));
    // The colour bar: a gradient of 64 steps and five values from the lowest to the highest mean.
    let means = cell_means(0);
    let (lo, hi) = (means.iter().copied().fold(f64::MAX, f64::min), means.iter().copied().fold(f64::MIN, f64::max));
    assert!(svg.matches("<rect").count() >= 64 + means.len(), "no colour bar in {} rects", svg.matches("<rect").count());
    for k in 0..=4 {
        let tick = format!("{:.2}", hi - (hi - lo) * k as f64 / 4.0);
        assert!(svg.lines().any(|l| l.trim() == tick), "colour bar value {tick} missing");
    }
    // Task names on the axes, where the benchmark has them; numbers otherwise.
    assert!(svg.contains("1  red · heavy") && svg.contains("2  blue · light"), "task names missing from the axes");
    assert!(svg.contains("evaluated task m") && svg.contains("after training task n"));
    // Print resolution: 300 dpi of the printed size, recorded in the PNG.
    let png = std::fs::File::open(out.join("heatmap-po.png")).unwrap();
    let reader = png::Decoder::new(std::io::BufReader::new(png)).read_info().unwrap();
    let info = reader.info();
    let dims = info.pixel_dims.expect("a pHYs chunk");
    assert_eq!((dims.xppu, dims.unit), (11811, png::Unit::Meter), "300 dpi = 11811 pixels per metre");
    let (sw, _) = svg_size(&svg);
    assert!(info.width as f32 / (sw / 96.0) >= 300.0, "{} pixels for {} inches", info.width, sw / 96.0);
    // Every figure also as its own PDF, a page of the figure's printed size.
    for p in paths.iter().filter(|p| p.extension().is_some_and(|e| e == "svg")) {
        let pdf = std::fs::read(p.with_extension("pdf")).unwrap_or_else(|e| panic!("{}: {e}", p.with_extension("pdf").display()));
        assert!(pdf.starts_with(b"%PDF-"), "{} is no PDF", p.display());
        let (w, h) = svg_size(&read(p));
        let media = format!("/MediaBox[0 0 {} {}]", w * 0.75, h * 0.75);
        assert!(pdf.windows(media.len()).any(|x| x == media.as_bytes()), "{} lacks {media}", p.display());
    }
}

#[test]
fn captions_say_how_many_seeds_and_one_seed_prints_no_plus_minus() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r");
    let specs = all_specs();
    render(&specs, &input(), &out).unwrap();
    for f in ["summary.md", "pnm-M.md", "curves-po.svg"] {
        assert!(read(&out.join(f)).contains("mean ± std over n = 2 seeds"), "{f} does not say n = 2");
    }
    assert!(read(&out.join("heatmap-po.svg")).contains("mean over n = 2 seeds"));
    let mut one = input();
    one.evals.retain(|r| r.seed == 1);
    one.train_episodes.retain(|e| e.seed == 1);
    one.task_costs.retain(|c| c.seed == 1);
    render(&specs, &one, &out).unwrap();
    for f in ["summary.md", "pnm-M.md", "pnm-stacked.md", "summary.tex", "curves-po.svg", "heatmap-po.svg", "task-costs-po.svg"] {
        let text = read(&out.join(f));
        assert!(text.contains("one seed"), "{f} does not say one seed");
        assert!(!text.contains('±') && !text.contains("\\pm") && !text.contains("over seeds"), "{f} shows a spread of one seed");
    }
}

#[test]
fn labels_name_methods_and_benchmarks_in_every_table_and_figure() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r");
    let mut inp = input();
    inp.labels.methods.insert("arl".into(), "ARL (ours)".into());
    inp.labels.methods.insert("ddqn-er".into(), "DDQN+ER".into());
    inp.labels.benchmarks.insert("po".into(), "Pushing objects".into());
    render(&all_specs(), &inp, &out).unwrap();
    let summary = read(&out.join("summary.md"));
    assert!(summary.contains("| ARL (ours) |") && summary.contains("| DDQN+ER (M=1000) |") && summary.contains("Pushing objects"), "{summary}");
    assert!(!summary.contains("| arl |") && !summary.contains("ddqn-er"), "{summary}");
    let stacked = read(&out.join("pnm-stacked.md"));
    assert!(stacked.contains("ARL (ours)") && stacked.contains("Pushing objects") && !stacked.contains("| arl |"), "{stacked}");
    assert!(read(&out.join("summary.tex")).contains("ARL (ours)"));
    for f in ["heatmap-po.svg", "curves-po.svg", "task-costs-po.svg"] {
        let svg = read(&out.join(f));
        assert!(svg.contains("Pushing objects"), "{f} lacks the benchmark's label");
        assert!(svg.contains("ARL (ours)"), "{f} lacks the method's label");
    }
    assert!(read(&out.join("centroids-po-arl-seed1.svg")).contains("ARL (ours)"));
    // File names keep the pipeline's names.
    assert!(out.join("heatmap-po.png").is_file() && out.join("centroids-po-arl-seed1.png").is_file());
}

/// Intervals over seeds (issue 36): a summary table's CSV carries the hand-computed t-interval
/// of each measure, BWT is GEM's final minus just-learned, bold needs an interval clear of the
/// others', and a bootstrap gives the same bytes on every render.
#[test]
fn summary_intervals_are_the_hand_computed_t_intervals_and_bootstraps_repeat() {
    use arlpipe::report::{IntervalMethod, IntervalSpec};
    let dir = tempfile::tempdir().unwrap();
    let t = IntervalSpec { method: IntervalMethod::T, level: 0.95, resamples: 4000 };
    let spec = |name: &str, interval: IntervalSpec| {
        ReportSpec::SummaryTable(SummaryTableSpec {
            name: Some(name.into()),
            metrics: vec!["P".into(), "F".into(), "BWT".into()],
            interval: Some(interval),
            ..Default::default()
        })
    };
    let boot = IntervalSpec { method: IntervalMethod::Bootstrap, level: 0.9, resamples: 2000 };
    render(&[spec("t", t), spec("boot", boot)], &input(), &dir.path().join("a")).unwrap();
    let csv = read(&dir.path().join("a/t.csv"));
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap_or_else(|| panic!("no column {name} in {header:?}"));
    // P of a run is (1/N) Σ_m P[m][N], which grows by 0.5 a seed: seeds 1 and 2 give c + 0.5 and
    // c + 1, so the interval is the mean ± t(0.975, 1) · s / √2 with s = 0.5 / √2.
    let half = 12.706205 * (0.5 / 2f64.sqrt()) / 2f64.sqrt();
    let mut checked = 0;
    for line in csv.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let num = |c: &str| f[col(c)].parse::<f64>().unwrap();
        match f[col("metric")] {
            "P" => {
                assert!((num("lower") - (num("mean") - half)).abs() < 1e-4 && (num("upper") - (num("mean") + half)).abs() < 1e-4, "{line}");
                checked += 1;
            }
            // Every task ends 2 lower per task trained after it: BWT = −(4 + 2) / 2 on every
            // seed, so the interval is that point; F is its mirror here.
            "BWT" => assert!((num("mean") + 3.0).abs() < 1e-9 && (num("lower") + 3.0).abs() < 1e-9 && (num("upper") + 3.0).abs() < 1e-9, "{line}"),
            "F" => assert!((num("mean") - 3.0).abs() < 1e-9, "{line}"),
            other => panic!("metric {other}"),
        }
    }
    assert_eq!(checked, 6, "two benchmarks × three series");
    // The series' P lie 1.5 apart, well inside intervals of ± 3.18: no value is clearly best.
    let md = read(&dir.path().join("a/t.md"));
    assert!(!md.lines().skip(3).any(|l| l.contains("**")), "bold although every interval overlaps:\n{md}");
    assert!(md.contains("95 % t-interval") && md.contains("overlaps no other's"), "{md}");
    // The bootstrap is seeded by what it is of: a second render gives the same bytes.
    render(&[spec("t", t), spec("boot", boot)], &input(), &dir.path().join("b")).unwrap();
    for f in ["boot.csv", "boot.md", "boot.tex", "t.csv"] {
        assert_eq!(read(&dir.path().join("a").join(f)), read(&dir.path().join("b").join(f)), "{f}");
    }
    assert!(read(&dir.path().join("a/boot.csv")).contains("lower,upper"));
}

/// `ablation_plot` (issue 36): one figure per benchmark against every grid axis of the
/// selected series, and a CSV of every point drawn whose means are the summary's.
#[test]
fn an_ablation_plot_draws_each_series_of_an_axis_at_its_value_with_the_summarys_means() {
    use arlpipe::report::AblationPlotSpec;
    let dir = tempfile::tempdir().unwrap();
    let specs = [
        ReportSpec::AblationPlot(AblationPlotSpec::default()),
        ReportSpec::SummaryTable(SummaryTableSpec::default()),
    ];
    let paths = render(&specs, &input(), &dir.path().join("r")).unwrap();
    let names: Vec<String> = paths.iter().map(|p| p.file_name().unwrap().to_string_lossy().to_string()).collect();
    for b in BENCHES {
        for e in ["png", "svg", "pdf"] {
            assert!(names.contains(&format!("ablation-{b}.{e}")), "ablation-{b}.{e} missing from {names:?}");
        }
        let (w, h, _) = png_info(&dir.path().join(format!("r/ablation-{b}.png")));
        assert!(w > 1000 && h > 1000, "a 300 dpi figure of two panels: {w}×{h}");
    }
    // The grid's one axis is M (ddqn-er at 1000 and 5000; arl has no M and is not drawn):
    // 2 benchmarks × 2 metrics × 2 values.
    let csv = read(&dir.path().join("r/ablation.csv"));
    let rows: Vec<Vec<&str>> = csv.lines().skip(1).map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 8, "{csv}");
    assert!(rows.iter().all(|r| r[1] == "M" && (r[2] == "1000" || r[2] == "5000") && r[3] == "ddqn-er"), "{csv}");
    let summary = read(&dir.path().join("r/summary.csv"));
    for r in &rows {
        let (bench, value, metric, mean) = (r[0], r[2], r[4], r[5]);
        let hit = summary.lines().any(|l| {
            let f: Vec<&str> = l.split(',').collect();
            f[0] == bench && f[1] == "ddqn-er" && f[2] == value && f[3] == metric && (f[4].parse::<f64>().unwrap() - mean.parse::<f64>().unwrap()).abs() < 1e-12
        });
        assert!(hit, "{r:?} is not the summary's mean\n{summary}");
    }
}

/// P[m][n] = `v` of one run of `arl` on po, seed 1 (`reference`: a reference run's return on
/// task m, trained alone), for the measures' hand computations.
fn one_run_cell(m: usize, n: usize, v: f64, reference: bool) -> EvalRecord {
    EvalRecord {
        benchmark: "po".into(),
        method: "arl".into(),
        params: BTreeMap::new(),
        seed: 1,
        trained_task: n,
        eval_task: m,
        mean_return: v,
        episodes: 5,
        run_id: format!("r{m}{n}{reference}{}", "0".repeat(56)),
        reference,
    }
}

/// FWT (GEM): 1/(N−1) Σ_{m≥2} (P[m][m−1] − b_m) from the evaluations outside the triangle
/// (`eval_tasks: all`) and of the initial agent (`eval_initial`, n = 0), by hand on one run.
#[test]
fn forward_transfer_is_gems_before_training_minus_the_initial_agents_score() {
    let cell = |m: usize, n: usize, v: f64| one_run_cell(m, n, v, false);
    // b = (1, 2, 3); P[2][1] = 4, P[3][2] = 9: FWT = ((4 − 2) + (9 − 3)) / 2 = 4.
    let mut evals = vec![cell(1, 0, 1.0), cell(2, 0, 2.0), cell(3, 0, 3.0), cell(2, 1, 4.0), cell(3, 1, 0.0), cell(3, 2, 9.0)];
    for n in 1..=3 {
        for m in 1..=n {
            evals.push(cell(m, n, 10.0));
        }
    }
    let input = ReportInput { evals, seeds: vec![1], pipeline_name: "fwt".into(), ..Default::default() };
    let spec = ReportSpec::SummaryTable(SummaryTableSpec { metrics: vec!["FWT".into(), "BWT".into()], ..Default::default() });
    let dir = tempfile::tempdir().unwrap();
    render(&[spec], &input, &dir.path().join("r")).unwrap();
    let csv = read(&dir.path().join("r/summary.csv"));
    let mean_of = |metric: &str| -> f64 {
        let line = csv.lines().find(|l| l.split(',').nth(2) == Some(metric)).unwrap_or_else(|| panic!("{metric}: {csv}"));
        line.split(',').nth(3).unwrap().parse().unwrap()
    };
    assert_eq!(mean_of("FWT"), 4.0, "{csv}");
    assert_eq!(mean_of("BWT"), 0.0, "{csv}");
}

/// INT (Chaudhry et al. 2018): 1/(N−1) Σ_{m≥2} (P_alone[m] − P[m][m]), against reference
/// runs of each task alone, by hand on one run; a reference evaluation is no cell of the
/// matrix (P and the P[m][n] table do not see it).
#[test]
fn intransigence_is_the_reference_runs_return_minus_what_the_sequence_leaves_a_task() {
    let cell = one_run_cell;
    // P[2][2] = 5, alone 8; P[3][3] = 4, alone 6: INT = ((8 − 5) + (6 − 4)) / 2 = 2.5
    let mut evals = Vec::new();
    for n in 1..=3 {
        for m in 1..=n {
            evals.push(cell(m, n, if m == n { [10.0, 5.0, 4.0][m - 1] } else { 1.0 }, false));
        }
    }
    evals.extend([cell(2, 2, 8.0, true), cell(3, 3, 6.0, true)]);
    let input = ReportInput { evals, seeds: vec![1], pipeline_name: "int".into(), ..Default::default() };
    let spec = ReportSpec::SummaryTable(SummaryTableSpec { metrics: vec!["P".into(), "INT".into()], ..Default::default() });
    let dir = tempfile::tempdir().unwrap();
    render(&[spec], &input, &dir.path().join("r")).unwrap();
    let csv = read(&dir.path().join("r/summary.csv"));
    let mean_of = |metric: &str| -> f64 {
        let line = csv.lines().find(|l| l.split(',').nth(2) == Some(metric)).unwrap_or_else(|| panic!("{metric}: {csv}"));
        line.split(',').nth(3).unwrap().parse().unwrap()
    };
    assert_eq!(mean_of("INT"), 2.5, "{csv}");
    // P = (1 + 1 + 4) / 3: the references are not the run's final evaluations
    assert_eq!(mean_of("P"), 2.0, "{csv}");
}
