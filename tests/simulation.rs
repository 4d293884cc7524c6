//! The simulation on its own (no rendering): pedestrians on potential fields, cars on lanes
//! with traffic lights, checked on hand-made grounds and on the demo street.

use bevy::prelude::*;
use streetlife::simulate::crowd::CrowdParams;
use streetlife::simulate::eikonal::Grid;
use streetlife::simulate::ground::{Ground, ground_from_scene};
use streetlife::simulate::lights::{LightMode, Phase};
use streetlife::simulate::runner::{AgentKind, SimRunner};
use streetlife::simulate::spawn::walker;
use streetlife::simulate::{AgentId, SimSettings};

const RATE: f64 = 30.0;

/// A ground of `w` x `h` metres (cell 0.25 m) walkable where `walkable` says, with these
/// goals, lanes and crosswalks.
fn ground(
    w: f32,
    h: f32,
    walkable: impl Fn(Vec2) -> bool,
    goals: &[Vec2],
    lanes: Vec<(Vec<Vec2>, f32)>,
    crosswalks: Vec<Vec<Vec2>>,
) -> Ground {
    let grid = Grid {
        origin: Vec2::ZERO,
        cell: 0.25,
        size: UVec2::new((w / 0.25) as u32, (h / 0.25) as u32),
    };
    Ground::from_mask(
        grid,
        walkable,
        goals,
        lanes,
        crosswalks,
        &CrowdParams::default(),
    )
}

/// No spawning: only the people placed by hand.
fn scripted() -> SimSettings {
    SimSettings {
        pedestrians: 0,
        cars: 0,
        ..Default::default()
    }
}

fn place(runner: &mut SimRunner, people: &[(Vec2, usize, f32)]) {
    for (i, &(at, goal, speed)) in people.iter().enumerate() {
        let bundle = walker(runner.ground(), at, goal, speed, 1.0);
        runner.world_mut().spawn((bundle, AgentId(1000 + i as u64)));
    }
}

/// Run until nobody is left or `seconds` pass; returns each step's pedestrians
/// (id, position) and whether everyone arrived.
fn run_crowd(runner: &mut SimRunner, seconds: f32) -> (Vec<Vec<(u64, Vec2)>>, bool) {
    let mut steps = Vec::new();
    for _ in 0..(seconds * RATE as f32) as usize {
        runner.step();
        let now: Vec<(u64, Vec2)> = runner
            .agents()
            .into_iter()
            .filter(|a| a.kind == AgentKind::Pedestrian)
            .map(|a| (a.id, a.position))
            .collect();
        let empty = now.is_empty();
        steps.push(now);
        if empty {
            return (steps, true);
        }
    }
    (steps, false)
}

fn min_distance(steps: &[Vec<(u64, Vec2)>]) -> f32 {
    let mut best = f32::INFINITY;
    for now in steps {
        for (i, a) in now.iter().enumerate() {
            for b in &now[i + 1..] {
                best = best.min(a.1.distance(b.1));
            }
        }
    }
    best
}

/// A corridor `length` x `width` metres along x with a goal 1 m in from each end.
fn corridor(length: f32, width: f32) -> Ground {
    corridor_with_goals(length, width, &[1.0, length - 1.0])
}

/// A corridor `length` x `width` metres along x with goals on its axis at these x.
fn corridor_with_goals(length: f32, width: f32, xs: &[f32]) -> Ground {
    let mid = 0.5 * width;
    let goals: Vec<Vec2> = xs.iter().map(|&x| Vec2::new(x, mid)).collect();
    ground(
        length,
        width,
        |p| p.y > 0.0 && p.y < width,
        &goals,
        vec![],
        vec![],
    )
}

#[test]
fn a_lone_walker_in_a_corridor_goes_straight_at_free_speed() {
    let g = corridor(40.0, 4.0);
    let start = g.goals[0];
    let goal = g.goals[1];
    let mut r = SimRunner::new(g, scripted(), 1, RATE);
    place(&mut r, &[(start, 1, 1.3)]);
    let (steps, done) = run_crowd(&mut r, 60.0);
    assert!(done, "did not arrive");
    let path: Vec<Vec2> = steps
        .iter()
        .filter_map(|s| s.first().map(|a| a.1))
        .collect();
    let worst_lateral = path
        .iter()
        .map(|p| (p.y - start.y).abs())
        .fold(0.0, f32::max);
    assert!(
        worst_lateral < 0.05,
        "strayed {worst_lateral} m from the line"
    );
    // Free speed over the middle of the way (no crowd, nothing in the way).
    let mid: Vec<&Vec2> = path.iter().filter(|p| p.x > 10.0 && p.x < 30.0).collect();
    let speed = (mid.last().unwrap().x - mid[0].x) / ((mid.len() - 1) as f32 / RATE as f32);
    assert!((speed - 1.3).abs() < 0.02, "walked at {speed} m/s");
    let expected = (goal.x - start.x - CrowdParams::default().goal_radius) / 1.3;
    let took = path.len() as f32 / RATE as f32;
    assert!(
        (took - expected).abs() < 0.5,
        "took {took} s, expected {expected}"
    );
}

/// Where the photo's edges hide the corridor's ends, people come in only there, stand a while
/// at a goal in view (they do not vanish on the spot), then walk on out of view and go.
#[test]
fn people_come_from_out_of_view_stand_at_a_goal_in_view_and_walk_on_out() {
    let mut g = corridor_with_goals(40.0, 4.0, &[1.0, 20.0, 39.0]);
    g.hidden = vec![true, false, true];
    let (ends, middle) = ([g.goals[0], g.goals[2]], g.goals[1]);
    let settings = SimSettings {
        pedestrians: 6,
        cars: 0,
        spawn_rate: 2.0,
        ..Default::default()
    };
    let mut r = SimRunner::new(g, settings, 3, RATE);
    // Each person's first and last place, and how long they stood within 0.5 m of the middle.
    let mut seen: std::collections::HashMap<u64, (Vec2, Vec2, f32)> = Default::default();
    let at_start: Vec<u64> = r.agents().iter().map(|a| a.id).collect();
    for _ in 0..(90.0 * RATE) as usize {
        r.step();
        for a in r.agents() {
            let e = seen.entry(a.id).or_insert((a.position, a.position, 0.0));
            e.1 = a.position;
            if a.position.distance(middle) < 0.6 && a.velocity.length() < 0.05 {
                e.2 += 1.0 / RATE as f32;
            }
        }
    }
    let now: Vec<u64> = r.agents().iter().map(|a| a.id).collect();
    let near_an_end = |p: Vec2| ends.iter().any(|e| e.distance(p) < 1.0);
    let mut stood = 0;
    for (id, &(first, last, standing)) in &seen {
        if !at_start.contains(id) {
            assert!(near_an_end(first), "person {id} appeared at {first}");
        }
        if !now.contains(id) {
            assert!(near_an_end(last), "person {id} vanished at {last}");
        }
        if standing >= 1.5 {
            assert!(standing < 8.5, "person {id} stood {standing} s");
            stood += 1;
        }
    }
    let gone = seen.keys().filter(|id| !now.contains(id)).count();
    assert!(gone >= 10, "only {gone} people came and went in 90 s");
    assert!(stood >= 3, "only {stood} people stood at the middle goal");
}

/// A photo's sidewalk that never leaves its view (no goal out of view): people stand at each
/// goal they reach and walk on to another, 2 to 5 stops, before vanishing at one (the paper's
/// people vanished at the first, in plain view, a few seconds after they came); a hand-made
/// ground that does not linger keeps that.
#[test]
fn where_no_way_leads_out_of_view_people_stay_for_a_few_stops() {
    let corridor = || corridor_with_goals(24.0, 4.0, &[1.0, 12.0, 23.0]);
    let settings = SimSettings {
        pedestrians: 4,
        cars: 0,
        spawn_rate: 2.0,
        ..Default::default()
    };
    // Each person's life (first, last seen) and the goals they stood at, in order.
    let run = |g: Ground| {
        let goals = g.goals.clone();
        let mut r = SimRunner::new(g, settings.clone(), 7, RATE);
        let mut seen: std::collections::HashMap<u64, (f32, f32, Vec<usize>, f32)> =
            Default::default();
        for _ in 0..(120.0 * RATE) as usize {
            r.step();
            let t = r.time();
            for a in r.agents() {
                let e = seen.entry(a.id).or_insert((t, t, Vec::new(), 0.0));
                e.1 = t;
                let at = goals.iter().position(|g| g.distance(a.position) < 0.8);
                if let (Some(k), true) = (at, a.velocity.length() < 0.05) {
                    e.3 += 1.0 / RATE as f32;
                    if e.3 >= 1.5 && e.2.last() != Some(&k) {
                        e.2.push(k);
                    }
                } else {
                    e.3 = 0.0;
                }
            }
        }
        let end = r.time();
        (seen, end)
    };
    let mut lingering = corridor();
    lingering.linger = true;
    let (seen, end) = run(lingering);
    let done: Vec<_> = seen.values().filter(|v| v.0 > 0.0 && v.1 < end).collect();
    assert!(done.len() >= 4, "only {} people came and went", done.len());
    for (first, last, stops, _) in &done {
        assert!(
            (2..=5).contains(&stops.len()),
            "a person from {first} s to {last} s stood at {stops:?}"
        );
        assert!(
            stops.windows(2).all(|w| w[0] != w[1]),
            "stood twice running at one goal: {stops:?}"
        );
    }
    let life = |s: &[&(f32, f32, Vec<usize>, f32)]| {
        s.iter().map(|v| v.1 - v.0).sum::<f32>() / s.len() as f32
    };
    let (paper, end) = run(corridor());
    let paper: Vec<_> = paper.values().filter(|v| v.0 > 0.0 && v.1 < end).collect();
    assert!(
        paper.iter().all(|v| v.2.is_empty()),
        "a hand-made ground's people stood at a goal"
    );
    assert!(
        life(&done) > 2.0 * life(&paper),
        "lingering people stay {:.0} s, the paper's {:.0} s",
        life(&done),
        life(&paper)
    );
}

/// A short sidewalk with few goals and many people (Havana's, KITTI's): at most two stand at
/// a goal at once, the others walk on past it (packed groups of five and six stood there).
#[test]
fn no_more_than_two_people_stand_at_a_goal_at_once() {
    let mut g = corridor_with_goals(16.0, 4.0, &[1.0, 8.0, 15.0]);
    g.linger = true;
    let goals = g.goals.clone();
    let settings = SimSettings {
        pedestrians: 12,
        cars: 0,
        spawn_rate: 4.0,
        ..Default::default()
    };
    let mut r = SimRunner::new(g, settings, 5, RATE);
    let (mut most, mut stood) = (0, 0);
    for _ in 0..(90.0 * RATE) as usize {
        r.step();
        let agents = r.agents();
        for goal in &goals {
            let standing = agents
                .iter()
                .filter(|a| a.position.distance(*goal) < 1.0 && a.velocity.length() < 0.05)
                .count();
            most = most.max(standing);
            stood += standing;
        }
    }
    assert!(most <= 2, "{most} people stood at one goal at once");
    let seconds = stood as f64 / RATE;
    assert!(seconds > 30.0, "people stood {seconds:.0} s in all");
}

#[test]
fn two_groups_crossing_head_on_pass_without_overlap() {
    let g = corridor(30.0, 5.0);
    let mut people = Vec::new();
    for i in 0..5 {
        let y = 1.0 + 0.75 * i as f32;
        // Rows that mirror each other exactly: the symmetric case is the hard one.
        people.push((Vec2::new(4.0 + (i % 2) as f32, y), 1, 1.3));
        people.push((Vec2::new(26.0 - (i % 2) as f32, y), 0, 1.3));
    }
    let mut r = SimRunner::new(g, scripted(), 1, RATE);
    place(&mut r, &people);
    let (steps, done) = run_crowd(&mut r, 60.0);
    assert!(done, "not everyone arrived: {:?}", steps.last());
    let d = min_distance(&steps);
    let tolerance = 0.1;
    assert!(
        d > CrowdParams::default().min_distance - tolerance,
        "came within {d} m"
    );
    // No deadlock: it takes little more than walking the corridor alone.
    let took = steps.len() as f32 / RATE as f32;
    assert!(took < 2.0 * 26.0 / 1.3, "took {took} s");
}

#[test]
fn an_obstacle_in_the_way_is_walked_around() {
    let block = |p: Vec2| (9.0..11.0).contains(&p.x) && (4.0..6.0).contains(&p.y);
    let g = ground(
        20.0,
        10.0,
        |p| !block(p),
        &[Vec2::new(2.0, 5.0), Vec2::new(18.0, 5.0)],
        vec![],
        vec![],
    );
    let (start, goal) = (g.goals[0], g.goals[1]);
    let mut r = SimRunner::new(g.clone(), scripted(), 1, RATE);
    place(&mut r, &[(start, 1, 1.3)]);
    let (steps, done) = run_crowd(&mut r, 60.0);
    assert!(done, "did not arrive");
    let path: Vec<Vec2> = steps
        .iter()
        .filter_map(|s| s.first().map(|a| a.1))
        .collect();
    for p in &path {
        assert!(!block(*p) && g.crowd.is_walkable(*p), "walked through {p}");
    }
    let length: f32 = path.windows(2).map(|w| w[0].distance(w[1])).sum();
    assert!(
        length < 1.25 * start.distance(goal),
        "a detour of {length} m"
    );
    // It went round, not through: some point beside the block.
    assert!(
        path.iter()
            .any(|p| (9.0..11.0).contains(&p.x) && (p.y - 5.0).abs() > 1.0)
    );
}

#[test]
fn a_crowd_goes_through_a_narrow_door_without_jamming() {
    // Two rooms 10 x 10 m joined by a door 1.5 m wide in a wall at x = 10.
    let door = |p: Vec2| (10.0..10.5).contains(&p.x) && !(4.25..5.75).contains(&p.y);
    let g = ground(
        20.0,
        10.0,
        |p| !door(p),
        &[Vec2::new(17.0, 5.0), Vec2::new(3.0, 5.0)],
        vec![],
        vec![],
    );
    let mut people = Vec::new();
    for i in 0..12 {
        let at = Vec2::new(2.0 + (i % 4) as f32 * 1.5, 2.0 + (i / 4) as f32 * 2.5);
        people.push((at, 0, 1.2 + 0.02 * i as f32));
    }
    // And two coming the other way through the same door.
    people.push((Vec2::new(15.0, 4.0), 1, 1.3));
    people.push((Vec2::new(16.0, 6.0), 1, 1.3));
    let mut r = SimRunner::new(g.clone(), scripted(), 1, RATE);
    place(&mut r, &people);
    let (steps, done) = run_crowd(&mut r, 120.0);
    assert!(done, "stuck: {:?}", steps.last());
    let d = min_distance(&steps);
    assert!(d > 0.4, "came within {d} m");
    for now in &steps {
        for (_, p) in now {
            assert!(g.crowd.is_walkable(*p), "{p} is in the wall");
        }
    }
}

/// A road along x with one lane eastward and a crosswalk over it at x 60..64, sidewalks on
/// both sides (y < 3 and y > 11).
fn street() -> Ground {
    let crosswalk = vec![
        Vec2::new(60.0, 3.0),
        Vec2::new(64.0, 3.0),
        Vec2::new(64.0, 11.0),
        Vec2::new(60.0, 11.0),
    ];
    let lane = vec![Vec2::new(0.0, 5.0), Vec2::new(100.0, 5.0)];
    ground(
        100.0,
        14.0,
        |p| p.y < 3.0 || p.y > 11.0 || (60.0..64.0).contains(&p.x),
        &[
            Vec2::new(55.0, 1.5),
            Vec2::new(70.0, 12.5),
            Vec2::new(70.0, 1.5),
            Vec2::new(55.0, 12.5),
        ],
        vec![(lane, 12.0)],
        vec![crosswalk],
    )
}

#[test]
fn cars_queue_at_a_red_crosswalk_and_all_move_off_on_green() {
    let settings = SimSettings {
        pedestrians: 0,
        cars: 5,
        car_rate: 2.0,
        lights: LightMode::Pedestrians,
        light_offset: 0.0,
        ..Default::default()
    };
    let mut r = SimRunner::new(street(), settings, 3, RATE);
    let half = streetlife::simulate::CAR_LENGTH / 2.0;
    let (start, end) = (60.0, 64.0);
    let check = |r: &mut SimRunner| {
        let mut cars: Vec<_> = r
            .agents()
            .into_iter()
            .filter(|a| a.kind == AgentKind::Car)
            .collect();
        cars.sort_by(|a, b| a.s.unwrap().total_cmp(&b.s.unwrap()));
        for w in cars.windows(2) {
            let gap = w[1].s.unwrap() - w[0].s.unwrap() - 2.0 * half;
            assert!(gap > 0.5, "cars {} and {} {gap} m apart", w[0].id, w[1].id);
        }
        for c in &cars {
            let (rear, front) = (c.s.unwrap() - half, c.s.unwrap() + half);
            let on = front > start && rear < end;
            assert!(
                !(on && c.velocity.length() < 0.1),
                "car {} stopped on the crosswalk",
                c.id
            );
        }
        cars
    };
    // Held red for cars (walk for people) for a minute: a queue forms before the crosswalk.
    for _ in 0..(60.0 * RATE) as usize {
        r.step();
        check(&mut r);
    }
    assert_eq!(r.lights().0[0].phase(), Phase::Walk);
    let queue = check(&mut r);
    assert_eq!(queue.len(), 5, "five cars waiting");
    for c in &queue {
        assert!(c.s.unwrap() + half < start, "car {} past the line", c.id);
        assert!(c.velocity.length() < 0.05, "car {} still moving", c.id);
    }
    // Green for cars: every car that waited crosses.
    r.settings_mut().lights = LightMode::Cars;
    let waiting: Vec<u64> = queue.iter().map(|c| c.id).collect();
    let mut crossed = std::collections::BTreeSet::new();
    for _ in 0..(60.0 * RATE) as usize {
        r.step();
        for c in check(&mut r) {
            if c.s.unwrap() - half > end {
                crossed.insert(c.id);
            }
        }
    }
    for id in waiting {
        // A car despawned at the end of the lane also crossed.
        let gone = !r.agents().iter().any(|a| a.id == id);
        assert!(crossed.contains(&id) || gone, "car {id} never crossed");
    }
}

#[test]
fn pedestrians_step_onto_the_crosswalk_only_on_their_green() {
    let settings = SimSettings {
        pedestrians: 20,
        cars: 3,
        light_offset: 0.0,
        ..Default::default()
    };
    let mut r = SimRunner::new(street(), settings, 5, RATE);
    let mut on_before: std::collections::HashMap<u64, bool> = Default::default();
    let mut crossings = 0;
    for _ in 0..(150.0 * RATE) as usize {
        r.step();
        let walk = r.lights().walk(0);
        let agents = r.agents();
        for a in agents.iter().filter(|a| a.kind == AgentKind::Pedestrian) {
            let on = r.ground().crowd.crossing_at(a.position).is_some();
            let before = on_before.insert(a.id, on);
            if on && before == Some(false) {
                assert!(
                    walk,
                    "pedestrian {} stepped on at phase {:?}",
                    a.id,
                    r.lights().0[0].phase()
                );
                crossings += 1;
            }
        }
    }
    assert!(crossings >= 10, "only {crossings} people crossed");
}

/// A shared paving 8 m wide with one lane down its middle: a car at walking pace passes a
/// person who strolls its way 1.5 m off the lane (where people keep on a shared street) rather
/// than crawling behind them (drivers once waited for anyone within 1.7 m), and the person is
/// never inside its footprint and a quarter metre round it.
#[test]
fn on_shared_paving_a_car_passes_a_person_beside_its_lane() {
    use streetlife::simulate::CAR_LENGTH;
    let lane = vec![Vec2::new(0.0, 4.0), Vec2::new(100.0, 4.0)];
    let g = ground(
        100.0,
        8.0,
        |_| true,
        &[Vec2::new(95.0, 2.5), Vec2::new(99.0, 4.0)],
        vec![(lane, 2.0)],
        vec![],
    );
    let settings = SimSettings {
        pedestrians: 0,
        cars: 1,
        car_rate: 10.0,
        ..Default::default()
    };
    let mut r = SimRunner::new(g, settings, 3, RATE);
    // Beside the lane, going its way at a stroll, ten metres ahead of the car this seed
    // places (at x = 50).
    place(&mut r, &[(Vec2::new(60.0, 2.5), 0, 0.8)]);
    let (mut behind, mut passed, mut inside) =
        (std::collections::HashSet::new(), false, Vec::new());
    for step in 0..(40.0 * RATE) as usize {
        r.step();
        let agents = r.agents();
        let Some(p) = agents.iter().find(|a| a.kind == AgentKind::Pedestrian) else {
            break;
        };
        for c in agents.iter().filter(|a| a.kind == AgentKind::Car) {
            let d = p.position - c.position;
            if d.x.abs() < 0.5 * CAR_LENGTH + 0.25 && d.y.abs() < 0.9 + 0.25 {
                inside.push((step, d));
            }
            if d.x > CAR_LENGTH {
                behind.insert(c.id);
            }
            passed |= behind.contains(&c.id) && d.x < -CAR_LENGTH;
        }
    }
    assert!(!behind.is_empty(), "no car came up behind the person");
    assert!(passed, "the car never passed the person beside its lane");
    assert!(inside.is_empty(), "inside the car's footprint: {inside:?}");
}

fn demo_ground(settings: &SimSettings) -> Ground {
    let scene = streetlife::demo::render(&streetlife::demo::DemoParams::default());
    ground_from_scene(&scene, settings)
}

#[test]
fn the_same_seed_gives_the_same_trajectories_bit_for_bit() {
    let settings = SimSettings {
        pedestrians: 25,
        cars: 4,
        ..Default::default()
    };
    let g = demo_ground(&settings);
    let run = |seed| {
        let mut r = SimRunner::new(g.clone(), settings.clone(), seed, RATE);
        let trace = r.trace(20.0, |_| {});
        serde_json::to_string(&trace).unwrap()
    };
    let (a, b, c) = (run(7), run(7), run(8));
    assert_eq!(a, b);
    assert_ne!(a, c);
}

#[test]
fn an_hour_of_steady_spawning_stays_bounded_and_nobody_is_stuck() {
    let settings = SimSettings {
        pedestrians: 20,
        cars: 5,
        ..Default::default()
    };
    let g = demo_ground(&settings);
    assert!(!g.lanes.is_empty() && !g.trips.is_empty() && !g.crosswalks.is_empty());
    let rate = 10.0; // coarser steps keep an hour of it quick
    let mut r = SimRunner::new(g, settings, 11, rate);
    let mut first_seen: std::collections::HashMap<u64, (f32, AgentKind)> = Default::default();
    let mut gone = 0;
    let mut most = 0;
    let bound = 240.0; // seconds any agent may take to leave, waiting at lights included
    let mut alive = std::collections::HashSet::new();
    for _ in 0..(3600.0 * rate) as usize {
        r.step();
        let t = r.time();
        let agents = r.agents();
        let peds = agents
            .iter()
            .filter(|a| a.kind == AgentKind::Pedestrian)
            .count();
        most = most.max(peds);
        assert!(peds <= 20, "{peds} pedestrians");
        let now: std::collections::HashSet<u64> = agents.iter().map(|a| a.id).collect();
        gone += alive.difference(&now).count();
        for a in &agents {
            assert!(
                a.position.is_finite() && a.velocity.is_finite(),
                "agent {} NaN",
                a.id
            );
            let (born, kind) = *first_seen.entry(a.id).or_insert((t, a.kind));
            assert!(
                t - born < bound,
                "{kind:?} {} stuck since {born} s at {}",
                a.id,
                a.position
            );
        }
        alive = now;
    }
    assert!(most >= 15, "the crowd never filled: at most {most}");
    assert!(
        gone > 300,
        "only {gone} agents completed their trips in an hour"
    );
}

#[test]
fn a_shown_field_is_solved_everywhere_even_with_nobody_walking_to_it() {
    let settings = SimSettings {
        pedestrians: 0,
        cars: 0,
        ..Default::default()
    };
    let mut r = SimRunner::new(street(), settings, 1, RATE);
    r.world_mut()
        .insert_resource(streetlife::simulate::pedestrians::ShowField(Some(2)));
    r.step();
    let fields = r.world().resource::<streetlife::simulate::CrowdFields>();
    let phi = fields.potentials[2].as_ref().expect("the shown field");
    let crowd = &r.ground().crowd;
    let reached = (0..phi.len())
        .filter(|&k| crowd.walkable[k] && phi[k].is_finite())
        .count();
    assert_eq!(reached, crowd.walkable.iter().filter(|&&w| w).count());
}

/// Ten seconds on `g`: people walk (`at_least` of them) and nothing else moves.
fn pedestrians_only_for_ten_seconds(g: Ground, settings: SimSettings, at_least: usize) {
    let mut r = SimRunner::new(g, settings, 3, RATE);
    for _ in 0..(10.0 * RATE) as usize {
        r.step();
    }
    let agents = r.agents();
    assert!(agents.iter().all(|a| a.kind == AgentKind::Pedestrian));
    assert!(agents.len() >= at_least, "{} pedestrians", agents.len());
}

#[test]
fn a_scene_with_too_little_road_is_pedestrian_only_and_its_road_walkable() {
    use streetlife::scene::Label;
    let mut scene = streetlife::demo::render(&streetlife::demo::DemoParams::default());
    // Keep a sliver of road (well under 40 m^2 on the ground): the rest becomes unknown.
    let (w, h) = (scene.width(), scene.height());
    for y in 0..h {
        for x in 0..w {
            let l = scene.labels.get_pixel(x, y)[0];
            let keep = y > h - 20 && x < 40;
            if (l == Label::Drivable.id() || l == Label::Crosswalk.id()) && !keep {
                scene
                    .labels
                    .put_pixel(x, y, image::Luma([Label::Unknown.id()]));
            }
        }
    }
    let settings = SimSettings {
        pedestrians: 10,
        cars: 5,
        ..Default::default()
    };
    let g = ground_from_scene(&scene, &settings);
    assert!(
        g.lanes.is_empty() && g.crosswalks.is_empty(),
        "{} lanes",
        g.lanes.len()
    );
    let drivable = g
        .bev
        .cells
        .iter()
        .filter(|&&c| c & streetlife::scene::bev::DRIVABLE != 0);
    assert!(
        drivable
            .clone()
            .all(|&c| c & streetlife::scene::bev::WALKABLE != 0),
        "the remaining road is walkable"
    );
    pedestrians_only_for_ten_seconds(g, settings, 5);
}

#[test]
fn a_paving_too_small_to_drive_and_without_sidewalk_is_walked_between_goals_of_its_own() {
    use streetlife::scene::Label;
    // A sidewalk photographed from itself, which the model calls road: only the near rows
    // are ground, all of it road (well under 40 m^2), and the scene had no origins or
    // destinations (it drew them on walkable ground, and there was none).
    let mut scene = streetlife::demo::render(&streetlife::demo::DemoParams::default());
    let (w, h) = (scene.width(), scene.height());
    for y in 0..h {
        for x in 0..w {
            let l = Label::from_id(scene.labels.get_pixel(x, y)[0]);
            let ground = matches!(
                l,
                Some(Label::Drivable | Label::Crosswalk | Label::Walkable)
            );
            let near = y > h - h / 8;
            let to = if near && ground {
                Label::Drivable
            } else if ground {
                Label::Unknown
            } else {
                continue;
            };
            scene.labels.put_pixel(x, y, image::Luma([to.id()]));
        }
    }
    scene.meta.od_pool.clear();
    let settings = SimSettings {
        pedestrians: 6,
        cars: 3,
        ..Default::default()
    };
    let g = ground_from_scene(&scene, &settings);
    assert!(g.lanes.is_empty(), "{} lanes", g.lanes.len());
    let road = g.bev.area(streetlife::scene::bev::DRIVABLE);
    assert!(road > 4.0 && road < 40.0, "{road} m2 of road");
    assert!(!g.trips.is_empty() && g.room >= 1, "room for {}", g.room);
    pedestrians_only_for_ten_seconds(g, settings, 1);
}

#[test]
fn cars_placed_at_start_up_keep_clear_of_a_lane_start_in_plain_view() {
    let settings = SimSettings {
        pedestrians: 0,
        cars: 4,
        car_rate: 0.0,
        ..Default::default()
    };
    // The lane's first 40 m are where a car would show big by the camera (its entry is past
    // them); its start-up cars are all beyond.
    let mut g = street();
    g.lanes[0].entry = Some(40.0);
    let mut r = SimRunner::new(g.clone(), settings.clone(), 7, RATE);
    r.step();
    let s: Vec<f32> = r.agents().iter().filter_map(|a| a.s).collect();
    assert!(s.len() >= 2, "cars placed: {s:?}");
    assert!(
        s.iter().all(|&s| s >= 40.0),
        "a car before the entry: {s:?}"
    );
    // A lane no car may enter gets none at start-up either.
    g.lanes[0].entry = None;
    let mut r = SimRunner::new(g, settings, 7, RATE);
    r.step();
    assert_eq!(r.agents().len(), 0);
}

#[test]
fn a_path_or_a_pedestrian_place_the_label_map_calls_road_is_walked_and_never_driven() {
    use streetlife::scene::street::StreetKind;
    let mut scene = streetlife::demo::render(&streetlife::demo::DemoParams::default());
    let settings = SimSettings {
        pedestrians: 10,
        cars: 5,
        ..Default::default()
    };
    // The demo's road, as a road: lanes.
    assert!(!ground_from_scene(&scene, &settings).lanes.is_empty());
    // The same ground read as an unpaved path, or as a piazza its people stand all over: no
    // lanes, its road walkable, nobody drives.
    for kind in [StreetKind::Path, StreetKind::Pedestrian] {
        scene.meta.street = kind;
        let g = ground_from_scene(&scene, &settings);
        assert!(g.lanes.is_empty(), "{kind:?}: {} lanes", g.lanes.len());
        assert!(
            g.bev
                .cells
                .iter()
                .filter(|&&c| c & streetlife::scene::bev::DRIVABLE != 0)
                .all(|&c| c & streetlife::scene::bev::WALKABLE != 0),
            "{kind:?}: the road is walkable"
        );
        pedestrians_only_for_ten_seconds(g, settings.clone(), 5);
    }
}

#[test]
fn a_road_too_small_to_drive_is_walked_unless_the_photos_own_cars_stand_on_it() {
    use streetlife::scene::Label;
    use streetlife::scene::bev::{CROSSWALK, DRIVABLE, WALKABLE};
    use streetlife::simulate::ground::MIN_DRIVABLE_AREA;
    let mut scene = streetlife::demo::render(&streetlife::demo::DemoParams::default());
    // The road kept only in the photo's bottom rows, a few metres before the camera: too
    // little to drive (a sidewalk the model calls road, or the road before a parked taxi).
    let h = scene.height();
    for (_, y, l) in scene.labels.enumerate_pixels_mut() {
        if l[0] == Label::Drivable.id() && y < h * 17 / 20 {
            *l = image::Luma([Label::Unknown.id()]);
        }
    }
    let settings = SimSettings {
        pedestrians: 10,
        cars: 5,
        ..Default::default()
    };
    let road_walked = |g: &Ground| {
        let road: Vec<u8> = g
            .bev
            .cells
            .iter()
            .copied()
            // A crossing is walked either way.
            .filter(|&c| c & DRIVABLE != 0 && c & CROSSWALK == 0)
            .collect();
        let walked = road.iter().filter(|&&c| c & WALKABLE != 0).count();
        (road.len(), walked)
    };
    let g = ground_from_scene(&scene, &settings);
    let area = g.bev.area(DRIVABLE);
    assert!(area > 2.0 && area < MIN_DRIVABLE_AREA, "{area} m2 of road");
    assert!(g.lanes.is_empty());
    let (road, walked) = road_walked(&g);
    assert_eq!(walked, road, "the small road is walked");
    // The photo's own cars stand on it, none of its people: a road, not walked, not driven.
    scene.meta.traffic_on_road = true;
    let g = ground_from_scene(&scene, &settings);
    assert!(g.lanes.is_empty());
    let (road, walked) = road_walked(&g);
    assert!(road > 0);
    assert_eq!(walked, 0, "{walked} of {road} road cells walked");
}
