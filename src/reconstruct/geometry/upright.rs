//! Whether a photo is the right way up: in a street photo the sky lies above the ground. A
//! photo handed over upside down (a phone held the wrong way, a flipped scan) would otherwise
//! reconstruct with its "ground" in the sky and a camera a few decimetres up.
//!
//! The label map says where the sky and the ground (road, sidewalk) are. A network trained on
//! upright photos does not say "sky" at the bottom of an upside-down one: it reads it as a
//! poorer street (little ground, sky or walls where the ground is), though it may read it as a
//! fair one (a further-trained street model gave the Cityscapes demo photo turned over 0.31,
//! the right way up 0.54). So every photo is segmented both ways up (one more inference, tens
//! of milliseconds), and turned when the turned photo's map is clearly more of a street
//! ([`SkyGroundOrder::score`]: ground low and sky high in the frame).
//!
//! The same map judges two estimates of the camera's up that disagree ([`sky_below`]): the sky
//! is never below the horizon.

use glam::{Vec2, Vec3};

use crate::infer::segmentation::{Segmentation, Semantic};
use crate::scene::Intrinsics;

/// Least share of the photo a class must cover to count.
const MIN_SHARE: f32 = 0.02;
/// How far apart (in image heights) the two mean rows must be for an order to be claimed.
const MIN_GAP: f32 = 0.1;

/// How much better the turned photo's score must be for the turn to be kept.
pub const TURN_MARGIN: f32 = 0.1;

/// Where the sky and the ground lie in a label map.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SkyGroundOrder {
    /// Mean row of the sky's pixels over the image height (0 top, 1 bottom), and its share.
    pub sky: Option<(f32, f32)>,
    /// Likewise for road and sidewalk.
    pub ground: Option<(f32, f32)>,
    /// How upright the map reads: the photo's share of ground in its lower half less that in
    /// its upper half, plus the share of sky in its upper half less that in its lower half
    /// (about 0.5 for a street photo, negative upside down).
    pub score: f32,
}

impl SkyGroundOrder {
    /// Sky and ground both seen, and the sky clearly below.
    pub fn is_upside_down(&self) -> bool {
        matches!((self.sky, self.ground), (Some((s, _)), Some((g, _))) if s > g + MIN_GAP)
    }

    /// Sky and ground both seen, and the sky clearly above.
    pub fn is_upright(&self) -> bool {
        matches!((self.sky, self.ground), (Some((s, _)), Some((g, _))) if s + MIN_GAP < g)
    }

    pub fn describe(&self) -> String {
        let part = |name: &str, v: Option<(f32, f32)>| match v {
            Some((row, share)) => format!(
                "{name} {:.0}% of the photo, mean row at {:.0}% of its height",
                100.0 * share,
                100.0 * row
            ),
            None => format!("no {name} to speak of"),
        };
        format!(
            "label map: {}; {}; upright score {:.2}",
            part("sky", self.sky),
            part("ground", self.ground),
            self.score
        )
    }
}

/// The sky's and the ground's mean rows in `seg`.
pub fn sky_ground_order(seg: &Segmentation) -> SkyGroundOrder {
    let (mut sky, mut ground) = ((0.0f64, 0usize), (0.0f64, 0usize));
    let mut score = 0i64;
    for y in 0..seg.height {
        let row = (y as f64 + 0.5) / seg.height as f64;
        let lower = if 2 * y + 1 > seg.height { 1 } else { -1 };
        for x in 0..seg.width {
            match seg.at(x, y) {
                Semantic::Sky => {
                    sky.0 += row;
                    sky.1 += 1;
                    score -= lower;
                }
                Semantic::Road | Semantic::Sidewalk => {
                    ground.0 += row;
                    ground.1 += 1;
                    score += lower;
                }
                _ => {}
            }
        }
    }
    let n = (seg.width as usize * seg.height as usize).max(1) as f32;
    let summary = |(sum, count): (f64, usize)| {
        let share = count as f32 / n;
        (share >= MIN_SHARE).then(|| ((sum / count as f64) as f32, share))
    };
    SkyGroundOrder {
        sky: summary(sky),
        ground: summary(ground),
        score: score as f32 / n,
    }
}

/// Beyond this angle between two estimates of up one of them is wrong (a phone's reading taken
/// as it was raised, a vertical vanishing point placed by a long lens's nearly parallel lines):
/// [`sky_below`] judges. Berlin's lines and phone differ by 3 degrees, Lund's by 0.4-4.5; a
/// Lund photo's reading said 31 degrees of roll for a level photo, another's vertical point 20
/// degrees of pitch for a level one.
pub const MAX_DISAGREEMENT_DEG: f32 = 5.0;
/// How much less of the sky the other estimate must put below the horizon than the first does
/// to be taken instead.
pub const JUDGE_MARGIN: f32 = 0.02;

/// The share of the label map's sky below the horizon that world up `up` (camera
/// coordinates) gives a camera `k` of an image `size` (every fourth pixel each way); `None`
/// where the map has no sky. The sky is never below the horizon, while ground may rise above
/// it (steps, a street uphill): how two estimates of the horizon that disagree are told apart.
pub fn sky_below(seg: &Segmentation, k: &Intrinsics, size: (u32, u32), up: Vec3) -> Option<f32> {
    let (sx, sy) = (
        size.0 as f32 / seg.width as f32,
        size.1 as f32 / seg.height as f32,
    );
    let (mut below, mut all) = (0usize, 0usize);
    for y in (0..seg.height).step_by(4) {
        for x in (0..seg.width).step_by(4) {
            if seg.at(x, y) != Semantic::Sky {
                continue;
            }
            let px = Vec2::new((x as f32 + 0.5) * sx - 0.5, (y as f32 + 0.5) * sy - 0.5);
            all += 1;
            below += usize::from(k.ray(px).dot(up) <= 0.0);
        }
    }
    (all > 0).then(|| below as f32 / all as f32)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map(w: u32, h: u32, class: impl Fn(u32, u32) -> Semantic) -> Segmentation {
        Segmentation {
            width: w,
            height: h,
            classes: (0..h)
                .flat_map(|y| (0..w).map(move |x| (x, y)))
                .map(|(x, y)| class(x, y))
                .collect(),
            seconds: 0.0,
        }
    }

    #[test]
    fn sky_above_road_is_upright_and_below_is_not() {
        let street = |_x: u32, y: u32| match y {
            0..30 => Semantic::Sky,
            30..60 => Semantic::Building,
            _ => Semantic::Road,
        };
        let upright = sky_ground_order(&map(80, 100, street));
        assert!(
            upright.is_upright() && !upright.is_upside_down(),
            "{upright:?}"
        );
        let flipped = sky_ground_order(&map(80, 100, |x, y| street(x, 99 - y)));
        assert!(
            flipped.is_upside_down() && !flipped.is_upright(),
            "{flipped:?}"
        );
        assert!(flipped.describe().contains("sky"));
    }

    #[test]
    fn without_sky_or_ground_nothing_is_claimed() {
        let walls = sky_ground_order(&map(50, 50, |_, y| {
            if y < 45 {
                Semantic::Building
            } else {
                Semantic::Road
            }
        }));
        assert!(!walls.is_upright() && !walls.is_upside_down(), "{walls:?}");
        // A speck of sky (under 2%) at the bottom says nothing.
        let speck = sky_ground_order(&map(50, 50, |x, y| {
            if y == 49 && x < 20 {
                Semantic::Sky
            } else if y < 25 {
                Semantic::Sidewalk
            } else {
                Semantic::Building
            }
        }));
        assert!(!speck.is_upside_down(), "{speck:?}");
    }

    #[test]
    fn the_sky_lies_above_a_level_cameras_horizon_and_below_a_tilted_ones() {
        // Sky above row 40, ground below row 60, a level camera's horizon at row 50.
        let seg = map(100, 100, |_, y| match y {
            0..40 => Semantic::Sky,
            40..60 => Semantic::Building,
            _ => Semantic::Road,
        });
        let k = Intrinsics {
            fx: 80.0,
            fy: 80.0,
            cx: 50.0,
            cy: 50.0,
        };
        let level = Vec3::new(0.0, -1.0, 0.0);
        assert_eq!(sky_below(&seg, &k, (100, 100), level), Some(0.0));
        // Rolled 30 degrees, the horizon crosses the sky on one side.
        let r = 30f32.to_radians();
        let rolled = Vec3::new(r.sin(), -r.cos(), 0.0);
        let below = sky_below(&seg, &k, (100, 100), rolled).unwrap();
        assert!(below > 0.05, "{below}");
        // Pitched 20 degrees down, the horizon is above the sky's lower part.
        let p = 20f32.to_radians();
        let pitched = Vec3::new(0.0, -p.cos(), -p.sin());
        assert!(sky_below(&seg, &k, (100, 100), pitched).unwrap() > 0.05);
        // Pitched 20 degrees up, the road's far end is above the horizon (a street uphill, or
        // steps): no sky below it, nothing wrong.
        let up_hill = Vec3::new(0.0, -p.cos(), p.sin());
        assert_eq!(sky_below(&seg, &k, (100, 100), up_hill), Some(0.0));
        // A map of walls says nothing.
        let walls = map(100, 100, |_, _| Semantic::Building);
        assert_eq!(sky_below(&walls, &k, (100, 100), level), None);
    }
}
