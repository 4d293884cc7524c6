//! Camera height from people and cars standing on the ground (Hoiem, Efros and Hebert 2006):
//! for an object of real height H whose box runs from row v_t (top) to v_b (its foot), with the
//! horizon at row v_0 in that column, the camera is y_c = H (v_b - v_0) / (v_b - v_t) above the
//! ground. Priors: people 1.7 m, cars 1.5 m. Boxes cut by the image's edges, or whose foot is
//! not below the horizon, say nothing. The median over all boxes is the estimate.

use crate::infer::detector::{Class, Detection};
use crate::scene::{GroundPlane, Intrinsics};

/// Heights of the object classes, metres.
pub const PERSON_HEIGHT: f32 = 1.7;
pub const CAR_HEIGHT: f32 = 1.5;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HeightEstimate {
    pub height: f32,
    pub people: usize,
    pub cars: usize,
}

/// `plane` gives the horizon (its height does not matter).
pub fn camera_height(
    detections: &[Detection],
    k: &Intrinsics,
    plane: &GroundPlane,
    size: (u32, u32),
) -> Option<HeightEstimate> {
    let (w, h) = (size.0 as f32, size.1 as f32);
    let mut estimates = Vec::new();
    let (mut people, mut cars) = (0, 0);
    for d in detections {
        let prior = match d.class {
            Class::Person => PERSON_HEIGHT,
            Class::Car => CAR_HEIGHT,
            _ => continue,
        };
        let cut = d.min.x <= 1.0 || d.min.y <= 1.0 || d.max.x >= w - 2.0 || d.max.y >= h - 2.0;
        let foot = d.foot();
        let Some(v0) = plane.horizon_row(k, foot.x) else {
            continue;
        };
        let (vb, vt) = (d.max.y, d.min.y);
        if cut || vb <= v0 + 2.0 || vb - vt < 8.0 {
            continue;
        }
        let y = prior * (vb - v0) / (vb - vt);
        if (0.3..=30.0).contains(&y) {
            estimates.push(y);
            if d.class == Class::Person {
                people += 1;
            } else {
                cars += 1;
            }
        }
    }
    if estimates.is_empty() {
        return None;
    }
    estimates.sort_by(f32::total_cmp);
    Some(HeightEstimate {
        height: estimates[estimates.len() / 2],
        people,
        cars,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{Vec2, Vec3};

    /// The box of an upright object of height `tall` standing at (x, z) in front of a level
    /// camera `cam_h` above the ground.
    fn boxed(k: &Intrinsics, cam_h: f32, x: f32, z: f32, tall: f32, class: Class) -> Detection {
        // Camera coordinates: Y down, the ground at Y = cam_h.
        let foot = k.project(Vec3::new(x, cam_h, z)).unwrap();
        let head = k.project(Vec3::new(x, cam_h - tall, z)).unwrap();
        Detection {
            class,
            score: 0.9,
            min: Vec2::new(foot.x - 10.0, head.y),
            max: Vec2::new(foot.x + 10.0, foot.y),
        }
    }

    #[test]
    fn people_and_cars_of_average_height_give_the_camera_height() {
        let k = Intrinsics::centred(1280, 720, 1000.0);
        let plane = GroundPlane::from_pose(1.0, 0.0, 0.0);
        let dets = vec![
            boxed(&k, 2.3, -2.0, 12.0, 1.7, Class::Person),
            boxed(&k, 2.3, 1.5, 20.0, 1.7, Class::Person),
            boxed(&k, 2.3, 4.0, 15.0, 1.5, Class::Car),
            // A person cut by the image's bottom edge says nothing.
            boxed(&k, 2.3, 0.0, 2.0, 1.7, Class::Person),
            // Bicycles are not used.
            boxed(&k, 2.3, 0.0, 9.0, 1.0, Class::Bicycle),
        ];
        let e = camera_height(&dets, &k, &plane, (1280, 720)).unwrap();
        assert!((e.height - 2.3).abs() < 0.01, "{e:?}");
        assert_eq!((e.people, e.cars), (2, 1));
    }

    #[test]
    fn nothing_usable_no_estimate() {
        let k = Intrinsics::centred(640, 480, 500.0);
        let plane = GroundPlane::from_pose(1.0, 0.0, 0.0);
        assert!(camera_height(&[], &k, &plane, (640, 480)).is_none());
    }
}
