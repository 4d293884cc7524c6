//! Straight line segments in a photo, in the manner of LSD (von Gioi et al. 2010), simplified:
//! pixels with a strong gradient are grown into regions whose level-line angles agree within a
//! tolerance, and each long, thin region becomes a segment along its principal axis.
//!
//! Steps: grey image at most `max_side` pixels across, and always scaled by 0.8 (antialiasing); Sobel gradients; seeds in decreasing
//! gradient order (coarse bins); 8-connected growth while the pixel's level-line angle is within
//! `angle_tolerance` of the region's (angles mod pi, averaged as doubled angles); a region of at
//! least `min_pixels` whose extent along its axis is `min_length` and at least `min_aspect` times
//! its width is kept.

use glam::Vec2;
use image::{GrayImage, RgbImage, imageops};

use crate::infer::segmentation::Segmentation;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segment {
    pub a: Vec2,
    pub b: Vec2,
}

impl Segment {
    pub fn length(&self) -> f32 {
        self.a.distance(self.b)
    }

    pub fn direction(&self) -> Vec2 {
        (self.b - self.a).normalize_or_zero()
    }

    pub fn midpoint(&self) -> Vec2 {
        0.5 * (self.a + self.b)
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SegmentParams {
    /// The image is analysed at most this many pixels across.
    pub max_side: u32,
    /// Least gradient magnitude (grey levels 0..255 per pixel).
    pub min_gradient: f32,
    pub angle_tolerance_deg: f32,
    pub min_pixels: usize,
    pub min_length: f32,
    pub min_aspect: f32,
}

impl Default for SegmentParams {
    fn default() -> Self {
        Self {
            max_side: 960,
            min_gradient: 10.0,
            angle_tolerance_deg: 22.5,
            min_pixels: 12,
            min_length: 18.0,
            min_aspect: 5.0,
        }
    }
}

/// The `segments` that lie on the built world, not on people or vehicles (the label map's
/// removable classes, `seg` of any size): a person's outline and a vehicle's pillars lean and
/// curve, and taken for verticals they tilt the camera (a minibus's sloped side and the people
/// beside it had a Madrid sidewalk photo 22.6 degrees pitched up; 2.1 down without them). A
/// segment is dropped where most of five points along it have a removable pixel within 2 px
/// to either side.
pub fn on_the_built_world(
    segments: Vec<Segment>,
    seg: &Segmentation,
    size: (u32, u32),
) -> Vec<Segment> {
    let (sx, sy) = (
        seg.width as f32 / size.0 as f32,
        seg.height as f32 / size.1 as f32,
    );
    let removable = |q: Vec2| {
        let (x, y) = ((q.x * sx).floor(), (q.y * sy).floor());
        x >= 0.0
            && y >= 0.0
            && (x as u32) < seg.width
            && (y as u32) < seg.height
            && seg.at(x as u32, y as u32).is_removable()
    };
    segments
        .into_iter()
        .filter(|s| {
            let d = s.direction();
            let across = 2.0 * Vec2::new(-d.y, d.x);
            let on_things = (0..5)
                .filter(|&i| {
                    let q = s.a.lerp(s.b, (i as f32 + 0.5) / 5.0);
                    removable(q) || removable(q + across) || removable(q - across)
                })
                .count();
            on_things < 3
        })
        .collect()
}

/// Segments of `photo`, in its own pixel coordinates.
pub fn detect_segments(photo: &RgbImage, p: &SegmentParams) -> Vec<Segment> {
    let grey = imageops::grayscale(photo);
    let (w0, h0) = grey.dimensions();
    // Always at least a 0.8 downscale with filtering, as LSD does: it undoes the staircase of
    // aliased edges, which otherwise reads as runs of exactly vertical or horizontal lines.
    let s = (p.max_side as f32 / w0.max(h0) as f32).min(1.0) * 0.8;
    let grey = {
        imageops::resize(
            &grey,
            ((w0 as f32 * s).round() as u32).max(1),
            ((h0 as f32 * s).round() as u32).max(1),
            imageops::FilterType::Triangle,
        )
    };
    let scale = Vec2::new(
        w0 as f32 / grey.width() as f32,
        h0 as f32 / grey.height() as f32,
    );
    segments_of_grey(&grey, p)
        .into_iter()
        .map(|seg| Segment {
            a: (seg.a + 0.5) * scale - 0.5,
            b: (seg.b + 0.5) * scale - 0.5,
        })
        .collect()
}

fn segments_of_grey(grey: &GrayImage, p: &SegmentParams) -> Vec<Segment> {
    let (w, h) = (grey.width() as usize, grey.height() as usize);
    if w < 3 || h < 3 {
        return Vec::new();
    }
    let at = |x: usize, y: usize| grey.as_raw()[y * w + x] as f32;
    let mut angle = vec![0.0f32; w * h];
    let mut mag = vec![0.0f32; w * h];
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            let gx = (at(x + 1, y - 1) + 2.0 * at(x + 1, y) + at(x + 1, y + 1))
                - (at(x - 1, y - 1) + 2.0 * at(x - 1, y) + at(x - 1, y + 1));
            let gy = (at(x - 1, y + 1) + 2.0 * at(x, y + 1) + at(x + 1, y + 1))
                - (at(x - 1, y - 1) + 2.0 * at(x, y - 1) + at(x + 1, y - 1));
            let m = 0.125 * (gx * gx + gy * gy).sqrt();
            mag[y * w + x] = m;
            // The level line runs across the gradient; angles mod pi.
            angle[y * w + x] = gx.atan2(-gy).rem_euclid(std::f32::consts::PI);
        }
    }
    // Seeds from the strongest gradients down (1024 bins of magnitude).
    let max = mag.iter().copied().fold(0.0, f32::max).max(1e-6);
    let mut bins: Vec<Vec<u32>> = vec![Vec::new(); 1024];
    for (i, &m) in mag.iter().enumerate() {
        if m >= p.min_gradient {
            bins[((m / max) * 1023.0) as usize].push(i as u32);
        }
    }
    let tol = p.angle_tolerance_deg.to_radians();
    let mut used = vec![false; w * h];
    let mut out = Vec::new();
    let mut region: Vec<usize> = Vec::new();
    for &seed in bins.iter().rev().flatten() {
        let seed = seed as usize;
        if used[seed] {
            continue;
        }
        region.clear();
        region.push(seed);
        used[seed] = true;
        // Mean doubled angle of the region.
        let (mut c2, mut s2) = ((2.0 * angle[seed]).cos(), (2.0 * angle[seed]).sin());
        let mut i = 0;
        while i < region.len() {
            let k = region[i];
            i += 1;
            let (x, y) = (k % w, k / w);
            let region_angle = 0.5 * s2.atan2(c2);
            for dy in -1i64..=1 {
                for dx in -1i64..=1 {
                    let (nx, ny) = (x as i64 + dx, y as i64 + dy);
                    if nx < 1 || ny < 1 || nx >= w as i64 - 1 || ny >= h as i64 - 1 {
                        continue;
                    }
                    let n = ny as usize * w + nx as usize;
                    if used[n] || mag[n] < p.min_gradient {
                        continue;
                    }
                    let mut d = (angle[n] - region_angle).rem_euclid(std::f32::consts::PI);
                    d = d.min(std::f32::consts::PI - d);
                    if d <= tol {
                        used[n] = true;
                        region.push(n);
                        c2 += (2.0 * angle[n]).cos();
                        s2 += (2.0 * angle[n]).sin();
                    }
                }
            }
        }
        if region.len() >= p.min_pixels
            && let Some(seg) = fit(&region, w, &mag, p)
        {
            out.push(seg);
        }
    }
    out
}

/// The segment along a region's principal axis (gradient-weighted), if long and thin enough.
fn fit(region: &[usize], w: usize, mag: &[f32], p: &SegmentParams) -> Option<Segment> {
    let pos = |k: usize| Vec2::new((k % w) as f32, (k / w) as f32);
    let total: f32 = region.iter().map(|&k| mag[k]).sum();
    let centre = region.iter().map(|&k| pos(k) * mag[k]).sum::<Vec2>() / total;
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for &k in region {
        let d = pos(k) - centre;
        sxx += mag[k] * d.x * d.x;
        sxy += mag[k] * d.x * d.y;
        syy += mag[k] * d.y * d.y;
    }
    let axis = Vec2::from_angle(0.5 * (2.0 * sxy).atan2(sxx - syy));
    let across = axis.perp();
    let (mut lo, mut hi, mut wlo, mut whi) = (f32::MAX, f32::MIN, f32::MAX, f32::MIN);
    for &k in region {
        let d = pos(k) - centre;
        let (u, v) = (d.dot(axis), d.dot(across));
        lo = lo.min(u);
        hi = hi.max(u);
        wlo = wlo.min(v);
        whi = whi.max(v);
    }
    let (length, width) = (hi - lo, (whi - wlo).max(1.0));
    (length >= p.min_length && length >= p.min_aspect * width).then(|| Segment {
        a: centre + axis * lo,
        b: centre + axis * hi,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::infer::segmentation::Semantic;

    #[test]
    fn the_edges_of_a_rectangle_are_found_where_they_are() {
        let img = RgbImage::from_fn(200, 150, |x, y| {
            if (50..150).contains(&x) && (40..110).contains(&y) {
                image::Rgb([220, 220, 220])
            } else {
                image::Rgb([40, 40, 40])
            }
        });
        let segs = detect_segments(&img, &SegmentParams::default());
        // Each of the four edges is covered by a segment lying on it.
        let edges = [
            (Vec2::new(50.0, 40.0), Vec2::new(149.0, 40.0)),
            (Vec2::new(50.0, 109.0), Vec2::new(149.0, 109.0)),
            (Vec2::new(50.0, 40.0), Vec2::new(50.0, 109.0)),
            (Vec2::new(149.0, 40.0), Vec2::new(149.0, 109.0)),
        ];
        for (a, b) in edges {
            let dir = (b - a).normalize();
            let found = segs.iter().any(|s| {
                let along = s.direction().dot(dir).abs() > 0.99;
                let off = (s.midpoint() - a).perp_dot(dir).abs();
                along && off < 1.5 && s.length() > 0.7 * a.distance(b)
            });
            assert!(found, "no segment on {a}-{b}: {segs:?}");
        }
    }

    #[test]
    fn lines_on_people_and_vehicles_are_dropped_and_the_walls_kept() {
        // A 100x100 label map: a bus over x 40-79, a wall elsewhere; the image twice its size.
        let seg = Segmentation {
            width: 100,
            height: 100,
            classes: (0..100 * 100)
                .map(|i| {
                    if (40..80).contains(&(i % 100)) {
                        Semantic::Bus
                    } else {
                        Semantic::Building
                    }
                })
                .collect(),
            seconds: 0.0,
        };
        let at = |x: f32| Segment {
            a: Vec2::new(x, 20.0),
            b: Vec2::new(x + 8.0, 180.0),
        };
        // On the wall left of the bus; inside it; along its edge (its outline); right of it.
        let kept = on_the_built_world(
            vec![at(20.0), at(110.0), at(76.0), at(170.0)],
            &seg,
            (200, 200),
        );
        assert_eq!(kept, vec![at(20.0), at(170.0)]);
    }

    #[test]
    fn a_flat_image_has_no_segments() {
        let img = RgbImage::from_pixel(64, 64, image::Rgb([90, 90, 90]));
        assert!(detect_segments(&img, &SegmentParams::default()).is_empty());
    }
}
