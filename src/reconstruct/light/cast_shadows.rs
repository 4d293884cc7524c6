//! The sun's direction from the shadows that vertical things (poles, lamp posts, trunks, sign
//! posts, the photo's people) cast on the ground: a vertical thing's shadow leaves its foot
//! along the ground, away from the sun; its length against the thing's height gives the
//! elevation.
//!
//! Steps:
//! 1. Vertical things: line segments that point at world up's vanishing point (within 2
//!    degrees) and stand on the ground (ground just below their lower end, within 30 m), and
//!    stand alone (a facade's door and window edges stand in rows along its base); and the
//!    detector's people on foot standing on the ground within 30 m (their boxes' feet and
//!    tops).
//! 2. Around each foot, rays along the ground every 2.5 degrees, sampled 0.4-3 m out (a
//!    person's, shorter than a pole's: 0.5-1.8 m): the share of shadowed ground on each. A
//!    foot inside a large shadow (most rays dark) or in the open sun (no ray dark) tells
//!    nothing; one narrow ray band (lit 20-30 degrees to either side, 25-35 for a person's
//!    wider shadow) much darker than the rest is its shadow, its direction the middle of the
//!    darkest rays: a facade's or canopy's wide band is not. The thing's own pixels are left
//!    out, and so are the rays straight behind it as seen from the camera (the thing hides
//!    that ground; a dark pole on pale paving looks like shadow).
//! 3. The feet's shadow azimuths, weighted by how clear each peak is, vote; the strongest
//!    20-degree cluster wins (at least two feet, or one pole's very clear shadow; one
//!    person's never). Azimuth of the sun = shadow + 180.
//! 4. Elevation: where the shadow along the winning ray ends against the thing's height in the
//!    photo, for the feet whose shadow ends on lit ground in view; the median of two or more.

use glam::{Vec2, Vec3};
use image::GrayImage;

use crate::infer::detector::{Class, Detection};
use crate::reconstruct::segments::Segment;
use crate::scene::{GroundFrame, GroundPlane, Intrinsics, Label};

/// What the cast shadows say.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CastShadowSun {
    /// Sun azimuth, degrees clockwise from the view direction (seen from above).
    pub azimuth_deg: f32,
    /// Elevation above the horizon, degrees, where shadow lengths could be measured.
    pub elevation_deg: Option<f32>,
    /// How many vertical things' shadows agreed, and how many of those were people.
    pub feet: usize,
    pub people: usize,
}

/// The most of the median ray around a foot that may be shadow for its peak to count.
pub const MAX_MEDIAN_SHARE: f32 = 0.35;

/// How clear one thing's shadow must be (its ray's shadowed share over the median ray's) for
/// it to say the sun alone, with no second thing agreeing (a pole's; a person's never does).
pub const SINGLE_THING_CLARITY: f32 = 0.75;

/// A ground direction (x, z of the ground frame) at azimuth `a` radians clockwise from forward.
fn along(a: f32) -> Vec2 {
    Vec2::new(a.sin(), -a.cos())
}

/// Distance from `p` to the segment `a`-`b`.
fn to_segment(p: Vec2, a: Vec2, b: Vec2) -> f32 {
    let ab = b - a;
    let t = ((p - a).dot(ab) / ab.length_squared().max(1e-9)).clamp(0.0, 1.0);
    p.distance(a + ab * t)
}

/// One upright thing whose shadow is looked for.
struct Thing {
    /// Its lower and upper ends in the photo.
    bottom: Vec2,
    top: Vec2,
    /// Its foot in camera coordinates, and on the ground (the ground frame's x, z).
    foot: Vec3,
    at: Vec2,
    /// A person's box (the person's own pixels, left out of the rays); `None` for an edge.
    body: Option<(Vec2, Vec2)>,
}

impl Thing {
    fn new(
        bottom: Vec2,
        top: Vec2,
        foot: Vec3,
        frame: &GroundFrame,
        body: Option<(Vec2, Vec2)>,
    ) -> Self {
        let f = frame.to_world(foot);
        Self {
            bottom,
            top,
            foot,
            at: Vec2::new(f.x, f.z),
            body,
        }
    }

    /// Whether pixel `px` is the thing itself.
    fn covers(&self, px: Vec2) -> bool {
        match self.body {
            Some((lo, hi)) => px.cmpge(lo - 1.0).all() && px.cmple(hi + 1.0).all(),
            None => to_segment(px, self.bottom, self.top) < 4.0,
        }
    }

    /// Where its rays are sampled, metres from the foot: (first, step), 14 samples. A
    /// person's shadow is as long as they are tall at 45 degrees, a pole's several metres;
    /// and a person's is wide: nearer their feet it would darken rays 25 degrees off.
    fn rays(&self) -> (f32, f32) {
        if self.body.is_some() {
            (0.5, 0.1)
        } else {
            (0.4, 0.2)
        }
    }

    /// How far to either side of its shadow the rays must be lit, bins of 2.5 degrees: 20-30
    /// degrees for a pole's thin shadow, 25-35 for a person's, as wide as their shoulders.
    fn beside(&self) -> std::ops::RangeInclusive<usize> {
        if self.body.is_some() { 10..=14 } else { 8..=12 }
    }

    /// The least height, metres, whose shadow's length measures the elevation: a short edge
    /// is often part of its thing only; a person is as tall as the box says.
    fn min_height(&self) -> f32 {
        if self.body.is_some() { 1.0 } else { 2.0 }
    }
}

/// Estimate the sun from the shadows of vertical segments and of the photo's people (the
/// detector's boxes, `detections`, of which only people on foot count); `None` when no shadow
/// is clear.
pub fn sun_from_cast_shadows(
    segments: &[Segment],
    detections: &[Detection],
    labels: &GrayImage,
    shadow: &GrayImage,
    k: &Intrinsics,
    plane: &GroundPlane,
) -> Option<CastShadowSun> {
    let (w, h) = labels.dimensions();
    let frame = GroundFrame::new(plane);
    let up = plane.up();
    let label = |p: Vec2| {
        let (x, y) = (p.x.round(), p.y.round());
        (x >= 0.0 && y >= 0.0 && x < w as f32 && y < h as f32).then(|| {
            let (x, y) = (x as u32, y as u32);
            (
                Label::from_id(labels.get_pixel(x, y)[0]).unwrap_or(Label::Unknown),
                shadow.get_pixel(x, y)[0] >= 128,
            )
        })
    };
    // Ground and shadow around a pixel (3 x 3): a far shadow running sideways is thinner than a
    // pixel, so a single pixel misses it.
    let near = |p: Vec2| {
        let mut found: Option<(Label, bool)> = None;
        for (dx, dy) in [(0.0, 0.0), (-1.0, 0.0), (1.0, 0.0), (0.0, -1.0), (0.0, 1.0)] {
            if let Some((l, sh)) = label(p + Vec2::new(dx, dy))
                && l.is_ground()
            {
                let dark = found.is_some_and(|f| f.1) || sh;
                found = Some((l, dark));
            }
        }
        found
    };
    let pixel = |g: Vec2| k.project(frame.to_camera(GroundFrame::on_ground(g)));
    let bins = 144;
    // (shadow azimuth, weight, foot, a person's)
    let mut votes: Vec<(f32, f32, Vec2, bool)> = Vec::new();
    let mut elevations: Vec<(f32, f32)> = Vec::new(); // (shadow azimuth, elevation)
    let mut things: Vec<Thing> = Vec::new();
    for s in segments {
        let (bottom, top) = if s.a.y > s.b.y {
            (s.a, s.b)
        } else {
            (s.b, s.a)
        };
        if bottom.distance(top) < 15.0 {
            continue;
        }
        // Vertical: the image of world up at the foot points along the segment.
        let Some(foot) = plane.intersect(k, bottom + Vec2::new(0.0, 1.0)) else {
            continue;
        };
        if foot.z > 30.0 {
            continue;
        }
        let Some(above) = k.project(foot + up * 0.5) else {
            continue;
        };
        let (dir_up, dir_seg) = ((above - bottom).normalize(), (top - bottom).normalize());
        if dir_up.dot(dir_seg) < 2f32.to_radians().cos() {
            continue;
        }
        // Standing on the ground: ground just below the lower end.
        if !matches!(label(bottom + Vec2::new(0.0, 4.0)), Some((l, _)) if l.is_ground()) {
            continue;
        }
        things.push(Thing::new(bottom, top, foot, &frame, None));
    }
    // Poles and trunks stand alone; the edges of doors, windows and corners of a facade stand
    // in rows along its base, at the edge of the shadow band the building casts: a thing with
    // two or more others 0.4-2 m away is part of a facade. (A pole's two edges are closer.)
    let isolated: Vec<bool> = things
        .iter()
        .map(|a| {
            things
                .iter()
                .filter(|b| (0.4..2.0).contains(&a.at.distance(b.at)))
                .count()
                < 2
        })
        .collect();
    things = things
        .into_iter()
        .zip(isolated)
        .filter_map(|(t, alone)| alone.then_some(t))
        .collect();
    // The photo's people on foot: upright, and their height known from the box.
    for d in detections
        .iter()
        .filter(|d| d.class == Class::Person && !d.on_wheels(detections))
    {
        let (bottom, top) = (d.foot(), Vec2::new(d.foot().x, d.min.y));
        let Some(foot) = plane.intersect(k, bottom) else {
            continue;
        };
        if foot.z > 30.0
            || !matches!(label(bottom + Vec2::new(0.0, 3.0)), Some((l, _)) if l.is_ground())
        {
            continue;
        }
        things.push(Thing::new(bottom, top, foot, &frame, Some((d.min, d.max))));
    }
    for thing in &things {
        let (top, foot, f) = (thing.top, thing.foot, thing.at);
        let (first, step_m) = thing.rays();
        // The ground straight behind the thing (seen from the camera) is hidden by the thing
        // itself, whose dark pixels would pass for a shadow there: those rays are left out.
        let behind = f.x.atan2(-f.y);
        let share: Vec<Option<f32>> = (0..bins)
            .map(|i| {
                let a = (i as f32 + 0.5) * std::f32::consts::TAU / bins as f32;
                if angle_between(a, behind) < 25f32.to_radians() {
                    return None;
                }
                let (mut dark, mut n) = (0, 0);
                for step in 0..14 {
                    let t = first + step_m * step as f32;
                    let Some(px) = pixel(f + along(a) * t) else {
                        continue;
                    };
                    if thing.covers(px) {
                        continue;
                    }
                    if let Some((_, sh)) = near(px) {
                        n += 1;
                        dark += sh as u32;
                    }
                }
                (n >= 5).then(|| dark as f32 / n as f32)
            })
            .collect();
        let known: Vec<f32> = share.iter().flatten().copied().collect();
        if known.len() < bins / 2 {
            continue;
        }
        let mut sorted = known.clone();
        sorted.sort_by(f32::total_cmp);
        let median = sorted[sorted.len() / 2];
        let Some((darkest, peak)) = share
            .iter()
            .enumerate()
            .filter_map(|(i, s)| s.map(|s| (i, s)))
            .max_by(|a, b| a.1.total_cmp(&b.1))
        else {
            continue;
        };
        // A shadow as wide as a person is wide in angle near the foot: several rays side by
        // side are as dark as the darkest. Its direction is the middle of that run.
        let as_dark = |j: usize| share[j % bins].is_some_and(|s| s >= peak - 1e-3);
        let run = |step: usize| {
            (1..bins / 4)
                .take_while(|&d| as_dark(darkest + step * d))
                .count()
        };
        let (left, right) = (run(bins - 1), run(1));
        let centre = darkest as f32 + 0.5 * (right as f32 - left as f32);
        let best = (centre.round() as usize) % bins;
        // A thin thing's shadow is narrow: 20-30 degrees to either side the ground is lit. A
        // facade's or a canopy's shadow band is wide and says nothing of the direction.
        let lit_beside = thing.beside().all(|d| {
            [best + d, best + bins - d]
                .iter()
                .all(|&j| share[j % bins].is_none_or(|s| s < 0.4))
        });
        // (Paving joints and cracks in the shadow mask darken every ray a little: the median
        // ray may be up to a third dark.)
        if peak < 0.6 || median > MAX_MEDIAN_SHARE || !lit_beside {
            continue;
        }
        let a = (centre + 0.5) * std::f32::consts::TAU / bins as f32;
        // And thin in metres: 0.6 m to either side of it the ground is lit, where a facade's
        // shadow band along its base (narrow in angle seen from a foot at its edge) is dark on
        // one side.
        let side = Vec2::new(-along(a).y, along(a).x);
        let thin = [1.0f32, 1.5, 2.0]
            .iter()
            .filter(|&&t| {
                [-0.6f32, 0.6].iter().all(|&off| {
                    matches!(
                        pixel(f + along(a) * t + side * off).and_then(near),
                        Some((_, false))
                    )
                })
            })
            .count()
            >= 2;
        if !thin {
            continue;
        }
        tracing::debug!(
            "cast shadow: foot at ({:.1}, {:.1}) m, shadow azimuth {:.0} deg, peak {peak:.2}, median {median:.2}",
            f.x,
            f.y,
            a.to_degrees()
        );
        votes.push((a, peak - median, f, thing.body.is_some()));
        // Elevation: the shadow's end along this ray against the thing's height.
        // (A little to either side too: the ray is only as true as its 2.5-degree bin.)
        let mut end = None;
        'walk: for step in 0..150 {
            let t = first + 0.1 * step as f32;
            let mut lit_ground = 0;
            for off in [-0.15f32, 0.0, 0.15] {
                let px = pixel(f + along(a) * t + side * off);
                if px.is_some_and(|px| thing.covers(px)) {
                    continue 'walk;
                }
                match px.and_then(near) {
                    Some((_, true)) => continue 'walk,
                    Some((_, false)) => lit_ground += 1,
                    None => {}
                }
            }
            if lit_ground == 0 {
                break; // out of view or off the ground: the end is not seen
            }
            end = Some(t);
            break;
        }
        // A thing that leaves the photo at its top edge is taller than it looks: its length
        // says nothing of the elevation.
        let cut_off = top.y < 3.0;
        if let Some(len) = end.filter(|_| !cut_off) {
            // Height of the thing's top above the foot: where the foot's vertical meets it.
            let height = height_at_row(k, foot, up, top.y);
            // A short segment is often part of its thing only, a short shadow one cut by a
            // gap in the mask: neither measures the sun.
            if let Some(hgt) = height.filter(|&x| x >= thing.min_height() && len >= 1.0) {
                tracing::debug!(
                    "cast shadow: {hgt:.1} m tall, shadow {len:.1} m long: elevation {:.0} deg",
                    hgt.atan2(len).to_degrees()
                );
                elevations.push((a, hgt.atan2(len).to_degrees()));
            }
        }
    }
    // The strongest cluster of azimuths within +-10 degrees.
    let cluster = |a: f32| {
        votes
            .iter()
            .filter(|v| angle_between(v.0, a) < 10f32.to_radians())
            .map(|v| v.1)
            .sum::<f32>()
    };
    let (centre, _) = votes
        .iter()
        .map(|v| (v.0, cluster(v.0)))
        .max_by(|a, b| a.1.total_cmp(&b.1))?;
    let members: Vec<&(f32, f32, Vec2, bool)> = votes
        .iter()
        .filter(|v| angle_between(v.0, centre) < 10f32.to_radians())
        .collect();
    // Distinct things (a pole's two edges are one), and how clear the best is.
    let mut things_agreeing: Vec<(Vec2, bool)> = Vec::new();
    for m in &members {
        if things_agreeing.iter().all(|t| t.0.distance(m.2) > 0.5) {
            things_agreeing.push((m.2, m.3));
        }
    }
    // One person alone never says it: a person's dark clothes, bag or the kerb at their feet
    // pass for a shadow too easily (a Cityscapes photo's one walker gave the sun behind the
    // camera under a high sun).
    let clearest = members
        .iter()
        .filter(|m| !m.3)
        .map(|m| m.1)
        .fold(0.0, f32::max);
    if things_agreeing.len() < 2 && clearest < SINGLE_THING_CLARITY {
        return None;
    }
    // Weighted circular mean of the cluster.
    let mean = members
        .iter()
        .map(|v| Vec2::new(v.0.sin(), v.0.cos()) * v.1)
        .sum::<Vec2>();
    let shadow_az = mean.x.atan2(mean.y);
    let mut els: Vec<f32> = elevations
        .iter()
        .filter(|e| angle_between(e.0, shadow_az) < 10f32.to_radians())
        .map(|e| e.1)
        .collect();
    els.sort_by(f32::total_cmp);
    let sun_az = (shadow_az.to_degrees() + 180.0 + 180.0).rem_euclid(360.0) - 180.0;
    Some(CastShadowSun {
        azimuth_deg: sun_az,
        // One length alone is too easily a shadow cut short by another: two at least.
        elevation_deg: (els.len() >= 2).then(|| els[els.len() / 2]),
        feet: things_agreeing.len(),
        people: things_agreeing.iter().filter(|t| t.1).count(),
    })
}

fn angle_between(a: f32, b: f32) -> f32 {
    let d = (a - b).rem_euclid(std::f32::consts::TAU);
    d.min(std::f32::consts::TAU - d)
}

/// Height above `foot` (camera coordinates) of the point of its vertical that projects to row
/// `row`, by bisection (the projection's row falls monotonically with height).
fn height_at_row(k: &Intrinsics, foot: Vec3, up: Vec3, row: f32) -> Option<f32> {
    let y = |hgt: f32| k.project(foot + up * hgt).map(|p| p.y);
    let (mut lo, mut hi) = (0.0f32, 30.0f32);
    if y(hi)? > row || y(lo)? < row {
        return None;
    }
    for _ in 0..40 {
        let mid = 0.5 * (lo + hi);
        if y(mid)? > row {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(0.5 * (lo + hi))
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::Luma;

    /// A level camera 1.6 m up over lit ground, with poles (feet at ground-frame x, z, height)
    /// casting shadows 0.2 m wide away from a sun at `az`, `el` degrees.
    fn scene(
        poles: &[(f32, f32, f32)],
        az: f32,
        el: f32,
    ) -> (Vec<Segment>, GrayImage, GrayImage, Intrinsics, GroundPlane) {
        scene_of(poles, 0.2, az, el)
    }

    /// [`scene`] with shadows `width` metres wide.
    fn scene_of(
        poles: &[(f32, f32, f32)],
        width: f32,
        az: f32,
        el: f32,
    ) -> (Vec<Segment>, GrayImage, GrayImage, Intrinsics, GroundPlane) {
        let (w, h) = (800, 600);
        let k = Intrinsics::from_hfov(w, h, 70.0);
        let plane = GroundPlane::from_pose(1.6, 8f32.to_radians(), 0.0);
        let frame = GroundFrame::new(&plane);
        let mut labels = GrayImage::new(w, h);
        let mut shadow = GrayImage::new(w, h);
        let away = along((az + 180.0).to_radians());
        for y in 0..h {
            for x in 0..w {
                let Some(p) = plane.intersect(&k, Vec2::new(x as f32, y as f32)) else {
                    continue;
                };
                labels.put_pixel(x, y, Luma([Label::Walkable.id()]));
                let g = frame.to_world(p);
                let g = Vec2::new(g.x, g.z);
                for &(px, pz, hgt) in poles {
                    let d = g - Vec2::new(px, pz);
                    let t = d.dot(away);
                    let across = (d - away * t).length();
                    if t > 0.0 && t < hgt / el.to_radians().tan() && across < width / 2.0 {
                        shadow.put_pixel(x, y, Luma([255]));
                    }
                }
            }
        }
        let segments = poles
            .iter()
            .map(|&(px, pz, hgt)| {
                let foot = frame.to_camera(Vec3::new(px, 0.0, pz));
                let top = frame.to_camera(Vec3::new(px, hgt, pz));
                Segment {
                    a: k.project(foot).unwrap() - Vec2::new(0.0, 1.0),
                    b: k.project(top).unwrap(),
                }
            })
            .collect();
        (segments, labels, shadow, k, plane)
    }

    #[test]
    fn poles_shadows_give_the_sun() {
        let poles = [(-3.0, -9.0, 3.5), (2.5, -12.0, 4.0), (-1.0, -16.0, 3.0)];
        for (az, el) in [
            (-120.0f32, 35.0f32),
            (60.0, 50.0),
            (150.0, 30.0),
            (-30.0, 45.0),
        ] {
            let (segs, labels, shadow, k, plane) = scene(&poles, az, el);
            let est = sun_from_cast_shadows(&segs, &[], &labels, &shadow, &k, &plane)
                .unwrap_or_else(|| panic!("no estimate for {az}/{el}"));
            let err = angle_between(est.azimuth_deg.to_radians(), az.to_radians()).to_degrees();
            assert!(err < 5.0, "azimuth {} for {az}", est.azimuth_deg);
            assert!(est.feet >= 2, "{} feet", est.feet);
            let e = est.elevation_deg.expect("shadow ends in view");
            assert!((e - el).abs() < 5.0, "elevation {e} for {el}");
        }
    }

    #[test]
    fn one_clear_pole_on_jointed_paving_gives_the_sun() {
        let (az, el) = (-20.0f32, 40.0f32);
        let (segs, labels, mut shadow, k, plane) = scene(&[(-0.5, -9.0, 5.0)], az, el);
        // Paving joints that pass for shadow: 3 cm lines on a 0.6 m grid on the ground.
        let frame = GroundFrame::new(&plane);
        for (x, y, p) in shadow.enumerate_pixels_mut() {
            if let Some(c) = plane.intersect(&k, Vec2::new(x as f32, y as f32)) {
                let g = frame.to_world(c);
                let joint = |v: f32| (v / 0.6 + 0.25).rem_euclid(1.0) < 0.05;
                if joint(g.x) || joint(g.z) {
                    *p = Luma([255]);
                }
            }
        }
        let est = sun_from_cast_shadows(&segs, &[], &labels, &shadow, &k, &plane).expect("a sun");
        let err = angle_between(est.azimuth_deg.to_radians(), az.to_radians()).to_degrees();
        assert!(err < 5.0, "azimuth {}", est.azimuth_deg);
        assert_eq!(est.feet, 1);
    }

    #[test]
    fn no_shadows_or_one_big_shadow_tell_nothing() {
        let poles = [(-3.0, -9.0, 3.5), (2.5, -12.0, 4.0)];
        let (segs, labels, _, k, plane) = scene(&poles, 40.0, 40.0);
        let none = GrayImage::new(labels.width(), labels.height());
        assert!(sun_from_cast_shadows(&segs, &[], &labels, &none, &k, &plane).is_none());
        let all = GrayImage::from_pixel(labels.width(), labels.height(), Luma([255]));
        assert!(sun_from_cast_shadows(&segs, &[], &labels, &all, &k, &plane).is_none());
    }

    /// The detector's boxes of people (feet at ground-frame x, z, height; 0.5 m wide) in a
    /// [`scene_of`], their pixels labelled as standing things, as a label map has them.
    fn people_in(
        people: &[(f32, f32, f32)],
        labels: &mut GrayImage,
        k: &Intrinsics,
        plane: &GroundPlane,
    ) -> Vec<Detection> {
        let frame = GroundFrame::new(plane);
        let boxes: Vec<Detection> = people
            .iter()
            .map(|&(x, z, hgt)| {
                let p = |dx: f32, y: f32| k.project(frame.to_camera(Vec3::new(x + dx, y, z)));
                let (lo, hi) = (p(-0.25, hgt).unwrap(), p(0.25, 0.0).unwrap());
                Detection {
                    class: Class::Person,
                    score: 0.9,
                    min: lo,
                    max: hi,
                }
            })
            .collect();
        for (x, y, l) in labels.enumerate_pixels_mut() {
            let px = Vec2::new(x as f32, y as f32);
            if boxes
                .iter()
                .any(|d| px.cmpge(d.min).all() && px.cmplt(d.max - Vec2::new(0.0, 1.0)).all())
            {
                *l = Luma([Label::Obstacle.id()]);
            }
        }
        boxes
    }

    #[test]
    fn the_photos_people_s_shadows_give_the_sun_and_their_lengths_its_elevation() {
        let people = [(-3.0, -7.0, 1.75), (0.5, -11.0, 1.65), (3.5, -8.0, 1.8)];
        for (az, el) in [(-120.0f32, 30.0f32), (60.0, 25.0), (-30.0, 35.0)] {
            let (_, mut labels, shadow, k, plane) = scene_of(&people, 0.45, az, el);
            let found = people_in(&people, &mut labels, &k, &plane);
            let est = sun_from_cast_shadows(&[], &found, &labels, &shadow, &k, &plane)
                .unwrap_or_else(|| panic!("no estimate for {az}/{el}"));
            let err = angle_between(est.azimuth_deg.to_radians(), az.to_radians()).to_degrees();
            assert!(err < 6.0, "azimuth {} for {az}", est.azimuth_deg);
            assert_eq!((est.feet, est.people), (3, 3));
            let e = est.elevation_deg.expect("shadows end in view");
            assert!((e - el).abs() < 5.0, "elevation {e} for {el}");
        }
    }

    #[test]
    fn one_person_people_on_bicycles_or_the_shade_round_their_feet_tell_nothing() {
        let people = [(-3.0, -7.0, 1.75), (0.5, -11.0, 1.65)];
        let (_, mut labels, shadow, k, plane) = scene_of(&people, 0.45, -120.0, 30.0);
        let mut found = people_in(&people, &mut labels, &k, &plane);
        assert!(sun_from_cast_shadows(&[], &found, &labels, &shadow, &k, &plane).is_some());
        // One person alone, however clear their shadow.
        assert!(sun_from_cast_shadows(&[], &found[..1], &labels, &shadow, &k, &plane).is_none());
        // Riders: a bicycle's box over the lower half of each.
        let bikes: Vec<Detection> = found
            .iter()
            .map(|d| Detection {
                class: Class::Bicycle,
                min: Vec2::new(d.min.x, 0.5 * (d.min.y + d.max.y)),
                ..*d
            })
            .collect();
        found.extend(bikes);
        assert!(sun_from_cast_shadows(&[], &found, &labels, &shadow, &k, &plane).is_none());
        // An overcast day: a dark ring of shade 0.5 m round each foot, no direction.
        let frame = GroundFrame::new(&plane);
        let mut shade = GrayImage::new(labels.width(), labels.height());
        for (x, y, p) in shade.enumerate_pixels_mut() {
            if let Some(c) = plane.intersect(&k, Vec2::new(x as f32, y as f32)) {
                let g = frame.to_world(c);
                if people
                    .iter()
                    .any(|&(px, pz, _)| Vec2::new(g.x - px, g.z - pz).length() < 0.5)
                {
                    *p = Luma([255]);
                }
            }
        }
        let found = people_in(&people, &mut labels, &k, &plane);
        assert!(sun_from_cast_shadows(&[], &found, &labels, &shade, &k, &plane).is_none());
    }
}
