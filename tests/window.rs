//! The live window opens, animates and shows its panel (under Xvfb when there is no display).

use std::process::Command;

#[test]
fn view_opens_a_window_with_the_panel() {
    let have_display = std::env::var_os("DISPLAY").is_some();
    let xvfb = Command::new("xvfb-run").arg("--help").output().is_ok();
    assert!(
        have_display || xvfb,
        "a window test needs a display or xvfb-run (apt-get install xvfb)"
    );
    let tmp = tempfile::tempdir().unwrap();
    let shot = tmp.path().join("window.png");
    // Drawn for a while (the panel's first frames) after it is ready, then closed.
    in_window(
        &format!(
            r#""$0" view {DRIVEN} --screenshot "$1" --pedestrians 10 &
pid=$!
wait_for '^ready$'
finish"#
        ),
        &[shot.to_str().unwrap()],
    );
    let img = image::open(&shot)
        .expect("the window's screenshot")
        .to_rgb8();
    assert_eq!(
        (img.width(), img.height()),
        (1280, 720),
        "the window has the photo's size"
    );
    // The egui panel is drawn over the top-left corner in its dark theme: mostly dark pixels
    // where the demo photo is light facade.
    let dark = (20..200)
        .flat_map(|x| (20..120).map(move |y| (x, y)))
        .filter(|&(x, y)| img.get_pixel(x, y).0.iter().all(|&c| c < 60))
        .count();
    assert!(dark > 5000, "no panel in the corner ({dark} dark pixels)");
}

/// The scene editor driven through real X input events (xdotool under Xvfb), each step waiting
/// for the window to log the last one handled: a click on the panel's "paint labels" box
/// turns the brush on, 1 picks "walkable", a drag across the road paints it, a click on the
/// panel's "save" saves (the panel is anchored to the window's top right, so its widgets have
/// fixed places in the 1280x720 window). The saved scene folder has
/// the road walkable where the drag went and says a person edited it.
#[test]
fn the_editor_paints_and_saves_through_real_input() {
    use streetlife::scene::Label;
    let xdotool = Command::new("xdotool").arg("version").output().is_ok();
    assert!(
        xdotool,
        "the editor's window test needs xdotool (apt-get install xdotool; scripts/setup.sh does)"
    );
    let tmp = tempfile::tempdir().unwrap();
    let saved = tmp.path().join("edited");
    let shot = tmp.path().join("editor.png");
    // The demo as the window shows it, to know what the road was.
    let demo = streetlife::demo::render(&streetlife::demo::DemoParams::default());
    let (y, xs) = (620u32, [140u32, 180, 220, 260, 300, 340, 380, 410]);
    for &x in &xs[1..] {
        assert_eq!(
            demo.labels.get_pixel(x, y)[0],
            Label::Drivable.id(),
            "({x}, {y})"
        );
    }
    let moves: String = xs[1..]
        .iter()
        .map(|x| {
            format!("xdotool mousemove --window \"$w\" {x} {y}; wait_for '^cursor {x} {y}$'\n")
        })
        .collect();
    let script = format!(
        r#""$0" view {DRIVEN} --save-to "$1" --screenshot "$2" --pedestrians 4 &
pid=$!
wait_for '^ready$'
w=$(xdotool search --sync --name '^streetlife$' | head -1)
xdotool windowfocus --sync "$w"
xdotool mousemove --window "$w" 944 81
wait_for '^cursor 944 81$'
xdotool click 1
wait_for '^release Left' 1
xdotool key --window "$w" 1
wait_for '^key Digit1$'
xdotool mousemove --window "$w" {x0} {y}
wait_for '^cursor {x0} {y}$'
xdotool mousedown 1
wait_for '^press Left' 2
{moves}xdotool mouseup 1
wait_for '^release Left' 2
xdotool mousemove --window "$w" 1044 60
wait_for '^cursor 1044 60$'
xdotool click 1
wait_for '^saved 1 saved'
finish"#,
        x0 = xs[0]
    );
    let out = in_window(&script, &[saved.to_str().unwrap(), shot.to_str().unwrap()]);
    let scene = saved_scene(&saved, &out);
    // Along the whole drag: each move was handled before the next was made.
    let painted = xs[1..]
        .iter()
        .filter(|&&x| scene.labels.get_pixel(x, y)[0] == Label::Walkable.id())
        .count();
    assert_eq!(painted, xs.len() - 1, "points painted along the drag");
    // Away from the drag the road is still road.
    assert_eq!(scene.labels.get_pixel(300, 690)[0], Label::Drivable.id());
    assert_eq!(
        scene.meta.provenance.estimators["regions"],
        streetlife::editor::EDITED
    );
}

/// The scene folder the window saved, or a failure with what the window said.
fn saved_scene(dir: &std::path::Path, out: &std::process::Output) -> streetlife::scene::Scene {
    streetlife::scene::io::load(dir).unwrap_or_else(|e| {
        panic!(
            "no saved scene ({e}); the window said: {}",
            String::from_utf8_lossy(&out.stderr)
        )
    })
}

/// What every window script starts with: `$EVENTS`, the window's event log (`view --events`),
/// `$DONE`, the file that closes it (`view --exit-when`), `wait_for PATTERN [N]`, which waits
/// until the log has N lines (default 1) matching PATTERN (grep -E), and fails the script saying what it
/// waited for if the window exits first or 120 s pass (a busy machine is slow, never wrong).
const PRELUDE: &str = r#"
wait_for() {
  n=0
  until [ "$(grep -cE "$1" "$EVENTS" 2>/dev/null)" -ge "${2:-1}" ]; do
    n=$((n + 1))
    if ! kill -0 "$pid" 2>/dev/null; then
      echo "the window exited while the script waited for: $1" >&2; exit 1
    fi
    if [ "$n" -gt 1200 ]; then
      echo "waited 120 s for the window to log: $1 (it logged: $(tr '\n' ';' < "$EVENTS"))" >&2
      kill "$pid"; exit 1
    fi
    sleep 0.1
  done
}
finish() { touch "$DONE"; wait "$pid"; }
"#;

/// Run a shell script driving `streetlife view` (`$0` the binary, `$1`, `$2`.. the extra
/// arguments; the script passes `--events "$EVENTS" --exit-when "$DONE"`), under Xvfb unless
/// there is a display.
fn in_window(script: &str, args: &[&str]) -> std::process::Output {
    let tmp = tempfile::tempdir().unwrap();
    let mut cmd = if std::env::var_os("DISPLAY").is_some() {
        Command::new("sh")
    } else {
        let mut c = Command::new("xvfb-run");
        c.args(["-a", "-s", "-screen 0 1600x1000x24", "sh"]);
        c
    };
    let out = cmd
        .args([
            "-c",
            &format!("{PRELUDE}{script}"),
            env!("CARGO_BIN_EXE_streetlife"),
        ])
        .args(args)
        .env("EVENTS", tmp.path().join("events.log"))
        .env("DONE", tmp.path().join("done"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "the window script failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// The arguments every driven window gets: its event log, its exit file, and a deadline far
/// past any wait (so a script that dies cannot leave a window open).
const DRIVEN: &str = r#"--events "$EVENTS" --exit-when "$DONE" --exit-after 600"#;

/// A panorama is looked around by dragging: a drag of 300 px to the left at a 60-degree view
/// 720 px high turns the view 25 degrees right, so the window then shows what it shows when
/// opened looking 25 degrees right, and not what it showed before the drag.
#[test]
fn a_panorama_is_looked_around_by_dragging() {
    let pano = "../shared/testdata/panoramas/dresden_square_1k.hdr";
    assert!(
        std::path::Path::new(pano).exists(),
        "{pano} is missing: the test data is in ../shared/testdata"
    );
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("pano");
    let out = Command::new(env!("CARGO_BIN_EXE_streetlife"))
        .args(["reconstruct", "--panorama", pano, "-o"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let shot = |name: &str| tmp.path().join(name).to_str().unwrap().to_string();
    let (dragged, turned, ahead) = (shot("dragged.png"), shot("turned.png"), shot("ahead.png"));
    let quiet = "--pedestrians 0 --cars 0";
    let drag = format!(
        r#""$0" view "$1" {quiet} --look 0,0,60 {DRIVEN} --screenshot "$2" &
pid=$!
wait_for '^ready$'
w=$(xdotool search --sync --name '^streetlife$' | head -1)
xdotool mousemove --window "$w" 800 400
wait_for '^cursor 800 400$'
xdotool mousedown 1
wait_for '^press Left'
for x in 750 700 650 600 550 500; do
  xdotool mousemove --window "$w" $x 400
  wait_for "^cursor $x 400\$"
done
xdotool mouseup 1
wait_for '^release Left'
finish"#
    );
    let open = format!(
        r#""$0" view "$1" {quiet} --look "$3" {DRIVEN} --screenshot "$2" &
pid=$!
wait_for '^ready$'
finish"#
    );
    let d = dir.to_str().unwrap();
    for (script, args) in [
        (&drag, vec![d, &dragged]),
        (&open, vec![d, &turned, "25,0,60"]),
        (&open, vec![d, &ahead, "0,0,60"]),
    ] {
        in_window(script, &args);
    }
    let load = |p: &str| image::open(p).expect("a screenshot").to_rgb8();
    let (dragged, turned, ahead) = (load(&dragged), load(&turned), load(&ahead));
    assert_eq!((dragged.width(), dragged.height()), (1280, 720));
    // Mean difference per channel, away from the panel (top left) whose clock differs.
    let diff = |a: &image::RgbImage, b: &image::RgbImage| {
        let (mut sum, mut n) = (0u64, 0u64);
        for (x, y, p) in a.enumerate_pixels() {
            if x < 400 && y < 300 {
                continue;
            }
            let q = b.get_pixel(x, y);
            sum += (0..3).map(|c| p[c].abs_diff(q[c]) as u64).sum::<u64>();
            n += 3;
        }
        sum as f64 / n as f64
    };
    let (same, before) = (diff(&dragged, &turned), diff(&dragged, &ahead));
    eprintln!("after the drag: {same:.2}/255 from the turned view, {before:.2}/255 from the start");
    assert!(
        same < 2.0,
        "after the drag the view differs from the one 25 degrees right by {same:.2}/255"
    );
    assert!(
        before > 4.0 * same.max(1.0),
        "the drag did not turn the view ({before:.2}/255 from where it started)"
    );
}

/// The horizon dragged on the photo through real input: H picks the horizon tool, a drag of
/// its middle 40 px down lowers it by 40 px (the camera pitched up), Ctrl+S saves.
#[test]
fn the_horizon_is_dragged_on_the_photo() {
    let tmp = tempfile::tempdir().unwrap();
    let saved = tmp.path().join("edited");
    let demo = streetlife::demo::render(&streetlife::demo::DemoParams::default());
    let (k, plane) = (demo.meta.intrinsics, demo.meta.ground_plane);
    let w = demo.width() as f32 - 1.0;
    let row = |x: f32| plane.horizon_row(&k, x).unwrap();
    // The window shows the demo at its own size, so window pixels are photo pixels.
    let (x, y) = (640.0, row(640.0).round());
    let expected = streetlife::editor::horizon_through(
        &k,
        glam::Vec2::new(0.0, row(0.0) + 40.0),
        glam::Vec2::new(w, row(w) + 40.0),
    )
    .unwrap();
    let script = format!(
        r#""$0" view {DRIVEN} --save-to "$1" --pedestrians 2 &
pid=$!
wait_for '^ready$'
w=$(xdotool search --sync --name '^streetlife$' | head -1)
xdotool windowfocus --sync "$w"
xdotool key --window "$w" h
wait_for '^key KeyH$'
xdotool mousemove --window "$w" {x} {y}
wait_for '^cursor {x} {y}$'
xdotool mousedown 1
wait_for '^press Left'
for dy in 10 20 30 40; do
  yy=$(({y} + dy))
  xdotool mousemove --window "$w" {x} $yy
  wait_for "^cursor {x} $yy\$"
done
xdotool mouseup 1
wait_for '^release Left'
xdotool keydown --window "$w" ctrl key --window "$w" s keyup --window "$w" ctrl
wait_for '^saved 1 saved'
finish"#,
        y = y as i32
    );
    let out = in_window(&script, &[saved.to_str().unwrap()]);
    let scene = saved_scene(&saved, &out);
    let up = scene.meta.ground_plane.up();
    let (pitch, roll) = ((-up.z).asin().to_degrees(), up.x.atan2(-up.y).to_degrees());
    let before = (-plane.up().z).asin().to_degrees();
    assert!(
        (pitch - expected.0).abs() < 0.2 && (roll - expected.1).abs() < 0.2,
        "pitch {pitch:.2} roll {roll:.2}, expected {:.2} {:.2} (was {before:.2})",
        expected.0,
        expected.1
    );
    assert!(pitch < before - 1.0, "the camera pitched up");
    assert_eq!(
        scene.meta.provenance.estimators["horizon"],
        streetlife::editor::EDITED
    );
    // The saved horizon is 40 px lower across the photo.
    let moved = scene.meta.ground_plane.horizon_row(&k, 640.0).unwrap();
    assert!((moved - row(640.0) - 40.0).abs() < 1.0, "{moved}");
}
