//! Learned estimators through ONNX Runtime (`ort`, loaded at run time).
//!
//! [`runtime`] finds and loads `libonnxruntime.so` once; [`detector`] runs a COCO person and
//! vehicle detector (SSD-MobileNet-v2). Every backend degrades to the classical estimate when its
//! runtime or model is missing, and says so in the log and the scene's provenance.

pub mod detector;
pub mod runtime;
