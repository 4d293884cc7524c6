//! The focal length from the photo itself, for photos whose EXIF has none: two vanishing points
//! of orthogonal directions v1, v2 (image points, principal point c at the centre, square
//! pixels) satisfy (v1 - c) . (v2 - c) = -f^2 (Caprile and Torre 1990).
//!
//! Up to three vanishing points are found one after the other (RANSAC, each taking its lines
//! out of the next one's), in the image: which focal length the search assumes changes the
//! angles of its tolerance a little, not where lines meet. Every pair whose points are both
//! finite and near enough to the image to be measured gives a candidate; a pair counts only
//! where it is orthogonal under its own f (so the product is negative) and the field of view it
//! gives is one cameras have. The pair with the most support (the weaker point's line length)
//! wins; a level camera looking down a street (vertical lines parallel in the image, the cross
//! street's at infinity) has no such pair, and then nothing is claimed.

use glam::Vec2;

use crate::reconstruct::segments::Segment;
use crate::reconstruct::vanishing::{VanishingParams, ransac};
use crate::scene::Intrinsics;

/// What the vanishing points said of the focal length.
#[derive(Clone, Debug, PartialEq)]
pub struct FocalFromLines {
    pub f_px: f32,
    /// The two vanishing points used, image pixels.
    pub points: [Vec2; 2],
    /// The weaker one's support, pixels of line.
    pub support: f32,
}

/// Fields of view the estimate may give, degrees, across the photo's diagonal (a camera's
/// field of view does not change when it is turned to portrait): from a short telephoto's to
/// the widest phone lens's (13 mm equivalent, 120 degrees). A pair of points that gives more
/// is a mismeasure (lines on a bus's side or on people taken for a family of parallels).
const DIAGONAL_FOV_RANGE: (f32, f32) = (30.0, 120.0);
/// A vanishing point farther than this many image sizes from the centre is too poorly placed
/// to measure f from (a near-parallel set of lines).
const MAX_DISTANCE: f32 = 4.0;

/// The focal length of a `w` x `h` photo from its line segments, if two orthogonal vanishing
/// points show it.
pub fn focal_from_vanishing_points(
    w: u32,
    h: u32,
    segments: &[Segment],
    p: &VanishingParams,
) -> Option<FocalFromLines> {
    let size = w.max(h) as f32;
    let diagonal = (w as f32).hypot(h as f32);
    // Any focal length will do for the search; this one is a common phone camera's.
    let k = Intrinsics::centred(w, h, 0.8 * size);
    let centre = Vec2::new(k.cx, k.cy);
    let mut left: Vec<usize> = (0..segments.len()).collect();
    let mut points: Vec<(Option<Vec2>, f32)> = Vec::new();
    for seed in 0..3u64 {
        let Some(vp) = ransac(&k, segments, &left, p, 11 + seed, |_| true) else {
            break;
        };
        let d = vp.direction;
        let image = (d.z.abs() > 1e-6)
            .then(|| Vec2::new(k.cx + k.fx * d.x / d.z, k.cy + k.fy * d.y / d.z))
            .filter(|q| (*q - centre).length() < MAX_DISTANCE * size);
        points.push((image, vp.support));
        left.retain(|i| !vp.inliers.contains(i));
    }
    let mut best: Option<FocalFromLines> = None;
    for i in 0..points.len() {
        for j in i + 1..points.len() {
            let ((Some(a), sa), (Some(b), sb)) = (points[i], points[j]) else {
                continue;
            };
            let f2 = -(a - centre).dot(b - centre);
            if f2 <= 0.0 {
                continue;
            }
            let f = f2.sqrt();
            let fov = 2.0 * (0.5 * diagonal / f).atan().to_degrees();
            if !(DIAGONAL_FOV_RANGE.0..=DIAGONAL_FOV_RANGE.1).contains(&fov) {
                continue;
            }
            let support = sa.min(sb);
            if best.as_ref().is_none_or(|b| support > b.support) {
                best = Some(FocalFromLines {
                    f_px: f,
                    points: [a, b],
                    support,
                });
            }
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    /// Segments of the edges of boxes seen by a camera of focal `f` pitched down by `pitch`
    /// and turned by `yaw` (radians): three orthogonal families of lines.
    fn box_lines(w: u32, h: u32, f: f32, pitch: f32, yaw: f32) -> Vec<Segment> {
        let k = Intrinsics::centred(w, h, f);
        let rot = glam::Mat3::from_rotation_x(-pitch) * glam::Mat3::from_rotation_y(yaw);
        let project = |p: Vec3| {
            let c = rot * p;
            (c.z > 0.5).then(|| Vec2::new(k.cx + f * c.x / c.z, k.cy + f * c.y / c.z))
        };
        let mut out = Vec::new();
        for bx in -3..=3 {
            for bz in 1..=4 {
                let o = Vec3::new(bx as f32 * 6.0, -1.5, bz as f32 * 8.0 + 4.0);
                let corners =
                    |dx: f32, dy: f32, dz: f32| o + Vec3::new(dx * 3.0, dy * 3.0, dz * 3.0);
                for (a, b) in [
                    ((0.0, 0.0, 0.0), (1.0, 0.0, 0.0)),
                    ((0.0, 1.0, 0.0), (1.0, 1.0, 0.0)),
                    ((0.0, 0.0, 0.0), (0.0, 1.0, 0.0)),
                    ((1.0, 0.0, 0.0), (1.0, 1.0, 0.0)),
                    ((0.0, 0.0, 0.0), (0.0, 0.0, 1.0)),
                    ((0.0, 1.0, 0.0), (0.0, 1.0, 1.0)),
                    ((1.0, 0.0, 0.0), (1.0, 0.0, 1.0)),
                    ((1.0, 1.0, 0.0), (1.0, 1.0, 1.0)),
                ] {
                    let (Some(pa), Some(pb)) = (
                        project(corners(a.0, a.1, a.2)),
                        project(corners(b.0, b.1, b.2)),
                    ) else {
                        continue;
                    };
                    let inside =
                        |q: Vec2| q.x >= 0.0 && q.y >= 0.0 && q.x < w as f32 && q.y < h as f32;
                    if inside(pa) && inside(pb) && pa.distance(pb) > 15.0 {
                        out.push(Segment { a: pa, b: pb });
                    }
                }
            }
        }
        out
    }

    #[test]
    fn two_orthogonal_vanishing_points_give_the_focal_length() {
        for (f, pitch, yaw) in [(700.0, 0.12, 0.6), (1000.0, 0.2, 0.45), (500.0, 0.15, 0.8)] {
            let lines = box_lines(1024, 768, f, pitch, yaw);
            let got = focal_from_vanishing_points(1024, 768, &lines, &VanishingParams::default())
                .unwrap_or_else(|| panic!("f {f}: none from {} lines", lines.len()));
            assert!(
                (got.f_px - f).abs() < 0.03 * f,
                "f {f} pitch {pitch} yaw {yaw}: {}",
                got.f_px
            );
        }
    }

    #[test]
    fn a_field_of_view_no_camera_has_is_refused_held_level_or_upright() {
        // The widest phone lens (13 mm equivalent) is about 120 degrees across the diagonal:
        // f = 370 px for 1024x768 (diagonal 1280); 300 px is 129 degrees, wider than any.
        // Upright, its width sees only 104 degrees: the diagonal is what tells.
        for (w, h) in [(1024, 768), (768, 1024)] {
            let wide = box_lines(w, h, 300.0, 0.15, 0.7);
            assert!(
                focal_from_vanishing_points(w, h, &wide, &VanishingParams::default()).is_none(),
                "{w}x{h}: f 300 px (a 129 degree diagonal) was taken"
            );
            let lines = box_lines(w, h, 700.0, 0.15, 0.7);
            let got = focal_from_vanishing_points(w, h, &lines, &VanishingParams::default())
                .unwrap_or_else(|| panic!("{w}x{h}: f 700 px refused"));
            assert!((got.f_px - 700.0).abs() < 21.0, "{w}x{h}: {}", got.f_px);
        }
    }

    #[test]
    fn parallel_lines_claim_nothing() {
        // Only vertical and horizontal image lines: every vanishing point at infinity.
        let mut lines = Vec::new();
        for i in 0..20 {
            let x = 20.0 + 30.0 * i as f32;
            lines.push(Segment {
                a: Vec2::new(x, 40.0),
                b: Vec2::new(x, 300.0),
            });
            lines.push(Segment {
                a: Vec2::new(10.0, 20.0 + 15.0 * i as f32),
                b: Vec2::new(600.0, 20.0 + 15.0 * i as f32),
            });
        }
        assert!(
            focal_from_vanishing_points(640, 480, &lines, &VanishingParams::default()).is_none()
        );
    }
}
