//! `choreo bench search`: posture search at the paper's scale (661,862 frames, Table 2) and at 100×,
//! each query timed against this machine's memory read bandwidth over the same bytes and against
//! faiss-cpu's exact `IndexFlatL2` on the same 21-float features.

use std::io::Write;
use std::time::Instant;

use anyhow::{Context as _, bail};
use choreo_core::db::ClipId;
use choreo_core::motion::features::{FEATURE_DIMS, PostureFeatures};
use choreo_core::search::{
    ClipRange, FeatureTable, FeatureTableBuilder, Mirror, PruningStats, Query, SearchOptions,
    WindowCache, search_with_stats,
};
use clap::Args;
use rayon::prelude::*;

use super::{load_average, median};
use crate::cli::Cli;

/// The paper's Table 2 total.
pub const PAPER_FRAMES: usize = 661_862;

/// Options of `choreo bench search`.
#[derive(Debug, Args)]
pub struct SearchBenchArgs {
    /// Timed repetitions of each query (the median is reported).
    #[arg(long, default_value_t = 15)]
    pub repeats: usize,
    /// Skip the 100× (66 M frame) table, which needs about 3 GB of memory and 5.6 GB of disk.
    #[arg(long)]
    pub skip_large: bool,
    /// Skip the faiss comparison.
    #[arg(long)]
    pub skip_faiss: bool,
    /// Python interpreter with faiss-cpu and numpy (`pip install faiss-cpu`).
    #[arg(long, default_value = "python3")]
    pub python: String,
    /// Bench the database as it is: each clip once, unchanged, not replicated up to the paper's
    /// 661,862 frames (a real, diverse archive: no near-copies flatter the pruning).
    #[arg(long)]
    pub no_pad: bool,
}

/// A small deterministic generator for the perturbations (SplitMix64).
struct Jitter(u64);

impl Jitter {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [−1, 1).
    fn symmetric(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 23) as f32 - 1.0
    }
}

/// Runs the benchmark.
pub fn run(cli: &Cli, args: &SearchBenchArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    let path = cli.db_path()?;
    let db = crate::cli::open_read_only(&path)?;
    let base = db
        .feature_columns()
        .context("reading the search features")?;
    if base.is_empty() {
        bail!("the database {} has no clips", path.display());
    }
    let base_frames: usize = base.iter().map(|c| c.frame_count as usize).sum();
    writeln!(
        out,
        "choreo bench search: {} threads, load average {} at start",
        rayon::current_num_threads(),
        load_average().unwrap_or_else(|| "?".to_owned())
    )?;
    writeln!(
        out,
        "base: {} real clips, {base_frames} frames at 30 fps from {}",
        base.len(),
        path.display()
    )?;

    // Paper scale: the real clips again and again, each copy turned to another facing and
    // jittered by up to 0.2 % of the body height per value, until 661,862 frames. With
    // `--no-pad`, the clips once, as stored.
    let started = Instant::now();
    let mut builder = FeatureTableBuilder::default();
    let mut jitter = Jitter(7);
    let mut total = 0usize;
    let mut replica = 0i64;
    if args.no_pad {
        for clip in &base {
            replica += 1;
            builder.push(
                ClipId(replica),
                clip.category.clone(),
                clip.fps,
                &clip.columns,
            )?;
        }
    }
    'fill: loop {
        if args.no_pad {
            break;
        }
        for clip in &base {
            let frames = (clip.frame_count as usize).min(PAPER_FRAMES - total);
            if frames == 0 {
                break 'fill;
            }
            let columns = perturbed_columns(
                &clip.columns,
                clip.frame_count as usize,
                frames,
                &mut jitter,
            );
            replica += 1;
            builder.push(ClipId(replica), clip.category.clone(), clip.fps, &columns)?;
            total += frames;
        }
    }
    let table = builder.finish();
    let options = SearchOptions::default();
    let cache = WindowCache::default();
    let windows = cache.window_table(&table, options.posture_taper(), &options.weights)?;
    writeln!(
        out,
        "\n{}: {} frames in {} clips, built in {:.1} s; window table {:.1} MB of 16-bit codes and \
         {:.1} MB of block bounds",
        if args.no_pad {
            "the database as it is"
        } else {
            "paper scale"
        },
        table.frame_count(),
        table.clips().len(),
        started.elapsed().as_secs_f64(),
        windows.scan_bytes() as f64 / 1e6,
        windows.summary_bytes() as f64 / 1e6
    )?;

    let queries = query_postures(&table, 16)?;
    let bound_ms = read_bound_ms(windows.codes(), args.repeats);
    writeln!(
        out,
        "  memory read bound: sum over the {:.1} MB of codes, {bound_ms:.2} ms ({:.1} GB/s)",
        windows.scan_bytes() as f64 / 1e6,
        windows.scan_bytes() as f64 / bound_ms / 1e6
    )?;
    let posture = time_queries(&table, &cache, &queries, &options, args.repeats)?;
    let posture_ms = posture.median_ms;
    writeln!(
        out,
        "  single posture, top 10: median {posture_ms:.2} ms = {:.2} × the read bound; {}",
        posture_ms / bound_ms,
        posture.describe(bound_ms)
    )?;
    let mirrored = SearchOptions {
        mirror: Mirror::Both,
        ..SearchOptions::default()
    };
    let mirrored = time_queries(&table, &cache, &queries, &mirrored, args.repeats)?;
    writeln!(
        out,
        "  single posture and its mirror: median {:.2} ms = {:.2} × the read bound; {}",
        mirrored.median_ms,
        mirrored.median_ms / bound_ms,
        mirrored.describe(bound_ms)
    )?;
    let sequence = time_sequences(&table, &cache, args.repeats.clamp(5, 9))?;
    let frame_bytes = table.frame_count() * FEATURE_DIMS * 4;
    let frame_bound_ms = table
        .column(0)
        .map(|_| read_bound_f32_ms(&table, args.repeats))
        .unwrap_or(f64::NAN);
    writeln!(
        out,
        "  60-frame sequence, top 10: median {:.1} ms = {:.2} × the read bound of its {:.1} MB of \
         f32 columns ({frame_bound_ms:.2} ms); {}",
        sequence.median_ms,
        sequence.median_ms / frame_bound_ms,
        frame_bytes as f64 / 1e6,
        sequence.describe(frame_bound_ms)
    )?;
    if args.skip_faiss {
        writeln!(out, "  faiss: skipped")?;
    } else {
        match faiss_ms(&table, &queries, &args.python) {
            Ok(faiss) => writeln!(
                out,
                "  faiss-cpu IndexFlatL2, one query, k = 10, same 21 floats: median {faiss:.2} ms; \
                 Choreo / faiss = {:.2}",
                posture_ms / faiss
            )?,
            Err(error) => writeln!(out, "  faiss: not measured ({error:#})")?,
        }
    }

    if args.skip_large || args.no_pad {
        writeln!(
            out,
            "\n100×: skipped{}",
            if args.no_pad {
                " (it replicates the table; --no-pad benches the database as it is)"
            } else {
                ""
            }
        )?;
    } else {
        large_table(&table, &queries, args, out)?;
    }
    writeln!(
        out,
        "\nload average {} at the end",
        load_average().unwrap_or_else(|| "?".to_owned())
    )?;
    Ok(())
}

/// A clip's first `frames` frames (of `frame_count`) turned by a random yaw and jittered.
fn perturbed_columns(
    columns: &[f32],
    frame_count: usize,
    frames: usize,
    jitter: &mut Jitter,
) -> Vec<f32> {
    let yaw = std::f32::consts::PI * jitter.symmetric();
    let (sin, cos) = yaw.sin_cos();
    let mut out = vec![0.0; FEATURE_DIMS * frames];
    for f in 0..frames {
        let mut v = [0.0f32; FEATURE_DIMS];
        for (d, x) in v.iter_mut().enumerate() {
            *x = columns[d * frame_count + f];
        }
        let mut p = PostureFeatures::from_array(&v);
        let rotate =
            |a: glam::Vec3| glam::Vec3::new(a.x * cos + a.z * sin, a.y, -a.x * sin + a.z * cos);
        for vector in &mut p.vectors {
            let noise = glam::Vec3::new(jitter.symmetric(), jitter.symmetric(), jitter.symmetric());
            *vector = rotate(*vector) + 0.002 * noise;
        }
        for normal in &mut p.normals {
            let noise = glam::Vec3::new(jitter.symmetric(), jitter.symmetric(), jitter.symmetric());
            *normal = (rotate(*normal) + 0.002 * noise).normalize_or_zero();
        }
        for (d, x) in p.to_array().into_iter().enumerate() {
            out[d * frames + f] = x;
        }
    }
    out
}

/// Postures of evenly spread frames with a little sensor-like jitter.
fn query_postures(table: &FeatureTable, count: usize) -> anyhow::Result<Vec<PostureFeatures>> {
    let clips = table.clips();
    let mut jitter = Jitter(99);
    (0..count)
        .map(|i| {
            let clip = &clips[(i * 7919) % clips.len()];
            let frame = (i as u32 * 104_729) % clip.frame_count;
            let mut p = table.frame_features(clip.clip_id, frame)?;
            for v in &mut p.vectors {
                *v += 0.01
                    * glam::Vec3::new(jitter.symmetric(), jitter.symmetric(), jitter.symmetric());
            }
            Ok(p)
        })
        .collect()
}

/// Times of a set of queries and how much of the data they looked at.
struct Timing {
    median_ms: f64,
    /// Median fractions of the blocks opened and of the windows scored exactly.
    blocks_opened_ratio: f64,
    windows_exact_ratio: f64,
}

impl Timing {
    fn from_runs(mut times_ms: Vec<f64>, stats: &[PruningStats]) -> Self {
        let ratio = |part: fn(&PruningStats) -> (usize, usize)| {
            let mut ratios: Vec<f64> = stats
                .iter()
                .map(|s| {
                    let (a, b) = part(s);
                    a as f64 / b.max(1) as f64
                })
                .collect();
            median(&mut ratios)
        };
        Self {
            median_ms: median(&mut times_ms),
            blocks_opened_ratio: ratio(|s| (s.blocks_opened, s.blocks)),
            windows_exact_ratio: ratio(|s| (s.windows_exact, s.windows)),
        }
    }

    /// The pruning, and why a query can beat the time to read everything once.
    fn describe(&self, bound_ms: f64) -> String {
        let below = if self.median_ms < bound_ms {
            " (faster than one full read: the bounds skip most of the data)"
        } else {
            ""
        };
        format!(
            "bounds opened {:.3} % of the blocks and scored {:.4} % of the windows exactly{below}",
            100.0 * self.blocks_opened_ratio,
            100.0 * self.windows_exact_ratio
        )
    }
}

/// Median time of the queries, each repeated, after one untimed warm-up query.
fn time_queries(
    table: &FeatureTable,
    cache: &WindowCache,
    queries: &[PostureFeatures],
    options: &SearchOptions,
    repeats: usize,
) -> anyhow::Result<Timing> {
    search_with_stats(table, cache, &Query::Posture(queries[0]), options)?;
    let mut times = Vec::new();
    let mut stats = Vec::new();
    for _ in 0..repeats.max(1) {
        for q in queries {
            let started = Instant::now();
            let (hits, s) = search_with_stats(table, cache, &Query::Posture(*q), options)?;
            times.push(started.elapsed().as_secs_f64() * 1e3);
            std::hint::black_box(hits);
            stats.push(s);
        }
    }
    Ok(Timing::from_runs(times, &stats))
}

/// Median time of 60-frame sequence queries: stretches of the table's own clips as a depth
/// sensor would see them again (1 cm of noise per vector component, in standing heights, and the
/// dancer turned to another facing).
fn time_sequences(
    table: &FeatureTable,
    cache: &WindowCache,
    count: usize,
) -> anyhow::Result<Timing> {
    let options = SearchOptions::default();
    let n = options.window_frames;
    let mut jitter = Jitter(1234);
    let mut times = Vec::new();
    let mut stats = Vec::new();
    for (i, clip) in table
        .clips()
        .iter()
        .step_by(7)
        .filter(|c| c.frame_count >= 2 * n)
        .take(count.max(1) + 1)
        .enumerate()
    {
        let start = (i as u32 * 37) % (clip.frame_count - n);
        let turn = glam::Quat::from_rotation_y(std::f32::consts::PI * jitter.symmetric());
        let frames = (start..start + n)
            .map(|f| {
                let mut p = table.frame_features(clip.clip_id, f)?;
                for v in &mut p.vectors {
                    let noise =
                        glam::Vec3::new(jitter.symmetric(), jitter.symmetric(), jitter.symmetric());
                    *v = turn * (*v + 0.01 * noise);
                }
                for normal in &mut p.normals {
                    *normal = turn * *normal;
                }
                Ok(p)
            })
            .collect::<Result<Vec<_>, choreo_core::search::SearchError>>()?;
        let started = Instant::now();
        let (hits, s) = search_with_stats(table, cache, &Query::Sequence(frames), &options)?;
        let elapsed_ms = started.elapsed().as_secs_f64() * 1e3;
        std::hint::black_box(hits);
        // The first query warms the caches up.
        if i > 0 {
            times.push(elapsed_ms);
            stats.push(s);
        }
    }
    Ok(Timing::from_runs(times, &stats))
}

/// The time to read `codes` once on all threads (a sum the compiler cannot skip, vectorised for
/// the CPU like the search kernels), median.
fn read_bound_ms(codes: &[u16], repeats: usize) -> f64 {
    let mut times = Vec::new();
    for _ in 0..repeats.max(3) {
        let started = Instant::now();
        let sum: u64 = codes
            .par_chunks(1 << 16)
            .map(|chunk| pulp::Arch::new().dispatch(SumU16(chunk)))
            .sum();
        times.push(started.elapsed().as_secs_f64() * 1e3);
        std::hint::black_box(sum);
    }
    median(&mut times)
}

/// The time to read all f32 frame columns of an in-memory table once, median.
fn read_bound_f32_ms(table: &FeatureTable, repeats: usize) -> f64 {
    let mut times = Vec::new();
    for _ in 0..repeats.max(3) {
        let started = Instant::now();
        let sum: f32 = (0..FEATURE_DIMS)
            .filter_map(|d| table.column(d))
            .flat_map(|column| {
                column
                    .par_chunks(1 << 15)
                    .map(|c| pulp::Arch::new().dispatch(SumF32(c)))
                    .collect::<Vec<_>>()
            })
            .sum();
        times.push(started.elapsed().as_secs_f64() * 1e3);
        std::hint::black_box(sum);
    }
    median(&mut times)
}

/// A lane-wise sum of `u16` values (no value is dropped, so every byte is read).
struct SumU16<'a>(&'a [u16]);

impl pulp::WithSimd for SumU16<'_> {
    type Output = u64;

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> u64 {
        let mut lanes = [0u32; 32];
        let blocks = self.0.chunks_exact(32);
        let tail: u64 = blocks.remainder().iter().map(|&x| u64::from(x)).sum();
        for block in blocks {
            for (lane, &x) in lanes.iter_mut().zip(block) {
                *lane += u32::from(x);
            }
        }
        lanes.iter().map(|&l| u64::from(l)).sum::<u64>() + tail
    }
}

/// A lane-wise sum of `f32` values.
struct SumF32<'a>(&'a [f32]);

impl pulp::WithSimd for SumF32<'_> {
    type Output = f32;

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> f32 {
        let mut lanes = [0f32; 32];
        let blocks = self.0.chunks_exact(32);
        let tail: f32 = blocks.remainder().iter().sum();
        for block in blocks {
            for (lane, &x) in lanes.iter_mut().zip(block) {
                *lane += x;
            }
        }
        lanes.iter().sum::<f32>() + tail
    }
}

const FAISS_SCRIPT: &str = r#"
import sys, time
import numpy as np
import faiss
path, n, d, queries = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
x = np.fromfile(path, dtype="<f4").reshape(n, d)
q = np.fromfile(queries, dtype="<f4").reshape(-1, d)
index = faiss.IndexFlatL2(d)
index.add(x)
index.search(q[:1], 10)
times = []
for _ in range(5):
    for i in range(len(q)):
        t = time.perf_counter()
        index.search(q[i:i + 1], 10)
        times.append(time.perf_counter() - t)
print("faiss_ms", float(np.median(times)) * 1e3, "threads", faiss.omp_get_max_threads())
"#;

/// faiss-cpu's exact L2 scan over the table's frames (row-major 21 floats), one query at a time,
/// in a Python subprocess; median milliseconds.
fn faiss_ms(
    table: &FeatureTable,
    queries: &[PostureFeatures],
    python: &str,
) -> anyhow::Result<f64> {
    let dir = tempfile::tempdir().context("creating a temporary folder")?;
    let rows = table.frame_count();
    let mut bytes = Vec::with_capacity(rows * FEATURE_DIMS * 4);
    let columns: Vec<&[f32]> = (0..FEATURE_DIMS)
        .map(|d| table.column(d).context("faiss needs an in-memory table"))
        .collect::<anyhow::Result<_>>()?;
    for f in 0..rows {
        for column in &columns {
            bytes.extend_from_slice(&column[f].to_le_bytes());
        }
    }
    let features = dir.path().join("features.f32");
    std::fs::write(&features, &bytes).context("writing the features for faiss")?;
    let query_bytes: Vec<u8> = queries
        .iter()
        .flat_map(|q| q.to_array())
        .flat_map(f32::to_le_bytes)
        .collect();
    let query_path = dir.path().join("queries.f32");
    std::fs::write(&query_path, query_bytes)?;
    let (rows, dims) = (rows.to_string(), FEATURE_DIMS.to_string());
    let stdout = super::run_python(
        python,
        dir.path(),
        "faiss_bench.py",
        FAISS_SCRIPT,
        &[
            features.as_os_str(),
            rows.as_ref(),
            dims.as_ref(),
            query_path.as_os_str(),
        ],
    )?;
    stdout
        .split_whitespace()
        .skip_while(|w| *w != "faiss_ms")
        .nth(1)
        .and_then(|v| v.parse().ok())
        .with_context(|| format!("unexpected faiss output {stdout:?}"))
}

/// The 100× table: the paper-scale columns 100 times, each copy jittered, in a column file that
/// only re-ranked clips are read back from; the 16-bit window codes in memory.
fn large_table(
    paper: &FeatureTable,
    queries: &[PostureFeatures],
    args: &SearchBenchArgs,
    out: &mut dyn Write,
) -> anyhow::Result<()> {
    const COPIES: usize = 100;
    let started = Instant::now();
    let dir = tempfile::tempdir().context("creating a temporary folder")?;
    let path = dir.path().join("columns.f32");
    let n = paper.frame_count();
    let frames = n * COPIES;
    let columns: Vec<&[f32]> = (0..FEATURE_DIMS)
        .map(|d| {
            paper
                .column(d)
                .context("the paper-scale table is in memory")
        })
        .collect::<anyhow::Result<_>>()?;
    FeatureTable::write_column_file(&path, frames, |dim, column| {
        column
            .par_chunks_mut(n)
            .enumerate()
            .for_each(|(copy, chunk)| {
                let mut jitter = Jitter((copy * FEATURE_DIMS + dim) as u64);
                for (x, &source) in chunk.iter_mut().zip(columns[dim]) {
                    *x = source + 0.001 * jitter.symmetric();
                }
            });
    })
    .with_context(|| format!("writing {}", path.display()))?;
    let mut clips = Vec::with_capacity(paper.clips().len() * COPIES);
    for copy in 0..COPIES {
        for clip in paper.clips() {
            clips.push(ClipRange {
                clip_id: ClipId((copy * paper.clips().len()) as i64 + clip.clip_id.0),
                first_frame: (copy * n) as u32 + clip.first_frame,
                ..clip.clone()
            });
        }
    }
    let table = FeatureTable::from_column_file(&path, clips)?;
    let written_s = started.elapsed().as_secs_f64();
    let options = SearchOptions::default();
    let cache = WindowCache::default();
    let windows = cache.window_table(&table, options.posture_taper(), &options.weights)?;
    writeln!(
        out,
        "\n100×: {} frames in {} clips; column file {:.2} GB written and scanned in {written_s:.0} s, \
         window table {:.2} GB built in {:.0} s",
        table.frame_count(),
        table.clips().len(),
        (frames * FEATURE_DIMS * 4) as f64 / 1e9,
        windows.scan_bytes() as f64 / 1e9,
        started.elapsed().as_secs_f64() - written_s
    )?;
    let repeats = args.repeats.clamp(1, 3);
    let bound_ms = read_bound_ms(windows.codes(), repeats);
    writeln!(
        out,
        "  memory read bound: {bound_ms:.0} ms ({:.1} GB/s)",
        windows.scan_bytes() as f64 / bound_ms / 1e6
    )?;
    let posture = time_queries(&table, &cache, queries, &options, repeats)?;
    writeln!(
        out,
        "  single posture, top 10: median {:.1} ms = {:.3} × the read bound; {}",
        posture.median_ms,
        posture.median_ms / bound_ms,
        posture.describe(bound_ms)
    )?;
    Ok(())
}
