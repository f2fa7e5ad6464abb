//! Shards: the `--shard I/N` syntax, the shard files' names, and merging them into `sweep.csv`
//! after checking that they cover every run exactly once.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use super::spec::{ShardError, ShardSyntax, SweepError};
use crate::output::OutputError;

/// File name of shard `i` of `n`: `sweep.shard-<i>-of-<n>.csv`.
pub fn shard_file_name(i: usize, n: usize) -> String {
    format!("sweep.shard-{i}-of-{n}.csv")
}

/// Parse `I/N`.
pub fn parse_shard(s: &str) -> Result<(usize, usize), ShardSyntax> {
    let (i, n) = s
        .split_once('/')
        .ok_or_else(|| ShardSyntax::NotAFraction(s.to_string()))?;
    let i: usize = i
        .trim()
        .parse()
        .map_err(|_| ShardSyntax::Index(i.to_string()))?;
    let n: usize = n
        .trim()
        .parse()
        .map_err(|_| ShardSyntax::Count(n.to_string()))?;
    if n == 0 || i >= n {
        return Err(ShardSyntax::Range(i, n));
    }
    Ok((i, n))
}

/// Concatenate the shard tables `sweep.shard-*-of-N.csv` in `dir` into `sweep.csv` in run order
/// (rows copied verbatim). `runs` is the sweep's run count: every run must appear exactly once.
/// Returns the path written.
pub fn merge_shards(dir: &Path, runs: usize) -> Result<PathBuf, SweepError> {
    let io = |p: &Path, source| {
        SweepError::Output(OutputError::Io {
            path: p.to_path_buf(),
            source,
        })
    };
    let mut files: Vec<(usize, usize, PathBuf)> = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(|e| io(dir, e))? {
        let entry = entry.map_err(|e| io(dir, e))?;
        let name = entry.file_name().to_string_lossy().into_owned();
        let parsed = name
            .strip_prefix("sweep.shard-")
            .and_then(|r| r.strip_suffix(".csv"))
            .and_then(|r| {
                let (i, n) = r.split_once("-of-")?;
                Some((i.parse::<usize>().ok()?, n.parse::<usize>().ok()?))
            });
        if let Some((i, n)) = parsed {
            files.push((i, n, entry.path()));
        }
    }
    let counts: BTreeSet<usize> = files.iter().map(|f| f.1).collect();
    let n = match counts.len() {
        0 => {
            return Err(ShardError::NoFiles {
                dir: dir.to_path_buf(),
            }
            .into())
        }
        1 => counts.into_iter().next().unwrap_or(1),
        _ => {
            return Err(ShardError::MixedCounts {
                dir: dir.to_path_buf(),
                counts: counts.into_iter().collect(),
            }
            .into())
        }
    };
    files.sort();
    let have: Vec<usize> = files.iter().map(|f| f.0).collect();
    let missing: Vec<usize> = (0..n).filter(|i| !have.contains(i)).collect();
    if !missing.is_empty() {
        return Err(ShardError::Missing {
            dir: dir.to_path_buf(),
            missing,
            count: n,
        }
        .into());
    }
    let mut header: Option<String> = None;
    let mut rows: Vec<(usize, String)> = Vec::new();
    for (_, _, p) in &files {
        let text = std::fs::read_to_string(p).map_err(|e| io(p, e))?;
        let mut lines = text.lines();
        let h = lines.next().unwrap_or("").to_string();
        match &header {
            None => header = Some(h),
            Some(h0) if *h0 != h => return Err(ShardError::Header { path: p.clone() }.into()),
            Some(_) => {}
        }
        for (k, l) in lines.enumerate() {
            let idx = l
                .split(',')
                .next()
                .and_then(|x| x.parse::<usize>().ok())
                .ok_or_else(|| ShardError::NoRunIndex {
                    path: p.clone(),
                    line: k + 2,
                })?;
            rows.push((idx, l.to_string()));
        }
    }
    rows.sort_by_key(|r| r.0);
    let got: Vec<usize> = rows.iter().map(|r| r.0).collect();
    let expected: Vec<usize> = (0..runs).collect();
    if got != expected {
        let missing: Vec<usize> = expected
            .iter()
            .copied()
            .filter(|i| !got.contains(i))
            .collect();
        return Err(ShardError::Incomplete {
            dir: dir.to_path_buf(),
            rows: got.len(),
            runs,
            missing,
        }
        .into());
    }
    let mut out = header.unwrap_or_default();
    out.push('\n');
    for (_, l) in rows {
        out.push_str(&l);
        out.push('\n');
    }
    let path = dir.join("sweep.csv");
    std::fs::write(&path, out).map_err(|e| io(&path, e))?;
    Ok(path)
}
