//! What the live window has done, written line by line to a file (`view --events FILE`), so a
//! script that drives the window waits for what it needs instead of sleeping for a fixed time:
//! the window drawing, each input event handled, the scene saved, the screenshot written.
//! `view --exit-when FILE` closes the window (after its screenshot) once FILE exists.
//!
//! Lines, each flushed when written:
//! - `ready`: the window shows the scene: the agents' models are loaded and the renderer has
//!   drawn several frames in a row with no pipeline left compiling;
//! - `key NAME`: a key press handled (`key KeyH`, `key Digit1`, `key ControlLeft`);
//! - `press BUTTON X Y` / `release BUTTON X Y`: a mouse button handled, at the cursor's window
//!   position (rounded logical pixels);
//! - `cursor X Y`: the cursor's move to (X, Y) handled;
//! - `saved N MESSAGE`: the editor's N-th save, with what it said (`saved 1 saved out/edited`);
//! - `screenshot PATH`: the screenshot is on disk.
//!
//! Every line is written in `Last`, after the frame's systems (the editor's among them) have
//! seen the input it names.

use std::io::Write;
use std::path::PathBuf;
use std::sync::Mutex;

use bevy::input::ButtonState;
use bevy::input::keyboard::KeyboardInput;
use bevy::input::mouse::MouseButtonInput;
use bevy::prelude::*;
use bevy::window::CursorMoved;

/// Frames drawn before the window counts as ready (the first few may not be presented yet).
const READY_AFTER_FRAMES: u32 = 5;

/// Frames in a row the renderer must have drawn with no pipeline still compiling (until then
/// Bevy skips what it cannot draw yet: the photo, a panorama's faces, the agents).
const SETTLED_FRAMES: u32 = 3;

/// Frames the render world has drawn in a row with every pipeline compiled, shared with it.
#[derive(Resource, Clone, Default)]
struct Settled(std::sync::Arc<std::sync::atomic::AtomicU32>);

/// The event log's file, when asked for.
#[derive(Resource)]
pub struct ScriptEvents {
    file: Mutex<std::fs::File>,
}

impl ScriptEvents {
    /// A new, empty log at `path` (an old one is replaced, so nothing stale is read).
    pub fn create(path: &std::path::Path) -> anyhow::Result<Self> {
        use anyhow::Context;
        let file = std::fs::File::create(path)
            .with_context(|| format!("--events {}: cannot write it", path.display()))?;
        Ok(Self {
            file: Mutex::new(file),
        })
    }

    pub fn say(&self, line: &str) {
        let mut f = self.file.lock().unwrap_or_else(|e| e.into_inner());
        // A log that cannot be written only leaves its script waiting, which it reports.
        let _ = writeln!(f, "{line}").and_then(|_| f.flush());
    }
}

/// `view --exit-when FILE`: the file whose appearance closes the window.
#[derive(Resource, Clone, Debug)]
pub struct ExitWhen(pub PathBuf);

/// Adds the log's systems (to `Last`) when `events` is given.
pub struct ScriptEventsPlugin {
    pub events: Option<PathBuf>,
}

impl Plugin for ScriptEventsPlugin {
    fn build(&self, app: &mut App) {
        let Some(path) = &self.events else {
            return;
        };
        match ScriptEvents::create(path) {
            Ok(log) => {
                let settled = Settled::default();
                app.insert_resource(log)
                    .insert_resource(settled.clone())
                    .add_systems(Last, (say_ready, say_input, say_saved));
                if let Some(render) = app.get_sub_app_mut(bevy::render::RenderApp) {
                    render.insert_resource(settled).add_systems(
                        bevy::render::Render,
                        count_settled.in_set(bevy::render::RenderSystems::Cleanup),
                    );
                }
            }
            Err(e) => tracing::error!("{e:#}"),
        }
    }
}

/// In the render world: count the frames drawn with nothing left to compile.
fn count_settled(settled: Res<Settled>, cache: Res<bevy::render::render_resource::PipelineCache>) {
    use std::sync::atomic::Ordering;
    if cache.waiting_pipelines().next().is_none() {
        settled.0.fetch_add(1, Ordering::Relaxed);
    } else {
        settled.0.store(0, Ordering::Relaxed);
    }
}

fn say_ready(
    log: Res<ScriptEvents>,
    frames: Res<bevy::diagnostic::FrameCount>,
    settled: Res<Settled>,
    models: Option<Res<crate::render::agents::AgentModels>>,
    server: Res<AssetServer>,
    mut said: Local<bool>,
) {
    if *said || frames.0 < READY_AFTER_FRAMES {
        return;
    }
    let loaded = models.is_none_or(|m| {
        m.all()
            .all(|m| server.is_loaded_with_dependencies(&m.scene))
    });
    if loaded && settled.0.load(std::sync::atomic::Ordering::Relaxed) >= SETTLED_FRAMES {
        log.say("ready");
        *said = true;
    }
}

fn say_input(
    log: Res<ScriptEvents>,
    mut keys: MessageReader<KeyboardInput>,
    mut buttons: MessageReader<MouseButtonInput>,
    mut moves: MessageReader<CursorMoved>,
    windows: Query<&Window>,
) {
    for k in keys.read() {
        if k.state == ButtonState::Pressed && !k.repeat {
            log.say(&format!("key {:?}", k.key_code));
        }
    }
    for m in moves.read() {
        log.say(&format!(
            "cursor {} {}",
            m.position.x.round(),
            m.position.y.round()
        ));
    }
    for b in buttons.read() {
        let at = windows
            .get(b.window)
            .ok()
            .and_then(|w| w.cursor_position())
            .map(|p| format!(" {} {}", p.x.round(), p.y.round()))
            .unwrap_or_default();
        let what = match b.state {
            ButtonState::Pressed => "press",
            ButtonState::Released => "release",
        };
        log.say(&format!("{what} {:?}{at}", b.button));
    }
}

fn say_saved(
    log: Res<ScriptEvents>,
    editor: Option<Res<super::editing::EditorState>>,
    mut said: Local<u32>,
) {
    let Some(editor) = editor else {
        return;
    };
    if editor.saves > *said {
        *said = editor.saves;
        log.say(&format!("saved {} {}", editor.saves, editor.message));
    }
}
