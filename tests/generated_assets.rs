//! The committed GLB files in assets/ are exactly what the generators produce, and both are
//! valid glTF with the skin and clips the renderer expects.

use std::path::Path;

use streetlife::agents::{AgentAsset, AgentKind, car_model, pedestrian_model};

#[test]
fn committed_models_match_their_generators() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets");
    for (name, bytes) in [
        ("pedestrian.glb", pedestrian_model::generate()),
        ("car.glb", car_model::generate()),
    ] {
        let on_disk = std::fs::read(dir.join(name)).unwrap();
        assert!(
            on_disk == bytes,
            "assets/{name} is stale: run `streetlife assets -o assets`"
        );
    }
}

#[test]
fn generated_models_parse_with_skin_and_clips() {
    let ped = gltf::Gltf::from_slice(&pedestrian_model::generate()).unwrap();
    assert_eq!(ped.skins().count(), 1);
    assert_eq!(ped.skins().next().unwrap().joints().count(), 12);
    assert_eq!(ped.animations().next().unwrap().name(), Some("Walk"));
    let car = gltf::Gltf::from_slice(&car_model::generate()).unwrap();
    assert_eq!(car.animations().next().unwrap().channels().count(), 4);
    // Both inspect cleanly as agents of their kind.
    AgentAsset::from_bytes(
        "p.glb",
        pedestrian_model::generate(),
        None,
        AgentKind::Pedestrian,
        None,
    )
    .unwrap();
    AgentAsset::from_bytes("c.glb", car_model::generate(), None, AgentKind::Car, None).unwrap();
}
