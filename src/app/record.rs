//! `streetlife record`: frames streamed to disk as PNG (and to MP4 through ffmpeg when it is on
//! PATH), with constant memory however long the video.
//!
//! Everything is written into a staging folder beside the output and renamed into place at the
//! end, so a failed or interrupted recording leaves no half-written output behind.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

use anyhow::{Context, bail};
use indicatif::{ProgressBar, ProgressStyle};

use super::headless::{Frame, HeadlessApp, HeadlessConfig};

/// What to record.
#[derive(Clone, Debug)]
pub struct RecordOptions {
    pub seconds: f32,
    pub out: PathBuf,
    pub force: bool,
    /// Also encode `video.mp4` (when ffmpeg is available).
    pub mp4: bool,
    pub progress: bool,
}

/// What a recording produced (also written into its folder as `record.json`).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct RecordReport {
    pub frames: u64,
    pub mp4: Option<PathBuf>,
    pub seconds_wall: f64,
    /// The most pedestrians and cars on the ground at once.
    pub most_pedestrians: usize,
    pub most_cars: usize,
    /// The crowd asked for, and the most its walkable ground holds (`None`: no limit).
    pub pedestrians_asked: usize,
    pub room: Option<usize>,
    /// Where the scene came from and the estimator of each of its parts.
    pub provenance: crate::scene::Provenance,
}

/// A recording stages in `.NAME` + this + a random tail beside its output folder NAME.
pub const STAGING_SUFFIX: &str = ".recording-";

/// The summary file every recording folder holds.
pub const REPORT_FILE: &str = "record.json";

/// Frames in flight between the renderer and the writer: this bounds memory.
const FRAMES_IN_FLIGHT: usize = 4;

pub fn record(cfg: HeadlessConfig, opts: &RecordOptions) -> anyhow::Result<RecordReport> {
    let started = std::time::Instant::now();
    if !(opts.seconds.is_finite() && opts.seconds > 0.0) {
        bail!("--seconds {} must be a positive number", opts.seconds);
    }
    if cfg.fps == 0 || cfg.fps > 240 {
        bail!("--fps {} must be between 1 and 240", cfg.fps);
    }
    let n_frames = (opts.seconds * cfg.fps as f32).round().max(1.0) as u64;
    let staging = prepare_output(&opts.out, opts.force)?;
    let (w, h) = (cfg.frame_size().x, cfg.frame_size().y);
    let fps = cfg.fps;
    let mut ffmpeg = if opts.mp4 {
        start_ffmpeg(staging.path(), w, h, fps)
    } else {
        None
    };

    let provenance = cfg.rig.primary().meta.provenance.clone();
    let pedestrians_asked = cfg.settings.pedestrians;
    let mut app = HeadlessApp::new(cfg, FRAMES_IN_FLIGHT);
    let room = app
        .app
        .world()
        .get_resource::<crate::simulate::Ground>()
        .map(|g| g.room)
        .filter(|&r| r != usize::MAX);
    let (mut most_pedestrians, mut most_cars) = (0, 0);
    let frames = app.frames().clone();
    let dir = staging.path().to_path_buf();
    let mut ffmpeg_stdin = ffmpeg.as_mut().and_then(|c| c.stdin.take());
    let writer = std::thread::spawn(move || -> anyhow::Result<u64> {
        let mut next = 0u64;
        let mut pending = std::collections::BTreeMap::new();
        while next < n_frames {
            let Ok(frame) = frames.recv() else { break };
            pending.insert(frame.index, frame);
            while let Some(f) = pending.remove(&next) {
                write_frame(&dir, &f, ffmpeg_stdin.as_mut())?;
                next += 1;
            }
        }
        drop(ffmpeg_stdin);
        Ok(next)
    });

    let bar = if opts.progress {
        ProgressBar::new(n_frames)
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} recording [{bar:40}] {pos}/{len} frames, {per_sec}, eta {eta}",
        )
        .expect("template")
        .progress_chars("=> "),
    );
    let render = (|| -> anyhow::Result<()> {
        app.warm_up()?;
        for _ in 0..n_frames {
            app.render_frame()?;
            let (p, c) = app.agent_counts();
            most_pedestrians = most_pedestrians.max(p);
            most_cars = most_cars.max(c);
            bar.inc(1);
            if writer.is_finished() {
                break; // the writer failed; its error is reported below
            }
        }
        for _ in 0..20 {
            if writer.is_finished() {
                break;
            }
            app.flush();
        }
        Ok(())
    })();
    bar.finish_and_clear();
    app.exit();
    let written = writer
        .join()
        .map_err(|_| anyhow::anyhow!("the frame writer panicked"))??;
    render?;
    if written != n_frames {
        bail!("only {written} of {n_frames} frames were written");
    }
    let mp4 = match ffmpeg {
        Some(child) => finish_ffmpeg(child, staging.path())?,
        None => None,
    };
    let report = RecordReport {
        frames: written,
        mp4: mp4.map(|_| opts.out.join("video.mp4")),
        seconds_wall: started.elapsed().as_secs_f64(),
        most_pedestrians,
        most_cars,
        pedestrians_asked,
        room,
        provenance,
    };
    let json = serde_json::to_vec_pretty(&report).expect("the report serialises");
    std::fs::write(staging.path().join(REPORT_FILE), json)
        .with_context(|| format!("cannot write {REPORT_FILE} in {}", staging.path().display()))?;
    let staged = staging.keep();
    if opts.out.exists() {
        std::fs::remove_dir_all(&opts.out)
            .with_context(|| format!("cannot replace {}", opts.out.display()))?;
    }
    std::fs::rename(&staged, &opts.out)
        .with_context(|| format!("cannot move the recording to {}", opts.out.display()))?;
    Ok(report)
}

/// Check the output folder and make the staging folder beside it.
fn prepare_output(out: &Path, force: bool) -> anyhow::Result<tempfile::TempDir> {
    if out.exists() && !force {
        bail!(
            "{} exists already: choose another output folder or pass --force to replace it",
            out.display()
        );
    }
    if out.exists() && !out.is_dir() {
        bail!("{} exists and is not a folder", out.display());
    }
    let parent = out
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(parent).with_context(|| {
        format!(
            "cannot create {}: check the path and permissions",
            parent.display()
        )
    })?;
    let name = out.file_name().and_then(|n| n.to_str()).unwrap_or("record");
    tempfile::Builder::new()
        .prefix(&format!(".{name}{STAGING_SUFFIX}"))
        .tempdir_in(parent)
        .with_context(|| format!("cannot write in {}: check it is writable", parent.display()))
}

pub fn frame_name(index: u64) -> String {
    format!("frame_{index:06}.png")
}

fn write_frame(
    dir: &Path,
    f: &Frame,
    ffmpeg: Option<&mut std::process::ChildStdin>,
) -> anyhow::Result<()> {
    // Drop alpha without copying the frame first.
    let rgb: image::RgbImage = image::buffer::ConvertBuffer::convert(&f.image);
    let path = dir.join(frame_name(f.index));
    rgb.save(&path)
        .with_context(|| format!("cannot write {}", path.display()))?;
    if let Some(stdin) = ffmpeg {
        // A broken pipe means ffmpeg failed; its status is reported when it is reaped.
        let _ = stdin.write_all(rgb.as_raw());
    }
    Ok(())
}

fn start_ffmpeg(dir: &Path, w: u32, h: u32, fps: u32) -> Option<Child> {
    // yuv420p needs even sizes: crop a pixel off odd ones.
    let (ew, eh) = (w & !1, h & !1);
    let spawned = Command::new("ffmpeg")
        .args([
            "-hide_banner",
            "-loglevel",
            "error",
            "-y",
            "-f",
            "rawvideo",
            "-pix_fmt",
            "rgb24",
        ])
        .args(["-s", &format!("{w}x{h}"), "-r", &fps.to_string(), "-i", "-"])
        .args([
            "-vf",
            &format!("crop={ew}:{eh}:0:0"),
            "-c:v",
            "libx264",
            "-preset",
            "veryfast",
            "-crf",
            "18",
            "-pix_fmt",
            "yuv420p",
        ])
        .arg(dir.join("video.mp4"))
        .stdin(Stdio::piped())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn();
    match spawned {
        Ok(c) => Some(c),
        Err(_) => {
            tracing::warn!(
                "ffmpeg is not on PATH: writing PNG frames only (install ffmpeg for video.mp4)"
            );
            None
        }
    }
}

fn finish_ffmpeg(child: Child, dir: &Path) -> anyhow::Result<Option<PathBuf>> {
    let out = child.wait_with_output().context("ffmpeg did not finish")?;
    if !out.status.success() {
        let _ = std::fs::remove_file(dir.join("video.mp4"));
        tracing::warn!(
            "ffmpeg failed ({}): {}; the PNG frames are complete",
            out.status,
            String::from_utf8_lossy(&out.stderr).trim()
        );
        return Ok(None);
    }
    Ok(Some(dir.join("video.mp4")))
}
