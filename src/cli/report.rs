//! `arlpipe report` and `arlpipe compare`: reports from the cache, running nothing.

use super::session::{fail, print_reports, session};
use super::global::{Failure, Global};
use arlpipe::pipeline::Presence;
use std::path::PathBuf;

/// Arguments of `arlpipe report`.
#[derive(Debug, clap::Args)]
pub struct ReportArgs {
    #[command(flatten)]
    pub places: super::Places,
    /// The pipeline file.
    pub file: PathBuf,
    #[arg(help = super::session::OVERRIDES_HELP, value_name = "PATH=VALUE")]
    pub overrides: Vec<String>,
}

/// Runs `arlpipe report`: stages that are not cached show as missing cells.
pub fn report(global: &Global, args: ReportArgs) -> Result<(), Failure> {
    let session = session(global);
    let loaded = session.load_with(&args.file, &args.overrides).map_err(fail)?;
    let (pipeline, graph) = (&loaded.pipeline, &loaded.graph);
    if pipeline.reports.is_empty() {
        return Err(Failure::usage(anyhow::anyhow!("{}: the pipeline has no `reports:` entries", args.file.display())));
    }
    let store = session.open_read();
    if !graph.stages.iter().any(|s| store.presence(&s.key) == Presence::Present) {
        return Err(Failure::run(anyhow::anyhow!(
            "nothing of pipeline `{}` is computed yet in {}: run it first (`arlpipe run {}`); no report was written",
            graph.name,
            global.cache.display(),
            args.file.display()
        )));
    }
    let written = session.write_reports(&loaded, &store).map_err(fail)?;
    print_reports(&written, &pipeline.name);
    Ok(())
}

/// Arguments of `arlpipe compare`.
#[derive(Debug, clap::Args)]
pub struct CompareArgs {
    #[command(flatten)]
    pub places: super::Places,
    /// The pipeline files (each one's P/F rows, `NAME/method`, one table).
    #[arg(required = true, num_args = 1..)]
    pub files: Vec<PathBuf>,
    /// Also write the table as Markdown, CSV and LaTeX (and a PDF) into this folder.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Coverage of the intervals of the differences two pipelines' measures show, in (0, 1).
    #[arg(long, default_value_t = 0.95)]
    pub level: f64,
}

/// Runs `arlpipe compare`: prints the P/F table of the pipelines side by side from the cache
/// (stages not cached print `missing`) and, with `--out`, keeps its files.
pub fn compare(global: &Global, args: CompareArgs) -> Result<(), Failure> {
    use arlpipe::pipeline::compare::{COMPARE_STEM, compare_input, render_compare};
    use arlpipe::pipeline::compare::{differences, differences_markdown, each_input, labels};
    if !(args.level > 0.0 && args.level < 1.0) {
        return Err(Failure::usage(anyhow::anyhow!("--level {}: must lie in (0, 1), e.g. 0.95", args.level)));
    }
    let session = session(global);
    let loaded = args.files.iter().map(|f| session.load(f)).collect::<Result<Vec<_>, _>>().map_err(fail)?;
    let store = session.open_read();
    let each = each_input(&loaded, &store, &session.fingerprints).map_err(fail)?;
    let input = compare_input(&loaded, &each);
    // Two pipelines: how sure the comparison is, series by series.
    let diff_table = if loaded.len() == 2 {
        let names = labels(&loaded);
        Some(differences_markdown(&names[0], &names[1], args.level, &differences(&each[0], &each[1], args.level).map_err(fail)?))
    } else {
        None
    };
    // without --out, a private folder that goes once the table is printed
    let (dir, keep) = match &args.out {
        Some(d) => (d.clone(), true),
        None => (std::env::temp_dir().join(format!("arlpipe-compare-{}", std::process::id())), false),
    };
    let files = render_compare(&input, &dir).map_err(fail);
    let table = files.as_ref().ok().and_then(|_| std::fs::read_to_string(dir.join(format!("{COMPARE_STEM}.md"))).ok());
    if !keep {
        let _ = std::fs::remove_dir_all(&dir);
    }
    let files = files?;
    print!("{}", table.unwrap_or_default());
    if let Some(diff) = &diff_table {
        println!();
        print!("{diff}");
        if keep {
            let p = dir.join(format!("{COMPARE_STEM}-differences.md"));
            std::fs::write(&p, diff).map_err(|e| Failure::run(anyhow::anyhow!("{}: {e}", p.display())))?;
        }
    }
    if keep {
        println!("compare: {} files in {}", files.len(), dir.display());
    }
    Ok(())
}
