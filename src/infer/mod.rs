//! Learned estimators through ONNX Runtime (`ort`, loaded at run time).
//!
//! - [`runtime`]: finds and loads `libonnxruntime.so` once per process.
//! - [`session`]: the runner all backends share (threads, contract checks, tensors, timing).
//! - [`manifest`]: `models/models.toml`, the model folders, checksums and `models fetch`.
//! - Backends: [`detector`] (COCO people and vehicles), [`segmentation`] (SegFormer,
//!   Cityscapes or ADE20K), [`depth`] (metric monocular depth), [`inpainting`] (LaMa),
//!   [`sun_direction`] (SunCompass: where the sun is, from the photo).
//!
//! Every backend degrades to the classical estimate when its runtime or model is missing, and
//! says so in the log and the scene's provenance.

pub mod depth;
pub mod detector;
pub mod inpainting;
pub mod manifest;
pub mod runtime;
pub mod segmentation;
pub mod session;
pub mod sun_direction;
