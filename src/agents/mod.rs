//! Agent models: the generated built-in pedestrian and car, and the inspection of any glTF given
//! instead.

pub mod asset;
pub mod car_model;
pub mod glb;
pub mod pedestrian_model;
pub mod people;
pub mod validate;

pub use asset::{AgentAsset, AgentKind};

/// Distance a walker covers in one walk cycle (two steps), as a fraction of its height.
pub const CYCLE_DISTANCE_PER_HEIGHT: f32 = 0.83;

/// The built-in pedestrian, inspected.
pub fn builtin_pedestrian() -> AgentAsset {
    AgentAsset::from_bytes(
        "pedestrian.glb",
        pedestrian_model::generate(),
        None,
        AgentKind::Pedestrian,
        None,
    )
    .expect("the generated pedestrian is valid")
}

/// The built-in people (see [`people`]), inspected.
pub fn builtin_people() -> Vec<AgentAsset> {
    people::BUILTIN
        .iter()
        .map(|(name, bytes)| {
            AgentAsset::from_bytes(
                &format!("{name}.glb"),
                bytes.to_vec(),
                None,
                AgentKind::Pedestrian,
                None,
            )
            .expect("the committed people are valid")
        })
        .collect()
}

/// The built-in cars (see [`car_model::SHAPES`]), inspected.
pub fn builtin_cars() -> Vec<AgentAsset> {
    car_model::SHAPES
        .iter()
        .map(|shape| {
            AgentAsset::from_bytes(
                &format!("{}.glb", shape.name),
                car_model::build(shape),
                None,
                AgentKind::Car,
                None,
            )
            .expect("the generated cars are valid")
        })
        .collect()
}

/// The first built-in car, inspected.
pub fn builtin_car() -> AgentAsset {
    builtin_cars().swap_remove(0)
}
