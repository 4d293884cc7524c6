//! The classical road/sidewalk split: where no segmentation model says which ground is road, the
//! ground's colour is read across the street.
//!
//! 1. Ground pixels (2 to 30 m ahead) are lifted onto the ground plane and binned by their
//!    lateral position, 0.25 m bins, in a street frame turned by an angle about the vertical.
//! 2. The angle (within 20 degrees of the view direction) is the one whose lateral bins explain
//!    the most brightness variance: there, curbs and surfaces run along the bins.
//! 3. Boundaries (curbs) are where the median brightness of the metre on one side differs from
//!    the metre on the other by a third; medians so that painted lines do not count.
//! 4. The road is the band between boundaries 5 to 25 m wide that is darkest and most even
//!    along the street (asphalt is darker than paving; facades below the horizon are uneven);
//!    none such and the ground stays walkable (a plaza, a pedestrian street).

use glam::{Vec2, Vec3};
use image::{GrayImage, Luma, RgbImage};

use crate::scene::bev::to_sim;
use crate::scene::{GroundFrame, GroundPlane, Intrinsics, Label};

/// The street frame: lateral `u` and forward `v` (metres) from the ground frame's (x, z).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StreetFrame {
    /// Turn of the street's axis from the view direction, radians (positive: toward +x).
    pub angle: f32,
}

impl StreetFrame {
    /// (u, v): across the street (right positive) and along it (forward positive).
    pub fn uv(&self, xz: Vec2) -> Vec2 {
        let (s, c) = self.angle.sin_cos();
        // Forward is -z; the axis turned by `angle` toward +x is (s, -c).
        let along = Vec2::new(s, -c);
        let across = Vec2::new(c, s);
        Vec2::new(xz.dot(across), xz.dot(along))
    }

    /// Back to the ground frame's (x, z).
    pub fn xz(&self, uv: Vec2) -> Vec2 {
        let (s, c) = self.angle.sin_cos();
        Vec2::new(c, s) * uv.x + Vec2::new(s, -c) * uv.y
    }
}

/// What the split found.
#[derive(Clone, Debug, PartialEq)]
pub struct RoadSplit {
    pub frame: StreetFrame,
    /// Lateral extent of the road, metres (u0 < u1).
    pub road: Option<(f32, f32)>,
    /// Lateral positions of the boundaries found (curbs, edges).
    pub boundaries: Vec<f32>,
}

const BIN: f32 = 0.25;
/// How much darker (0..1 brightness) a band with a lane line in it counts.
const PAINT_BONUS: f32 = 0.15;
const HALF_WIDTH: f32 = 20.0;
/// Paint is told from the paving within this many metres of it, either side.
const PAINT_REFERENCE: f32 = 1.0;
const NEAR: f32 = 2.0;
const FAR: f32 = 30.0;

/// Brightness (Rec. 601 luma) in 0..1.
pub fn luminance(p: &image::Rgb<u8>) -> f32 {
    (0.299 * p[0] as f32 + 0.587 * p[1] as f32 + 0.114 * p[2] as f32) / 255.0
}

/// Every `step`-th pixel (in both directions) whose label passes `keep` and that lies on the
/// ground plane, with its ground point (x, z) in the ground frame.
pub fn ground_points(
    labels: &GrayImage,
    k: &Intrinsics,
    plane: &GroundPlane,
    step: u32,
    keep: impl Fn(Label) -> bool,
) -> Vec<(u32, u32, Vec2)> {
    let frame = GroundFrame::new(plane);
    let (w, h) = labels.dimensions();
    let mut out = Vec::new();
    for y in (0..h).step_by(step as usize) {
        for x in (0..w).step_by(step as usize) {
            if !Label::from_id(labels.get_pixel(x, y)[0]).is_some_and(&keep) {
                continue;
            }
            if let Some(p) = plane.intersect(k, Vec2::new(x as f32, y as f32)) {
                out.push((x, y, to_sim(&frame, p)));
            }
        }
    }
    out
}

/// Ground samples: (x, z) on the ground and brightness, every `step` pixels.
fn samples(
    img: &RgbImage,
    labels: &GrayImage,
    k: &Intrinsics,
    plane: &GroundPlane,
    step: u32,
) -> Vec<(Vec2, f32)> {
    ground_points(labels, k, plane, step, Label::is_ground)
        .into_iter()
        .filter(|(_, _, xz)| (NEAR..=FAR).contains(&-xz.y) && xz.x.abs() <= HALF_WIDTH + 10.0)
        .map(|(x, y, xz)| (xz, luminance(img.get_pixel(x, y))))
        .collect()
}

/// Per lateral bin: mean brightness and count.
fn profile(samples: &[(Vec2, f32)], frame: StreetFrame) -> Vec<(f32, u32)> {
    let n = (2.0 * HALF_WIDTH / BIN) as usize;
    let mut bins = vec![(0.0f32, 0u32); n];
    for &(xz, l) in samples {
        let uv = frame.uv(xz);
        let i = ((uv.x + HALF_WIDTH) / BIN).floor();
        if i >= 0.0 && (i as usize) < n {
            let b = &mut bins[i as usize];
            b.0 += l;
            b.1 += 1;
        }
    }
    for b in &mut bins {
        if b.1 > 0 {
            b.0 /= b.1 as f32;
        }
    }
    bins
}

/// Per lateral bin: median brightness, count, interquartile range along the street, and
/// whether bright paint runs along it: its 90th percentile far above the paving's brightness
/// there, the median of the medians of the bins within [`PAINT_REFERENCE`] metres (its own
/// median would do for asphalt, but a dark thing in one bin, a bollard's foot or a pole's
/// shadow along the street, lowers it until the paving itself looks like paint).
fn median_profile(samples: &[(Vec2, f32)], frame: StreetFrame) -> Vec<(f32, u32, f32, bool)> {
    let n = (2.0 * HALF_WIDTH / BIN) as usize;
    let mut values: Vec<Vec<f32>> = vec![Vec::new(); n];
    for &(xz, l) in samples {
        let i = ((frame.uv(xz).x + HALF_WIDTH) / BIN).floor();
        if i >= 0.0 && (i as usize) < n {
            values[i as usize].push(l);
        }
    }
    let stats: Vec<Option<(f32, u32, f32, f32)>> = values
        .into_iter()
        .map(|mut v| {
            v.sort_by(f32::total_cmp);
            let c = v.len();
            (c > 0).then(|| (v[c / 2], c as u32, v[c * 3 / 4] - v[c / 4], v[c * 9 / 10]))
        })
        .collect();
    let reach = (PAINT_REFERENCE / BIN) as usize;
    (0..n)
        .map(|i| {
            let Some((m, c, iqr, p90)) = stats[i] else {
                return (0.0, 0, 0.0, false);
            };
            let around: Vec<f32> = (i.saturating_sub(reach)..(i + reach + 1).min(n))
                .filter_map(|j| stats[j].map(|s| s.0))
                .collect();
            let paving = median(around).unwrap_or(m);
            (m, c, iqr, p90 > 1.5 * paving && p90 > paving + 0.15)
        })
        .collect()
}

/// Brightness variance explained by the lateral bins.
fn explained(bins: &[(f32, u32)]) -> f32 {
    let total: u32 = bins.iter().map(|b| b.1).sum();
    if total == 0 {
        return 0.0;
    }
    let mean = bins.iter().map(|b| b.0 * b.1 as f32).sum::<f32>() / total as f32;
    bins.iter()
        .map(|b| b.1 as f32 * (b.0 - mean).powi(2))
        .sum::<f32>()
        / total as f32
}

fn median(mut v: Vec<f32>) -> Option<f32> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f32::total_cmp);
    Some(v[v.len() / 2])
}

/// Find the road across the street (see the module docs).
pub fn split_road(
    img: &RgbImage,
    labels: &GrayImage,
    k: &Intrinsics,
    plane: &GroundPlane,
) -> RoadSplit {
    let s = samples(img, labels, k, plane, 2);
    let frame = (-20..=20)
        .map(|d| {
            let f = StreetFrame {
                angle: (d as f32).to_radians(),
            };
            (f, explained(&profile(&s, f)))
        })
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .expect("a non-empty range")
        .0;
    // Medians along the street: a crosswalk or a marking covering part of a bin's length does
    // not move it.
    let bins = median_profile(&s, frame);
    let min_count = 8;
    let valid = |i: usize| bins[i].1 >= min_count;
    // Boundaries: median of the metre left against the metre right.
    let window = (1.0 / BIN) as usize;
    let side_medians = |i: usize| {
        let left = median(
            (i - window..i)
                .filter(|&j| valid(j))
                .map(|j| bins[j].0)
                .collect(),
        );
        let right = median(
            (i..i + window)
                .filter(|&j| valid(j))
                .map(|j| bins[j].0)
                .collect(),
        );
        (left, right)
    };
    let mut strength = vec![0.0f32; bins.len()];
    for (i, st) in strength
        .iter_mut()
        .enumerate()
        .take(bins.len().saturating_sub(window))
        .skip(window)
    {
        if let (Some(a), Some(b)) = side_medians(i) {
            let r = (a - b).abs() / a.max(b).max(1e-3);
            if r > 0.33 {
                *st = r;
            }
        }
    }
    // Local maxima within a metre.
    let mut boundaries = Vec::new();
    for i in 0..bins.len() {
        if strength[i] > 0.0
            && (i.saturating_sub(window)..(i + window).min(bins.len()))
                .all(|j| strength[j] <= strength[i] && (strength[j] < strength[i] || j >= i))
        {
            boundaries.push(i);
        }
    }
    // Bands between consecutive boundaries (and the ends of the data).
    let first = (0..bins.len()).find(|&i| valid(i));
    let last = (0..bins.len()).rev().find(|&i| valid(i));
    let mut road = None;
    if let (Some(first), Some(last)) = (first, last) {
        let mut edges = vec![first];
        edges.extend(
            boundaries
                .iter()
                .copied()
                .filter(|&b| b > first && b < last),
        );
        edges.push(last + 1);
        let mut best: Option<(f32, usize, usize)> = None;
        // Bands between boundaries, and runs of up to three of them (a lane line, or a
        // building's shadow along one lane, splits a road).
        let spans = (0..edges.len())
            .flat_map(|i| (i + 1..(i + 4).min(edges.len())).map(move |j| (i, j)))
            .map(|(i, j)| (edges[i], edges[j]));
        for (a, b) in spans {
            let width = (b - a) as f32 * BIN;
            if !(5.0..=25.0).contains(&width) {
                continue;
            }
            let Some(l) = median((a..b).filter(|&j| valid(j)).map(|j| bins[j].0).collect()) else {
                continue;
            };
            // Asphalt is dark and even along the street; facades seen below the horizon (and
            // projected onto the ground behind them) are uneven: windows and walls.
            let spread =
                median((a..b).filter(|&j| valid(j)).map(|j| bins[j].2).collect()).unwrap_or(1.0);
            // Lane lines are painted on roads: a band with one inside it (not at its edges,
            // where curbs are bright) counts as darker.
            let margin = (0.5 / BIN) as usize;
            let painted = (a + margin..b.saturating_sub(margin)).any(|j| valid(j) && bins[j].3);
            let l = l + spread - if painted { PAINT_BONUS } else { 0.0 };
            // Bounded by a real boundary on at least one side (a plaza has none). Facades seen
            // below the horizon are no longer ground here (the free-space boundary).
            let bounded = boundaries.contains(&a) || boundaries.contains(&b);
            if bounded && best.is_none_or(|(bl, _, _)| l < bl) {
                best = Some((l, a, b));
            }
        }
        road = best.map(|(_, a, b)| (a as f32 * BIN - HALF_WIDTH, b as f32 * BIN - HALF_WIDTH));
    }
    RoadSplit {
        frame,
        road,
        boundaries: boundaries
            .iter()
            .map(|&i| i as f32 * BIN - HALF_WIDTH)
            .collect(),
    }
}

/// Relabel walkable ground whose lateral position falls in the road band as drivable.
pub fn apply(
    split: &RoadSplit,
    labels: &mut GrayImage,
    k: &Intrinsics,
    plane: &GroundPlane,
) -> usize {
    let Some((u0, u1)) = split.road else {
        return 0;
    };
    let on_road: Vec<(u32, u32)> = ground_points(labels, k, plane, 1, |l| l == Label::Walkable)
        .into_iter()
        .filter(|&(_, _, xz)| (u0..u1).contains(&split.frame.uv(xz).x))
        .map(|(x, y, _)| (x, y))
        .collect();
    for &(x, y) in &on_road {
        labels.put_pixel(x, y, Luma([Label::Drivable.id()]));
    }
    on_road.len()
}

/// The lateral extent (5th to 95th percentile) of the drivable pixels 2 to 30 m ahead, in the
/// street frame: the road band of a label map.
pub fn drivable_band(
    labels: &GrayImage,
    k: &Intrinsics,
    plane: &GroundPlane,
    street: StreetFrame,
) -> Option<(f32, f32)> {
    let mut us: Vec<f32> = ground_points(labels, k, plane, 2, Label::is_drivable)
        .into_iter()
        .map(|(_, _, xz)| street.uv(xz))
        .filter(|uv| (NEAR..FAR).contains(&uv.y))
        .map(|uv| uv.x)
        .collect();
    if us.len() < 50 {
        return None;
    }
    us.sort_by(f32::total_cmp);
    let (a, b) = (us[us.len() / 20], us[us.len() * 19 / 20]);
    (b - a >= 3.0).then_some((a, b))
}

/// Painted lines along the road band `band` (street frame `street`): the lateral positions,
/// metres, of the drivable bins (2 to 30 m ahead) along which bright paint runs (a lane line,
/// an edge line, a dashed centre line: the bin's 90th percentile far above its median), at
/// least half a metre in from the band's edges (a kerb's bright face is not paint). A road
/// has them; a lane of cobbles or setts, a piazza's bricks, a pedestrian street's slabs have
/// none.
pub fn lane_lines(
    img: &RgbImage,
    labels: &GrayImage,
    k: &Intrinsics,
    plane: &GroundPlane,
    street: StreetFrame,
    band: (f32, f32),
) -> Vec<f32> {
    let s: Vec<(Vec2, f32)> = ground_points(labels, k, plane, 1, |l| l == Label::Drivable)
        .into_iter()
        .filter(|(_, _, xz)| (NEAR..=FAR).contains(&street.uv(*xz).y))
        .map(|(x, y, xz)| (xz, luminance(img.get_pixel(x, y))))
        .collect();
    // A line's bin sees its paint over a good stretch of the street: at least this many
    // samples (a metre or two of a far bin's length).
    const MIN_SAMPLES: u32 = 40;
    median_profile(&s, street)
        .into_iter()
        .enumerate()
        .filter(|(_, (_, n, _, paint))| *paint && *n >= MIN_SAMPLES)
        .map(|(i, _)| (i as f32 + 0.5) * BIN - HALF_WIDTH)
        .filter(|&u| u > band.0 + 0.5 && u < band.1 - 0.5)
        .collect()
}

/// How much of the drivable ground 2 to 15 m ahead is busy at the pixel's scale (`gravel`'s
/// detail over its floor): setts, cobbles and slabs' joints against asphalt's smooth grain.
pub fn paving_texture(
    img: &RgbImage,
    labels: &GrayImage,
    k: &Intrinsics,
    plane: &GroundPlane,
) -> f32 {
    let detail = crate::reconstruct::gravel::detail(img);
    let w = img.width() as usize;
    let (mut busy, mut all) = (0usize, 0usize);
    for (x, y, xz) in ground_points(labels, k, plane, 2, |l| l == Label::Drivable) {
        if (2.0..15.0).contains(&-xz.y) {
            all += 1;
            busy += usize::from(
                detail[y as usize * w + x as usize] > crate::reconstruct::gravel::BUSY_FLOOR,
            );
        }
    }
    busy as f32 / all.max(1) as f32
}

/// A camera-coordinate ground point from street-frame (u, v).
pub fn street_to_camera(frame: &GroundFrame, street: StreetFrame, uv: Vec2) -> Vec3 {
    crate::scene::bev::from_sim(frame, street.xz(uv))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn street_frame_round_trips_and_turns_the_right_way() {
        let f = StreetFrame {
            angle: 10f32.to_radians(),
        };
        let xz = Vec2::new(1.5, -7.0);
        assert!((f.xz(f.uv(xz)) - xz).length() < 1e-5);
        // Straight ahead along the turned axis is v > 0, u = 0.
        let ahead = f.xz(Vec2::new(0.0, 10.0));
        assert!(ahead.x > 0.0 && ahead.y < 0.0);
        assert!(f.uv(ahead).x.abs() < 1e-5);
    }

    #[test]
    fn a_dark_band_between_light_paving_is_the_road() {
        // A synthetic level camera 1.6 m up over a street whose road (dark) spans u in [-6, 2].
        let (w, h) = (480, 320);
        let k = Intrinsics::centred(w, h, 300.0);
        let plane = GroundPlane::from_pose(1.6, 0.15, 0.0);
        let frame = GroundFrame::new(&plane);
        let street = StreetFrame {
            angle: 6f32.to_radians(),
        };
        let mut labels = GrayImage::new(w, h);
        let img = RgbImage::from_fn(w, h, |x, y| {
            let Some(p) = plane.intersect(&k, Vec2::new(x as f32, y as f32)) else {
                return image::Rgb([150, 180, 220]);
            };
            labels.put_pixel(x, y, Luma([Label::Walkable.id()]));
            let uv = street.uv(to_sim(&frame, p));
            // A painted line inside the road must not split it.
            if (uv.x + 2.0).abs() < 0.08 {
                return image::Rgb([200, 200, 200]);
            }
            if (-6.0..2.0).contains(&uv.x) {
                image::Rgb([40, 40, 45])
            } else {
                image::Rgb([150, 145, 140])
            }
        });
        let split = split_road(&img, &labels, &k, &plane);
        // The angle search's optimum is flat to a few degrees (the bins are 0.25 m wide).
        assert!(
            (split.frame.angle.to_degrees() - 6.0).abs() <= 2.5,
            "{split:?}"
        );
        let (u0, u1) = split.road.expect("a road");
        assert!(
            (u0 + 6.0).abs() < 0.6 && (u1 - 2.0).abs() < 0.6,
            "{split:?}"
        );
        // Uniform paving: no road.
        let plaza = RgbImage::from_pixel(w, h, image::Rgb([150, 145, 140]));
        assert_eq!(split_road(&plaza, &labels, &k, &plane).road, None);
    }

    #[test]
    fn a_painted_line_along_the_road_is_found_and_setts_have_none() {
        // A level camera 1.6 m up over a road u in [-4, 4] labelled drivable: asphalt with a
        // dashed centre line (3 m of paint every 9 m), or setts (a bright top, dark joints,
        // every 0.12 m both ways) with no paint.
        let (w, h) = (640, 400);
        let k = Intrinsics::centred(w, h, 400.0);
        let plane = GroundPlane::from_pose(1.6, 0.15, 0.0);
        let frame = GroundFrame::new(&plane);
        let street = StreetFrame { angle: 0.0 };
        let render = |paint: &dyn Fn(Vec2) -> [u8; 3]| {
            let mut labels = GrayImage::new(w, h);
            let img = RgbImage::from_fn(w, h, |x, y| {
                let Some(p) = plane.intersect(&k, Vec2::new(x as f32, y as f32)) else {
                    return image::Rgb([150, 180, 220]);
                };
                let uv = street.uv(to_sim(&frame, p));
                if uv.x.abs() < 4.0 {
                    labels.put_pixel(x, y, Luma([Label::Drivable.id()]));
                }
                image::Rgb(paint(uv))
            });
            lane_lines(&img, &labels, &k, &plane, street, (-4.0, 4.0))
        };
        let marked = render(&|uv| {
            if uv.x.abs() < 0.075 && uv.y.rem_euclid(9.0) < 3.0 {
                [210, 210, 210]
            } else {
                [50, 50, 55]
            }
        });
        assert!(
            !marked.is_empty() && marked.iter().all(|u| u.abs() < 0.4),
            "{marked:?}"
        );
        let setts = render(&|uv| {
            let joint = |v: f32| v.rem_euclid(0.12) < 0.02;
            if joint(uv.x) || joint(uv.y) {
                [70, 68, 66]
            } else {
                [120, 116, 110]
            }
        });
        assert!(setts.is_empty(), "{setts:?}");
        // Even paving with something dark along one bin (a bollard's foot, a post's shadow):
        // the bin's median drops, its brightest tenth is still only the paving.
        let dark_strip = render(&|uv| {
            if (-1.2..-1.0).contains(&uv.x) && (2.0..20.0).contains(&uv.y) {
                [40, 40, 40]
            } else {
                [110, 106, 100]
            }
        });
        assert!(dark_strip.is_empty(), "{dark_strip:?}");
    }
}
