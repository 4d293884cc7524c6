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
