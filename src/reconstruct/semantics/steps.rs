//! Steps on ground the label map calls sidewalk. CamVid has no class for stairs: the Berlin
//! cathedral's flight of steps was labelled pavement, and under the one ground plane a person
//! walking up it stood 20-40 m away instead of 12-18 m and a step or two up, so half the crowd
//! came out at half the real people's size beside them.
//!
//! A flight of steps has a signature flat ground does not: its edges (each nosing lit over its
//! shaded riser) repeat at a nearly constant period in the image, where the same period in
//! ground metres would have to be several metres long. Flat paving's joints, seen along the
//! ground, crowd together toward the horizon (their period in rows falls as (v - v0)^2), and a
//! slab is at most about a metre long.
//!
//! 1. Bands of columns ([`band_width`]); in each, the vertical luminance gradient averaged over
//!    the band's walkable pixels, row by row (signed, so a horizontal edge adds up across the
//!    band and texture cancels).
//! 2. Windows of rows down each band ([`window`] rows a side, every half window) where most
//!    pixels are walkable: the window's strongest autocorrelation peak ([`MIN_CORRELATION`])
//!    gives its period in rows, and that period carried onto the ground plane at the window's
//!    centre gives the period in metres a flat ground would need (the flat-equivalent tread).
//! 3. Flights: runs of at least [`MIN_WINDOWS`] windows whose periods agree within
//!    [`PERIOD_SPREAD`], all but one of them with a flat-equivalent tread over
//!    [`MIN_FLAT_TREAD`] metres (those are the steps; the lowest, nearest the camera, may come
//!    out short enough for paving).
//!    Then, in the other bands, any such window at the period the flights share (the same
//!    staircase, where the label map leaves only its lowest steps walkable); and a band between
//!    two with flights takes the rows they share (a person or a blurred patch hid its repeats).
//! 4. [`apply`]: the walkable pixels of a flight's windows stop being walkable (obstacle: the
//!    flight then stands at its foot's depth, as steps rise from the ground in front of them).

use glam::Vec2;
use image::{GrayImage, RgbImage};

use crate::scene::{GroundPlane, Intrinsics, Label};

/// The least normalised autocorrelation of a window's gradient profile for it to have a period.
pub const MIN_CORRELATION: f32 = 0.35;
/// Periods of a flight's windows are within this share of their median.
pub const PERIOD_SPREAD: f32 = 0.15;
/// Consecutive windows (half a window apart) a flight spans at least.
pub const MIN_WINDOWS: usize = 3;
/// The least flat-equivalent tread of a step, metres: paving slabs and their joints are at most
/// about a metre; steps seen from a few metres below come out at several.
pub const MIN_FLAT_TREAD: f32 = 2.0;
/// The least coherence of a window's gradient across its band (the band mean's energy over the
/// pixels' mean energy: 1 for edges running straight across the band, 1/width for noise).
pub const MIN_COHERENCE: f32 = 0.2;
/// The least share of a window's pixels that are walkable.
const MIN_WALKABLE: f32 = 0.6;
/// The shortest period looked for, rows (a pixel's noise repeats at 1-3).
const MIN_LAG: usize = 4;

/// Columns per band: 1/32 of the width, at least 32.
pub fn band_width(w: u32) -> u32 {
    (w / 32).max(32)
}

/// Rows either side of a window's centre: 2.6% of the height (40 at 1536 rows), at least 16.
pub fn window(h: u32) -> u32 {
    ((h as f32 * 0.026).round() as u32).max(16)
}

/// One flight of steps found in one band of columns.
#[derive(Clone, Debug, PartialEq)]
pub struct Flight {
    /// Columns `x0..x1` and rows `top..bottom` (inclusive, exclusive).
    pub x0: u32,
    pub x1: u32,
    pub top: u32,
    pub bottom: u32,
    /// The steps' period, rows, and the flat-equivalent tread at the flight's lowest window.
    pub period: f32,
    pub flat_tread: f32,
}

/// One window of a band: its centre row, period (rows), flat-equivalent tread (metres).
#[derive(Clone, Copy, Debug)]
struct Window {
    centre: u32,
    period: f32,
    flat_tread: f32,
}

/// The flights of steps on the walkable ground of `labels`.
pub fn find_flights(
    img: &RgbImage,
    labels: &GrayImage,
    k: &Intrinsics,
    plane: &GroundPlane,
) -> Vec<Flight> {
    let (w, h) = labels.dimensions();
    let luma = |x: u32, y: u32| crate::reconstruct::road::luminance(img.get_pixel(x, y));
    let walkable = |x: u32, y: u32| labels.get_pixel(x, y)[0] == Label::Walkable.id();
    let (band, half) = (band_width(w), window(h));
    let mut bands: Vec<(u32, u32, Vec<Option<Window>>)> = Vec::new();
    let mut x0 = 0;
    while x0 + band <= w {
        let x1 = x0 + band;
        let cx = 0.5 * (x0 + x1) as f32;
        let Some(horizon) = plane.horizon_row(k, cx) else {
            x0 = x1;
            continue;
        };
        // The band's mean signed gradient, its pixels' mean squared gradient and its walkable
        // share, row by row.
        let mut profile = vec![0.0f32; h as usize];
        let mut power = vec![0.0f32; h as usize];
        let mut share = vec![0.0f32; h as usize];
        for y in 1..h.saturating_sub(1) {
            let (mut sum, mut sq, mut n) = (0.0, 0.0, 0);
            for x in x0..x1 {
                if walkable(x, y) {
                    let g = luma(x, y + 1) - luma(x, y - 1);
                    sum += g;
                    sq += g * g;
                    n += 1;
                }
            }
            if n > 0 {
                profile[y as usize] = sum / n as f32;
                power[y as usize] = sq / n as f32;
            }
            share[y as usize] = n as f32 / band as f32;
        }
        let start = (horizon.max(0.0) as u32 + half + 2).min(h);
        let windows: Vec<Option<Window>> = (start..h.saturating_sub(half))
            .step_by((half / 2).max(1) as usize)
            .map(|v| {
                let rows = (v - half) as usize..(v + half) as usize;
                let walk = share[rows.clone()].iter().sum::<f32>() / rows.len() as f32;
                let coherent = profile[rows.clone()].iter().map(|g| g * g).sum::<f32>()
                    / power[rows.clone()].iter().sum::<f32>().max(1e-12);
                if walk < MIN_WALKABLE || coherent < MIN_COHERENCE {
                    return None;
                }
                let period = dominant_period(&profile[rows], half as usize)?;
                let flat_tread = flat_tread(k, plane, cx, v as f32, period)?;
                Some(Window {
                    centre: v,
                    period,
                    flat_tread,
                })
            })
            .collect();
        bands.push((x0, x1, windows));
        x0 = x1;
    }
    let flight = |x0: u32, x1: u32| {
        move |(top, bottom, period, flat_tread): (u32, u32, f32, f32)| Flight {
            x0,
            x1,
            top,
            bottom,
            period,
            flat_tread,
        }
    };
    let mut flights: Vec<Flight> = Vec::new();
    let mut found = vec![false; bands.len()];
    for (i, (x0, x1, windows)) in bands.iter().enumerate() {
        let runs = flights_in(windows, half, MIN_WINDOWS, None);
        found[i] = !runs.is_empty();
        flights.extend(runs.into_iter().map(flight(*x0, *x1)));
    }
    if flights.is_empty() {
        return flights;
    }
    let period = median(flights.iter().map(|f| f.period).collect());
    for (i, (x0, x1, windows)) in bands.iter().enumerate() {
        if !found[i] {
            let runs = flights_in(windows, half, 1, Some(period));
            found[i] = !runs.is_empty();
            flights.extend(runs.into_iter().map(flight(*x0, *x1)));
        }
    }
    // Gaps of one band between flights take the rows both neighbours' flights cover: a band's
    // rows from its flights' top to their bottom, and their least flat tread.
    let rows = |x0: u32| -> Option<(u32, u32, f32)> {
        let mine: Vec<&Flight> = flights.iter().filter(|f| f.x0 == x0).collect();
        Some((
            mine.iter().map(|f| f.top).min()?,
            mine.iter().map(|f| f.bottom).max()?,
            mine.iter().map(|f| f.flat_tread).reduce(f32::min)?,
        ))
    };
    let mut fills = Vec::new();
    for i in 1..bands.len().saturating_sub(1) {
        if found[i] || !found[i - 1] || !found[i + 1] {
            continue;
        }
        if let (Some(a), Some(b)) = (rows(bands[i - 1].0), rows(bands[i + 1].0)) {
            let (top, bottom) = (a.0.max(b.0), a.1.min(b.1));
            if top < bottom {
                fills.push(Flight {
                    x0: bands[i].0,
                    x1: bands[i].1,
                    top,
                    bottom,
                    period,
                    flat_tread: a.2.min(b.2),
                });
            }
        }
    }
    flights.extend(fills);
    flights
}

/// The lag of the strongest autocorrelation peak of `profile` over lags [`MIN_LAG`]..`max_lag`,
/// if its normalised correlation is over [`MIN_CORRELATION`].
fn dominant_period(profile: &[f32], max_lag: usize) -> Option<f32> {
    let mean = profile.iter().sum::<f32>() / profile.len() as f32;
    let p: Vec<f32> = profile.iter().map(|v| v - mean).collect();
    let energy: f32 = p.iter().map(|v| v * v).sum();
    if energy < 1e-8 {
        return None;
    }
    let corr = |lag: usize| p.iter().zip(&p[lag..]).map(|(a, b)| a * b).sum::<f32>() / energy;
    let lags: Vec<(usize, f32)> = (MIN_LAG..max_lag.min(p.len() / 2))
        .map(|l| (l, corr(l)))
        .collect();
    // A peak: higher than its neighbours (the correlation at small lags is high for any smooth
    // profile; a peak is a repeat).
    let (lag, c) = lags
        .windows(3)
        .filter(|t| t[1].1 >= t[0].1 && t[1].1 >= t[2].1)
        .map(|t| t[1])
        .max_by(|a, b| a.1.total_cmp(&b.1))?;
    (c >= MIN_CORRELATION).then_some(lag as f32)
}

/// The ground length (metres) that `period` rows at row `v` of column `u` span on `plane`.
fn flat_tread(k: &Intrinsics, plane: &GroundPlane, u: f32, v: f32, period: f32) -> Option<f32> {
    let near = plane.intersect(k, Vec2::new(u, v + 0.5 * period))?;
    let far = plane.intersect(k, Vec2::new(u, v - 0.5 * period))?;
    Some(near.distance(far))
}

/// Runs of at least `least` windows (in order down the band) that make a flight, at `period`
/// where one is given: (top row, bottom row, period, flat-equivalent tread at its lowest window).
fn flights_in(
    windows: &[Option<Window>],
    half: u32,
    least: usize,
    period: Option<f32>,
) -> Vec<(u32, u32, f32, f32)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < windows.len() {
        let Some(first) = windows[i] else {
            i += 1;
            continue;
        };
        // Extend while the period stays within the spread of the run's median.
        let mut run = vec![first];
        let mut j = i + 1;
        while let Some(Some(next)) = windows.get(j) {
            let median = median(run.iter().map(|w| w.period).collect());
            if (next.period - median).abs() > PERIOD_SPREAD * median {
                break;
            }
            run.push(*next);
            j += 1;
        }
        // Only the windows too long in metres for paving are steps.
        let steps: Vec<&Window> = run
            .iter()
            .filter(|w| w.flat_tread >= MIN_FLAT_TREAD)
            .collect();
        let at_period = |p: f32| {
            (median(run.iter().map(|w| w.period).collect()) - p).abs() <= PERIOD_SPREAD * p
        };
        // Alone, all but one of the run's windows (its lowest, nearest the camera, may be
        // short enough for paving); at a known period, `least` of them.
        let enough = !steps.is_empty()
            && match period {
                None => run.len() >= least && steps.len() + 1 >= least,
                Some(p) => steps.len() >= least && at_period(p),
            };
        if enough {
            let step = half / 2;
            let top = steps
                .iter()
                .map(|w| w.centre)
                .min()
                .unwrap_or(0)
                .saturating_sub(step);
            let bottom = steps.iter().map(|w| w.centre).max().unwrap_or(0) + step;
            let lowest = steps.iter().max_by_key(|w| w.centre).expect("steps");
            let period = median(run.iter().map(|w| w.period).collect());
            out.push((top, bottom, period, lowest.flat_tread));
        }
        i = j.max(i + 1);
    }
    out
}

fn median(mut v: Vec<f32>) -> f32 {
    v.sort_by(f32::total_cmp);
    v[v.len() / 2]
}

/// What [`apply`] took out of the walkable ground.
#[derive(Clone, Debug, PartialEq)]
pub struct Taken {
    pub pixels: usize,
    pub flights: Vec<Flight>,
}

impl Taken {
    /// For the regions' provenance: empty when nothing was taken, else "; N pixels of steps ...".
    pub fn describe(&self) -> String {
        if self.pixels == 0 {
            return String::new();
        }
        let of = |f: fn(&Flight) -> f32| median(self.flights.iter().map(f).collect());
        format!(
            "; {} pixels of steps labelled sidewalk are not walkable ({} bands of edges repeating every {:.0} rows, {:.1} m apart on flat ground)",
            self.pixels,
            self.flights.len(),
            of(|f| f.period),
            of(|f| f.flat_tread),
        )
    }
}

/// Take the flights of steps out of the walkable ground (obstacle).
pub fn apply(img: &RgbImage, labels: &mut GrayImage, k: &Intrinsics, plane: &GroundPlane) -> Taken {
    let flights = find_flights(img, labels, k, plane);
    let mut n = 0;
    for f in &flights {
        for y in f.top..f.bottom.min(labels.height()) {
            for x in f.x0..f.x1 {
                if labels.get_pixel(x, y)[0] == Label::Walkable.id() {
                    labels.put_pixel(x, y, image::Luma([Label::Obstacle.id()]));
                    n += 1;
                }
            }
        }
    }
    Taken { pixels: n, flights }
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::Rgb;

    /// A 640x480 view 1.6 m up, level, f = 600: walkable below the horizon (row 240).
    fn scene() -> (Intrinsics, GroundPlane, GrayImage) {
        let k = Intrinsics::centred(640, 480, 600.0);
        let plane = GroundPlane::from_pose(1.6, 0.0, 0.0);
        let labels = GrayImage::from_fn(640, 480, |_, y| {
            image::Luma([if y > 242 {
                Label::Walkable.id()
            } else {
                Label::Building.id()
            }])
        });
        (k, plane, labels)
    }

    /// Noise in 0..amp, from a hash of the pixel (splitmix64's finaliser).
    fn noise(x: u32, y: u32, amp: f32) -> f32 {
        let mut z = ((y as u64) << 32 | x as u64).wrapping_add(0x9e37_79b9_7f4a_7c15);
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        amp * (z % 1000) as f32 / 1000.0
    }

    #[test]
    fn a_flight_of_steps_is_found_and_taken_out_of_the_walkable_ground() {
        let (k, plane, mut labels) = scene();
        // Steps from row 252 to 312, just below the horizon, every 8 rows: a lit tread over a
        // shaded riser (on flat ground 8 rows there would be 2-8 m). In one band of columns
        // (320-351) something plain hides them.
        let img = RgbImage::from_fn(640, 480, |x, y| {
            let v = if (252..312).contains(&y) && (320..352).contains(&x) {
                150.0
            } else if (252..312).contains(&y) {
                if (y - 252) % 8 < 5 { 190.0 } else { 120.0 }
            } else {
                150.0
            } + noise(x, y, 20.0);
            Rgb([v as u8; 3])
        });
        let Taken { pixels: n, flights } = apply(&img, &mut labels, &k, &plane);
        assert!(!flights.is_empty());
        for f in &flights {
            assert!((f.period - 8.0).abs() <= 1.0, "{f:?}");
            assert!(f.flat_tread >= MIN_FLAT_TREAD, "{f:?}");
            assert!(f.top >= 245 && f.bottom <= 320, "{f:?}");
        }
        // The flight's rows are no longer walkable across the photo; the flat ground below it
        // still is.
        assert!(n > 640 * 30, "{n}");
        let at = |x: u32, y: u32| labels.get_pixel(x, y)[0];
        let taken = (0..640)
            .filter(|&x| at(x, 285) == Label::Obstacle.id())
            .count();
        assert!(taken > 600, "{taken}");
        // The hidden band is taken too, from its neighbours.
        assert_eq!(at(336, 285), Label::Obstacle.id());
        assert!((0..640).all(|x| at(x, 460) == Label::Walkable.id()));
    }

    #[test]
    fn regular_paving_on_flat_ground_is_not_steps() {
        let (k, plane, mut labels) = scene();
        // Joints every 0.5 m along the ground: their rows crowd toward the horizon.
        let img = RgbImage::from_fn(640, 480, |x, y| {
            let d = plane.intersect(&k, Vec2::new(x as f32, y as f32 + 0.5));
            let joint = d.is_some_and(|p| (p.length() % 0.5) < 0.06);
            let v = if joint { 90.0 } else { 160.0 } + noise(x, y, 20.0);
            Rgb([v as u8; 3])
        });
        let taken = apply(&img, &mut labels, &k, &plane);
        assert_eq!((taken.pixels, taken.flights.len()), (0, 0), "{taken:?}");
        assert_eq!(taken.describe(), "");
        // Nor is plain texture.
        let img = RgbImage::from_fn(640, 480, |x, y| Rgb([(100.0 + noise(x, y, 80.0)) as u8; 3]));
        assert_eq!(apply(&img, &mut labels, &k, &plane).pixels, 0);
    }
}
