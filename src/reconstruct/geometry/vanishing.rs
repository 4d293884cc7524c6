//! Vanishing points by RANSAC, and the camera's pitch and roll from them.
//!
//! Work in the camera's own directions: a segment and the camera centre span its
//! interpretation plane, with unit normal n = K^-1 a x K^-1 b; lines of one 3D direction v have
//! n . v = 0. RANSAC draws pairs of segments (v = n1 x n2), scores a candidate by the length of
//! the segments within `tolerance` of it, and the winner is refined by least squares (the
//! eigenvector of the smallest eigenvalue of sum w n n^T over its inliers).
//!
//! World up is the vertical vanishing direction (facades, poles, trunks) turned toward the top
//! of the image; without enough vertical lines, the street's own vanishing point lies on the
//! horizon and, taking the roll as zero, gives the pitch. Without either, there is no estimate.

use glam::{DVec3, Vec3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::reconstruct::segments::Segment;
use crate::scene::Intrinsics;

/// A vanishing direction (unit, camera coordinates, sign arbitrary) and its support.
#[derive(Clone, Debug, PartialEq)]
pub struct VanishingPoint {
    pub direction: Vec3,
    /// Indices of the segments that meet there.
    pub inliers: Vec<usize>,
    /// Their total length, pixels.
    pub support: f32,
    /// The direction's covariance (radians squared) in the plane of `tangent`, from the
    /// inliers' scatter about it (weighted least squares, each segment's error variance
    /// inversely proportional to its length).
    pub covariance: [[f32; 2]; 2],
    pub tangent: [Vec3; 2],
}

impl VanishingPoint {
    /// The direction's error, one sigma in radians, as it turns toward `axis`.
    pub fn sigma_toward(&self, axis: Vec3) -> f32 {
        let t = axis - self.direction * axis.dot(self.direction);
        let Some(t) = t.try_normalize() else {
            return 0.0;
        };
        let a = [t.dot(self.tangent[0]), t.dot(self.tangent[1])];
        let c = &self.covariance;
        (a[0] * a[0] * c[0][0] + 2.0 * a[0] * a[1] * c[0][1] + a[1] * a[1] * c[1][1])
            .max(0.0)
            .sqrt()
    }
}

/// The covariance of a direction `v` fit to interpretation-plane normals `planes` (normal,
/// weight): residual n . v, perturbation along two tangents `t`, so that the residuals change by
/// n . t; the residual variance per unit weight is their weighted mean square over n - 2.
fn direction_covariance(planes: &[(DVec3, f64)], v: DVec3) -> ([[f32; 2]; 2], [Vec3; 2]) {
    let t0 = v.any_orthonormal_vector();
    let t1 = v.cross(t0);
    let (mut a, mut rss) = ([[0.0f64; 2]; 2], 0.0);
    for (n, w) in planes {
        let d = [n.dot(t0), n.dot(t1)];
        for r in 0..2 {
            for c in 0..2 {
                a[r][c] += w * d[r] * d[c];
            }
        }
        rss += w * n.dot(v).powi(2);
    }
    let scale = rss / (planes.len() as f64 - 2.0).max(1.0);
    let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
    let cov = if det > 1e-18 {
        [
            [a[1][1] / det * scale, -a[0][1] / det * scale],
            [-a[1][0] / det * scale, a[0][0] / det * scale],
        ]
    } else {
        [[1.0, 0.0], [0.0, 1.0]]
    };
    (
        cov.map(|row| row.map(|e| e as f32)),
        [t0.as_vec3(), t1.as_vec3()],
    )
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VanishingParams {
    pub iterations: usize,
    pub tolerance_deg: f32,
    /// Segments within this angle of the image's vertical are candidates for the vertical
    /// vanishing point.
    pub vertical_within_deg: f32,
    /// Least inliers and support (pixels) for a vanishing point to count.
    pub min_inliers: usize,
    pub min_support: f32,
}

impl Default for VanishingParams {
    fn default() -> Self {
        Self {
            iterations: 600,
            tolerance_deg: 1.0,
            vertical_within_deg: 25.0,
            min_inliers: 6,
            min_support: 200.0,
        }
    }
}

/// How the camera's up was found.
#[derive(Clone, Debug, PartialEq)]
pub enum UpSource {
    /// From the vertical vanishing point.
    Vertical(VanishingPoint),
    /// From a horizontal one, with zero roll.
    Horizon(VanishingPoint),
    /// From the phone's accelerometer; the photo's own estimate, if any, as pitch and roll.
    Accelerometer { vanishing: Option<(f32, f32)> },
}

/// World up in camera coordinates (unit, toward the image's top) and how it was found.
#[derive(Clone, Debug, PartialEq)]
pub struct CameraUp {
    pub up: Vec3,
    pub source: UpSource,
}

impl CameraUp {
    /// Pitch (positive looks down) and roll (positive: world up tilts toward the image's
    /// right), degrees, as [`crate::scene::GroundPlane::from_pose`] takes them.
    pub fn pitch_roll_deg(&self) -> (f32, f32) {
        let u = self.up;
        let roll = u.x.atan2(-u.y);
        let pitch = (-u.z).asin();
        (pitch.to_degrees(), roll.to_degrees())
    }

    /// The pitch's error, one sigma in radians, from the lines' scatter (`None` from the
    /// accelerometer, whose error is its own).
    pub fn pitch_sigma(&self) -> Option<f32> {
        match &self.source {
            // Pitch turns up toward the optical axis (the vertical point), the street's point
            // up and down (its elevation).
            UpSource::Vertical(vp) => Some(vp.sigma_toward(Vec3::Z)),
            UpSource::Horizon(vp) => Some(vp.sigma_toward(Vec3::Y)),
            UpSource::Accelerometer { .. } => None,
        }
    }

    pub fn describe(&self) -> String {
        let (pitch, roll) = self.pitch_roll_deg();
        match &self.source {
            UpSource::Vertical(vp) => format!(
                "vanishing points: vertical, {} segments ({:.0} px); pitch {pitch:.1} deg (+- {:.1} from their scatter), roll {roll:.1} deg",
                vp.inliers.len(),
                vp.support,
                vp.sigma_toward(Vec3::Z).to_degrees()
            ),
            UpSource::Horizon(vp) => format!(
                "vanishing points: the street's, {} segments ({:.0} px), roll taken as 0; pitch {pitch:.1} deg (+- {:.1} from their scatter)",
                vp.inliers.len(),
                vp.support,
                vp.sigma_toward(Vec3::Y).to_degrees()
            ),
            UpSource::Accelerometer { vanishing } => format!(
                "the phone's accelerometer (EXIF): pitch {pitch:.1} deg, roll {roll:.1} deg{}",
                vanishing.map_or(String::new(), |(p, r)| format!(
                    " (the vanishing points said {p:.1} and {r:.1})"
                ))
            ),
        }
    }
}

fn plane_of(k: &Intrinsics, s: &Segment) -> DVec3 {
    let a = k.ray(s.a).as_dvec3();
    let b = k.ray(s.b).as_dvec3();
    a.cross(b).normalize_or_zero()
}

/// The best vanishing point of the segments `candidates` (indices into `segments`).
/// Only directions `admit` accepts are hypotheses (a vertical vanishing point is far outside
/// the image, a street's inside it: without the constraint the stronger of the two wins).
pub fn ransac(
    k: &Intrinsics,
    segments: &[Segment],
    candidates: &[usize],
    p: &VanishingParams,
    seed: u64,
    admit: impl Fn(Vec3) -> bool,
) -> Option<VanishingPoint> {
    if candidates.len() < 2 {
        return None;
    }
    let planes: Vec<(DVec3, f64)> = candidates
        .iter()
        .map(|&i| (plane_of(k, &segments[i]), segments[i].length() as f64))
        .collect();
    let tol = (p.tolerance_deg as f64).to_radians().sin();
    let score = |v: DVec3| -> f64 {
        planes
            .iter()
            .filter(|(n, _)| n.dot(v).abs() < tol)
            .map(|(_, w)| *w)
            .sum()
    };
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut best: Option<(f64, DVec3)> = None;
    for _ in 0..p.iterations {
        let i = rng.random_range(0..planes.len());
        let j = rng.random_range(0..planes.len());
        let v = planes[i].0.cross(planes[j].0);
        if i == j || v.length() < 1e-6 {
            continue;
        }
        let v = v.normalize();
        if !admit(v.as_vec3()) {
            continue;
        }
        let s = score(v);
        if best.is_none_or(|b| s > b.0) {
            best = Some((s, v));
        }
    }
    let (_, mut v) = best?;
    // Least squares on the inliers, twice (the inlier set can change once).
    for _ in 0..2 {
        let mut m = [[0.0f64; 3]; 3];
        for (n, w) in planes.iter().filter(|(n, _)| n.dot(v).abs() < tol) {
            let n = n.to_array();
            for (r, row) in m.iter_mut().enumerate() {
                for (c, e) in row.iter_mut().enumerate() {
                    *e += w * n[r] * n[c];
                }
            }
        }
        let refined = smallest_eigenvector(m);
        if refined.dot(v).abs() > 0.9 && admit(refined.as_vec3()) {
            v = refined * refined.dot(v).signum();
        }
    }
    let (inliers, inlier_planes): (Vec<usize>, Vec<(DVec3, f64)>) = candidates
        .iter()
        .zip(&planes)
        .filter(|(_, (n, _))| n.dot(v).abs() < tol)
        .map(|(&i, &plane)| (i, plane))
        .unzip();
    let support = inliers.iter().map(|&i| segments[i].length()).sum();
    let (covariance, tangent) = direction_covariance(&inlier_planes, v);
    (inliers.len() >= p.min_inliers && support >= p.min_support).then(|| VanishingPoint {
        direction: v.as_vec3(),
        inliers,
        support,
        covariance,
        tangent,
    })
}

/// Eigenvector of the smallest eigenvalue of a symmetric 3x3 matrix (cyclic Jacobi).
fn smallest_eigenvector(mut a: [[f64; 3]; 3]) -> DVec3 {
    let mut v = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    for _ in 0..30 {
        let off = a[0][1].abs() + a[0][2].abs() + a[1][2].abs();
        if off < 1e-15 {
            break;
        }
        for (p, q) in [(0, 1), (0, 2), (1, 2)] {
            if a[p][q].abs() < 1e-18 {
                continue;
            }
            let theta = 0.5 * (a[q][q] - a[p][p]) / a[p][q];
            let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
            let c = 1.0 / (t * t + 1.0).sqrt();
            let s = t * c;
            for row in &mut a {
                let (arp, arq) = (row[p], row[q]);
                row[p] = c * arp - s * arq;
                row[q] = s * arp + c * arq;
            }
            let (row_p, row_q) = (a[p], a[q]);
            a[p] = std::array::from_fn(|r| c * row_p[r] - s * row_q[r]);
            a[q] = std::array::from_fn(|r| s * row_p[r] + c * row_q[r]);
            for row in &mut v {
                let (vp, vq) = (row[p], row[q]);
                row[p] = c * vp - s * vq;
                row[q] = s * vp + c * vq;
            }
        }
    }
    let i = (0..3)
        .min_by(|&x, &y| a[x][x].total_cmp(&a[y][y]))
        .unwrap_or(0);
    DVec3::new(v[0][i], v[1][i], v[2][i]).normalize()
}

/// World up from the photo's segments: the vertical vanishing point where there are enough
/// near-vertical lines, else the street's vanishing point with zero roll.
pub fn camera_up(k: &Intrinsics, segments: &[Segment], p: &VanishingParams) -> Option<CameraUp> {
    let (vertical, other) = split(segments, p);
    vertical_up(k, segments, &vertical, p).or_else(|| street_up(k, segments, &other, p))
}

/// Both estimates of world up: from the vertical vanishing point and from the street's (zero
/// roll), each where the lines give it. Nearly parallel verticals (a long lens) place the
/// vertical point poorly; the caller may judge between the two.
pub fn candidates(
    k: &Intrinsics,
    segments: &[Segment],
    p: &VanishingParams,
) -> (Option<CameraUp>, Option<CameraUp>) {
    let (vertical, other) = split(segments, p);
    (
        vertical_up(k, segments, &vertical, p),
        street_up(k, segments, &other, p),
    )
}

/// The segments' indices near vertical in the image, and the others.
fn split(segments: &[Segment], p: &VanishingParams) -> (Vec<usize>, Vec<usize>) {
    let cos_vertical = p.vertical_within_deg.to_radians().cos();
    (0..segments.len()).partition(|&i| segments[i].direction().y.abs() >= cos_vertical)
}

/// World up from the vertical vanishing point of the near-vertical segments `vertical`.
fn vertical_up(
    k: &Intrinsics,
    segments: &[Segment],
    vertical: &[usize],
    p: &VanishingParams,
) -> Option<CameraUp> {
    // Within 35 degrees of the image's vertical axis: |pitch| and |roll| below 35 degrees.
    ransac(k, segments, vertical, p, 1, |v| v.y.abs() > 0.82).and_then(|vp| {
        let mut up = vp.direction;
        if up.y > 0.0 {
            up = -up;
        }
        // Up must point into the upper half of the view, not along the optical axis.
        (-up.y > 0.6).then(|| CameraUp {
            up: up.normalize(),
            source: UpSource::Vertical(vp),
        })
    })
}

/// World up from the street's vanishing point (`other`: the segments not near vertical), roll
/// taken as zero.
fn street_up(
    k: &Intrinsics,
    segments: &[Segment],
    other: &[usize],
    p: &VanishingParams,
) -> Option<CameraUp> {
    // Lines going into the distance: their vanishing point is on the horizon, in front.
    let receding: Vec<usize> = other
        .iter()
        .copied()
        .filter(|&i| segments[i].direction().y.abs() > 0.1)
        .collect();
    let vp = ransac(k, segments, &receding, p, 2, |v| {
        v.y.abs() < 0.5 && v.z.abs() > 0.3
    })?;
    let v = if vp.direction.z < 0.0 {
        -vp.direction
    } else {
        vp.direction
    };
    // A horizontal direction within 30 degrees of level.
    if v.y.abs() > 0.5 {
        return None;
    }
    let up = Vec3::new(0.0, -v.z, v.y).normalize();
    Some(CameraUp {
        up,
        source: UpSource::Horizon(vp),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{Mat3, Vec2};

    /// Segments of 3D lines with direction `dir` through points spread in front of the camera.
    fn segments_toward(k: &Intrinsics, dir: Vec3, n: usize, offset: f32) -> Vec<Segment> {
        (0..n)
            .filter_map(|i| {
                let t = i as f32 + offset;
                let p = Vec3::new(
                    (t * 1.7).sin() * 6.0,
                    (t * 0.9).cos() * 3.0,
                    12.0 + (t * 2.3).sin().abs() * 10.0,
                );
                let a = k.project(p - dir * 1.5)?;
                let b = k.project(p + dir * 1.5)?;
                Some(Segment { a, b })
            })
            .collect()
    }

    #[test]
    fn up_is_recovered_from_vertical_lines_among_clutter() {
        let k = Intrinsics::centred(1280, 720, 900.0);
        let (pitch, roll) = (6f32.to_radians(), -3f32.to_radians());
        let rot = Mat3::from_rotation_z(roll) * Mat3::from_rotation_x(pitch);
        let up = rot * Vec3::NEG_Y;
        let street = rot * Vec3::Z;
        let mut segs = segments_toward(&k, up, 20, 0.0);
        segs.extend(segments_toward(&k, street, 15, 0.5));
        // Clutter: short random segments.
        for i in 0..30 {
            let c = Vec2::new((i * 97 % 1280) as f32, (i * 57 % 720) as f32);
            segs.push(Segment {
                a: c,
                b: c + Vec2::from_angle(i as f32) * 25.0,
            });
        }
        let found = camera_up(&k, &segs, &VanishingParams::default()).expect("an estimate");
        assert!(matches!(found.source, UpSource::Vertical(_)));
        let err = found.up.angle_between(up).to_degrees();
        assert!(err < 0.2, "up off by {err} deg");
    }

    #[test]
    fn without_verticals_the_street_gives_the_pitch() {
        let k = Intrinsics::centred(1280, 720, 900.0);
        let rot = Mat3::from_rotation_x(5f32.to_radians());
        let street = rot * Vec3::Z;
        let segs = segments_toward(&k, street, 20, 0.0);
        let found = camera_up(&k, &segs, &VanishingParams::default()).expect("an estimate");
        assert!(matches!(found.source, UpSource::Horizon(_)));
        let (pitch, roll) = found.pitch_roll_deg();
        assert!(
            (pitch - 5.0).abs() < 0.2 && roll.abs() < 1e-3,
            "{pitch} {roll}"
        );
    }

    #[test]
    fn the_pitchs_sigma_from_the_lines_scatter_matches_its_error() {
        // Short vertical lines with their ends 0.4 px off (a small, soft photo): the pitch's
        // error over many draws is about the sigma their scatter gives, and more lines give less.
        let k = Intrinsics::centred(512, 256, 565.0);
        let pitch = 2f32.to_radians();
        let up = Mat3::from_rotation_x(pitch) * Vec3::NEG_Y;
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut gauss = move || {
            let (u, v): (f32, f32) = (rng.random_range(1e-6..1.0), rng.random_range(0.0..1.0));
            (-2.0 * u.ln()).sqrt() * (std::f32::consts::TAU * v).cos()
        };
        let trial = |n: usize, offset: f32, gauss: &mut dyn FnMut() -> f32| {
            let segs: Vec<Segment> = segments_toward(&k, up, n, offset)
                .into_iter()
                .map(|s| Segment {
                    a: s.a + Vec2::new(gauss(), gauss()) * 0.4,
                    b: s.b + Vec2::new(gauss(), gauss()) * 0.4,
                })
                .collect();
            let p = VanishingParams {
                tolerance_deg: 3.0,
                min_support: 0.0,
                ..Default::default()
            };
            let found = camera_up(&k, &segs, &p)?;
            let err = found.pitch_roll_deg().0.to_radians() - pitch;
            Some((err, found.pitch_sigma().unwrap()))
        };
        let (mut sq, mut sigma, mut n) = (0.0, 0.0, 0);
        for t in 0..40 {
            if let Some((e, s)) = trial(8, t as f32 * 0.37, &mut gauss) {
                sq += e * e;
                sigma += s;
                n += 1;
            }
        }
        let (rms, sigma) = ((sq / n as f32).sqrt(), sigma / n as f32);
        assert!(n >= 30, "{n} estimates");
        assert!(
            rms / sigma > 0.5 && rms / sigma < 2.0,
            "error {rms} against sigma {sigma}"
        );
        let many: Vec<f32> = (0..10)
            .filter_map(|t| trial(32, t as f32 * 0.37, &mut gauss))
            .map(|(_, s)| s)
            .collect();
        let many = many.iter().sum::<f32>() / many.len().max(1) as f32;
        assert!(many < 0.7 * sigma, "{many} against {sigma}");
    }

    #[test]
    fn no_lines_no_estimate() {
        let k = Intrinsics::centred(640, 480, 500.0);
        assert!(camera_up(&k, &[], &VanishingParams::default()).is_none());
    }

    #[test]
    fn jacobi_finds_the_smallest_eigenvector() {
        let v = smallest_eigenvector([[4.0, 1.0, 0.0], [1.0, 3.0, 0.5], [0.0, 0.5, 0.2]]);
        let m = glam::DMat3::from_cols_array(&[4.0, 1.0, 0.0, 1.0, 3.0, 0.5, 0.0, 0.5, 0.2]);
        let mv = m * v;
        let lambda = mv.dot(v);
        assert!((mv - v * lambda).length() < 1e-9 && lambda < 0.2);
    }
}
