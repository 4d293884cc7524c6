//! The viewpoint from people and cars standing on the ground (Hoiem, Efros and Hebert 2006,
//! "Putting Objects in Perspective"): for an object of real height H whose box runs from row
//! v_t (top) to v_b (its foot), with the horizon at row v_0 in that column, the camera is
//! y_c = H (v_b - v_0) / (v_b - v_t) above the ground.
//!
//! One object alone is no measure: a horizon 13 px off (a street's vanishing point on a bend,
//! a focal length guessed) halves the height it gives for a car 40 px tall. So, as in the
//! paper, the camera height and the horizon are estimated together, with priors on both: the
//! height a street camera is held or mounted at, the horizon within its source's error, the
//! classes' heights. Objects at different distances pin the horizon; one far object moves the
//! estimate only part of the way from the prior. Each object's term is a Student-t mixed with
//! a uniform outlier (share [`OUTLIER_SHARE`]), so a person sitting, cut off by a hedge or
//! standing on steps costs at most a fixed amount and does not drag the rest: with a Student-t
//! alone, two people on Berlin's raised terrace, their feet just below the horizon, pulled it
//! 83 px up and the camera to 2.1 m against five people on the square who agree on 1.6. Boxes
//! cut by the image's edges, or whose foot is not below the horizon, say nothing.

use super::far_ground::FarGround;
use crate::infer::detector::{Class, Detection};
use crate::scene::{GroundPlane, Intrinsics};

/// Heights of the object classes, metres, and their spread (of the logarithm): Hoiem et al.'s
/// people 1.70 +- 0.09 m; cars from hatchbacks to vans, 1.50 +- 0.2 m.
pub const PERSON_HEIGHT: f32 = 1.7;
pub const CAR_HEIGHT: f32 = 1.5;
const PERSON_LN_SIGMA: f32 = 0.06;
const CAR_LN_SIGMA: f32 = 0.13;
/// Prior on the camera height: street cameras are held or mounted at 1.2-2.2 m (dash cams,
/// hand-held phones, mapping rigs): the default height +- 25%.
pub const PRIOR_HEIGHT: f32 = crate::reconstruct::DEFAULT_CAMERA_HEIGHT;
const PRIOR_LN_SIGMA: f32 = 0.25;
/// A detector's box edge: 5% of the box's height plus 1.5 px, one sigma.
const BOX_REL_SIGMA: f32 = 0.05;
const BOX_PX_SIGMA: f32 = 1.5;
/// The Student-t's degrees of freedom for each object's term.
const NU: f32 = 4.0;
/// The t density's normalisation for `NU` = 4: Gamma(5/2) / (sqrt(4 pi) Gamma(2)).
const T_NORM: f32 = 0.375;
/// Share of objects that are not standing on the ground at their class's height (sitting,
/// raised, a child, a box that is not a whole object), spread evenly over the heights searched.
pub const OUTLIER_SHARE: f32 = 0.2;
/// Share of photos whose lines give a horizon that is wrong outright, spread evenly over a span
/// of twice the image's height.
pub const LINES_OUTLIER_SHARE: f32 = 0.1;

/// One upright object's measurement.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Standing {
    pub class: Class,
    /// Rows of the box's top and foot, and of the horizon above the foot.
    pub top: f32,
    pub foot: f32,
    pub horizon: f32,
}

impl Standing {
    /// The camera height this object alone gives under the horizon it was measured against.
    pub fn height_alone(&self) -> f32 {
        class_height(self.class).0 * (self.foot - self.horizon) / (self.foot - self.top)
    }
}

fn class_height(class: Class) -> (f32, f32) {
    match class {
        Class::Person => (PERSON_HEIGHT, PERSON_LN_SIGMA),
        _ => (CAR_HEIGHT, CAR_LN_SIGMA),
    }
}

/// The people and cars in `detections` that can measure the camera (whole boxes, their foot
/// below the horizon of `plane`, whose height does not matter).
pub fn standing(
    detections: &[Detection],
    k: &Intrinsics,
    plane: &GroundPlane,
    size: (u32, u32),
) -> Vec<Standing> {
    let (w, h) = (size.0 as f32, size.1 as f32);
    detections
        .iter()
        .filter(|d| matches!(d.class, Class::Person | Class::Car))
        .filter(|d| !(d.min.x <= 1.0 || d.min.y <= 1.0 || d.max.x >= w - 2.0 || d.max.y >= h - 2.0))
        .filter_map(|d| {
            let horizon = plane.horizon_row(k, d.foot().x)?;
            let (foot, top) = (d.max.y, d.min.y);
            (foot > horizon + 2.0 && foot - top >= 8.0).then_some(Standing {
                class: d.class,
                top,
                foot,
                horizon,
            })
        })
        .collect()
}

/// The camera height and horizon that the objects and the priors make most likely.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Viewpoint {
    pub height: f32,
    /// How far the horizon moved down (px; negative: up) from the one it was given.
    pub horizon_shift: f32,
    pub people: usize,
    pub cars: usize,
    /// Rows between the horizon found and the label map's farthest ground, where it counted.
    pub far_ground: Option<f32>,
}

/// The most likely viewpoint (a search over a grid of heights and horizon shifts), or `None`
/// with neither objects nor far ground. `horizon_sigma` is the given horizon's error, one sigma,
/// in px; 0 keeps it. `far`: the label map's farthest ground, which moves the horizon only
/// (without an object of known size it cannot tell a high camera from a far street: the height
/// stays at its prior).
pub fn viewpoint(
    objects: &[Standing],
    far: Option<&FarGround>,
    horizon_sigma: f32,
) -> Option<Viewpoint> {
    if objects.is_empty() && (far.is_none() || horizon_sigma <= 0.0) {
        return None;
    }
    let terms: Vec<(f32, f32, f32)> = objects
        .iter()
        .map(|o| {
            let (tall, ln_sigma) = class_height(o.class);
            let size = o.foot - o.top;
            let edge = BOX_REL_SIGMA + BOX_PX_SIGMA / size;
            // ln y = ln H + ln(v_b - v_0) - ln(v_b - v_t): both box edges enter the last term.
            let sigma = (ln_sigma * ln_sigma + 2.0 * edge * edge).sqrt();
            (tall.ln() - size.ln(), sigma, o.foot - o.horizon)
        })
        .collect();
    // Within 3 sigmas of the horizon given; where the label map's ground says where it is,
    // also wherever that puts the farthest ground 10 m to beyond 1 km away, or just under it.
    let (from, to) = match far {
        Some(f) => (
            (-5.0 * horizon_sigma).min(f.below - f.fy * PRIOR_HEIGHT / 10.0),
            (5.0 * horizon_sigma).max(f.below + 3.0 * f.above_sigma),
        ),
        None => (-3.0 * horizon_sigma, 3.0 * horizon_sigma),
    };
    let step = (horizon_sigma / 20.0).max((to - from) / 800.0);
    let shifts: Vec<f32> = if horizon_sigma > 0.0 {
        (0..=((to - from) / step) as usize)
            .map(|i| from + i as f32 * step)
            .chain([0.0])
            .collect()
    } else {
        vec![0.0]
    };
    // The lines' horizon is sometimes wrong outright (a staircase's edges taken for the
    // street's): where the ground can overrule it, its term has a tail, as the objects' do.
    let line_outlier = far.map_or(0.0, |f| LINES_OUTLIER_SHARE / (2.0 * f.rows));
    let line_norm = 1.0 / (horizon_sigma * (std::f32::consts::TAU).sqrt());
    let (lo, hi, steps) = if objects.is_empty() {
        (PRIOR_HEIGHT.ln(), PRIOR_HEIGHT.ln(), 0)
    } else {
        (0.4f32.ln(), 8.0f32.ln(), 750)
    };
    let outlier = OUTLIER_SHARE / (hi - lo).max(1e-3);
    let mut best = (f32::INFINITY, PRIOR_HEIGHT.ln(), 0.0);
    let mut centres = vec![0.0; terms.len()];
    for &shift in &shifts {
        let shift_cost = match (horizon_sigma > 0.0, line_outlier > 0.0) {
            (false, _) => 0.0,
            (true, false) => 0.5 * (shift / horizon_sigma).powi(2),
            // Relative to the Gaussian's peak, so that a shift of 0 costs as it did.
            (true, true) => {
                let density = (1.0 - LINES_OUTLIER_SHARE)
                    * line_norm
                    * (-0.5 * (shift / horizon_sigma).powi(2)).exp()
                    + line_outlier;
                ((1.0 - LINES_OUTLIER_SHARE) * line_norm + line_outlier).ln() - density.ln()
            }
        };
        // Each object's ln y at this horizon; a foot at or above it cannot stand on the
        // ground, and its term is left in the tail.
        for (c, &(ln_ratio, _, below)) in centres.iter_mut().zip(&terms) {
            *c = ln_ratio + (below - shift).max(0.5).ln();
        }
        for i in 0..=steps {
            let ln_y = lo + (hi - lo) * i as f32 / steps.max(1) as f32;
            let mut c = shift_cost + 0.5 * ((ln_y - PRIOR_HEIGHT.ln()) / PRIOR_LN_SIGMA).powi(2);
            if let Some(far) = far {
                c += far.cost(shift, ln_y);
            }
            for (&centre, &(_, sigma, _)) in centres.iter().zip(&terms) {
                let z = (ln_y - centre) / sigma;
                let t = T_NORM / sigma * (-0.5 * (NU + 1.0) * (z * z / NU).ln_1p()).exp();
                c -= ((1.0 - OUTLIER_SHARE) * t + outlier).ln();
            }
            if c < best.0 {
                best = (c, ln_y, shift);
            }
        }
    }
    let people = objects.iter().filter(|o| o.class == Class::Person).count();
    Some(Viewpoint {
        height: best.1.exp(),
        horizon_shift: best.2,
        people,
        cars: objects.len() - people,
        far_ground: far.map(|f| f.below - best.2),
    })
}

/// The ground `plane` with its horizon `shift` px lower at the principal point (a turn about
/// the camera's X axis); its height is kept.
pub fn shift_horizon(plane: &GroundPlane, k: &Intrinsics, shift: f32) -> GroundPlane {
    let Some(v0) = plane.horizon_row(k, k.cx) else {
        return *plane;
    };
    let turn = ((k.cy - v0 - shift) / k.fy).atan() - ((k.cy - v0) / k.fy).atan();
    crate::reconstruct::plane::plane_from_up(
        glam::Mat3::from_rotation_x(turn) * plane.up(),
        plane.camera_height(),
    )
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

    /// The plane the estimator is given: level (its horizon at the image centre), or its
    /// horizon `tilt` px lower.
    fn given(tilt: f32, k: &Intrinsics) -> GroundPlane {
        shift_horizon(&GroundPlane::from_pose(1.0, 0.0, 0.0), k, tilt)
    }

    #[test]
    fn people_and_cars_of_average_height_give_the_camera_height() {
        let k = Intrinsics::centred(1280, 720, 1000.0);
        let dets = vec![
            boxed(&k, 2.3, -2.0, 12.0, 1.7, Class::Person),
            boxed(&k, 2.3, 1.5, 20.0, 1.7, Class::Person),
            boxed(&k, 2.3, 4.0, 15.0, 1.5, Class::Car),
            // A person cut by the image's bottom edge says nothing.
            boxed(&k, 2.3, 0.0, 2.0, 1.7, Class::Person),
            // Bicycles are not used.
            boxed(&k, 2.3, 0.0, 9.0, 1.0, Class::Bicycle),
        ];
        let objects = standing(&dets, &k, &given(0.0, &k), (1280, 720));
        let e = viewpoint(&objects, None, 0.0).unwrap();
        assert_eq!((e.people, e.cars), (2, 1));
        // Three objects that agree outweigh the prior (1.6 m), nearly all the way.
        assert!((e.height - 2.3).abs() < 0.1, "{e:?}");
        assert_eq!(e.horizon_shift, 0.0);
    }

    #[test]
    fn one_far_car_under_a_horizon_that_is_off_moves_the_height_only_part_way() {
        // As on KITTI 0000000050: one car 36 px tall, 30 m ahead of a camera 1.65 m up, and a
        // horizon from the street's lines 20 px too low. Alone the car says 0.8 m.
        let k = Intrinsics::centred(1242, 375, 720.0);
        let dets = vec![boxed(&k, 1.65, -4.0, 30.0, 1.5, Class::Car)];
        let objects = standing(&dets, &k, &given(20.0, &k), (1242, 375));
        let alone = objects[0].height_alone();
        assert!((0.7..0.9).contains(&alone), "{alone}");
        let e = viewpoint(&objects, None, 0.04 * 375.0).unwrap();
        assert!((1.3..1.7).contains(&e.height), "{e:?}");
        // The horizon moves toward the truth (20 px up), not past it.
        assert!((-20.0..-5.0).contains(&e.horizon_shift), "{e:?}");
    }

    #[test]
    fn objects_near_and_far_find_the_horizon_and_the_height() {
        // People from 6 to 30 m of a camera 1.4 m up; the given horizon is 20 px too high.
        let k = Intrinsics::centred(1280, 720, 1000.0);
        let dets: Vec<Detection> = [
            (-2.0, 6.0),
            (1.0, 9.0),
            (3.0, 14.0),
            (-3.0, 21.0),
            (2.0, 30.0),
        ]
        .iter()
        .map(|&(x, z)| boxed(&k, 1.4, x, z, 1.7, Class::Person))
        .collect();
        let objects = standing(&dets, &k, &given(-20.0, &k), (1280, 720));
        let e = viewpoint(&objects, None, 0.04 * 720.0).unwrap();
        assert!((e.horizon_shift - 20.0).abs() < 3.0, "{e:?}");
        assert!((e.height - 1.4).abs() < 0.1, "{e:?}");
    }

    #[test]
    fn a_person_sitting_among_standing_ones_does_not_drag_the_estimate() {
        let k = Intrinsics::centred(1280, 720, 1000.0);
        let mut dets: Vec<Detection> = [(-2.0, 8.0), (1.0, 11.0), (3.0, 15.0), (-3.0, 19.0)]
            .iter()
            .map(|&(x, z)| boxed(&k, 1.8, x, z, 1.7, Class::Person))
            .collect();
        // Seated: a box 0.9 m tall, which alone says 3.4 m.
        dets.push(boxed(&k, 1.8, 0.0, 10.0, 0.9, Class::Person));
        let objects = standing(&dets, &k, &given(0.0, &k), (1280, 720));
        let e = viewpoint(&objects, None, 0.0).unwrap();
        assert!((e.height - 1.8).abs() < 0.12, "{e:?}");
    }

    #[test]
    fn people_on_a_raised_terrace_near_the_horizon_do_not_move_it() {
        // As on the Berlin photo: five people on the square 11-16 m from a camera 1.6 m up,
        // and two on a terrace 1.1 m higher, 21 m off, whose feet are just below the horizon
        // (alone they say 0.5 m). The horizon is known to a degree (the phone's accelerometer).
        let k = Intrinsics::centred(2048, 1536, 2070.0);
        let mut dets: Vec<Detection> = [(-3.0, 11.0), (-1.0, 12.5), (2.0, 13.0), (4.0, 14.0)]
            .iter()
            .chain(&[(5.0, 16.0)])
            .map(|&(x, z)| boxed(&k, 1.6, x, z, 1.7, Class::Person))
            .collect();
        for x in [-8.0, -6.0] {
            dets.push(boxed(&k, 1.6 - 1.1, x, 21.0, 1.7, Class::Person));
        }
        let objects = standing(&dets, &k, &given(0.0, &k), (2048, 1536));
        assert_eq!(objects.len(), 7);
        let sigma = 2070.0 * 1f32.to_radians().tan();
        let e = viewpoint(&objects, None, sigma).unwrap();
        assert!((e.height - 1.6).abs() < 0.1, "{e:?}");
        assert!(e.horizon_shift.abs() < 0.5 * sigma, "{e:?}");
    }

    #[test]
    fn a_moved_horizon_is_where_it_was_asked() {
        let k = Intrinsics::centred(1000, 600, 800.0);
        let plane = GroundPlane::from_pose(1.6, 0.05, 0.0);
        let before = plane.horizon_row(&k, k.cx).unwrap();
        let moved = shift_horizon(&plane, &k, -25.0);
        let after = moved.horizon_row(&k, k.cx).unwrap();
        assert!((after - (before - 25.0)).abs() < 0.01, "{before} {after}");
        assert!((moved.camera_height() - 1.6).abs() < 1e-4);
    }

    #[test]
    fn the_farthest_ground_lifts_a_horizon_it_lies_above() {
        // As on Cityscapes at 512x256: a level camera assumed puts the horizon 18 px below where
        // the label map's road ends. No people or cars: the horizon moves up until that road is
        // within a street's reach (2 px under it at 1.6 m), the height stays at its prior.
        let k = Intrinsics::centred(512, 256, 565.0);
        let far = FarGround::new(-18.0, 565.0, 256.0);
        let e = viewpoint(&[], Some(&far), 0.08 * 256.0).unwrap();
        assert!((-26.0..-19.0).contains(&e.horizon_shift), "{e:?}");
        assert_eq!(e.height, PRIOR_HEIGHT);
        // Ground well under the horizon (a short street, a car ahead) does not move it.
        let short = FarGround::new(40.0, k.fy, 256.0);
        let s = viewpoint(&[], Some(&short), 0.08 * 256.0).unwrap();
        assert_eq!(s.horizon_shift, 0.0, "{s:?}");
        // A horizon given (sigma 0) stays where it is.
        assert!(viewpoint(&[], Some(&far), 0.0).is_none());
    }

    #[test]
    fn nothing_usable_no_estimate() {
        assert!(viewpoint(&[], None, 0.04 * 480.0).is_none());
    }
}
