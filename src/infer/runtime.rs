//! Finding and loading ONNX Runtime: `ORT_DYLIB_PATH`, then `models/lib` beside the working
//! folder or the executable, then an installed Python `onnxruntime` package (the PyPI wheel
//! ships the library). Loaded once per process.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use ort::environment::Environment;

/// Why ONNX Runtime is not available, with what to do about it.
#[derive(Debug, Clone, thiserror::Error)]
pub enum RuntimeError {
    #[error(
        "ONNX Runtime (libonnxruntime.so) not found: set ORT_DYLIB_PATH to it, or `pip install onnxruntime` (its wheel ships the library), or copy it into models/lib"
    )]
    NotFound,
    #[error("ORT_DYLIB_PATH={0} does not exist: point it at libonnxruntime.so")]
    BadEnvPath(PathBuf),
    #[error(
        "cannot load ONNX Runtime from {path}: {why} (a version older than 1.20, or not the library; `pip install -U onnxruntime` gives a current one)"
    )]
    Load { path: PathBuf, why: String },
}

fn library_in(dir: &Path) -> Option<PathBuf> {
    let mut found: Vec<PathBuf> = std::fs::read_dir(dir)
        .ok()?
        .flatten()
        .map(|e| e.path())
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with("libonnxruntime.so"))
        })
        .collect();
    // The plainest name first (libonnxruntime.so, then .so.1, then .so.1.x.y).
    found.sort_by_key(|p| p.as_os_str().len());
    found.into_iter().next()
}

/// The Python package's library folder, asking the interpreter where the package lives.
fn python_library() -> Option<PathBuf> {
    for python in ["python3", "python"] {
        let out = std::process::Command::new(python)
            .args([
                "-c",
                "import onnxruntime, os; print(os.path.dirname(onnxruntime.__file__))",
            ])
            .output()
            .ok()?;
        if out.status.success() {
            let dir = PathBuf::from(String::from_utf8_lossy(&out.stdout).trim());
            if let Some(p) = library_in(&dir.join("capi")) {
                return Some(p);
            }
        }
    }
    None
}

/// Where the library is, by the search order above.
pub fn find_library() -> Result<PathBuf, RuntimeError> {
    if let Some(p) = std::env::var_os("ORT_DYLIB_PATH") {
        let p = PathBuf::from(p);
        return if p.exists() {
            Ok(p)
        } else {
            Err(RuntimeError::BadEnvPath(p))
        };
    }
    let mut dirs = vec![PathBuf::from("models/lib")];
    if let Some(exe_dir) = std::env::current_exe()
        .ok()
        .and_then(|e| e.parent().map(Path::to_path_buf))
    {
        dirs.push(exe_dir.join("models/lib"));
    }
    dirs.push(Path::new(env!("CARGO_MANIFEST_DIR")).join("models/lib"));
    for d in dirs {
        if let Some(p) = library_in(&d) {
            return Ok(p);
        }
    }
    python_library().ok_or(RuntimeError::NotFound)
}

static ENVIRONMENT: OnceLock<Result<Environment, RuntimeError>> = OnceLock::new();

/// The process's ONNX Runtime environment, loading the library on first use.
pub fn environment() -> Result<&'static Environment, RuntimeError> {
    ENVIRONMENT
        .get_or_init(|| {
            let path = find_library()?;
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
