//! Simulation benchmarks: fast marching on growing grids, and whole simulation steps with
//! growing crowds (`cargo bench --bench simulation`). A small timing harness rather than
//! criterion: criterion's dependencies would change the features Bevy is built with and cost
//! a second cold build of it (see BENCHMARKS.md).

use std::time::Instant;

use bevy::math::{UVec2, Vec2};
use streetlife::simulate::SimSettings;
use streetlife::simulate::crowd::CrowdParams;
use streetlife::simulate::eikonal::{Grid, Source, fast_marching};
use streetlife::simulate::ground::Ground;
use streetlife::simulate::runner::SimRunner;

/// Median and spread of `runs` timings of `f`, milliseconds.
fn time_ms(runs: usize, mut f: impl FnMut()) -> (f64, f64, f64) {
    let mut t: Vec<f64> = (0..runs)
        .map(|_| {
            let s = Instant::now();
            f();
            s.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    t.sort_by(f64::total_cmp);
    (t[runs / 2], t[0], t[runs - 1])
}

/// 256 x 256 cells of 0.25 m (64 m square): sidewalks with a six-lane road across the
/// middle, one crosswalk, four goals near the corners.
fn city_block() -> Ground {
    let n = 256;
    let grid = Grid {
        origin: Vec2::ZERO,
        cell: 0.25,
        size: UVec2::splat(n),
    };
    let road = |p: Vec2| (22.0..42.0).contains(&p.y);
    let crosswalk = vec![
        Vec2::new(30.0, 22.0),
        Vec2::new(34.0, 22.0),
        Vec2::new(34.0, 42.0),
        Vec2::new(30.0, 42.0),
    ];
    let mut lanes = Vec::new();
    for i in 0..6 {
        let y = 23.7 + 3.3 * i as f32;
        let (a, b) = (Vec2::new(0.0, y), Vec2::new(64.0, y));
        lanes.push((if i < 3 { vec![a, b] } else { vec![b, a] }, 12.0));
    }
    let goals = [
        Vec2::new(3.0, 3.0),
        Vec2::new(61.0, 3.0),
        Vec2::new(3.0, 61.0),
        Vec2::new(61.0, 61.0),
    ];
    Ground::from_mask(
        grid,
        |p| !road(p) || (30.0..34.0).contains(&p.x),
        &goals,
        lanes,
        vec![crosswalk],
        &CrowdParams::default(),
    )
}

/// The scene editor's rebuild after an edit: the demo street's label brush stroke, then the
/// simulation's ground (BEV grid, crowd map, fields of every goal, lanes) from the scene.
fn editor_rebuild() {
    use streetlife::editor::{Edit, Editor};
    use streetlife::scene::Label;
    let scene = streetlife::demo::render(&streetlife::demo::DemoParams::default());
    let (w, h) = (scene.width() as f32, scene.height() as f32);
    let mut editor = Editor::new(scene);
    let settings = SimSettings::default();
    let mut x = 0.3;
    let (med, lo, hi) = time_ms(7, || {
        x += 0.01;
        editor
            .apply(Edit::Paint {
                label: Label::Walkable,
                from: Vec2::new(x * w, 0.85 * h),
                to: Vec2::new((x + 0.05) * w, 0.85 * h),
                radius: 10.0,
            })
            .unwrap();
        std::hint::black_box(streetlife::simulate::ground::ground_from_scene(
            &editor.scene,
            &settings,
        ));
    });
    println!(
        "editor: a brush stroke and the ground rebuilt ({}x{} demo): {med:.0} ms ({lo:.0}..{hi:.0})",
        w, h
    );
}

fn main() {
    editor_rebuild();
    println!("fast marching, one point source, uniform cost (median of 15, min..max):");
    let mut last = None;
    for n in [128u32, 256, 512] {
        let grid = Grid {
            origin: Vec2::ZERO,
            cell: 0.25,
            size: UVec2::splat(n),
        };
        let cost = vec![1.0; grid.len()];
        let src = Source::Point(Vec2::splat(n as f32 * 0.125));
        let (med, lo, hi) = time_ms(15, || {
            std::hint::black_box(fast_marching(&grid, &cost, &src));
        });
        let growth = last.map_or(String::new(), |l: f64| {
            format!(", x{:.1} for x4 cells", med / l)
        });
        println!("  {n}x{n}: {med:.2} ms ({lo:.2}..{hi:.2}){growth}");
        last = Some(med);
    }
    println!("simulation step on 256x256, 4 goals, 20 cars (median of 60 steps):");
    let ground = city_block();
    for (people, refresh) in [(50usize, 2u32), (200, 2), (1000, 2), (200, 1), (1000, 1)] {
        let settings = SimSettings {
            pedestrians: people,
            field_refresh: refresh,
            cars: 20,
            spawn_rate: 50.0,
            car_rate: 5.0,
            ..Default::default()
        };
        let mut r = SimRunner::new(ground.clone(), settings, 1, 30.0);
        for _ in 0..120 {
            r.step(); // cars come in, fields warm
        }
        let (med, lo, hi) = time_ms(60, || r.step());
        let agents = r.agents();
        let cars = agents
            .iter()
            .filter(|a| a.kind == streetlife::simulate::runner::AgentKind::Car)
            .count();
        println!(
            "  {people} pedestrians ({} present, {cars} cars), fields re-solved every {refresh} steps: {med:.2} ms ({lo:.2}..{hi:.2}) = {:.0} steps/s",
            agents.len() - cars,
            1e3 / med
        );
    }
}
