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
    let exe = env!("CARGO_BIN_EXE_streetlife");
    let args = [
        "view",
        "--exit-after",
        "12",
        "--screenshot",
        shot.to_str().unwrap(),
        "--pedestrians",
        "10",
    ];
    let out = if have_display {
        Command::new(exe).args(args).output().unwrap()
    } else {
        Command::new("xvfb-run")
            .args(["-a", "-s", "-screen 0 1600x1000x24", exe])
            .args(args)
            .output()
            .unwrap()
    };
    assert!(
        out.status.success(),
        "view failed: {}",
        String::from_utf8_lossy(&out.stderr)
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

/// The scene editor driven through real X input events (xdotool under Xvfb): P turns the
/// brush on, 1 picks "walkable", a drag across the road paints it, Ctrl+S saves. The saved
/// scene folder has the road walkable where the drag went and says a person edited it.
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
    let exe = env!("CARGO_BIN_EXE_streetlife");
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
        .map(|x| format!("xdotool mousemove --window \"$w\" {x} {y}; sleep 0.2; "))
        .collect();
    let script = format!(
        r#""$0" view --exit-after 18 --save-to "$1" --screenshot "$2" --pedestrians 4 &
pid=$!
w=$(xdotool search --sync --name '^streetlife$' | head -1)
sleep 6
xdotool windowfocus --sync "$w"
xdotool key --window "$w" p 1
sleep 1
xdotool mousemove --window "$w" {x0} {y} mousedown 1
sleep 0.3
{moves}
xdotool mouseup 1
sleep 1
xdotool keydown --window "$w" ctrl key --window "$w" s keyup --window "$w" ctrl
wait $pid"#,
        x0 = xs[0]
    );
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
            &script,
            exe,
            saved.to_str().unwrap(),
            shot.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "view failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let scene = streetlife::scene::io::load(&saved).unwrap_or_else(|e| {
        panic!(
            "no saved scene ({e}); the window said: {}",
            String::from_utf8_lossy(&out.stderr)
        )
    });
    // Along the drag (the first few points may fall before the press is seen).
    let painted = xs[3..]
        .iter()
        .filter(|&&x| scene.labels.get_pixel(x, y)[0] == Label::Walkable.id())
        .count();
    assert!(
        painted >= 4,
        "only {painted} of {} points painted",
        xs.len() - 3
    );
    // Away from the drag the road is still road.
    assert_eq!(scene.labels.get_pixel(300, 690)[0], Label::Drivable.id());
    assert_eq!(
        scene.meta.provenance.estimators["regions"],
        streetlife::editor::EDITED
    );
}
