//! The session runner every backend shares: loading a model with the process's ONNX Runtime
//! (two threads: the machine's cores), checking its inputs and outputs against what the backend
//! expects, image buffers to tensors, and the time of each run.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, bail};
use image::RgbImage;
use ort::session::{Session, SessionOutputs};
use ort::value::Tensor;

use super::runtime;

/// Threads ONNX Runtime may use within one operator (the machine has two cores).
pub const INTRA_THREADS: usize = 2;

/// A loaded model and what it is for (named in every error).
pub struct Runner {
    session: Session,
    pub path: PathBuf,
    /// What the model is for, e.g. "segmentation model".
    pub what: String,
    /// Wall time of the last run, seconds.
    pub last_seconds: f64,
}

impl Runner {
    /// Load `path` as a `what` (e.g. "depth model"); `hint` says where a good one comes from.
    pub fn load(path: &Path, what: &str, hint: &str) -> anyhow::Result<Self> {
        if !path.is_file() {
            bail!("{what} {} not found: {hint}", path.display());
        }
        let env = runtime::environment()?;
        let session = Session::builder(env)
            .and_then(|b| b.with_intra_threads(INTRA_THREADS).map_err(Into::into))
            .and_then(|mut b| b.commit_from_file(path))
            .map_err(|e| {
                anyhow::anyhow!(
                    "{what} {}: cannot be loaded ({e}); a truncated or damaged file? {hint}",
                    path.display()
                )
            })?;
        Ok(Self {
            session,
            path: path.to_path_buf(),
            what: what.to_string(),
            last_seconds: 0.0,
        })
    }

    /// [`Runner::load`], then [`Runner::require`]: a model that keeps its task's contract.
    pub fn open(
        path: &Path,
        what: &str,
        inputs: &[&str],
        outputs: &[&str],
        hint: &str,
    ) -> anyhow::Result<Self> {
        let runner = Self::load(path, what, hint)?;
        runner.require(inputs, outputs, hint)?;
        Ok(runner)
    }

    pub fn input_names(&self) -> Vec<&str> {
        self.session.inputs().iter().map(|o| o.name()).collect()
    }

    pub fn output_names(&self) -> Vec<&str> {
        self.session.outputs().iter().map(|o| o.name()).collect()
    }

    /// The declared shape of an input (-1 for a dynamic dimension), if it is a tensor.
    pub fn input_shape(&self, name: &str) -> Option<Vec<i64>> {
        self.session
            .inputs()
            .iter()
            .find(|o| o.name() == name)
            .and_then(|o| o.dtype().tensor_shape())
            .map(|s| s.to_vec())
    }

    /// Fail unless the model has these inputs and outputs (the contract of its task).
    pub fn require(&self, inputs: &[&str], outputs: &[&str], hint: &str) -> anyhow::Result<()> {
        let (have_in, have_out) = (self.input_names(), self.output_names());
        let missing: Vec<&str> = inputs
            .iter()
            .filter(|n| !have_in.contains(n))
            .chain(outputs.iter().filter(|n| !have_out.contains(n)))
            .copied()
            .collect();
        if !missing.is_empty() {
            bail!(
                "{} {}: has inputs {have_in:?} and outputs {have_out:?}, but a {} needs {missing:?} (the wrong task or export?) {hint}",
                self.what,
                self.path.display(),
                self.what
            );
        }
        Ok(())
    }

    /// Run the model on named tensors (f32 for most models, u8 for detectors that take raw
    /// pixels), timing it.
    pub fn run<T>(&mut self, inputs: Vec<(&str, Tensor<T>)>) -> anyhow::Result<SessionOutputs<'_>>
    where
        T: ort::value::PrimitiveTensorElementType + std::fmt::Debug + 'static,
    {
        let start = Instant::now();
        let what = self.what.clone();
        let path = self.path.display().to_string();
        let out = self
            .session
            .run(inputs)
            .with_context(|| format!("{what} {path}: inference failed"))?;
        self.last_seconds = start.elapsed().as_secs_f64();
        Ok(out)
    }
}

/// How pixels become network inputs: `(value / range - mean) / std`, per channel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Normalisation {
    pub range: f32,
    pub mean: [f32; 3],
    pub std: [f32; 3],
}

impl Normalisation {
    /// ImageNet statistics (SegFormer, Depth Anything).
    pub const IMAGENET: Self = Self {
        range: 255.0,
        mean: [0.485, 0.456, 0.406],
        std: [0.229, 0.224, 0.225],
    };
    /// Plain [0, 1] (LaMa).
    pub const UNIT: Self = Self {
        range: 255.0,
        mean: [0.0; 3],
        std: [1.0; 3],
    };

    pub fn apply(&self, value: u8, channel: usize) -> f32 {
        (value as f32 / self.range - self.mean[channel]) / self.std[channel]
    }
}

/// An RGB image as a normalised NCHW f32 tensor [1, 3, H, W].
pub fn nchw(img: &RgbImage, norm: &Normalisation) -> anyhow::Result<Tensor<f32>> {
    let (w, h) = img.dimensions();
    let plane = (w * h) as usize;
    let mut data = vec![0f32; 3 * plane];
    for (i, p) in img.pixels().enumerate() {
        for c in 0..3 {
            data[c * plane + i] = norm.apply(p[c], c);
        }
    }
    Ok(Tensor::<f32>::from_array((
        vec![1i64, 3, h as i64, w as i64],
        data.into_boxed_slice(),
    ))?)
}

/// A tensor's static spatial size `(width, height)` from an NCHW shape, `None` where dynamic.
pub fn static_size(shape: &[i64]) -> Option<(u32, u32)> {
    match shape {
        [_, _, h, w] if *h > 0 && *w > 0 => Some((*w as u32, *h as u32)),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn imagenet_normalisation_by_hand() {
        let n = Normalisation::IMAGENET;
        assert!((n.apply(0, 0) - (-0.485 / 0.229)).abs() < 1e-6);
        assert!((n.apply(255, 2) - ((1.0 - 0.406) / 0.225)).abs() < 1e-5);
        assert_eq!(Normalisation::UNIT.apply(51, 1), 0.2);
    }

    #[test]
    fn static_sizes_only_when_known() {
        assert_eq!(static_size(&[1, 3, 32, 64]), Some((64, 32)));
        assert_eq!(static_size(&[1, 3, -1, -1]), None);
        assert_eq!(static_size(&[1, 3]), None);
    }
}
