//! What the user points `view`, `record` and `simulate` at: a scene folder, a panorama folder,
//! a photo, a panorama image (2:1), or nothing (the demo).

use std::path::Path;
use std::sync::Arc;

use anyhow::Context;

use crate::demo::{self, DemoParams};
use crate::reconstruct::{self, ReconstructOptions};
use crate::scene::{Rig, io};

/// Load a scene folder or a panorama folder (all six faces, one world), reconstruct a photo
/// or a panorama image, or render the built-in demo when `input` is None.
pub fn resolve(input: Option<&Path>, reconstruct_opts: &ReconstructOptions) -> anyhow::Result<Rig> {
    let single = |s| Ok(Rig::single(Arc::new(s)));
    match input {
        None => {
            tracing::info!("no input: rendering the built-in demo street");
            single(demo::render(&DemoParams::default()))
        }
        Some(p) if p.join("panorama.json").is_file() => {
            let rig = reconstruct::panorama::rig::load(p)
                .with_context(|| format!("cannot load the panorama {}", p.display()))?;
            tracing::info!(
                "{} is a panorama: one world seen by its six faces (give a face folder, e.g. {}, for one perspective view)",
                p.display(),
                p.join("front").display()
            );
            Ok(rig)
        }
        Some(p) if p.is_dir() => single(io::load(p)?),
        Some(p) if p.is_file() && super::batch::is_panorama(p) => {
            tracing::info!(
                "reconstructing {} as a 360-degree panorama (an .hdr, or 2:1 with its left and right edges meeting; for a flat photo, reconstruct it into a folder without --panorama and give that)",
                p.display()
            );
            let pano = reconstruct::panorama::reconstruct_panorama(p, reconstruct_opts)
                .with_context(|| format!("cannot reconstruct the panorama {}", p.display()))?;
            reconstruct::panorama::rig::from_panorama(pano)
        }
        Some(p) if p.exists() => {
            tracing::info!("reconstructing {}", p.display());
            single(
                reconstruct::reconstruct(p, reconstruct_opts)
                    .with_context(|| format!("cannot reconstruct {}", p.display()))?,
            )
        }
        Some(p) => anyhow::bail!("{}: no such scene folder or photo", p.display()),
    }
}
