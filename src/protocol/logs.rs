//! The per-step and per-episode logs of a stage, as Parquet files (written and read with
//! polars), so that a researcher's notebook loads them with one call and the reports read
//! typed columns instead of parsing text.
//!
//! | file | columns |
//! |------|---------|
//! | `train_log.parquet` | `task` u32, `step` u32, `epsilon` f32, `action` u32, `reward` f32, `loss` f32?, `td_abs` f32?, `sigma` f32? |
//! | `episodes.parquet`  | `task` u32, `episode` u32, `return` f64, `length` u32, `end_step` u32, `terminal` bool |
//!
//! `?` marks a nullable column: null where the agent reported nothing at that step (no update
//! before warm-up; σ only for ARL). `task` is 1-based, as in the paper's tables. The files are
//! written single-threaded with fixed options, so the same log gives the same bytes.

use super::run::{EpisodeRecord, StepRecord};
use super::ProtocolError;
use polars::prelude::*;
use std::path::Path;

fn polars_err(path: &Path, e: PolarsError) -> ProtocolError {
    ProtocolError::Log { path: path.to_path_buf(), detail: e.to_string() }
}

fn u32s(it: impl Iterator<Item = usize>) -> Vec<u32> {
    it.map(|v| v as u32).collect()
}

fn write(path: &Path, columns: Vec<Column>) -> Result<(), ProtocolError> {
    let height = columns.first().map(|c| c.len()).unwrap_or(0);
    let mut df = DataFrame::new(height, columns).map_err(|e| polars_err(path, e))?;
    let file = std::fs::File::create(path).map_err(|e| ProtocolError::Log { path: path.to_path_buf(), detail: e.to_string() })?;
    ParquetWriter::new(file)
        .with_compression(ParquetCompression::Zstd(None))
        .set_parallel(false)
        .finish(&mut df)
        .map_err(|e| polars_err(path, e))?;
    Ok(())
}

/// Writes the training steps of task `task` (1-based) to `path`.
pub fn write_train_log(path: &Path, task: usize, steps: &[StepRecord]) -> Result<(), ProtocolError> {
    write(
        path,
        vec![
            Column::new("task".into(), vec![task as u32; steps.len()]),
            Column::new("step".into(), u32s(steps.iter().map(|s| s.step))),
            Column::new("epsilon".into(), steps.iter().map(|s| s.epsilon).collect::<Vec<f32>>()),
            Column::new("action".into(), u32s(steps.iter().map(|s| s.action))),
            Column::new("reward".into(), steps.iter().map(|s| s.reward).collect::<Vec<f32>>()),
            Column::new("loss".into(), steps.iter().map(|s| s.loss).collect::<Vec<Option<f32>>>()),
            Column::new("td_abs".into(), steps.iter().map(|s| s.td_abs).collect::<Vec<Option<f32>>>()),
            Column::new("sigma".into(), steps.iter().map(|s| s.sigma).collect::<Vec<Option<f32>>>()),
        ],
    )
}

/// Writes the episodes of task `task` (1-based) to `path`.
pub fn write_episodes(path: &Path, task: usize, episodes: &[EpisodeRecord]) -> Result<(), ProtocolError> {
    write(
        path,
        vec![
            Column::new("task".into(), vec![task as u32; episodes.len()]),
            Column::new("episode".into(), u32s(episodes.iter().map(|e| e.episode))),
            Column::new("return".into(), episodes.iter().map(|e| e.episode_return).collect::<Vec<f64>>()),
            Column::new("length".into(), u32s(episodes.iter().map(|e| e.length))),
            Column::new("end_step".into(), u32s(episodes.iter().map(|e| e.end_step))),
            Column::new("terminal".into(), episodes.iter().map(|e| e.terminal).collect::<Vec<bool>>()),
        ],
    )
}

/// Reads an episodes file written by [`write_episodes`].
pub fn read_episodes(path: &Path) -> Result<Vec<EpisodeRecord>, ProtocolError> {
    let file = std::fs::File::open(path).map_err(|e| ProtocolError::Log { path: path.to_path_buf(), detail: e.to_string() })?;
    let df = ParquetReader::new(file).finish().map_err(|e| polars_err(path, e))?;
    let col = |name: &str| df.column(name).map_err(|e| polars_err(path, e));
    let missing = |name: &str| ProtocolError::Log { path: path.to_path_buf(), detail: format!("null in column `{name}`") };
    let episode = col("episode")?.u32().map_err(|e| polars_err(path, e))?;
    let ret = col("return")?.f64().map_err(|e| polars_err(path, e))?;
    let length = col("length")?.u32().map_err(|e| polars_err(path, e))?;
    let end_step = col("end_step")?.u32().map_err(|e| polars_err(path, e))?;
    let terminal = col("terminal")?.bool().map_err(|e| polars_err(path, e))?;
    let mut out = Vec::with_capacity(df.height());
    for i in 0..df.height() {
        out.push(EpisodeRecord {
            episode: episode.get(i).ok_or_else(|| missing("episode"))? as usize,
            episode_return: ret.get(i).ok_or_else(|| missing("return"))?,
            length: length.get(i).ok_or_else(|| missing("length"))? as usize,
            end_step: end_step.get(i).ok_or_else(|| missing("end_step"))? as usize,
            terminal: terminal.get(i).ok_or_else(|| missing("terminal"))?,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn episodes() -> Vec<EpisodeRecord> {
        vec![
            EpisodeRecord { episode: 0, episode_return: 1.5, length: 10, end_step: 9, terminal: true },
            EpisodeRecord { episode: 1, episode_return: -0.25, length: 7, end_step: 16, terminal: false },
        ]
    }

    #[test]
    fn episodes_round_trip_through_parquet_with_the_same_bytes_each_time() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("a.parquet"), dir.path().join("b.parquet"));
        write_episodes(&a, 2, &episodes()).unwrap();
        write_episodes(&b, 2, &episodes()).unwrap();
        assert_eq!(read_episodes(&a).unwrap(), episodes());
        assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    }

    #[test]
    fn train_log_keeps_missing_values_as_nulls() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.parquet");
        let steps = [
            StepRecord { step: 0, epsilon: 1.0, action: 2, reward: 0.0, loss: None, td_abs: None, sigma: None },
            StepRecord { step: 1, epsilon: 0.9, action: 1, reward: 1.0, loss: Some(0.5), td_abs: Some(0.25), sigma: None },
        ];
        write_train_log(&path, 3, &steps).unwrap();
        let df = ParquetReader::new(std::fs::File::open(&path).unwrap()).finish().unwrap();
        assert_eq!(df.height(), 2);
        let loss = df.column("loss").unwrap().f32().unwrap();
        assert_eq!((loss.get(0), loss.get(1)), (None, Some(0.5)));
        assert_eq!(df.column("sigma").unwrap().null_count(), 2);
        assert_eq!(df.column("task").unwrap().u32().unwrap().get(1), Some(3));
    }

    #[test]
    fn a_file_that_is_not_parquet_is_an_error_naming_it() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("episodes.parquet");
        std::fs::write(&path, b"episode,return\n").unwrap();
        let err = read_episodes(&path).unwrap_err().to_string();
        assert!(err.contains("episodes.parquet"), "{err}");
    }
}
