//! The ground plane from the horizon (or world up) and the camera height, or fit to the 3D
//! points of a metric depth map (RANSAC, then least squares on the inliers).

use crate::scene::{GroundPlane, Intrinsics};

/// Pitch (radians, positive looks down) of a camera whose horizon crosses the principal column
/// at image row `horizon_y`.
pub fn pitch_from_horizon(k: &Intrinsics, horizon_y: f32) -> f32 {
    ((k.cy - horizon_y) / k.fy).atan()
}

/// The plane of a camera `height` metres above level ground with its horizon at `horizon_y`.
pub fn plane_from_horizon(k: &Intrinsics, horizon_y: f32, height: f32) -> GroundPlane {
    GroundPlane::from_pose(height, pitch_from_horizon(k, horizon_y), 0.0)
}

/// The plane of a camera `height` metres above the ground whose world up, in camera
/// coordinates, is `up` (unit).
pub fn plane_from_up(up: glam::Vec3, height: f32) -> GroundPlane {
    let n = -up.normalize() / height;
    GroundPlane {
        a: n.x,
        b: n.y,
        c: n.z,
    }
}

/// The same plane for a camera `height` metres above it.
pub fn with_height(plane: &GroundPlane, height: f32) -> GroundPlane {
    plane_from_up(plane.up(), height)
}

/// A plane fit to 3D ground points.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlaneFit {
    pub plane: GroundPlane,
    /// Points within the inlier distance, and all points tried.
    pub inliers: usize,
    pub points: usize,
    /// Root-mean-square distance of the inliers to the plane, metres.
    pub rms: f32,
}

/// Least squares for n . p = 1 (the scene format's a X + b Y + c Z = 1; per pixel that is
/// a x/f + b y/f + c = 1/Z), weighted equally; `None` when the points are degenerate.
pub fn least_squares(points: &[glam::Vec3]) -> Option<GroundPlane> {
    let (mut ata, mut atb) = (glam::DMat3::ZERO, glam::DVec3::ZERO);
    for p in points {
        let p = p.as_dvec3();
        ata += glam::DMat3::from_cols(p * p.x, p * p.y, p * p.z);
        atb += p;
    }
    // Degenerate (fewer than three points, or all on one line): a tiny determinant for
    // the matrix's scale.
    let scale = (ata.x_axis.x + ata.y_axis.y + ata.z_axis.z) / 3.0;
    if points.len() < 3 || ata.determinant().abs() < 1e-9 * scale.powi(3) {
        return None;
    }
    let n = (ata.inverse() * atb).as_vec3();
    n.is_finite().then_some(GroundPlane {
        a: n.x,
        b: n.y,
        c: n.z,
    })
}

/// Distance of a point to the plane, metres.
fn distance(plane: &GroundPlane, p: glam::Vec3) -> f32 {
    let n = plane.normal();
    (n.dot(p) - 1.0).abs() / n.length()
}

/// Fit the ground to 3D points (camera coordinates) robustly: RANSAC over triples whose normal
/// lies within `max_tilt_deg` of `up_prior` (so that a facade never wins), inliers within
/// `threshold` metres, then least squares on the best hypothesis' inliers.
pub fn fit_plane(
    points: &[glam::Vec3],
    up_prior: glam::Vec3,
    max_tilt_deg: f32,
    threshold: f32,
    iterations: usize,
) -> Option<PlaneFit> {
    use rand::{Rng, SeedableRng};
    if points.len() < 3 {
        return None;
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let cos_max = max_tilt_deg.to_radians().cos();
    // Score on a subsample: the count, not the exact set, decides the winner.
    let step = (points.len() / 4000).max(1);
    let sample: Vec<glam::Vec3> = points.iter().step_by(step).copied().collect();
    let mut best: Option<(usize, GroundPlane)> = None;
    for _ in 0..iterations {
        let tri: [glam::Vec3; 3] =
            std::array::from_fn(|_| sample[rng.random_range(0..sample.len())]);
        let n = (tri[1] - tri[0]).cross(tri[2] - tri[0]);
        if n.length_squared() < 1e-8 {
            continue;
        }
        let n = n.normalize();
        let d = n.dot(tri[0]);
        if d.abs() < 1e-3 {
            continue; // through the camera
        }
        // The plane n . p = d as a . p = 1; its up must be near the prior.
        let plane_n = n / d;
        let plane = GroundPlane {
            a: plane_n.x,
            b: plane_n.y,
            c: plane_n.z,
        };
        if plane.up().dot(up_prior.normalize()) < cos_max {
            continue;
        }
        let count = sample
            .iter()
            .filter(|&&p| distance(&plane, p) < threshold)
            .count();
        if best.is_none_or(|(c, _)| count > c) {
            best = Some((count, plane));
        }
    }
    let (_, hypothesis) = best?;
    let inliers: Vec<glam::Vec3> = points
        .iter()
        .copied()
        .filter(|&p| distance(&hypothesis, p) < threshold)
        .collect();
    let plane = least_squares(&inliers).unwrap_or(hypothesis);
    let rms = (inliers
        .iter()
        .map(|&p| distance(&plane, p).powi(2))
        .sum::<f32>()
        / inliers.len().max(1) as f32)
        .sqrt();
    Some(PlaneFit {
        plane,
        inliers: inliers.len(),
        points: points.len(),
        rms,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ransac_finds_the_ground_among_walls_and_cars() {
        use rand::{Rng, SeedableRng};
        let truth = GroundPlane::from_pose(1.65, 0.03, -0.01);
        let k = Intrinsics::centred(400, 300, 300.0);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut pts = Vec::new();
        // Ground pixels with 2 cm of noise along the ray, and 40% outliers nearer the camera
        // (cars, walls: in front of the ground).
        for _ in 0..3000 {
            let px = glam::Vec2::new(rng.random_range(0.0..400.0), rng.random_range(170.0..300.0));
            let Some(p) = truth.intersect(&k, px) else {
                continue;
            };
            let noise = 1.0 + rng.random_range(-0.02..0.02) / p.length();
            pts.push(if rng.random_bool(0.4) {
                p * rng.random_range(0.3..0.8)
            } else {
                p * noise
            });
        }
        let fit = fit_plane(&pts, truth.up(), 25.0, 0.1, 300).unwrap();
        assert!((fit.plane.camera_height() - 1.65).abs() < 0.02, "{fit:?}");
        assert!(fit.plane.up().angle_between(truth.up()).to_degrees() < 0.3);
        assert!(fit.rms < 0.03 && fit.inliers > 1500, "{fit:?}");
        // A prior 60 degrees off with a 25-degree limit admits no ground hypothesis.
        let off = glam::Quat::from_rotation_z(60f32.to_radians()) * truth.up();
        assert!(
            fit_plane(&pts, off, 25.0, 0.1, 300).is_none_or(|f| f
                .plane
                .up()
                .angle_between(truth.up())
                > 0.3)
        );
    }

    #[test]
    fn least_squares_is_exact_on_exact_points() {
        let truth = GroundPlane::from_pose(2.0, 0.1, 0.05);
        let k = Intrinsics::centred(100, 100, 80.0);
        let pts: Vec<glam::Vec3> = (0..50)
            .filter_map(|i| {
                truth.intersect(
                    &k,
                    glam::Vec2::new(((i * 7) % 100) as f32, 60.0 + ((i * 3) % 40) as f32),
                )
            })
            .collect();
        let p = least_squares(&pts).unwrap();
        assert!((p.normal() - truth.normal()).length() < 1e-4);
        assert!(
            least_squares(&pts[..2]).is_none(),
            "two points fix no plane"
        );
    }

    #[test]
    fn the_plane_reproduces_its_horizon() {
        let k = Intrinsics::centred(1200, 800, 1000.0);
        for hy in [150.0, 399.5, 620.0] {
            let p = plane_from_horizon(&k, hy, 1.6);
            assert!((p.horizon_row(&k, 600.0).unwrap() - hy).abs() < 0.05);
            assert!((p.camera_height() - 1.6).abs() < 1e-5);
        }
    }
}
