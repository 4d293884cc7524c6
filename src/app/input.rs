//! What the user points `view` and `record` at: a scene folder, a photo, or nothing (the demo).

use std::path::Path;

use anyhow::Context;

use crate::demo::{self, DemoParams};
use crate::reconstruct::{self, ReconstructOptions};
use crate::scene::{Scene, io};

/// Load a scene folder, reconstruct a photo, or render the built-in demo when `input` is None.
pub fn resolve(
    input: Option<&Path>,
    reconstruct_opts: &ReconstructOptions,
) -> anyhow::Result<Scene> {
    match input {
        None => {
            tracing::info!("no input: rendering the built-in demo street");
            Ok(demo::render(&DemoParams::default()))
        }
        Some(p) if p.join("panorama.json").is_file() => {
            let face = reconstruct::panorama::default_face(p).with_context(|| {
                format!(
                    "{}/panorama.json cannot be read or names no face scene: re-create it with `streetlife reconstruct --panorama`",
                    p.display()
                )
            })?;
            tracing::info!(
                "{} is a panorama: showing its {} face (give a face folder for another)",
                p.display(),
                face.display()
            );
            Ok(io::load(&face)?)
        }
        Some(p) if p.is_dir() => Ok(io::load(p)?),
        Some(p) if p.exists() => {
            tracing::info!("reconstructing {}", p.display());
            reconstruct::reconstruct(p, reconstruct_opts)
                .with_context(|| format!("cannot reconstruct {}", p.display()))
        }
        Some(p) => anyhow::bail!("{}: no such scene folder or photo", p.display()),
    }
}
