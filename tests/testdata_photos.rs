//! Every photo in ../shared/testdata reconstructs and records a few frames with agents in them.

mod common;

use std::path::{Path, PathBuf};
use std::sync::Arc;

use bevy::math::{UVec2, Vec2};
use common::render_lock;
use streetlife::app::headless::{HeadlessApp, HeadlessConfig};
use streetlife::reconstruct::{FocalOptions, ReconstructOptions, reconstruct};
use streetlife::render::plugin::builtin_assets;
use streetlife::simulate::SimSettings;

fn photos() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/testdata/photos");
    let mut v: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{} must hold the test photos: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| {
            matches!(
                p.extension().and_then(|e| e.to_str()),
                Some("png" | "jpg" | "jpeg")
            )
        })
        .collect();
    v.sort();
    v
}

/// Simulated on each photo's reconstructed ground for 5 s: its sidewalks hold a crowd, the
/// people asked for are there from the start, always on walkable ground or a crosswalk; where
/// the photo's road is found, cars drive on it, in their lanes.
#[test]
fn real_photos_have_people_on_sidewalks_and_cars_on_roads() {
    use streetlife::scene::bev::{CROSSWALK, DRIVABLE, GROUND_SEEN, OBSTACLE, VISIBLE, WALKABLE};
    use streetlife::simulate::ground::{MIN_DRIVABLE_AREA, ground_from_scene};
    use streetlife::simulate::runner::{AgentKind, SimRunner};
    // The photos whose road the label map must find (Berlin's is a plaza).
    let with_road = ["cityscapes", "kitti", "havana"];
    for photo in photos() {
        let name = photo.file_name().unwrap().to_string_lossy().to_string();
        let scene = reconstruct(&photo, &ReconstructOptions::default())
            .unwrap_or_else(|e| panic!("{name}: {e:#}"));
        let settings = SimSettings {
            pedestrians: 8,
            cars: 3,
            ..Default::default()
        };
        let ground = ground_from_scene(&scene, &settings);
        let walkable_m2 = ground.bev.area(WALKABLE);
        let road = ground.bev.area(DRIVABLE) >= MIN_DRIVABLE_AREA;
        if with_road.iter().any(|r| name.contains(r)) {
            assert!(
                road,
                "{name}: no road found ({:.0} m2)",
                ground.bev.area(DRIVABLE)
            );
            assert!(!ground.lanes.is_empty(), "{name}: a road without lanes");
        }
        let bev = ground.bev.clone();
        let lanes: Vec<_> = ground.lanes.iter().map(|l| l.path.clone()).collect();
        // The crowd asked for, or as many as the sidewalk holds (8 m2 each).
        assert!(!ground.trips.is_empty(), "{name}: nowhere to walk");
        // The sidewalks each photo shows hold at least this many people: about two thirds of
        // what the committed street model finds (Cityscapes 23, KITTI 4 and 4, Havana 15,
        // Berlin 24). A label map that thins them is what a viewer sees first, and no other
        // figure here catches it (a further-trained model: 20, 1, 0, 8, 17).
        let least_room = [
            ("cityscapes", 15),
            ("kitti", 3),
            ("havana", 10),
            ("berlin", 16),
        ];
        for (photo, least) in least_room {
            if name.contains(photo) {
                assert!(
                    ground.room >= least,
                    "{name}: its walkable ground has room for {} ({:.0} m2), not {least}",
                    ground.room,
                    ground.walkable_area()
                );
            }
        }
        let crowd = settings.pedestrians.min(ground.room);
        assert!(
            ground.room as f32 >= ground.walkable_area() / 10.0,
            "{name}: {} people on {:.0} m2",
            ground.room,
            ground.walkable_area()
        );
        let mut runner = SimRunner::new(ground, settings, 7, 30.0);
        let (mut most_people, mut most_cars) = (0, 0);
        for step in 0..150 {
            runner.step();
            let agents = runner.agents();
            let people: Vec<_> = agents
                .iter()
                .filter(|a| a.kind == AgentKind::Pedestrian)
                .collect();
            let cars: Vec<_> = agents.iter().filter(|a| a.kind == AgentKind::Car).collect();
            most_people = most_people.max(people.len());
            most_cars = most_cars.max(cars.len());
            // Within `cells` BEV cells (0.25 m) of ground with `flags`.
            let near_by = |p: Vec2, flags: u8, cells: i32| {
                (-cells..=cells).any(|i| {
                    (-cells..=cells).any(|j| {
                        bev.flags_at(p + Vec2::new(i as f32, j as f32) * bev.cell) & flags != 0
                    })
                })
            };
            let near = |p: Vec2, flags: u8| near_by(p, flags, 1);
            for p in &people {
                let f = bev.flags_at(p.position);
                // Within a crowd cell (0.5 m, two BEV cells) of walkable ground: the crowd's
                // cells count as walkable where three of their four quarters are, and it
                // closes one-cell gaps (the ground behind a pole, between two strips of
                // KITTI's track bed) that have no road in them.
                assert!(
                    near_by(p.position, WALKABLE | CROSSWALK, 2),
                    "{name}: step {step}: a pedestrian at {} on ground flagged {f:#b}",
                    p.position
                );
            }
            for c in &cars {
                let lane = &lanes[c.lane.unwrap()];
                let on_lane = lane.at(c.s.unwrap()).0.distance(c.position) < 0.5;
                // On the road, or out of sight (beyond the view, or where the photo shows
                // something nearer than the ground: behind a parked car).
                let f = bev.flags_at(c.position);
                let hidden = f & VISIBLE == 0 || f & OBSTACLE != 0 || f & GROUND_SEEN == 0;
                assert!(
                    on_lane && (hidden || near(c.position, DRIVABLE | CROSSWALK)),
                    "{name}: step {step}: a car at {} off its lane or the road ({f:#b}), {:.1} m \
                     along its lane from {}",
                    c.position,
                    c.s.unwrap(),
                    lane.at(0.0).0
                );
            }
        }
        if walkable_m2 >= 10.0 {
            assert_eq!(
                most_people, crowd,
                "{name}: {walkable_m2:.0} m2 of walkable ground"
            );
        }
        if road {
            assert!(most_cars >= 1, "{name}: a road with no traffic");
        }
    }
}

/// People walk into each photo from outside it and out of it again, where its walkable ground
/// leaves the frame at a side: of the people who arrive after the start, at least one in eight
/// first stands where no part of them shows (before, every one appeared from nothing a step
/// inside the photo), and of those who leave, one in eight is out of view when they go (the
/// rest come and go at origins inside the view: a door, the far end of a sidewalk). On every
/// photo the crowd stays near the size asked for, and few people vanish in plain view.
#[test]
fn people_walk_into_the_photo_from_outside_it() {
    use std::collections::HashMap;
    use streetlife::scene::Rig;
    use streetlife::simulate::ground::{ground_from_scene, photo_shows};
    use streetlife::simulate::runner::{AgentKind, SimRunner};
    use streetlife::simulate::walk_in::person_in_view;
    // KITTI 100's sidewalk leaves the frame at its bottom only: a person there still shows.
    // (KITTI 50's only walkable ground is the footpath along the wall across its tracks, which
    // leaves the frame only at its far end, 60 m off. The street model calls most of Havana's
    // promenade road: what is left walkable, a strip in the middle, reaches neither side.)
    let at_the_sides = ["cityscapes", "berlin"];
    for photo in photos() {
        let name = photo.file_name().unwrap().to_string_lossy().to_string();
        let scene = reconstruct(&photo, &ReconstructOptions::default())
            .unwrap_or_else(|e| panic!("{name}: {e:#}"));
        let settings = SimSettings {
            pedestrians: 12,
            cars: 0,
            ..Default::default()
        };
        let ground = ground_from_scene(&scene, &settings);
        let asked = if ground.trips.is_empty() {
            0.0
        } else {
            settings.pedestrians.min(ground.room) as f32
        };
        let rig = Rig::single(Arc::new(scene));
        let visible = photo_shows(&rig);
        let mut runner = SimRunner::new(ground, settings, 11, 10.0);
        let people = |runner: &mut SimRunner| -> HashMap<u64, Vec2> {
            let agents = runner.agents();
            agents
                .iter()
                .filter(|a| a.kind == AgentKind::Pedestrian)
                .map(|a| (a.id, a.position))
                .collect()
        };
        let mut last = people(&mut runner);
        let (mut entered, mut entered_unseen, mut left, mut left_unseen) = (0, 0, 0, 0);
        let mut crowd = 0;
        for _ in 0..600 {
            runner.step();
            let now = people(&mut runner);
            crowd += now.len();
            for (id, &p) in &now {
                if !last.contains_key(id) {
                    entered += 1;
                    entered_unseen += usize::from(!person_in_view(p, &visible));
                }
            }
            for (id, &p) in &last {
                if !now.contains_key(id) {
                    left += 1;
                    left_unseen += usize::from(!person_in_view(p, &visible));
                }
            }
            last = now;
        }
        let crowd = crowd as f32 / 600.0;
        eprintln!(
            "{name}: {entered_unseen} of {entered} entered out of view, {left_unseen} of {left} \
             left out of view; {crowd:.1} people on average"
        );
        // Where the ground has no way out of view people stay a few stops rather than vanish
        // at the first (Havana's specks of sidewalk kept 1-3 of 16 people, KITTI 100 70 came
        // and went in view in the minute).
        assert!(
            crowd >= 0.83 * asked && left - left_unseen <= 20,
            "{name}: {crowd:.1} people of {asked} on average, {} vanished in view",
            left - left_unseen
        );
        // Enough arrivals in the 20 s to judge by (a crowd with far goals, Havana's out to 60 m
        // along its promenade, turns over more slowly: 6 of 12).
        if at_the_sides.iter().any(|n| name.contains(n)) {
            assert!(
                entered as f32 >= 0.4 * asked
                    && 8 * entered_unseen >= entered
                    && 8 * left_unseen >= left,
                "{name}: {entered_unseen} of {entered} people entered out of view, \
                 {left_unseen} of {left} left out of view"
            );
        }
    }
}

/// The same square seen as the 360-degree panorama it is: all round the camera its cobbles read
/// as road, and lanes were laid across it while its people kept to the sidewalk patches at its
/// edges, 13-35 m away (nobody larger than a few pixels). Now it is a square: no cars, and
/// people walk across it, near the camera too.
#[test]
fn people_walk_across_the_panoramas_square_and_no_cars_cross_it() {
    use streetlife::reconstruct::panorama::{reconstruct_panorama, rig::from_panorama};
    use streetlife::simulate::ground::ground_from_rig;
    use streetlife::simulate::runner::{AgentKind, SimRunner};
    let hdr = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/testdata/panoramas/dresden_square_1k.hdr");
    let rig =
        from_panorama(reconstruct_panorama(&hdr, &ReconstructOptions::default()).unwrap()).unwrap();
    let settings = SimSettings {
        pedestrians: 16,
        cars: 4,
        ..Default::default()
    };
    let ground = ground_from_rig(&rig, &settings);
    assert!(
        ground.lanes.is_empty(),
        "{} lanes across the square",
        ground.lanes.len()
    );
    let mut runner = SimRunner::new(ground, settings, 5, 10.0);
    let (mut near, mut cars) = (0usize, 0usize);
    for _ in 0..600 {
        runner.step();
        for a in runner.agents() {
            match a.kind {
                AgentKind::Pedestrian => near += usize::from(a.position.length() < 12.0),
                _ => cars += 1,
            }
        }
    }
    assert_eq!(cars, 0, "cars on the square");
    // 16 people for 60 s: 9,600 samples; before, none came within 13 m.
    assert!(
        near >= 500,
        "{near} samples of people within 12 m of the camera"
    );
}

/// The first `frames` frames of `scene` recorded headless at 10 fps with `pedestrians` people
/// and no cars.
fn record(
    scene: streetlife::scene::Scene,
    pedestrians: usize,
    size: UVec2,
    frames: u64,
) -> Vec<streetlife::app::headless::Frame> {
    let cfg = HeadlessConfig {
        rig: Arc::new(scene.into()),
        assets: builtin_assets(),
        settings: SimSettings {
            pedestrians,
            cars: 0,
            ..Default::default()
        },
        seed: 1,
        size,
        fps: 10,
        render: Default::default(),
    };
    let mut app = HeadlessApp::new(cfg, 16);
    let out = app.render_frames(frames).unwrap();
    app.exit();
    out
}

#[test]
fn each_test_photo_reconstructs_and_records() {
    let _lock = render_lock();
    let list = photos();
    assert!(
        list.len() >= 5,
        "expected the shared test photos, found {list:?}"
    );
    for photo in list {
        // Photos without an EXIF focal length get one from their vanishing points or a
        // default field of view: none is refused.
        let opts = ReconstructOptions {
            max_side: 640,
            ..Default::default()
        };
        let scene =
            reconstruct(&photo, &opts).unwrap_or_else(|e| panic!("{}: {e:#}", photo.display()));
        assert!(
            !scene.meta.od_pool.is_empty(),
            "{}: no origins/destinations",
            photo.display()
        );
        let size =
            UVec2::new(scene.width() / 2 * 2, scene.height() / 2 * 2).min(UVec2::new(640, 480));
        let plate = scene.clean_plate.clone();
        let frames = record(scene, 6, size, 3);
        assert_eq!(frames.len(), 3);
        assert_ne!(
            frames[0].image.as_raw(),
            frames[2].image.as_raw(),
            "{}: nothing moves",
            photo.display()
        );
        // Agents are drawn: some pixels of frame 0 are not the photo's.
        let differs = frames[0].image.enumerate_pixels().filter(|(x, y, p)| {
            let q = plate.get_pixel((*x).min(plate.width() - 1), (*y).min(plate.height() - 1));
            (0..3).any(|c| (p[c] as i32 - q[c] as i32).abs() > 40)
        });
        assert!(differs.count() > 20, "{}: no agent pixels", photo.display());
    }
}

/// KITTI's LiDAR depth as the metric depth map: the plane fit gives the rig's camera height
/// (1.65 m) and a horizon close to the one the vanishing points give.
#[test]
fn the_ground_fit_to_kitti_lidar_depth_gives_the_rig_height() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/testdata");
    for frame in ["0000000050", "0000000100"] {
        let opts = ReconstructOptions {
            focal: FocalOptions {
                focal_px: Some(707.0493),
                ..Default::default()
            },
            depth_map: Some(root.join(format!("depth/kitti_{frame}_depth.png"))),
            detector: streetlife::reconstruct::ModelChoice::Off,
            ..Default::default()
        };
        let scene = reconstruct(&root.join(format!("photos/kitti_{frame}.png")), &opts).unwrap();
        let h = scene.meta.ground_plane.camera_height();
        let note = &scene.meta.provenance.estimators["ground_plane"];
        assert!((h - 1.65).abs() < 0.12, "{frame}: {h:.2} m ({note})");
        assert!(note.contains("fit to metric depth"), "{note}");
        // The plane's pitch: KITTI's camera is nearly level (within 3 degrees).
        let up = scene.meta.ground_plane.up();
        assert!((-up.z).asin().to_degrees().abs() < 3.0, "{up}");
    }
}

/// The Berlin photo's EXIF and Mapillary description give position, time and heading: the sun
/// comes from the solar position (26 May 2014, 10:56 UTC: about 57 degrees up, south-south-east,
/// so behind and to the right of a camera heading 60 degrees).
#[test]
fn the_berlin_sun_comes_from_its_exif() {
    let photo = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/testdata/photos/opensfm_berlin_02.jpg");
    let opts = ReconstructOptions {
        max_side: 640,
        detector: streetlife::reconstruct::ModelChoice::Off,
        ..Default::default()
    };
    let scene = reconstruct(&photo, &opts).unwrap();
    let note = &scene.meta.provenance.estimators["sun"];
    assert!(note.starts_with("solar position"), "{note}");
    let frame = scene.frame();
    let d = frame.dir_to_world(scene.meta.sun.direction).normalize();
    let (az, el) = (d.x.atan2(-d.z).to_degrees(), d.y.asin().to_degrees());
    assert!((el - 57.0).abs() < 3.0, "elevation {el} ({note})");
    assert!((90.0..150.0).contains(&az), "azimuth {az} ({note})");
    // The note gives the sun's compass bearing as users read it, not an angle from south or
    // from the view: at 12:56 local time, ten minutes before Berlin's solar noon, just east of
    // south.
    let bearing: f32 = note
        .split("bearing ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no bearing in {note}"));
    assert!((165.0..180.0).contains(&bearing), "{note}");
}

/// `img` as a JPEG file at `path` whose EXIF holds only `fields` (an APP1 "Exif" segment right
/// after the start-of-image marker), as a camera without GPS writes it.
fn write_jpeg_with_exif(img: &image::RgbImage, fields: &[exif::Field], path: &Path) {
    let mut jpeg = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, 92)
        .encode_image(img)
        .unwrap();
    let mut writer = exif::experimental::Writer::new();
    for f in fields {
        writer.push_field(f);
    }
    let mut tiff = std::io::Cursor::new(Vec::new());
    writer.write(&mut tiff, false).unwrap();
    let tiff = tiff.into_inner();
    let mut file = jpeg[..2].to_vec();
    file.extend([0xFF, 0xE1]);
    file.extend(((2 + 6 + tiff.len()) as u16).to_be_bytes());
    file.extend(b"Exif\0\0");
    file.extend(&tiff);
    file.extend(&jpeg[2..]);
    std::fs::write(path, file).unwrap();
}

/// Berlin's sunny photo with no EXIF but `fields`: its sun's kind, elevation (degrees) and the
/// provenance's words.
fn berlin_with_exif(fields: &[exif::Field]) -> (streetlife::scene::LightKind, f32, String) {
    let photo = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/testdata/photos/opensfm_berlin_02.jpg");
    let img = image::open(&photo).unwrap().to_rgb8();
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("berlin.jpg");
    write_jpeg_with_exif(&img, fields, &path);
    let opts = ReconstructOptions {
        max_side: 640,
        ..Default::default()
    };
    let scene = reconstruct(&path, &opts).unwrap();
    let (_, elevation) =
        streetlife::reconstruct::light::sun::angles(&scene.meta.sun, &scene.meta.ground_plane);
    (
        scene.meta.sun.kind,
        elevation,
        scene.meta.provenance.estimators["sun"].clone(),
    )
}

fn exif_field(tag: exif::Tag, value: exif::Value) -> exif::Field {
    exif::Field {
        tag,
        ifd_num: exif::In::PRIMARY,
        value,
    }
}

fn clock(at: &str) -> exif::Field {
    exif_field(
        exif::Tag::DateTimeOriginal,
        exif::Value::Ascii(vec![at.as_bytes().to_vec()]),
    )
}

/// The camera's clock alone gives a sunny photo's sun its elevation: Berlin's photo written
/// again as a JPEG whose EXIF holds only its DateTimeOriginal (12:56 local time on 26 May 2014;
/// no GPS place, no heading) is lit from the hour's prior at 45 degrees north, about 66 degrees
/// up (the sun stood 57-59 degrees up there), not from the 45-degree default.
#[test]
fn a_photos_clock_alone_gives_its_sun_an_elevation_for_the_hour() {
    use streetlife::scene::LightKind;
    let (kind, el, why) = berlin_with_exif(&[clock("2014:05:26 12:56:11")]);
    assert_eq!(kind, LightKind::Directional, "{why}");
    assert!(why.contains("a prior for the hour"), "{why}");
    assert!((el - 66.0).abs() < 2.0, "elevation {el} ({why})");
}

/// A dim exposure (EV100 11.2) rules the sun out at noon by the camera's clock (the winter
/// sun 22 degrees up at 45 north) but not at ten to four, when the clock puts it 4 degrees up:
/// the last light is dim and still casts shadows, and the sun is given the low sun's 8
/// degrees.
#[test]
fn a_dim_exposure_at_a_low_suns_hour_keeps_the_sun() {
    use exif::{Rational, Tag, Value};
    use streetlife::scene::LightKind;
    let exposure = [
        exif_field(
            Tag::FNumber,
            Value::Rational(vec![Rational::from((24, 10))]),
        ),
        exif_field(
            Tag::ExposureTime,
            Value::Rational(vec![Rational::from((1, 400))]),
        ),
        exif_field(Tag::PhotographicSensitivity, Value::Short(vec![100])),
    ];
    let (kind, _, why) =
        berlin_with_exif(&[&exposure[..], &[clock("2014:12:20 12:00:00")]].concat());
    assert_eq!(kind, LightKind::Diffuse, "{why}");
    assert!(why.contains("too dim for direct sun"), "{why}");
    let (kind, el, why) =
        berlin_with_exif(&[&exposure[..], &[clock("2014:12:20 15:50:00")]].concat());
    assert_eq!(kind, LightKind::Directional, "{why}");
    assert!((el - 8.0).abs() < 1.0, "elevation {el} ({why})");
}

/// The camera's exposure on real photos: the Arezzo street and piazza, overcast (EV100 11.4 and
/// 11.9 at 4:43 pm in October), get soft light, though the street's ground has dark patches
/// beside lit ones that had passed for a sun's shadows; the sunny Lund lanes (14.0 and 14.4)
/// keep their EXIF sun.
#[test]
fn an_exposure_too_dim_for_sun_gives_the_arezzo_photos_soft_light() {
    use streetlife::scene::LightKind;
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/testdata/shared_streets");
    let opts = ReconstructOptions {
        max_side: 640,
        detector: streetlife::reconstruct::ModelChoice::Off,
        ..Default::default()
    };
    for (name, want) in [
        ("arezzo_DSCN0025.jpg", LightKind::Diffuse),
        ("arezzo_DSCN0027.jpg", LightKind::Diffuse),
        ("opensfm_lund_13.jpg", LightKind::Directional),
        ("opensfm_lund_21.jpg", LightKind::Directional),
    ] {
        let scene = reconstruct(&dir.join(name), &opts).unwrap();
        let why = &scene.meta.provenance.estimators["sun"];
        assert_eq!(scene.meta.sun.kind, want, "{name}: {why}");
        assert_eq!(
            why.contains("too dim for direct sun"),
            want == LightKind::Diffuse,
            "{name}: {why}"
        );
    }
}

/// The sky's colour on real photos: Lund's blue lanes read clear, the Cityscapes demo's grey
/// sky overcast (and its light stays soft), KITTI 100's sky, blown out white, says nothing,
/// Havana's warm dusk golden (a low sun).
#[test]
fn the_skys_colour_says_clear_golden_or_overcast_only_where_it_can() {
    use streetlife::reconstruct::sky::{Clearness, read_sky};
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/testdata");
    let opts = ReconstructOptions {
        max_side: 640,
        detector: streetlife::reconstruct::ModelChoice::Off,
        ..Default::default()
    };
    for (name, want) in [
        ("shared_streets/opensfm_lund_13.jpg", Clearness::Clear),
        ("shared_streets/opensfm_lund_21.jpg", Clearness::Clear),
        ("photos/cityscapes_mmseg_demo.png", Clearness::Overcast),
        ("photos/kitti_0000000100.png", Clearness::Unknown),
        ("photos/monodepth2_havana_test_image.jpg", Clearness::Golden),
    ] {
        let scene = reconstruct(&dir.join(name), &opts).unwrap();
        let reading = read_sky(&scene.clean_plate, &scene.labels);
        assert_eq!(reading.clearness, want, "{name}: {}", reading.note());
        let note = &scene.meta.provenance.estimators["sky"];
        assert_eq!(note, &reading.note(), "{name}");
        if want == Clearness::Overcast {
            assert_eq!(
                scene.meta.sun.kind,
                streetlife::scene::LightKind::Diffuse,
                "{name}"
            );
        }
        // Havana's dusk: the sun is out and low (the backlit promenade's people cast long
        // shadows), so the learned direction lights it from near the horizon.
        if want == Clearness::Golden {
            let sun = &scene.meta.sun;
            let why = &scene.meta.provenance.estimators["sun"];
            assert_eq!(sun.kind, streetlife::scene::LightKind::Directional, "{why}");
            let elevation = streetlife::reconstruct::sun::angles(sun, &scene.meta.ground_plane).1;
            assert!(elevation < 15.0, "{name}: elevation {elevation}: {why}");
        }
    }
}

/// The Dresden panorama: four side faces share one ground and one sun, and their label maps
/// meet at the faces' common edges.
#[test]
fn the_test_panorama_reconstructs_with_shared_ground_and_sun() {
    use streetlife::reconstruct::panorama::{FACES, reconstruct_panorama};
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/testdata/panoramas/dresden_square_1k_tonemapped.jpg");
    // An open square whose far paving differs from the near: the ground runs to the horizon
    // (`--no-free-space`), so the faces' ground must meet along their shared edges.
    let opts = ReconstructOptions {
        detector: streetlife::reconstruct::ModelChoice::Off,
        free_space: false,
        ..Default::default()
    };
    let pano = reconstruct_panorama(&path, &opts).unwrap();
    assert_eq!(pano.scenes.len(), 4);
    assert_eq!(pano.meta.face_size, 256);
    let up = pano.meta.ground_plane.normal();
    let sun = pano.meta.sun.direction;
    for (scene, face) in pano.scenes.iter().zip(FACES) {
        let r = face.rotation();
        let n = r * scene.meta.ground_plane.normal();
        assert!(n.abs_diff_eq(up, 1e-5), "{}: plane {n} vs {up}", face.name);
        let s = r * scene.meta.sun.direction;
        assert!(s.abs_diff_eq(sun, 1e-4), "{}: sun {s} vs {sun}", face.name);
        assert_eq!(scene.meta.sun.kind, pano.meta.sun.kind);
        // A cobbled square: the bottom rows are ground, the top rows are not.
        let ground = |y: u32| {
            (0..scene.width())
                .filter(|&x| scene.label_at(x, y).is_ground())
                .count()
        };
        assert!(ground(250) > 200, "{}: bottom row", face.name);
        assert_eq!(ground(20), 0, "{}: top row", face.name);
    }
    // Neighbouring faces agree along their shared edge (the right column of one is the left
    // column of the next): the ground reaches the same row within two pixels.
    let first_ground_row = |s: &streetlife::scene::Scene, x: u32| {
        (0..s.height())
            .find(|&y| s.label_at(x, y).is_ground())
            .unwrap()
    };
    for i in 0..4 {
        let (a, b) = (&pano.scenes[i], &pano.scenes[(i + 1) % 4]);
        let (ra, rb) = (first_ground_row(a, 255), first_ground_row(b, 0));
        assert!(
            ra.abs_diff(rb) <= 2,
            "faces {i} and {}: {ra} vs {rb}",
            (i + 1) % 4
        );
    }
}

/// The Dresden panorama as its Radiance HDR original: read, exposed like a photo, and its sky
/// says what the tonemapped JPEG cannot: the square is under an overcast (diffuse light).
#[test]
fn the_hdr_panorama_reads_and_its_sky_says_overcast() {
    use streetlife::reconstruct::panorama::reconstruct_panorama;
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/testdata/panoramas/dresden_square_1k.hdr");
    let opts = ReconstructOptions {
        detector: streetlife::reconstruct::ModelChoice::Off,
        ..Default::default()
    };
    let pano = reconstruct_panorama(&path, &opts).unwrap();
    assert_eq!(pano.meta.sun.kind, streetlife::scene::LightKind::Diffuse);
    let note = &pano.meta.estimators["sun"];
    assert!(note.contains("HDR sky"), "{note}");
    assert!(pano.meta.sun.confidence >= 0.9);
    // Exposed like a photo: the cobbles mid-grey, the sky brighter, not all clipped.
    let plate = &pano.clean_plate_360;
    let mean = |y0: u32, y1: u32| {
        let px: Vec<f32> = (y0..y1)
            .flat_map(|y| (0..plate.width()).map(move |x| (x, y)))
            .map(|(x, y)| {
                plate
                    .get_pixel(x, y)
                    .0
                    .iter()
                    .map(|&c| c as f32)
                    .sum::<f32>()
                    / 3.0
            })
            .collect();
        px.iter().sum::<f32>() / px.len() as f32
    };
    let (sky, ground) = (mean(20, 80), mean(400, 480));
    assert!((40.0..160.0).contains(&ground), "ground {ground}");
    assert!(sky > ground && sky < 250.0, "sky {sky}, ground {ground}");
}

/// A street photo handed over upside down is turned upright (its label map reads as a street
/// only turned over) and says so; it reconstructs as the upright photo does.
#[test]
fn an_upside_down_photo_is_turned_upright() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/testdata/photos");
    let tmp = tempfile::tempdir().unwrap();
    for name in ["cityscapes_mmseg_demo.png", "kitti_0000000050.png"] {
        let photo = image::open(root.join(name)).unwrap().to_rgb8();
        let flipped = tmp.path().join(format!("flipped_{name}"));
        image::imageops::rotate180(&photo).save(&flipped).unwrap();
        let opts = ReconstructOptions::default();
        let upright = reconstruct(&root.join(name), &opts).unwrap();
        let turned = reconstruct(&flipped, &opts).unwrap();
        let said = &turned.meta.provenance.estimators["orientation"];
        assert!(said.starts_with("turned by 180"), "{name}: {said}");
        let kept = &upright.meta.provenance.estimators["orientation"];
        assert!(!kept.starts_with("turned"), "{name}: {kept}");
        let (a, b) = (
            upright.meta.ground_plane.camera_height(),
            turned.meta.ground_plane.camera_height(),
        );
        assert!(
            (a - b).abs() < 0.05 * a,
            "{name}: camera {a} m upright, {b} m turned"
        );
        assert_eq!(
            upright.clean_plate.as_raw(),
            turned.clean_plate.as_raw(),
            "{name}"
        );
    }
}

/// A segmentation model that is truncated or of another task is a clear error naming the
/// file when given; found in a models folder, it is passed over for the classical regions,
/// which the provenance says.
#[test]
fn a_broken_segmentation_model_names_itself_and_the_fallback() {
    use streetlife::reconstruct::ModelChoice;
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let photo = root.join("../shared/testdata/photos/kitti_0000000050.png");
    let tmp = tempfile::tempdir().unwrap();
    // The model reconstruction uses by default, truncated.
    let (entry, good) = streetlife::infer::manifest::Manifest::builtin()
        .find_task(streetlife::infer::manifest::Task::Segmentation)
        .map(|(e, p)| (e.file.clone(), p))
        .expect("a segmentation model in models/");
    let good = std::fs::read(good).unwrap();
    let cut = tmp.path().join(&entry);
    std::fs::write(&cut, &good[..good.len() / 3]).unwrap();
    let depth = root.join("tests/models/tiny_depth_metric.onnx");
    for bad in [&cut, &depth] {
        let opts = ReconstructOptions {
            segmentation: ModelChoice::Path(bad.clone()),
            ..Default::default()
        };
        let e = format!("{:#}", reconstruct(&photo, &opts).unwrap_err());
        let file = bad.file_name().unwrap().to_string_lossy().to_string();
        assert!(e.contains(&file) && e.contains("segmentation"), "{e}");
    }
    // Found (the truncated copy first in the search path, in a process of its own): the
    // classical regions, and the provenance says why.
    let out = tmp.path().join("scene");
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_streetlife"))
        .args([
            "reconstruct",
            photo.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ])
        .env("STREETLIFE_MODELS", tmp.path())
        .output()
        .unwrap();
    let log = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{log}");
    assert!(log.contains(&entry) && log.contains("classical"), "{log}");
    let meta: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("scene.json")).unwrap()).unwrap();
    let regions = meta["provenance"]["estimators"]["regions"]
        .as_str()
        .unwrap();
    let seg = meta["provenance"]["estimators"]["segmentation"]
        .as_str()
        .unwrap();
    assert!(regions.starts_with("classical"), "{regions}");
    assert!(seg.contains(&entry) && seg.starts_with("none"), "{seg}");
}

/// With no agents, a recorded frame is the clean plate: the photo's own shadows come back
/// through the occluder onto agents only, and a sun that is only a guess gives soft light.
/// Issue 14's target was a mean under 0.5/255 and no more than 0.05% of pixels off by over
/// 8/255 (Berlin, lit by its EXIF sun, was at 0.056%); now it is exact.
#[test]
fn without_agents_the_photo_is_unchanged() {
    let _lock = render_lock();
    for photo in photos() {
        let opts = ReconstructOptions {
            max_side: 1024,
            ..Default::default()
        };
        let scene = reconstruct(&photo, &opts).unwrap();
        let size = UVec2::new(scene.width(), scene.height());
        let plate = scene.clean_plate.clone();
        let frame = record(scene, 0, size, 1).remove(0).image;
        // Where no agent can reach, the backdrop is the clean plate copied (render/tiles.rs):
        // with none at all, every pixel is the plate's, but for sRGB rounding.
        let worst = frame
            .pixels()
            .zip(plate.pixels())
            .map(|(p, q)| (0..3).map(|c| p[c].abs_diff(q[c])).max().unwrap())
            .max()
            .unwrap();
        let off = frame
            .pixels()
            .zip(plate.pixels())
            .filter(|(p, q)| (0..3).any(|c| p[c].abs_diff(q[c]) > 1))
            .count();
        let name = photo.display();
        assert!(
            worst <= 1 && off == 0,
            "{name}: {off} pixels differ from the clean plate, by up to {worst}/255"
        );
    }
}

/// KITTI's frames show no crosswalk, but tram rails (narrow lines about 1.5 m apart, as
/// periodic as a zebra's stripes) and stripes of tree shade across the road: neither is found
/// as one (both were: people waited at a crossing that was not there).
#[test]
fn tram_rails_and_stripes_of_shade_are_not_crosswalks() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/testdata/photos");
    for frame in ["0000000050", "0000000100"] {
        let scene = reconstruct(
            &root.join(format!("kitti_{frame}.png")),
            &ReconstructOptions::default(),
        )
        .unwrap();
        assert!(
            scene.meta.crosswalks.is_empty(),
            "{frame}: {:?} ({})",
            scene.meta.crosswalks,
            scene.meta.provenance.estimators["crosswalks"]
        );
    }
}

/// KITTI 100's tram runs on a bed of stones right of the kerb, which the label map calls road:
/// a lane was laid over it and vans drove on the stones beside the camera. Now the stones are
/// gravel, not road (`reconstruct::gravel`), and no car's centre within 30 m of the camera
/// comes right of the kerb, marked by eye in the photo (pixels (655, 200) to (830, 375)).
#[test]
fn cars_keep_off_the_track_bed_beside_kittis_road() {
    use streetlife::scene::geometry::world_to_pixel;
    use streetlife::simulate::ground::ground_from_scene;
    use streetlife::simulate::runner::{AgentKind, SimRunner};
    let photo = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/testdata/photos/kitti_0000000100.png");
    let scene = reconstruct(&photo, &ReconstructOptions::default()).unwrap();
    let settings = SimSettings {
        pedestrians: 0,
        cars: 4,
        car_rate: 1.0,
        ..Default::default()
    };
    let ground = ground_from_scene(&scene, &settings);
    assert!(!ground.lanes.is_empty(), "KITTI 100's road has no lanes");
    let (k, frame) = (scene.meta.intrinsics, scene.frame());
    let kerb_x = |y: f32| 655.0 + (y - 200.0) * (830.0 - 655.0) / 175.0;
    let mut runner = SimRunner::new(ground, settings, 3, 10.0);
    let (mut near, mut over) = (0, Vec::new());
    for _ in 0..600 {
        runner.step();
        for a in runner.agents() {
            if a.kind != AgentKind::Car || a.position.length() > 30.0 {
                continue;
            }
            let at = bevy::math::Vec3::new(a.position.x, 0.0, a.position.y);
            let Some(px) = world_to_pixel(&k, &frame, at) else {
                continue;
            };
            if px.y >= 200.0 && px.y < 375.0 && px.x >= 0.0 {
                near += 1;
                if px.x > kerb_x(px.y) {
                    over.push((runner.time(), px));
                }
            }
        }
    }
    assert!(near > 50, "only {near} car samples near the camera in view");
    assert!(
        over.is_empty(),
        "cars on the track bed: {:?}",
        &over[..over.len().min(5)]
    );
}

/// KITTI 100's two tram tracks beside the road (their rails marked by eye in the photo: the
/// near track's left from pixel (775, 240) to (1020, 375), its right from (865, 240) to
/// (1242, 355); the far track's from (905, 228) to (1242, 312) and from (955, 225) to
/// (1242, 275)). The CamVid model called their stones sidewalk and people walked along them;
/// the street model calls them road. Found by their rails a gauge apart over stones
/// (`reconstruct::rails`), the beds are neither walked nor driven: between either track's
/// rails no pixel is walkable, drivable or a crosswalk, and the crowd's map has no cell.
#[test]
fn the_tram_track_bed_beside_kittis_road_is_neither_walked_nor_driven() {
    use streetlife::scene::Label;
    use streetlife::scene::geometry::world_to_pixel;
    use streetlife::simulate::ground::ground_from_scene;
    let photo = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/testdata/photos/kitti_0000000100.png");
    let scene = reconstruct(&photo, &ReconstructOptions::default()).unwrap();
    let rail =
        |(x0, y0): (f32, f32), (x1, y1): (f32, f32), y: f32| x0 + (y - y0) * (x1 - x0) / (y1 - y0);
    let left = |y: f32| rail((775.0, 240.0), (1020.0, 375.0), y);
    let right = |y: f32| rail((865.0, 240.0), (1242.0, 355.0), y);
    let far_left = |y: f32| rail((905.0, 228.0), (1242.0, 312.0), y);
    let far_right = |y: f32| rail((955.0, 225.0), (1242.0, 275.0), y);
    let between = |px: Vec2| {
        (px.y >= 240.0 && px.x > left(px.y) && px.x < right(px.y))
            || (px.y >= 228.0 && px.x > far_left(px.y) && px.x < far_right(px.y))
    };
    let (mut bed, mut ground) = (0, Vec::new());
    for (x, y, l) in scene.labels.enumerate_pixels() {
        if between(Vec2::new(x as f32, y as f32)) {
            bed += 1;
            let label = Label::from_id(l[0]).unwrap_or(Label::Unknown);
            if label.is_ground() {
                ground.push((x, y, label));
            }
        }
    }
    assert!(bed > 10_000, "{bed} pixels between the rails");
    assert!(
        ground.is_empty(),
        "{} of {bed} pixels between the rails are ground, e.g. {:?}",
        ground.len(),
        &ground[..ground.len().min(5)]
    );
    let settings = SimSettings::default();
    let crowd = ground_from_scene(&scene, &settings).crowd;
    let (k, frame) = (scene.meta.intrinsics, scene.frame());
    let on_bed = (0..crowd.grid.len())
        .filter(|&c| crowd.walkable[c])
        .filter_map(|c| {
            let p = crowd.grid.center_of(c);
            world_to_pixel(&k, &frame, bevy::math::Vec3::new(p.x, 0.0, p.y))
        })
        .filter(|&px| between(px))
        .count();
    assert_eq!(on_bed, 0, "crowd cells between the rails");
}

/// KITTI 100: a road with painted lines (lane lines, arrows, a stop line) whose only
/// sidewalks, along the wall and across the road, lie beyond the crowd's reach (70-110 m
/// under the estimated camera). It is a road, not a shared street, and nobody is sent onto it:
/// no cell of the crowd's map is ground the label map calls road (a square's opening once put
/// 880 m2 of it under people's feet).
#[test]
fn kittis_marked_road_without_a_sidewalk_in_reach_sends_nobody_onto_it() {
    use streetlife::scene::bev::{BevConfig, BevGrid, DRIVABLE, WALKABLE};
    use streetlife::scene::street::StreetKind;
    use streetlife::simulate::ground::ground_from_scene;
    let photo = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/testdata/photos/kitti_0000000100.png");
    let scene = reconstruct(&photo, &ReconstructOptions::default()).unwrap();
    let why = &scene.meta.provenance.estimators["street"];
    assert_eq!(scene.meta.street, StreetKind::Road, "{why}");
    assert!(!scene.meta.lanes.is_empty(), "no lanes on the road");
    let labelled = BevGrid::from_scene(&scene, BevConfig::default());
    let crowd = ground_from_scene(&scene, &SimSettings::default()).crowd;
    let on_road: Vec<Vec2> = (0..crowd.grid.len())
        .filter(|&c| crowd.walkable[c])
        .map(|c| crowd.grid.center_of(c))
        .filter(|&p| {
            let f = labelled.flags_at(p);
            f & DRIVABLE != 0 && f & WALKABLE == 0
        })
        .collect();
    assert!(
        on_road.is_empty(),
        "{} crowd cells on the road, e.g. {:?}",
        on_road.len(),
        &on_road[..on_road.len().min(5)]
    );
}

/// The Berlin cathedral's steps are labelled pavement by the street model. Under the one
/// ground plane a person on them stood 20-40 m away, at half the size of the real people beside
/// them; over half the crowd's time in view was spent there. Found as steps (their edges
/// repeating every 20 rows, metres apart on flat ground), they are not walked: nearly all of
/// the crowd's time in view is on the square below the lowest step (row 1400 of 1536), whose
/// paving the photo's own people, standing apart, make walkable.
#[test]
fn berlins_crowd_walks_the_square_not_the_cathedral_steps() {
    use streetlife::simulate::ground::ground_from_scene;
    use streetlife::simulate::runner::SimRunner;
    let photo = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/testdata/photos/opensfm_berlin_02.jpg");
    let scene = reconstruct(&photo, &ReconstructOptions::default()).unwrap();
    let note = &scene.meta.provenance.estimators["regions"];
    assert!(note.contains("pixels of steps"), "{note}");
    // Its people stand apart on the square, not in one group crossing a road: the paving the
    // street model calls road, where they stand, is walkable (`semantics::evidence`).
    assert!(note.contains("labelled road are walkable"), "{note}");
    let settings = SimSettings {
        pedestrians: 16,
        cars: 0,
        ..Default::default()
    };
    let ground = ground_from_scene(&scene, &settings);
    assert!(ground.room >= 16, "room for {} people", ground.room);
    let lowest_step = 1390.0 * scene.height() as f32 / 1536.0;
    let mut runner = SimRunner::new(ground, settings, 5, 10.0);
    let (mut seen, mut on_steps) = (0, 0);
    pedestrians_in_view(&mut runner, &scene, 1200, |_, _, px| {
        seen += 1;
        on_steps += (px.y < lowest_step) as usize;
    });
    let share = on_steps as f32 / seen.max(1) as f32;
    eprintln!(
        "{seen} samples in view, {:.0}% above the lowest step",
        100.0 * share
    );
    assert!(seen > 1000, "{seen}");
    assert!(
        share < 0.2,
        "{:.0}% of the time in view on the steps",
        100.0 * share
    );
}

/// Streets without sidewalks (two cobbled Lund lanes and an Arezzo street, phone photos, and a
/// cobbled square; the label map calls their paving road): no painted line runs along them and no sidewalk beside
/// them, so they are shared streets. People walk on the paving, near the camera too; the one
/// car at a time goes at walking pace, gets through and never runs into anyone. The test
/// photos' roads stay roads.
#[test]
fn lanes_without_sidewalks_are_shared_streets_whose_paving_people_walk() {
    use std::collections::HashSet;
    use streetlife::scene::street::{SHARED_SPEED_LIMIT, StreetKind};
    use streetlife::simulate::CAR_LENGTH;
    use streetlife::simulate::ground::ground_from_scene;
    use streetlife::simulate::runner::{AgentKind, SimRunner};
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/testdata");
    for name in [
        "shared_streets/opensfm_lund_13.jpg",
        "shared_streets/opensfm_lund_21.jpg",
        "shared_streets/arezzo_DSCN0025.jpg",
        // A piazza of bricks whose bollard's dark foot once read as a painted line.
        "shared_streets/arezzo_DSCN0027.jpg",
        // The Dresden panorama's cobbled square read as one flat photo: its label map calls
        // it all road, and none of its walkable specks took two origins.
        "panoramas/dresden_square_1k.hdr",
    ] {
        let scene = reconstruct(&dir.join(name), &ReconstructOptions::default()).unwrap();
        let why = &scene.meta.provenance.estimators["street"];
        assert_eq!(scene.meta.street, StreetKind::Shared, "{name}: {why}");
        assert!(
            why.contains("no painted lines") && why.contains("paved"),
            "{name}: {why}"
        );
        assert!(!scene.meta.lanes.is_empty(), "{name}: no lanes");
        let settings = SimSettings {
            pedestrians: 12,
            cars: 3,
            car_rate: 1.0,
            ..Default::default()
        };
        let ground = ground_from_scene(&scene, &settings);
        assert!(ground.room >= 8, "{name}: room for {} people", ground.room);
        let lanes: Vec<_> = ground.lanes.iter().map(|l| l.path.clone()).collect();
        let mut runner = SimRunner::new(ground, settings, 5, 10.0);
        let (mut people, mut near) = (HashSet::new(), HashSet::new());
        let (mut most_cars, mut fastest, mut closest) = (0, 0.0f32, f32::INFINITY);
        let mut run_into = Vec::new();
        let dt = runner.dt();
        let (mut stood, mut longest_stand, mut driven) =
            (std::collections::HashMap::<u64, f32>::new(), 0.0f32, 0.0f32);
        for _ in 0..600 {
            runner.step();
            let agents = runner.agents();
            let cars: Vec<_> = agents.iter().filter(|a| a.kind == AgentKind::Car).collect();
            most_cars = most_cars.max(cars.len());
            for c in &cars {
                fastest = fastest.max(c.velocity.length());
                driven += c.velocity.length() * dt;
                let t = stood.entry(c.id).or_insert(0.0);
                *t = if c.velocity.length() < 0.1 {
                    *t + dt
                } else {
                    0.0
                };
                longest_stand = longest_stand.max(*t);
            }
            for p in agents.iter().filter(|a| a.kind == AgentKind::Pedestrian) {
                people.insert(p.id);
                if p.position.length() < 15.0 {
                    near.insert(p.id);
                }
                for c in &cars {
                    closest = closest.min(c.position.distance(p.position));
                    // Inside the car's footprint (4.3 x 1.8 m, along its lane) and a
                    // shoulder's width more.
                    let along = lanes[c.lane.unwrap()].at(c.s.unwrap()).1;
                    let d = p.position - c.position;
                    let (a, b) = (d.dot(along).abs(), d.perp_dot(along).abs());
                    if a < 0.5 * CAR_LENGTH + 0.25 && b < 0.9 + 0.25 {
                        run_into.push((runner.time(), a, b));
                    }
                }
            }
        }
        eprintln!(
            "{name}: {} people, {} within 15 m; at most {most_cars} cars, fastest {fastest:.2} m/s, \
             nearest a person came to a car's centre {closest:.2} m; driven {driven:.1} m, \
             longest stand {longest_stand:.1} s",
            people.len(),
            near.len()
        );
        assert!(
            people.len() >= 12,
            "{name}: {} people in a minute",
            people.len()
        );
        assert!(near.len() >= 3, "{name}: {} people within 15 m", near.len());
        assert!(most_cars <= 1, "{name}: {most_cars} cars at once");
        // Its car gets through at walking pace: people step out of its way, and it never
        // waits long behind them (measured 29-106 m in the minute, stands of 2.3 s at most
        // but Lund 13's 10.7 s behind a group).
        assert!(
            driven >= 15.0,
            "{name}: its cars drove {driven:.1} m in a minute"
        );
        assert!(
            longest_stand <= 20.0,
            "{name}: a car stood {longest_stand:.1} s in the way"
        );
        assert!(
            fastest <= SHARED_SPEED_LIMIT + 0.2,
            "{name}: a car at {fastest} m/s"
        );
        // Nobody is run into (or through).
        assert!(
            run_into.is_empty(),
            "{name}: people inside a car's footprint (time, along, across): {:?}",
            &run_into[..run_into.len().min(5)]
        );
    }
    for name in [
        "photos/kitti_0000000050.png",
        "photos/kitti_0000000100.png",
        "photos/cityscapes_mmseg_demo.png",
        "photos/monodepth2_havana_test_image.jpg",
    ] {
        let scene = reconstruct(&dir.join(name), &ReconstructOptions::default()).unwrap();
        assert_eq!(
            scene.meta.street,
            StreetKind::Road,
            "{name}: {}",
            scene.meta.provenance.estimators["street"]
        );
    }
}

/// Run `runner` `steps` steps, calling `each(time, id, pixel)` for every pedestrian whose feet
/// are in the photo's view.
fn pedestrians_in_view(
    runner: &mut streetlife::simulate::runner::SimRunner,
    scene: &streetlife::scene::Scene,
    steps: usize,
    mut each: impl FnMut(f32, u64, Vec2),
) {
    use streetlife::scene::geometry::world_to_pixel;
    use streetlife::simulate::runner::AgentKind;
    let (k, frame) = (scene.meta.intrinsics, scene.frame());
    let (w, h) = (scene.width() as f32, scene.height() as f32);
    for _ in 0..steps {
        runner.step();
        let time = runner.time();
        for a in runner.agents() {
            if a.kind != AgentKind::Pedestrian {
                continue;
            }
            let at = bevy::math::Vec3::new(a.position.x, 0.0, a.position.y);
            let Some(px) = world_to_pixel(&k, &frame, at) else {
                continue;
            };
            if px.x >= 0.0 && px.y >= 0.0 && px.x < w && px.y < h {
                each(time, a.id, px);
            }
        }
    }
}

/// The learned sun of a mirrored photo is the mirror of its sun: each crop is run both ways
/// round. SunCompass alone is not so (it leans to a sun behind on the right), and the three
/// photos whose EXIF gives the sun show it: run one way round (measured in Python), the Lund
/// lane with the sun ahead on its left read 224 degrees as taken and 19 mirrored (mirrored back
/// 341; the EXIF says 295). With both ways round it says 315 and the mirror 45 (= 360 - 315),
/// and the three photos' mean error is 44 degrees (Berlin 78, Lund 13 20, Lund 21 34), not 65.
#[test]
fn the_learned_sun_of_a_mirrored_photo_is_mirrored_and_near_the_exif_sun() {
    use streetlife::infer::manifest::{Manifest, Task};
    use streetlife::infer::sun_direction::SunDirectionEstimator;
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let entry = Manifest::builtin()
        .of_task(Task::SunDirection)
        .next()
        .unwrap()
        .clone();
    let mut model =
        SunDirectionEstimator::load(&root.join("models").join(&entry.file), &entry).unwrap();
    let off = |a: f32, b: f32| ((a - b + 180.0).rem_euclid(360.0) - 180.0).abs();
    let mut errors = Vec::new();
    for (photo, exif_sun) in [
        ("photos/opensfm_berlin_02.jpg", 116.0),
        ("shared_streets/opensfm_lund_13.jpg", 295.0),
        ("shared_streets/opensfm_lund_21.jpg", 152.0),
    ] {
        let img = image::open(root.join("../shared/testdata").join(photo))
            .unwrap()
            .to_rgb8();
        let (sun, _) = model.estimate(&img).unwrap();
        let (mirror, _) = model
            .estimate(&image::imageops::flip_horizontal(&img))
            .unwrap();
        assert!(
            off(mirror.azimuth_deg, 360.0 - sun.azimuth_deg) < 1.0,
            "{photo}: {sun:?}, mirrored {mirror:?}"
        );
        assert!((mirror.agreement - sun.agreement).abs() < 0.02, "{photo}");
        errors.push(off(sun.azimuth_deg, exif_sun));
    }
    let mean = errors.iter().sum::<f32>() / errors.len() as f32;
    assert!(
        mean < 50.0,
        "azimuth errors {errors:?} against the EXIF sun"
    );
}
