//! The camera whose projection is the photo's intrinsics.
//!
//! The output image (window or recording) may differ in size and aspect from the photo: the
//! photo is scaled to cover it ([`ViewMapping`]) and cropped where it holds least of the ground
//! agents stand on ([`Interest`]; centred where that is even), and the projection uses the
//! intrinsics of that scaled, cropped photo, so a ground point lands on the output pixel where
//! the backdrop shows it.

use bevy::camera::{CameraProjection, SubCameraView};
use bevy::math::Vec3A;
use bevy::prelude::*;

use crate::scene::Intrinsics;

/// Near plane of the photo camera, metres.
pub const NEAR: f32 = 0.1;
/// Far limit used for culling and shadow cascades, metres.
pub const FAR: f32 = 1000.0;

/// How photo pixels map to output pixels: `out = photo * scale + offset` (pixel centres as in
/// OpenCV, see [`crate::scene::geometry`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ViewMapping {
    pub scale: f32,
    pub offset: Vec2,
}

impl ViewMapping {
    /// Scale the photo to cover an output of `out` pixels, centred.
    pub fn cover(photo: UVec2, out: Vec2) -> Self {
        Self::cover_keeping(photo, out, &Interest::default())
    }

    /// Scale the photo to cover an output of `out` pixels, the crop keeping as much of
    /// `interest` as it can (centred among crops that keep nearly as much).
    pub fn cover_keeping(photo: UVec2, out: Vec2, interest: &Interest) -> Self {
        let p = photo.as_vec2();
        let scale = (out.x / p.x).max(out.y / p.y);
        // The part of the photo the output shows, in photo pixels, and where it starts.
        let shown = out / scale;
        let start = Vec2::new(
            interest.best_start(&interest.cols, p.x, shown.x),
            interest.best_start(&interest.rows, p.y, shown.y),
        );
        // Pixel edges: photo [-0.5, w - 0.5] maps onto output [-0.5, out - 0.5], less the crop.
        let offset = Vec2::splat(0.5 * scale - 0.5) - start * scale;
        Self { scale, offset }
    }

    pub fn apply(&self, photo_px: Vec2) -> Vec2 {
        photo_px * self.scale + self.offset
    }

    /// Intrinsics of the output image.
    pub fn intrinsics(&self, k: &Intrinsics) -> Intrinsics {
        let c = self.apply(Vec2::new(k.cx, k.cy));
        Intrinsics {
            fx: k.fx * self.scale,
            fy: k.fy * self.scale,
            cx: c.x,
            cy: c.y,
        }
    }
}

/// What of a photo its output should keep when cropped: each column's and each row's weight
/// (the ground agents stand on), as running sums. Empty: every part alike (a centred crop).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Interest {
    /// `cols[i]`: the weight of columns `0..i` (one more entry than columns).
    pub cols: std::sync::Arc<[f32]>,
    pub rows: std::sync::Arc<[f32]>,
}

/// A crop keeping this share of the most it could keep is as good, and the centred one is
/// taken among those (so a photo with ground all across is cropped evenly).
const KEEP_SHARE: f32 = 0.97;

impl Interest {
    /// The photo's ground where agents go: walkable ground and crosswalks count one, road a
    /// quarter (a crop that keeps the sidewalks keeps the people, and the road's pixels, near
    /// and wide, outnumber them; Berlin's 4:3 photo at 16:9, centred, kept its steps and cut
    /// off the square in front of them, with everyone on it).
    pub fn from_scene(scene: &crate::scene::Scene) -> Self {
        use crate::scene::Label;
        let (w, h) = (scene.width() as usize, scene.height() as usize);
        let (mut cols, mut rows) = (vec![0.0f32; w], vec![0.0f32; h]);
        for (y, row) in rows.iter_mut().enumerate() {
            for (x, col) in cols.iter_mut().enumerate() {
                let weight = match scene.label_at(x as u32, y as u32) {
                    Label::Walkable | Label::Crosswalk => 1.0,
                    Label::Drivable => 0.25,
                    _ => 0.0,
                };
                *row += weight;
                *col += weight;
            }
        }
        let running = |v: Vec<f32>| -> std::sync::Arc<[f32]> {
            std::iter::once(0.0)
                .chain(v.into_iter().scan(0.0f32, |acc, x| {
                    *acc += x;
                    Some(*acc)
                }))
                .collect()
        };
        Self {
            cols: running(cols),
            rows: running(rows),
        }
    }

    /// Where a window `shown` pixels long over a photo side `len` long starts: centred, or
    /// where it keeps the most of `sums` (running sums over that side).
    fn best_start(&self, sums: &[f32], len: f32, shown: f32) -> f32 {
        let slack = (len - shown).max(0.0);
        let centred = 0.5 * slack;
        let n = sums.len();
        if slack < 1.0 || n < 2 || (n - 1) as f32 != len || sums[n - 1] <= 0.0 {
            return centred;
        }
        // The running sum at a fractional pixel edge.
        let at = |t: f32| {
            let t = t.clamp(0.0, (n - 1) as f32);
            let i = (t.floor() as usize).min(n - 2);
            sums[i] + (sums[i + 1] - sums[i]) * (t - i as f32)
        };
        let kept = |s: f32| at(s + shown) - at(s);
        let starts = || {
            (0..=slack.floor() as usize)
                .map(|s| s as f32)
                .chain([centred, slack])
        };
        let best = starts().map(kept).fold(0.0f32, f32::max);
        starts()
            .filter(|&s| kept(s) >= KEEP_SHARE * best)
            .min_by(|a, b| (a - centred).abs().total_cmp(&(b - centred).abs()))
            .unwrap_or(centred)
    }
}

/// Bevy clip-from-view matrix (reverse-Z, infinite far, Bevy's view axes: +Y up, -Z forward)
/// for OpenCV intrinsics `k` of a `size`-pixel image.
pub fn clip_from_view(k: &Intrinsics, size: Vec2, near: f32) -> Mat4 {
    let (w, h) = (size.x, size.y);
    Mat4::from_cols(
        Vec4::new(2.0 * k.fx / w, 0.0, 0.0, 0.0),
        Vec4::new(0.0, 2.0 * k.fy / h, 0.0, 0.0),
        Vec4::new(
            1.0 - 2.0 * (k.cx + 0.5) / w,
            2.0 * (k.cy + 0.5) / h - 1.0,
            0.0,
            -1.0,
        ),
        Vec4::new(0.0, 0.0, near, 0.0),
    )
}

/// The photo camera's projection (`Projection::custom(PhotoProjection::new(..))`).
#[derive(Clone, Debug)]
pub struct PhotoProjection {
    pub photo_intrinsics: Intrinsics,
    pub photo_size: UVec2,
    /// Current output size (the viewport), updated by Bevy.
    pub output_size: Vec2,
    /// What a crop to another aspect keeps.
    pub interest: Interest,
}

impl PhotoProjection {
    /// The photo projection a camera's `Projection` holds, if it is one.
    pub fn of(projection: &Projection) -> Option<&PhotoProjection> {
        match projection {
            Projection::Custom(c) => c.get::<PhotoProjection>(),
            _ => None,
        }
    }

    pub fn new(k: Intrinsics, photo_size: UVec2) -> Self {
        Self {
            photo_intrinsics: k,
            photo_size,
            output_size: photo_size.as_vec2(),
            interest: Interest::default(),
        }
    }

    pub fn mapping(&self) -> ViewMapping {
        ViewMapping::cover_keeping(self.photo_size, self.output_size, &self.interest)
    }

    pub fn output_intrinsics(&self) -> Intrinsics {
        self.mapping().intrinsics(&self.photo_intrinsics)
    }
}

impl CameraProjection for PhotoProjection {
    fn get_clip_from_view(&self) -> Mat4 {
        clip_from_view(&self.output_intrinsics(), self.output_size, NEAR)
    }

    fn get_clip_from_view_for_sub(&self, _sub_view: &SubCameraView) -> Mat4 {
        self.get_clip_from_view()
    }

    fn update(&mut self, width: f32, height: f32) {
        if width > 0.0 && height > 0.0 {
            self.output_size = Vec2::new(width, height);
        }
    }

    fn far(&self) -> f32 {
        FAR
    }

    fn get_frustum_corners(&self, z_near: f32, z_far: f32) -> [Vec3A; 8] {
        let k = self.output_intrinsics();
        let (w, h) = (self.output_size.x, self.output_size.y);
        let corners = |z: f32| {
            let d = z.abs();
            let right = (w - 0.5 - k.cx) / k.fx * d;
            let left = (-0.5 - k.cx) / k.fx * d;
            let top = (k.cy + 0.5) / k.fy * d;
            let bottom = -(h - 0.5 - k.cy) / k.fy * d;
            [
                Vec3A::new(right, bottom, z),
                Vec3A::new(right, top, z),
                Vec3A::new(left, top, z),
                Vec3A::new(left, bottom, z),
            ]
        };
        let (n, f) = (corners(z_near), corners(z_far));
        [n[0], n[1], n[2], n[3], f[0], f[1], f[2], f[3]]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Output pixel (OpenCV convention) of a view-space point through a clip matrix.
    fn to_pixel(m: Mat4, p_view: Vec3, size: Vec2) -> Vec2 {
        let c = m * p_view.extend(1.0);
        let ndc = c.truncate() / c.w;
        Vec2::new(
            (ndc.x + 1.0) * 0.5 * size.x - 0.5,
            (1.0 - ndc.y) * 0.5 * size.y - 0.5,
        )
    }

    #[test]
    fn clip_matrix_agrees_with_the_pinhole_model() {
        let k = Intrinsics {
            fx: 900.0,
            fy: 880.0,
            cx: 610.0,
            cy: 370.0,
        };
        let size = Vec2::new(1280.0, 720.0);
        let m = clip_from_view(&k, size, NEAR);
        for p_cv in [
            Vec3::new(1.0, 0.5, 10.0),
            Vec3::new(-3.0, 1.6, 4.0),
            Vec3::new(0.0, 0.0, 50.0),
        ] {
            let expect = k.project(p_cv).unwrap();
            let view = Vec3::new(p_cv.x, -p_cv.y, -p_cv.z);
            let got = to_pixel(m, view, size);
            assert!(got.distance(expect) < 1e-3, "{got} vs {expect}");
            // Reverse-Z: depth is near / distance.
            let c = m * view.extend(1.0);
            assert!((c.z / c.w - NEAR / p_cv.z).abs() < 1e-6);
        }
    }

    #[test]
    fn cover_mapping_centres_and_fills() {
        let m = ViewMapping::cover(UVec2::new(1280, 720), Vec2::new(640.0, 480.0));
        // Height-limited: 480/720 scale, crop the sides equally.
        assert!((m.scale - 2.0 / 3.0).abs() < 1e-6);
        let left_edge = m.apply(Vec2::new(-0.5, -0.5));
        let right_edge = m.apply(Vec2::new(1279.5, 719.5));
        assert!((left_edge.y + 0.5).abs() < 1e-4 && (right_edge.y - 479.5).abs() < 1e-4);
        assert!(
            (left_edge.x + 0.5 + right_edge.x - 639.5).abs() < 1e-3,
            "symmetric crop"
        );
        let same = ViewMapping::cover(UVec2::new(100, 50), Vec2::new(100.0, 50.0));
        assert!((same.scale - 1.0).abs() < 1e-6 && same.offset.length() < 1e-6);
    }

    /// Running sums of `weights`.
    fn sums(weights: impl Iterator<Item = f32>) -> std::sync::Arc<[f32]> {
        std::iter::once(0.0)
            .chain(weights.scan(0.0, |a, w| {
                *a += w;
                Some(*a)
            }))
            .collect()
    }

    #[test]
    fn a_crop_keeps_the_ground_and_is_centred_where_the_ground_is_even() {
        // A 4:3 photo, 400x300, whose ground is its bottom 60 rows, shown at 16:9 (400x225):
        // 75 rows go, all from the top.
        let (photo, out) = (UVec2::new(400, 300), Vec2::new(400.0, 225.0));
        let bottom = Interest {
            cols: sums((0..400).map(|_| 60.0)),
            rows: sums((0..300).map(|y| if y >= 240 { 400.0 } else { 0.0 })),
        };
        let m = ViewMapping::cover_keeping(photo, out, &bottom);
        assert!((m.scale - 1.0).abs() < 1e-6);
        // The ground kept but for a row or two (a crop within 3% of the best is as good, and
        // the nearer the centre the better).
        let last = m.apply(Vec2::new(0.0, 299.5));
        assert!(
            (224.5..=226.5).contains(&last.y),
            "the bottom edge at {last}"
        );
        // Ground on every row: centred, as with no interest at all.
        let even = Interest {
            cols: sums((0..400).map(|_| 300.0)),
            rows: sums((0..300).map(|_| 400.0)),
        };
        for i in [&even, &Interest::default()] {
            let c = ViewMapping::cover_keeping(photo, out, i);
            assert_eq!(c, ViewMapping::cover(photo, out));
            assert!((c.apply(Vec2::new(0.0, 37.5)).y).abs() < 1e-3);
        }
        // A wide photo's ground at its right: the crop keeps the right (1000x300 at 400x300).
        let right = Interest {
            cols: sums((0..1000).map(|x| if x >= 700 { 300.0 } else { 10.0 })),
            rows: sums((0..300).map(|_| 1000.0)),
        };
        let m = ViewMapping::cover_keeping(UVec2::new(1000, 300), Vec2::new(400.0, 300.0), &right);
        let edge = m.apply(Vec2::new(999.5, 0.0)).x;
        assert!((399.5..410.0).contains(&edge), "the right edge at {edge}");
    }

    #[test]
    fn frustum_corners_match_the_image_edges() {
        let k = Intrinsics::centred(200, 100, 100.0);
        let p = PhotoProjection::new(k, UVec2::new(200, 100));
        let c = p.get_frustum_corners(-1.0, -10.0);
        let m = p.get_clip_from_view();
        // Top-right far corner lands on the top-right pixel edge.
        let px = to_pixel(m, Vec3::from(c[5]), Vec2::new(200.0, 100.0));
        assert!(px.distance(Vec2::new(199.5, -0.5)) < 1e-3, "{px}");
    }
}
