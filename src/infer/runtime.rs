//! Finding and loading ONNX Runtime: `ORT_DYLIB_PATH`, then `models/lib` beside the working
//! folder or the executable, then the virtual environment `scripts/setup.sh` installs it into
//! (`$STREETLIFE_CACHE/ort-venv`), then an installed Python `onnxruntime` package (the PyPI
//! wheel ships the library). Loaded once per process.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use ort::environment::Environment;

/// Why ONNX Runtime is not available, with what to do about it.
#[derive(Debug, Clone, thiserror::Error)]
pub enum RuntimeError {
    #[error(
        "ONNX Runtime (libonnxruntime.so) not found (looked in {looked}): run `bash scripts/setup.sh` (it installs it where streetlife finds it), or set ORT_DYLIB_PATH to it, or `pip install onnxruntime` (its wheel ships the library)"
    )]
    NotFound { looked: String },
    #[error("ORT_DYLIB_PATH={0} does not exist: point it at libonnxruntime.so")]
    BadEnvPath(PathBuf),
    #[error(
        "cannot load ONNX Runtime from {path}: {why} (a version older than 1.20, or not the library; `pip install -U onnxruntime` gives a current one)"
    )]
    Load { path: PathBuf, why: String },
}

/// The entries of `dir` whose names start with `prefix`.
fn entries_starting(dir: &Path, prefix: &str) -> Vec<PathBuf> {
    std::fs::read_dir(dir)
        .map(|rd| {
            rd.flatten()
                .map(|e| e.path())
                .filter(|p| {
                    p.file_name()
                        .and_then(|n| n.to_str())
                        .is_some_and(|n| n.starts_with(prefix))
                })
                .collect()
        })
        .unwrap_or_default()
}

fn library_in(dir: &Path) -> Option<PathBuf> {
    let mut found = entries_starting(dir, "libonnxruntime.so");
    // The plainest name first (libonnxruntime.so, then .so.1, then .so.1.x.y).
    found.sort_by_key(|p| p.as_os_str().len());
    found.into_iter().next()
}

/// The Python package's library folder, asking the interpreter where the package lives.
fn python_library(python: &Path) -> Option<PathBuf> {
    let out = std::process::Command::new(python)
        .args([
            "-c",
            "import onnxruntime, os; print(os.path.dirname(onnxruntime.__file__))",
        ])
        .stderr(std::process::Stdio::null())
        .output()
        .ok()?;
    if !out.status.success() {
        return None;
    }
    let dir = PathBuf::from(String::from_utf8_lossy(&out.stdout).trim());
    library_in(&dir.join("capi"))
}

/// The wheel's library inside a virtual environment, found without running its Python:
/// `lib/python3.*/site-packages/onnxruntime/capi/`.
fn venv_library(venv: &Path) -> Option<PathBuf> {
    let mut libs = entries_starting(&venv.join("lib"), "python3");
    libs.sort();
    libs.into_iter()
        .rev()
        .find_map(|d| library_in(&d.join("site-packages/onnxruntime/capi")))
}

/// One place the library is looked for.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Place {
    /// `ORT_DYLIB_PATH`.
    Env(PathBuf),
    /// A folder holding `libonnxruntime.so*` (`models/lib`).
    Folder(PathBuf),
    /// A virtual environment with the `onnxruntime` wheel (the set-up's).
    Venv(PathBuf),
    /// A Python interpreter on `PATH` that imports `onnxruntime`.
    Python(&'static str),
}

impl std::fmt::Display for Place {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Place::Env(p) => write!(f, "ORT_DYLIB_PATH={}", p.display()),
            Place::Folder(p) => write!(f, "{}", p.display()),
            Place::Venv(p) => write!(f, "the set-up's venv {}", p.display()),
            Place::Python(p) => write!(f, "{p}'s onnxruntime package"),
        }
    }
}

/// The places searched, in order. `ORT_DYLIB_PATH`, where set (and not empty), is the only one.
pub fn places() -> Vec<Place> {
    if let Some(p) = std::env::var_os("ORT_DYLIB_PATH").filter(|p| !p.is_empty()) {
        return vec![Place::Env(PathBuf::from(p))];
    }
    let mut out = vec![Place::Folder(PathBuf::from("models/lib"))];
    if let Some(exe_dir) = std::env::current_exe()
        .ok()
        .and_then(|e| e.parent().map(Path::to_path_buf))
    {
        out.push(Place::Folder(exe_dir.join("models/lib")));
    }
    out.push(Place::Folder(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("models/lib"),
    ));
    out.push(Place::Venv(super::manifest::cache_root().join("ort-venv")));
    out.push(Place::Python("python3"));
    out.push(Place::Python("python"));
    out
}

/// The library a place holds, if any.
fn look(place: &Place) -> Result<Option<PathBuf>, RuntimeError> {
    Ok(match place {
        Place::Env(p) if p.exists() => Some(p.clone()),
        Place::Env(p) => return Err(RuntimeError::BadEnvPath(p.clone())),
        Place::Folder(d) => library_in(d),
        Place::Venv(v) => venv_library(v),
        Place::Python(p) => python_library(Path::new(p)),
    })
}

/// Where the library is, by the search order of [`places`], and which place gave it.
pub fn find_library() -> Result<(PathBuf, Place), RuntimeError> {
    let places = places();
    for place in &places {
        if let Some(p) = look(place)? {
            return Ok((p, place.clone()));
        }
    }
    Err(RuntimeError::NotFound {
        looked: places
            .iter()
            .map(|p| p.to_string())
            .collect::<Vec<_>>()
            .join(", "),
    })
}

/// Where model files are present but ONNX Runtime is not: what a command's summary line says,
/// with the one command that fixes it. `None` where the runtime loads or no model is there.
pub fn missing_for_models(manifest: &super::manifest::Manifest) -> Option<String> {
    let why = environment().err()?;
    let present: Vec<String> = manifest
        .models
        .iter()
        .filter(|m| m.supported)
        .filter_map(|m| super::manifest::locate(&m.file))
        .map(|p| p.display().to_string())
        .collect();
    if present.is_empty() {
        return None;
    }
    let what = match why {
        RuntimeError::NotFound { .. } => "ONNX Runtime was not found".to_string(),
        e => e.to_string(),
    };
    Some(format!(
        "the models ({}) did not run: {what}; run `bash scripts/setup.sh` (it installs ONNX Runtime where streetlife finds it), then this command again",
        present.join(", ")
    ))
}

static ENVIRONMENT: OnceLock<Result<Environment, RuntimeError>> = OnceLock::new();

/// The process's ONNX Runtime environment, loading the library on first use.
pub fn environment() -> Result<&'static Environment, RuntimeError> {
    ENVIRONMENT
        .get_or_init(|| {
            let (path, _) = find_library()?;
            let load = |why: String| RuntimeError::Load {
                path: path.clone(),
                why,
            };
            let builder = ort::init_from(&path).map_err(|e| load(e.to_string()))?;
            let env = builder
                .with_name("streetlife")
                .build()
                .map_err(|e| load(e.to_string()))?;
            tracing::info!("ONNX Runtime from {}", path.display());
            Ok(env)
        })
        .as_ref()
        .map_err(Clone::clone)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_venvs_wheel_is_found_without_running_its_python() {
        let dir = tempfile::tempdir().unwrap();
        assert_eq!(venv_library(dir.path()), None);
        let capi = dir
            .path()
            .join("lib/python3.11/site-packages/onnxruntime/capi");
        std::fs::create_dir_all(&capi).unwrap();
        assert_eq!(venv_library(dir.path()), None, "no library in it yet");
        std::fs::write(capi.join("libonnxruntime.so.1.32.0"), b"").unwrap();
        std::fs::write(capi.join("libonnxruntime_providers_shared.so"), b"").unwrap();
        assert_eq!(
            venv_library(dir.path()),
            Some(capi.join("libonnxruntime.so.1.32.0"))
        );
    }
}
