//! The application around the stages: inputs, the headless frame-exact renderer, recording, and
//! the live window with its panel.

pub mod batch;
pub mod editing;
pub mod headless;
pub mod input;
pub mod record;
pub mod script_events;
pub mod ui;
pub mod view;
