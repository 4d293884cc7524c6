//! The farthest ground the label map sees, as evidence for the horizon.
//!
//! Ground lies below the horizon, and where a street's visible ground ends (a car ahead, a bend,
//! the street's far end) it is tens to hundreds of metres away: a few pixels under the horizon.
//! A horizon from a few short vertical lines, or a level camera assumed, can be tens of pixels
//! off; on Cityscapes' val photos at 512x256, 0.043 of the road the label map had lay above the
//! horizon those gave and was lost to the scene. So the farthest ground enters the viewpoint's
//! search ([`super::height::viewpoint`]) as one more term: none of it above the horizon, and
//! not much farther than a street's far end under a candidate horizon and camera height. Only
//! ground joined to the image's bottom counts (a facade's patch the label map calls road does
//! not).

use crate::infer::segmentation::Segmentation;
use crate::reconstruct::semantics::neighbours4;
use crate::scene::{GroundPlane, Intrinsics};

/// The farthest ground a street photo shows lies within about this distance, metres (a car or a
/// bend ahead at 30-50 m, a long street's far end at 100-500 m; beyond, its rows are too thin
/// to label) ...
pub const FARTHEST_M: f32 = 500.0;
/// ... with this spread of its logarithm beyond it. Nearer costs nothing: a car, a bus or a
/// facade across the street often hides the rest, and a horizon the lines put well above the
/// ground is left where they put it.
pub const LN_SIGMA: f32 = 0.9;
/// Ground above the horizon costs as a Gaussian of this share of the image's height: none lies
/// there on level ground, but a street going uphill puts its far end there.
const ABOVE_SIGMA_SHARE: f32 = 0.02;
/// The top is the ground pixel this far into the farthest ones (a share of all ground pixels,
/// at least [`MIN_TOP_PIXELS`]), so that a few stray labels do not make it.
const TOP_SHARE: f32 = 0.001;
const MIN_TOP_PIXELS: usize = 3;
/// Less ground than this says nothing (a photo of a facade, a sidewalk's corner).
const MIN_GROUND_PIXELS: usize = 500;

/// The label map's farthest ground under a given plane's horizon.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FarGround {
    /// Rows between the horizon and the farthest ground, px (negative: above the horizon).
    pub below: f32,
    /// The focal length in rows, px: turns rows under the horizon into a distance.
    pub fy: f32,
    /// The image's height, px.
    pub rows: f32,
    /// One sigma of the ground above the horizon, px.
    pub above_sigma: f32,
}

impl FarGround {
    pub fn new(below: f32, fy: f32, rows: f32) -> Self {
        Self {
            below,
            fy,
            rows,
            above_sigma: (ABOVE_SIGMA_SHARE * rows).max(1.0),
        }
    }

    /// The term's cost (a negative log-likelihood) with the horizon moved `shift` px down and
    /// the camera `ln_height` (natural log of metres) above the ground.
    pub fn cost(&self, shift: f32, ln_height: f32) -> f32 {
        let below = self.below - shift;
        let (rows, above) = if below >= 0.5 {
            (below, 0.0)
        } else {
            (0.5, 0.5 * ((0.5 - below) / self.above_sigma).powi(2))
        };
        // Ground `rows` under the horizon lies at height * fy / rows.
        let ln_distance = ln_height + self.fy.ln() - rows.ln();
        let off = (ln_distance - FARTHEST_M.ln()).max(0.0);
        above + 0.5 * (off / LN_SIGMA).powi(2)
    }
}

/// The farthest ground of `seg` (road and sidewalk) under the horizon of `plane`, or `None`
/// where the label map has too little ground to say.
pub fn far_ground(seg: &Segmentation, k: &Intrinsics, plane: &GroundPlane) -> Option<FarGround> {
    let horizons: Vec<f32> = (0..seg.width)
        .map(|x| plane.horizon_row(k, x as f32))
        .collect::<Option<_>>()?;
    let reached = reached_from_below(seg);
    let mut below: Vec<f32> = seg
        .classes
        .iter()
        .enumerate()
        .filter(|&(i, c)| reached[i] && c.scene_label().is_ground())
        .map(|(i, _)| {
            let (x, y) = (i as u32 % seg.width, i as u32 / seg.width);
            y as f32 - horizons[x as usize]
        })
        .collect();
    if below.len() < MIN_GROUND_PIXELS {
        return None;
    }
    let nth = ((below.len() as f32 * TOP_SHARE) as usize).max(MIN_TOP_PIXELS);
    let (_, top, _) = below.select_nth_unstable_by(nth, f32::total_cmp);
    Some(FarGround::new(*top, k.fy, seg.height as f32))
}

/// The pixels of ground, people and vehicles that connect to the image's bottom row through
/// one another: the street's ground, not a facade's patch the label map calls road.
fn reached_from_below(seg: &Segmentation) -> Vec<bool> {
    let (w, h) = (seg.width as usize, seg.height as usize);
    let passable = |i: usize| {
        let c = seg.classes[i];
        c.scene_label().is_ground() || c.is_removable()
    };
    let mut reached = vec![false; w * h];
    let mut stack: Vec<usize> = ((h - 1) * w..h * w).filter(|&i| passable(i)).collect();
    for &i in &stack {
        reached[i] = true;
    }
    while let Some(i) = stack.pop() {
        for j in neighbours4(i, w, h).into_iter().flatten() {
            if !reached[j] && passable(j) {
                reached[j] = true;
                stack.push(j);
            }
        }
    }
    reached
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::infer::segmentation::Semantic;

    /// A label map of road from row `top` down, sky above.
    fn road_from(w: u32, h: u32, top: u32) -> Segmentation {
        Segmentation {
            width: w,
            height: h,
            classes: (0..w * h)
                .map(|i| {
                    if i / w >= top {
                        Semantic::Road
                    } else {
                        Semantic::Sky
                    }
                })
                .collect(),
            seconds: 0.0,
        }
    }

    #[test]
    fn the_farthest_ground_is_measured_from_the_horizon_and_ignores_stray_pixels() {
        let k = Intrinsics::centred(400, 300, 300.0);
        let plane = crate::reconstruct::plane::plane_from_horizon(&k, 100.0, 1.5);
        let mut seg = road_from(400, 300, 110);
        // Stray road pixels high in the sky do not make the top, nor a patch of a facade
        // that the label map calls road.
        seg.classes[20 * 400 + 5] = Semantic::Road;
        seg.classes[30 * 400 + 9] = Semantic::Road;
        for y in 40..60 {
            for x in 100..200 {
                seg.classes[y * 400 + x] = Semantic::Road;
            }
        }
        let far = far_ground(&seg, &k, &plane).expect("ground");
        assert!((far.below - 10.0).abs() < 0.5, "{far:?}");
        // No ground: no say.
        assert!(far_ground(&road_from(400, 300, 300), &k, &plane).is_none());
    }

    #[test]
    fn ground_above_the_horizon_or_too_far_costs_and_ground_within_reach_does_not() {
        // Ground 10 rows under the horizon at fy 300 and 1.5 m: 45 m away, within reach.
        let far = FarGround::new(10.0, 300.0, 300.0);
        let ln_h = 1.5f32.ln();
        assert_eq!(far.cost(0.0, ln_h), 0.0);
        assert_eq!(far.cost(-30.0, ln_h), 0.0);
        // A row under it: 450 m, within reach; half a row, 900 m, costs, and more above it.
        assert!(far.cost(9.0, ln_h) < 1e-3);
        assert!(far.cost(9.5, ln_h) > 0.1);
        assert!(far.cost(12.0, ln_h) > far.cost(10.0, ln_h));
    }
}
