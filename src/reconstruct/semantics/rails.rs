//! Tram and railway tracks on ground the label map calls sidewalk or road. CamVid, which the
//! first street segmentation was trained on, has no rail class: beside KITTI's road the tram's
//! track bed was labelled sidewalk between its stones and people walked along the rails; the
//! street model knows rail track but rarely says it (Cityscapes labels few), and calls a bed
//! road. A track has a signature nothing else on the ground has: two long straight lines on
//! the ground exactly one gauge apart (1.435 m), with no line as strong between them.
//!
//! 1. Edges: pixels of walkable or drivable ground within [`MAX_DISTANCE`] whose luminance
//!    gradient is over [`EDGE_MIN`] (street trams' rails in asphalt are found too, and step 3
//!    keeps them: cars drive over them).
//! 2. A Hough transform on the ground plane: each edge pixel votes for the line through its
//!    ground point along its own direction there (the image edge carried onto the ground;
//!    within [`ANGLE_SPREAD`], and within [`MAX_TURN`] of the view's forward), weighted by the
//!    ground length the pixel spans along the view (so a vote counts metres of edge and the
//!    far half of a track counts about as much as the near half).
//! 3. Tracks: pairs of lines of one direction a gauge apart ([`GAUGE`]), each at least
//!    [`MIN_LINE`] metres of edge, with no line between them half as strong (a pavement's
//!    joints repeat at every slab) and stones between them (over [`BED_BUSY`] of the ground
//!    between busy against the road at its distance, as `gravel` tells ballast from asphalt,
//!    by [`BED_RATIO`]), strongest pair first, at most
//!    [`MAX_TRACKS`].
//! 4. Neighbours: a rail's line parallel to a found track, [`NEIGHBOUR_GAP`] to
//!    [`TRACK_SPACING`] from its nearer rail with stones between, is the near rail of a second
//!    track whose far rail the edges miss (KITTI 100's lies in grass the label map calls
//!    vegetation); that track is taken to be as wide as the found one, and its bed must be
//!    stones too. Here edges and stones on ground labelled unknown or building count as well
//!    (the street model's words for KITTI 100's far bed).
//! 5. [`apply`]: walkable and drivable pixels whose ground point is within [`BED_MARGIN`] of a
//!    track's rails (the sleepers' ends and the ballast's shoulders), and between the rails of
//!    two tracks side by side, stop being ground (unknown).

use glam::Vec2;
use image::{GrayImage, RgbImage};

use crate::scene::bev::to_sim;
use crate::scene::{GroundFrame, GroundPlane, Intrinsics, Label};

/// The distance between a track's two lines of edge, metres: standard gauge (1.435 m between
/// the rails' inner faces, 1.5 between the heads' middles, each head with two edges 7 cm
/// apart), widened for the camera height's error, which scales every distance on the ground
/// (KITTI's is estimated 2.04 m for 1.65: 24% long).
pub const GAUGE: (f32, f32) = (1.15, 2.2);
/// The least luminance gradient (0..1 a pixel, central differences) of a rail's edge.
pub const EDGE_MIN: f32 = 0.06;
/// Edges further than this along the ground are not used, metres.
pub const MAX_DISTANCE: f32 = 30.0;
/// Directions tried, within this of the view's forward, degrees.
pub const MAX_TURN: f32 = 60.0;
/// The least edge a rail's line gathers, metres.
pub const MIN_LINE: f32 = 8.0;
/// The track bed on either side of the outer rail, metres.
pub const BED_MARGIN: f32 = 0.7;
/// Tracks side by side this close (between their nearest rails, metres) share one bed.
pub const TRACK_SPACING: f32 = 3.0;
/// At most this many tracks found by their two rails (each may have a neighbour beside it).
pub const MAX_TRACKS: usize = 2;
/// The least gap between a track's rail and a neighbouring track's nearer rail, metres: tracks'
/// centres lie at least 3 m apart (trams are 2.65 m wide, railways' centres 4 m apart), so
/// their rails 1.5 m; a kerb at a bed's edge is nearer (KITTI 100's, for the street model).
pub const NEIGHBOUR_GAP: f32 = 1.5;
/// The least share of busy pixels (gravel's test: detail over its floor) between a track's
/// rails, a quarter metre in from each (KITTI's beds: ballast, over half; slabs and asphalt,
/// rendered or photographed: a few percent).
pub const BED_BUSY: f32 = 0.45;
const BED_INSET: f32 = 0.25;
/// A bed's pixel is busy where its detail is this many times the road's median at its
/// distance (gravel's test, milder: 1.0 let two CamVid lanes between painted lines through as
/// beds, 2.0 began to lose KITTI 100's).
pub const BED_RATIO: f32 = 1.5;
/// Candidate pairs of lines checked for a bed of stones, strongest first.
const MAX_CANDIDATES: usize = 24;
/// An edge pixel votes for directions within this of its own on the ground, degrees.
const ANGLE_SPREAD: f32 = 2.0;
/// The most ground one pixel's vote counts for, metres (far pixels are blurred).
const MAX_WEIGHT: f32 = 0.5;
/// Hough bins: a degree of direction, this many metres of offset.
const RHO_BIN: f32 = 0.04;
const RHO_RANGE: f32 = 20.0;

/// A track found on the ground: the direction of its rails (a unit vector in the ground
/// frame's x, z) and their offsets across it, metres, left rail first.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Track {
    pub along: Vec2,
    pub rails: (f32, f32),
}

impl Track {
    fn across(&self) -> Vec2 {
        Vec2::new(self.along.y, -self.along.x)
    }
}

/// The ground a track bed may be labelled: CamVid's model calls its stones sidewalk, the
/// street model road.
fn on_ground(l: Label) -> bool {
    matches!(l, Label::Walkable | Label::Drivable)
}

/// The ground a second track beside a found one may lie on: a bed's labels, and unknown and
/// building, the street model's words for a bed of stones it has not learnt (KITTI 100's far
/// track).
fn beside_ground(l: Label) -> bool {
    on_ground(l) || matches!(l, Label::Unknown | Label::Building)
}

/// Tracks in the photo, strongest first.
pub fn find_tracks(
    img: &RgbImage,
    labels: &GrayImage,
    k: &Intrinsics,
    plane: &GroundPlane,
) -> Vec<Track> {
    let (w, h) = (img.width() as usize, img.height() as usize);
    if w < 3 || h < 3 {
        return vec![];
    }
    let lum: Vec<f32> = img
        .pixels()
        .map(crate::reconstruct::road::luminance)
        .collect();
    let n_theta = (2.0 * MAX_TURN) as usize + 1;
    let n_rho = (2.0 * RHO_RANGE / RHO_BIN) as usize;
    let thetas: Vec<Vec2> = (0..n_theta)
        .map(|i| {
            let t = (i as f32 - MAX_TURN).to_radians();
            Vec2::new(t.sin(), t.cos())
        })
        .collect();
    let hough = |keep: fn(Label) -> bool| {
        let mut votes = vec![0.0f32; n_theta * n_rho];
        vote(img, labels, k, plane, &lum, &thetas, keep, &mut votes);
        votes
    };
    let votes = hough(on_ground);
    let (g_lo, g_hi) = (
        (GAUGE.0 / RHO_BIN).round() as usize,
        (GAUGE.1 / RHO_BIN).round() as usize,
    );
    let mut tracks: Vec<(f32, usize, Track)> = Vec::new();
    let rho = |r: usize| r as f32 * RHO_BIN - RHO_RANGE + 0.5 * RHO_BIN;
    for (t, &along) in thetas.iter().enumerate() {
        let line = smoothed(&votes[t * n_rho..(t + 1) * n_rho]);
        let peak = |r: usize| is_peak(&line, r);
        for a in (0..n_rho).filter(|&r| peak(r)) {
            for b in (a + g_lo..=(a + g_hi).min(n_rho - 2)).filter(|&r| peak(r)) {
                let strength = line[a].min(line[b]);
                // Nothing as strong between the rails (a quarter metre in from each).
                let margin = (0.25 / RHO_BIN) as usize;
                let between = line[a + margin..b - margin]
                    .iter()
                    .copied()
                    .fold(0.0f32, f32::max);
                if between >= 0.5 * strength {
                    continue;
                }
                tracks.push((
                    strength,
                    t,
                    Track {
                        along,
                        rails: (rho(a), rho(b)),
                    },
                ));
            }
        }
    }
    if tracks.is_empty() {
        return vec![];
    }
    tracks.sort_by(|a, b| b.0.total_cmp(&a.0));
    tracks.truncate(MAX_CANDIDATES);
    // A track's bed is stones between its rails; a pavement's slabs are smooth. The ground
    // that could be a bed, every other pixel, with whether it is busy (once for all candidates).
    let detail = crate::reconstruct::gravel::detail(img);
    // Busy against the road at the same distance, as gravel is told (a grainy frame's asphalt,
    // cracked and dappled, is busy at the pixel's scale everywhere: CamVid's lanes between
    // painted lines had passed for beds); the fixed floor beyond the road's distances.
    let busy = crate::reconstruct::gravel::against_the_road(&detail, labels, k, plane, BED_RATIO);
    // Each point: where it is, whether it is busy, and whether a first track's bed may lie
    // there (sidewalk, road, unknown; a neighbour's may lie on building too).
    let bed: Vec<(Vec2, bool, bool)> =
        crate::reconstruct::road::ground_points(labels, k, plane, 2, beside_ground)
            .into_iter()
            .filter(|(_, _, g)| g.length() < MAX_DISTANCE)
            .map(|(x, y, g)| {
                let l = Label::from_id(labels.get_pixel(x, y)[0]);
                (
                    g,
                    busy[y as usize * w + x as usize].unwrap_or(
                        detail[y as usize * w + x as usize]
                            > crate::reconstruct::gravel::BUSY_FLOOR,
                    ),
                    l.is_some_and(|l| on_ground(l) || l == Label::Unknown),
                )
            })
            .collect();
    let rough = |t: &Track, neighbour: bool| {
        let across = t.across();
        let (lo, hi) = (t.rails.0 + BED_INSET, t.rails.1 - BED_INSET);
        let (mut busy, mut all) = (0usize, 0usize);
        for &(g, b, first) in &bed {
            let rho = g.dot(across);
            if (first || neighbour) && rho > lo && rho < hi {
                all += 1;
                busy += usize::from(b);
            }
        }
        all >= 50 && busy as f32 >= BED_BUSY * all as f32
    };
    let bed_is_rough = |t: &Track| rough(t, false);
    tracks.retain(|(_, _, t)| bed_is_rough(t));
    // The strongest, then others of about its direction that do not overlap it (a line at a
    // neighbouring angle is the same rails again).
    let clear_of = |found: &[(usize, Track)], t: &Track| {
        found.iter().all(|(_, f)| {
            f.along.dot(t.along) > 5f32.to_radians().cos()
                && (t.rails.0 > f.rails.1 + 0.5 || t.rails.1 < f.rails.0 - 0.5)
        })
    };
    let mut found: Vec<(usize, Track)> = Vec::new();
    for (_, theta, t) in tracks {
        if found.len() >= MAX_TRACKS {
            break;
        }
        if clear_of(&found, &t) {
            found.push((theta, t));
        }
    }
    if found.is_empty() {
        return vec![];
    }
    // A second track beside each, where only its near rail shows: the strongest such line on
    // each side. Its rails and bed may lie on ground the label map calls unknown or building,
    // so edges there vote for it and stones there count.
    let wide = hough(beside_ground);
    // Each direction's lines a rail's length: (offset, metres of edge).
    let rails_at: Vec<Vec<(f32, f32)>> = (0..n_theta)
        .map(|t| {
            let line = smoothed(&wide[t * n_rho..(t + 1) * n_rho]);
            (0..n_rho)
                .filter(|&r| is_peak(&line, r))
                .map(|r| (rho(r), line[r]))
                .collect()
        })
        .collect();
    let mut beside: Vec<(usize, Track)> = Vec::new();
    for &(theta, f) in &found {
        let gauge = f.rails.1 - f.rails.0;
        let track = |a: f32, b: f32| Track {
            along: f.along,
            rails: (a.min(b), a.max(b)),
        };
        let nearby = &rails_at[theta.saturating_sub(1)..=(theta + 1).min(n_theta - 1)];
        for side in [1.0f32, -1.0] {
            let near_rail = if side > 0.0 { f.rails.1 } else { f.rails.0 };
            let taken: Vec<(usize, Track)> = found.iter().chain(&beside).copied().collect();
            let mut best: Option<(f32, Track)> = None;
            for lines in nearby {
                for &(r, strength) in lines {
                    let gap = side * (r - near_rail);
                    if !(NEIGHBOUR_GAP..=TRACK_SPACING).contains(&gap)
                        || best.is_some_and(|(s, _)| s >= strength)
                    {
                        continue;
                    }
                    let implied = track(r, r + side * gauge);
                    if rough(&track(near_rail, r), true)
                        && rough(&implied, true)
                        && clear_of(&taken, &implied)
                    {
                        best = Some((strength, implied));
                    }
                }
            }
            if let Some((_, t)) = best {
                beside.push((theta, t));
            }
        }
    }
    found.extend(beside);
    found.into_iter().map(|(_, t)| t).collect()
}

/// One direction's votes smoothed over three bins (a rail's two edges and the photo's blur
/// spread it).
fn smoothed(votes: &[f32]) -> Vec<f32> {
    (0..votes.len())
        .map(|r| {
            if r == 0 || r + 1 >= votes.len() {
                votes[r]
            } else {
                votes[r - 1] + votes[r] + votes[r + 1]
            }
        })
        .collect()
}

/// Whether offset bin `r` of a smoothed line is a local peak a rail's length.
fn is_peak(line: &[f32], r: usize) -> bool {
    r > 0
        && r + 1 < line.len()
        && line[r] >= MIN_LINE
        && line[r] >= line[r - 1]
        && line[r] >= line[r + 1]
}

/// Each edge pixel of ground `keep` says: its vote for the line through its ground point along
/// its own direction there, added to `votes` (`thetas.len()` directions of offsets).
#[allow(clippy::too_many_arguments)]
fn vote(
    img: &RgbImage,
    labels: &GrayImage,
    k: &Intrinsics,
    plane: &GroundPlane,
    lum: &[f32],
    thetas: &[Vec2],
    keep: fn(Label) -> bool,
    votes: &mut [f32],
) {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let frame = GroundFrame::new(plane);
    let n_theta = thetas.len();
    let n_rho = votes.len() / n_theta;
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            if !Label::from_id(labels.get_pixel(x as u32, y as u32)[0]).is_some_and(keep) {
                continue;
            }
            let i = y * w + x;
            let gx = 0.5 * (lum[i + 1] - lum[i - 1]);
            let gy = 0.5 * (lum[i + w] - lum[i - w]);
            let strength = gx.hypot(gy);
            if strength < EDGE_MIN {
                continue;
            }
            // The edge's direction on the ground: along the image edge (across the gradient).
            let px = Vec2::new(x as f32, y as f32);
            let tangent = Vec2::new(-gy, gx) / strength;
            let (Some(p), Some(below), Some(on)) = (
                plane.intersect(k, px),
                plane.intersect(k, px + Vec2::Y),
                plane.intersect(k, px + 2.0 * tangent),
            ) else {
                continue;
            };
            let flat = |v| to_sim(&frame, v);
            let g = flat(p);
            if g.length() > MAX_DISTANCE {
                continue;
            }
            let d = flat(on) - g;
            if d.length_squared() < 1e-12 {
                continue;
            }
            // Lines are undirected: fold the angle into (-90, 90] degrees from the z axis.
            let mut angle = d.x.atan2(d.y).to_degrees();
            if angle > 90.0 {
                angle -= 180.0;
            } else if angle <= -90.0 {
                angle += 180.0;
            }
            if angle.abs() > MAX_TURN + ANGLE_SPREAD {
                continue;
            }
            // Metres of ground the pixel spans, down the image.
            let weight = g.distance(flat(below)).min(MAX_WEIGHT);
            let centre = (angle + MAX_TURN).round() as isize;
            for t in centre - ANGLE_SPREAD as isize..=centre + ANGLE_SPREAD as isize {
                if t < 0 || t as usize >= n_theta {
                    continue;
                }
                let along = thetas[t as usize];
                let rho = g.dot(Vec2::new(along.y, -along.x));
                let r = ((rho + RHO_RANGE) / RHO_BIN) as isize;
                if r >= 0 && (r as usize) < n_rho {
                    votes[t as usize * n_rho + r as usize] += weight;
                }
            }
        }
    }
}

/// Mark the track beds' walkable and drivable pixels unknown; how many changed.
pub fn apply(img: &RgbImage, labels: &mut GrayImage, k: &Intrinsics, plane: &GroundPlane) -> usize {
    let tracks = find_tracks(img, labels, k, plane);
    if tracks.is_empty() {
        return 0;
    }
    // Beds as bands across the first track's direction (the others run alongside it).
    let across = tracks[0].across();
    let mut bands: Vec<(f32, f32)> = tracks
        .iter()
        .map(|t| {
            // Offsets across the first track's direction (the same within a few degrees).
            let (a, b) = (t.rails.0, t.rails.1);
            (a - BED_MARGIN, b + BED_MARGIN)
        })
        .collect();
    bands.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut merged: Vec<(f32, f32)> = Vec::new();
    for b in bands {
        match merged.last_mut() {
            Some(m) if b.0 - m.1 < TRACK_SPACING - 2.0 * BED_MARGIN => m.1 = m.1.max(b.1),
            _ => merged.push(b),
        }
    }
    let ground = crate::reconstruct::road::ground_points(labels, k, plane, 1, on_ground);
    let mut n = 0;
    for (x, y, g) in ground {
        let rho = g.dot(across);
        if merged.iter().any(|b| rho >= b.0 && rho <= b.1) {
            labels.put_pixel(x, y, image::Luma([Label::Unknown.id()]));
            n += 1;
        }
    }
    n
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A camera 1.6 m above level ground, 60 degree field of view, 640x360, and a pavement
    /// whose shade at each ground point (x across, z ahead) `shade` gives.
    fn pavement(shade: impl Fn(f32, f32) -> f32) -> (RgbImage, GrayImage, Intrinsics, GroundPlane) {
        let (w, h) = (640, 360);
        let k = Intrinsics::from_hfov(w, h, 60.0);
        let plane = GroundPlane::from_pose(1.6, 12f32.to_radians(), 0.0);
        let frame = GroundFrame::new(&plane);
        let mut img = RgbImage::new(w, h);
        let mut labels = GrayImage::new(w, h);
        for y in 0..h {
            for x in 0..w {
                // Four samples a pixel, so thin lines far away blur as in a photo.
                let mut s = 0.0;
                let mut ground = 0;
                for (dx, dy) in [(-0.25, -0.25), (0.25, -0.25), (-0.25, 0.25), (0.25, 0.25)] {
                    if let Some(p) = plane.intersect(&k, Vec2::new(x as f32 + dx, y as f32 + dy)) {
                        let g = frame.to_world(p);
                        s += shade(g.x, g.z);
                        ground += 1;
                    }
                }
                if ground == 4 {
                    let v = (s / 4.0 * 255.0) as u8;
                    img.put_pixel(x, y, image::Rgb([v, v, v]));
                    labels.put_pixel(x, y, image::Luma([Label::Walkable.id()]));
                }
            }
        }
        (img, labels, k, plane)
    }

    fn label_at(labels: &GrayImage, k: &Intrinsics, plane: &GroundPlane, x: f32, z: f32) -> u8 {
        let frame = GroundFrame::new(plane);
        let px = k
            .project(frame.to_camera(glam::Vec3::new(x, 0.0, z)))
            .unwrap();
        labels.get_pixel(px.x as u32, px.y as u32)[0]
    }

    /// The ground x of each pixel (across the view), where the pixel sees the ground.
    fn relabel(
        labels: &mut GrayImage,
        k: &Intrinsics,
        plane: &GroundPlane,
        f: impl Fn(f32) -> Option<Label>,
    ) {
        let frame = GroundFrame::new(plane);
        for y in 0..labels.height() {
            for x in 0..labels.width() {
                let Some(p) = plane.intersect(k, Vec2::new(x as f32, y as f32)) else {
                    continue;
                };
                if let Some(l) = f(frame.to_world(p).x) {
                    labels.put_pixel(x, y, image::Luma([l.id()]));
                }
            }
        }
    }

    /// A bed of 6 cm stones: a shade in 0.25..0.65 per stone.
    fn stone(x: f32, z: f32) -> f32 {
        let (i, j) = ((x / 0.06).floor() as i64, (z / 0.06).floor() as i64);
        let hash = (i.wrapping_mul(73_856_093) ^ j.wrapping_mul(19_349_663)).rem_euclid(1000);
        0.25 + 0.4 * hash as f32 / 1000.0
    }

    /// Rails at x = -0.5 and 1.0 (the near track) and at 3.0 and 4.5 (a second track), all on
    /// stones from -1.2 to 5.2, the label map relabelled past `from` as `label`.
    fn two_tracks(
        from: f32,
        label: Label,
    ) -> (
        RgbImage,
        GrayImage,
        Intrinsics,
        GroundPlane,
        impl Fn(f32) -> bool,
    ) {
        let rail = |x: f32| {
            [-0.5f32, 1.0, 3.0, 4.5]
                .iter()
                .any(|r| (x - r).abs() < 0.035)
        };
        let (img, mut labels, k, plane) = pavement(|x, z| {
            if rail(x) {
                0.85
            } else if (-1.2..5.2).contains(&x) {
                stone(x, z)
            } else {
                0.45
            }
        });
        relabel(&mut labels, &k, &plane, |x| (x > from).then_some(label));
        (img, labels, k, plane, rail)
    }

    /// Two tracks found, the second's rails at 3.0 and 4.5.
    fn assert_second_track(tracks: &[Track]) {
        assert_eq!(tracks.len(), 2, "{tracks:?}");
        let (a, b) = tracks[1].rails;
        assert!(
            (a - 3.0).abs() < 0.15 && (b - 4.5).abs() < 0.2,
            "{tracks:?}"
        );
    }

    #[test]
    fn a_second_track_whose_far_rail_lies_in_the_grass_is_a_track_too() {
        // The label map calls the ground past 4.0 grass (an obstacle), so the second track's
        // far rail casts no walkable edge.
        let (img, mut labels, k, plane, rail) = two_tracks(4.0, Label::Obstacle);
        assert_second_track(&find_tracks(&img, &labels, &k, &plane));
        apply(&img, &mut labels, &k, &plane);
        for z in [-8.0, -14.0] {
            for x in [0.25, 2.0, 3.5] {
                assert_eq!(
                    label_at(&labels, &k, &plane, x, z),
                    Label::Unknown.id(),
                    "({x}, {z})"
                );
            }
            assert_eq!(label_at(&labels, &k, &plane, -2.0, z), Label::Walkable.id());
        }
        // Beside a track on smooth paving, a painted line 2 m from its rail is no track.
        let (img, mut labels, k, plane) = pavement(|x, z| {
            if rail(x) && x < 2.0 || (x - 3.0).abs() < 0.05 {
                0.85
            } else if (-1.2..1.7).contains(&x) {
                stone(x, z)
            } else {
                0.45
            }
        });
        assert_eq!(find_tracks(&img, &labels, &k, &plane).len(), 1);
        apply(&img, &mut labels, &k, &plane);
        for x in [2.5, 3.5] {
            assert_eq!(
                label_at(&labels, &k, &plane, x, -8.0),
                Label::Walkable.id(),
                "{x}"
            );
        }
    }

    #[test]
    fn a_second_track_on_stones_the_label_map_calls_building_is_a_track_too() {
        // The label map calls everything past 2.5 m building (the street model on a bed of
        // stones it has not learnt): the second track's near rail, at 3.0, casts no edge on
        // ground, only on "building".
        let (img, mut labels, k, plane, _) = two_tracks(2.5, Label::Building);
        assert_second_track(&find_tracks(&img, &labels, &k, &plane));
        apply(&img, &mut labels, &k, &plane);
        for z in [-8.0, -14.0] {
            assert_eq!(label_at(&labels, &k, &plane, 2.0, z), Label::Unknown.id());
        }
    }

    #[test]
    fn a_track_on_the_pavement_stops_being_walkable_and_the_pavement_stays() {
        // Rails (7 cm bright heads) at x = -0.5 and 1.0 m, a gauge apart, running away from
        // the camera (its forward is -z in the ground frame) on a bed of 6 cm stones, a
        // smooth pavement beside it.
        let rail = |x: f32| (x + 0.5).abs() < 0.035 || (x - 1.0).abs() < 0.035;
        let (img, mut labels, k, plane) = pavement(|x, z| {
            if rail(x) {
                0.85
            } else if (-1.2..1.7).contains(&x) {
                stone(x, z)
            } else {
                0.45
            }
        });
        let tracks = find_tracks(&img, &labels, &k, &plane);
        assert_eq!(tracks.len(), 1, "{tracks:?}");
        let (a, b) = tracks[0].rails;
        assert!(((b - a).abs() - 1.5).abs() < 0.1, "{tracks:?}");
        let n = apply(&img, &mut labels, &k, &plane);
        assert!(n > 0);
        let unknown = Label::Unknown.id();
        let walkable = Label::Walkable.id();
        for z in [-4.0, -8.0, -15.0] {
            assert_eq!(
                label_at(&labels, &k, &plane, 0.25, z),
                unknown,
                "between the rails {z}"
            );
            assert_eq!(
                label_at(&labels, &k, &plane, 1.5, z),
                unknown,
                "the bed's shoulder {z}"
            );
            assert_eq!(
                label_at(&labels, &k, &plane, -2.0, z),
                walkable,
                "beside it {z}"
            );
        }
    }

    #[test]
    fn two_lines_a_gauge_apart_on_smooth_paving_are_not_a_track() {
        // A pair of painted stripes 1.5 m apart (a cycle lane's edges) on smooth slabs.
        let (img, mut labels, k, plane) = pavement(|x, _| {
            if (x + 0.5).abs() < 0.05 || (x - 1.0).abs() < 0.05 {
                0.9
            } else {
                0.45
            }
        });
        assert!(find_tracks(&img, &labels, &k, &plane).is_empty());
        assert_eq!(apply(&img, &mut labels, &k, &plane), 0);
    }

    #[test]
    fn kerbs_slab_joints_and_painted_lines_are_not_tracks() {
        // Slabs of 0.5 m (dark joints both ways), a kerb's edge at x = -2, a painted stripe.
        let (img, mut labels, k, plane) = pavement(|x, z| {
            let joint = |v: f32| (v.rem_euclid(0.5)) < 0.02;
            if x < -2.0 {
                0.2
            } else if (x - 3.0).abs() < 0.06 {
                0.9
            } else if joint(x) || joint(z) {
                0.3
            } else {
                0.55
            }
        });
        assert!(find_tracks(&img, &labels, &k, &plane).is_empty());
        assert_eq!(apply(&img, &mut labels, &k, &plane), 0);
    }
}
