//! streetlife: brings a still street photo to life.
//!
//! The crate's map, stage by stage (see README.md for the data between them):
//! - [`scene`]: the scene data model and its on-disk format, shared by every stage.
//! - [`reconstruct`]: a photo in, a scene out (plain Rust, no Bevy).
//! - [`demo`]: the built-in demo street, rendered with exact ground truth.
//! - [`agents`]: the generated pedestrian and car glTF models and the inspection of others.
//! - [`simulate`]: pedestrians and cars as Bevy entities moved on a fixed step.
//! - [`render`]: the photo camera, backdrop compositing, light and agent models.
//! - [`app`]: headless frame-exact recording and the live window.

// Bevy systems take many parameters and long query types by design.
#![allow(clippy::type_complexity, clippy::too_many_arguments)]

pub mod agents;
pub mod app;
pub mod demo;
pub mod editor;
pub mod infer;
pub mod reconstruct;
pub mod render;
pub mod scene;
pub mod simulate;
