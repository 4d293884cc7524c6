//! `models/models.toml`: every model streetlife can run, where it comes from and its contract;
//! where model files are looked for; checking and fetching them.

use std::io::Read;
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use serde::Deserialize;
use sha2::{Digest, Sha256};

use super::session::Normalisation;

/// The manifest, built into the binary (so that `models list` works from anywhere).
pub const MANIFEST: &str = include_str!("../../models/models.toml");

#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Task {
    Detection,
    Segmentation,
    Depth,
    Inpainting,
    TextSegmentation,
    /// The sun's direction relative to the camera (SunCompass).
    SunDirection,
}

/// The label set a segmentation (or detection) model predicts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LabelSet {
    /// The project's street model's 10 classes (road, sidewalk, terrain, rail track, building,
    /// pole, vegetation, sky, person, vehicle), trained on several cities.
    Streets,
    /// Cityscapes' 19 train ids.
    Cityscapes,
    /// ADE20K's 150 classes (SceneParse150 order).
    Ade20k,
    /// CamVid's 11 classes (SegNet's order: sky, building, pole, road, pavement, tree, sign,
    /// fence, car, pedestrian, bicyclist).
    Camvid,
    Coco,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Layout {
    Nchw,
    NhwcU8,
}

#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct InputSpec {
    pub name: String,
    /// The second input of an inpainting model (1 = hole).
    #[serde(default)]
    pub mask: Option<String>,
    pub layout: Layout,
    /// Size given to a model whose input size is dynamic.
    #[serde(default)]
    pub width: Option<u32>,
    #[serde(default)]
    pub height: Option<u32>,
    /// Dynamic sizes are rounded to a multiple of this (the network's patch or stride).
    #[serde(default = "one")]
    pub multiple: u32,
    #[serde(default = "range")]
    pub range: f32,
    #[serde(default)]
    pub mean: [f32; 3],
    #[serde(default = "ones")]
    pub std: [f32; 3],
}

fn one() -> u32 {
    1
}
fn range() -> f32 {
    255.0
}
fn ones() -> [f32; 3] {
    [1.0; 3]
}
fn unit() -> f32 {
    1.0
}

impl InputSpec {
    pub fn normalisation(&self) -> Normalisation {
        Normalisation {
            range: self.range,
            mean: self.mean,
            std: self.std,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct OutputSpec {
    pub name: String,
    /// Output value to metres (depth) or to 0..255 (inpainting).
    #[serde(default = "unit")]
    pub scale: f32,
    pub meaning: String,
}

/// One model of the manifest.
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct ModelEntry {
    pub name: String,
    pub task: Task,
    pub file: String,
    pub source: String,
    #[serde(default)]
    pub url: String,
    #[serde(default)]
    pub sha256: String,
    pub licence: String,
    pub supported: bool,
    #[serde(default)]
    pub labels: Option<LabelSet>,
    pub input: InputSpec,
    pub output: OutputSpec,
}

#[derive(Clone, Debug, Deserialize)]
pub struct Manifest {
    #[serde(rename = "model")]
    pub models: Vec<ModelEntry>,
}

impl Manifest {
    /// The built-in manifest.
    pub fn builtin() -> Self {
        toml::from_str(MANIFEST).expect("models/models.toml is checked by a unit test")
    }

    pub fn get(&self, name: &str) -> anyhow::Result<&ModelEntry> {
        self.models
            .iter()
            .find(|m| m.name == name)
            .with_context(|| {
                let names: Vec<&str> = self.models.iter().map(|m| m.name.as_str()).collect();
                format!("no model named {name:?} in models/models.toml (known: {names:?})")
            })
    }

    /// The supported models of a task, in the manifest's order (its preference).
    pub fn of_task(&self, task: Task) -> impl Iterator<Item = &ModelEntry> {
        self.models
            .iter()
            .filter(move |m| m.task == task && m.supported)
    }

    /// The entry describing a model file given by path: the one with its file name, else the
    /// task's first (a model given by path is assumed to keep its task's contract).
    pub fn for_path(&self, task: Task, path: &Path) -> Option<&ModelEntry> {
        let file = path.file_name().and_then(|n| n.to_str());
        self.of_task(task)
            .find(|m| Some(m.file.as_str()) == file)
            .or_else(|| self.of_task(task).next())
    }

    /// The first supported model of a task present in a models folder, with its path.
    pub fn find_task(&self, task: Task) -> Option<(&ModelEntry, PathBuf)> {
        self.of_task(task)
            .find_map(|m| locate(&m.file).map(|p| (m, p)))
    }
}

/// Folders searched for model files, in order: `$STREETLIFE_MODELS`, `./models`, the project's
/// `models/`, `~/.cache/streetlife/models` (where `models fetch` and the conversion script put
/// them), and the shared test models beside the project.
pub fn model_dirs() -> Vec<PathBuf> {
    let mut dirs: Vec<PathBuf> = Vec::new();
    if let Some(d) = std::env::var_os("STREETLIFE_MODELS") {
        dirs.push(PathBuf::from(d));
    }
    dirs.push(PathBuf::from("models"));
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    dirs.push(root.join("models"));
    dirs.push(cache_dir());
    dirs.push(root.join("../shared/models"));
    dirs
}

/// streetlife's cache, where `scripts/setup.sh` installs what it needs: `$STREETLIFE_CACHE`,
/// else `$XDG_CACHE_HOME/streetlife`, else `~/.cache/streetlife`.
pub fn cache_root() -> PathBuf {
    if let Some(d) = std::env::var_os("STREETLIFE_CACHE") {
        return PathBuf::from(d);
    }
    let base = std::env::var_os("XDG_CACHE_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache")))
        .unwrap_or_else(|| PathBuf::from(".cache"));
    base.join("streetlife")
}

/// `models/` in [`cache_root`] (`~/.cache/streetlife/models`).
pub fn cache_dir() -> PathBuf {
    cache_root().join("models")
}

/// The first existing `file` in [`model_dirs`].
pub fn locate(file: &str) -> Option<PathBuf> {
    model_dirs()
        .into_iter()
        .map(|d| d.join(file))
        .find(|p| p.is_file())
}

/// SHA-256 of a file, lowercase hex.
pub fn sha256_file(path: &Path) -> anyhow::Result<String> {
    let mut f =
        std::fs::File::open(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut hasher = Sha256::new();
    let mut buf = vec![0u8; 1 << 20];
    loop {
        let n = f.read(&mut buf)?;
        if n == 0 {
            break;
        }
        hasher.update(&buf[..n]);
    }
    Ok(hasher
        .finalize()
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect())
}

/// What `models list` says of a model.
#[derive(Clone, Debug, PartialEq)]
pub enum Status {
    Missing,
    /// Present; `checksum` is `Some(true)` when it matches the pinned one, `Some(false)` when
    /// it differs, `None` when none is pinned.
    Present {
        path: PathBuf,
        checksum: Option<bool>,
        loads: Result<(), String>,
    },
}

/// Check a present model: its checksum against the pinned one, and whether it loads with the
/// inputs and outputs its task needs.
pub fn status(entry: &ModelEntry) -> Status {
    let Some(path) = locate(&entry.file) else {
        return Status::Missing;
    };
    let checksum = (!entry.sha256.is_empty())
        .then(|| sha256_file(&path).ok().map(|s| s == entry.sha256))
        .flatten();
    Status::Present {
        loads: check_loads(entry, &path).map_err(|e| format!("{e:#}")),
        path,
        checksum,
    }
}

/// Load a model and check its contract's input and output names.
pub fn check_loads(entry: &ModelEntry, path: &Path) -> anyhow::Result<()> {
    let mut inputs = vec![entry.input.name.as_str()];
    inputs.extend(entry.input.mask.as_deref());
    super::session::Runner::open(
        path,
        &format!("{} model", entry.name),
        &inputs,
        &[entry.output.name.as_str()],
        "",
    )
    .map(|_| ())
}

/// Download a model into `dir` with curl, check it, and move it into place (only a complete,
/// checked file ever has the model's name).
pub fn fetch(entry: &ModelEntry, dir: &Path) -> anyhow::Result<PathBuf> {
    if entry.url.is_empty() {
        bail!(
            "{} has no download address: it is made locally ({})",
            entry.name,
            entry.source
        );
    }
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let target = dir.join(&entry.file);
    if target.is_file() {
        bail!(
            "{} is already there; delete it first to fetch it again",
            target.display()
        );
    }
    let part = tempfile::Builder::new()
        .prefix(&format!(".{}.", entry.file))
        .suffix(".part")
        .tempfile_in(dir)?;
    let status = std::process::Command::new("curl")
        .args(["--fail", "--location", "--silent", "--show-error", "-o"])
        .arg(part.path())
        .arg(&entry.url)
        .status()
        .context(
            "cannot run curl: install it (apt-get install curl) or download the file by hand",
        )?;
    if !status.success() {
        bail!(
            "downloading {} from {} failed (no network?): download it by hand and put it at {}",
            entry.name,
            entry.url,
            target.display()
        );
    }
    let sum = sha256_file(part.path())?;
    if entry.sha256.is_empty() {
        tracing::warn!(
            "{}: no checksum pinned in models/models.toml; got sha256 {sum}",
            entry.name
        );
    } else if sum != entry.sha256 {
        bail!(
            "{} from {}: checksum mismatch (got {sum}, models.toml pins {}); the file was not kept",
            entry.name,
            entry.url,
            entry.sha256
        );
    }
    check_loads(entry, part.path())
        .with_context(|| format!("{} downloaded but does not load; not kept", entry.name))?;
    part.persist(&target)?;
    Ok(target)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_manifest_parses_and_covers_every_task() {
        let m = Manifest::builtin();
        for task in [
            Task::Detection,
            Task::Segmentation,
            Task::Depth,
            Task::Inpainting,
            Task::SunDirection,
        ] {
            assert!(m.of_task(task).next().is_some(), "{task:?}");
        }
        let mut names: Vec<&str> = m.models.iter().map(|e| e.name.as_str()).collect();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), m.models.len(), "names are unique");
        for e in &m.models {
            assert!(
                e.sha256.is_empty() || e.sha256.len() == 64,
                "{}: sha256",
                e.name
            );
            if e.task == Task::Segmentation {
                assert!(e.labels.is_some(), "{} names its labels", e.name);
            }
        }
        assert!(m.get("nonesuch").is_err());
    }

    #[test]
    fn a_path_takes_the_entry_of_its_file_name() {
        let m = Manifest::builtin();
        let ade = m
            .for_path(
                Task::Segmentation,
                Path::new("/x/segformer_b0_ade20k_512.onnx"),
            )
            .unwrap();
        assert_eq!(ade.labels, Some(LabelSet::Ade20k));
        let other = m
            .for_path(Task::Segmentation, Path::new("/x/mine.onnx"))
            .unwrap();
        assert_eq!(other.labels, Some(LabelSet::Cityscapes));
    }

    #[test]
    fn sha256_of_a_known_string() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("abc");
        std::fs::write(&p, b"abc").unwrap();
        assert_eq!(
            sha256_file(&p).unwrap(),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
    }
}
