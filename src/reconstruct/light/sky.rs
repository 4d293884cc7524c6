//! The sky's colour as evidence of the weather: a clear sky is blue, an overcast one grey, a
//! low sun's golden.
//!
//! 1. [`read_sky`]: the pixels the label map calls sky, two pixels clear of anything else (a
//!    facade's or a tree's fringe is no sky); clipped pixels (every channel at the top) are
//!    set apart, as they have no colour left.
//! 2. [`Clearness`]: a clear sky's unclipped pixels have a median share of blue in linear light
//!    over [`CLEAR_BLUE`], or spread from white to blue ([`CLEAR_SPREAD`]); an overcast one is
//!    under [`GREY_BLUE`], unsaturated and of one colour across ([`GREY_SPREAD`]: a cloud deck
//!    is, a clear sky whitened round the sun is not), and not much clipped
//!    ([`MAX_CLIPPED_GREY`]: a glare's fringe is grey too); a sky mostly clipped, or too little
//!    of it, says neither. A warm, coloured one (under [`GOLDEN_BLUE`], at least
//!    [`GOLDEN_SATURATION`]) is golden: a low sun is out.
//!
//! Where the sun stands (beyond low, under a golden sky) the sky does not say here: a
//! clear-sky luminance model (Perez et al.'s, fitted as Lalonde et al.'s sky cue does) and a
//! search for the sun's disc were tried and dropped: on the two Lund photos whose EXIF gives
//! the sun they pointed 65 and 157 degrees off (a street's slot of sky is brightest toward its
//! far end, whatever the sun), and the disc was found on a white patch at the end of the
//! street (BENCHMARKS.md).

use image::{GrayImage, RgbImage};

use crate::reconstruct::shadows::{linear, median};
use crate::scene::Label;

/// A sky whose unclipped pixels' median blue share (b / (r + g + b), linear) is over this is
/// clear: Lund's deep blue 0.59-0.63, KITTI 50's washed-out blue 0.39, a pale blue sky over a
/// park 0.40; hazy Arezzo 0.36, the overcast Cityscapes demo 0.34.
pub const CLEAR_BLUE: f32 = 0.38;
/// A sky under this blue share, and unsaturated (median saturation under [`GREY_SATURATION`]),
/// is overcast: the Cityscapes demo's 0.34.
pub const GREY_BLUE: f32 = 0.35;
pub const GREY_SATURATION: f32 = 0.1;
/// Nor is a sky overcast whose blue share spreads more than this between its 10th and 90th
/// percentiles. A cloud deck scatters all colours alike, so it is one grey across (the overcast
/// Cityscapes demo 0.006, Dresden 0.010, an overcast Arezzo lane 0.022); a clear sky is
/// whitened by the aureole round the sun and deepens to blue away from it, so a view toward a
/// low sun reads grey on the whole but spreads (the sun test set's 1k views facing the sun
/// 0.047-0.070, a hazy sunrise's views 0.039-0.078).
pub const GREY_SPREAD: f32 = 0.03;
/// A sky whose blue share spreads this much or more is clear, however pale on the whole (and
/// unless much of it is clipped, [`MAX_CLIPPED_GREY`], where the spread is a glare's fringe,
/// or it is warm, under [`GOLDEN_BLUE`]): whitened toward the sun, blue away from it. Of 84
/// Cityscapes and 42 IDD val photos and the test photos, none whose sky spreads so is
/// overcast (the widest of Cityscapes' 0.038; the IDD photos it makes clear are sunny, their
/// trucks' shadows hard); the sun test sets' views across and toward a low sun, 0.05-0.08, are
/// clear by it. A partly cloudy sky spreads too, its sun out or not: a weakness.
pub const CLEAR_SPREAD: f32 = 0.05;
/// A sky under this blue share and at least [`GOLDEN_SATURATION`] saturated is golden: warm and
/// coloured, lit by a low sun through a long path of air (Havana's dusk 0.27 and 0.14). No grey
/// or blue sky is so (the overcast Cityscapes demo 0.34 / 0.06, the sun set's grey sunset views
/// 0.32-0.35 / 0.02-0.04); a cloud deck lit so from below has the low sun under it.
pub const GOLDEN_BLUE: f32 = 0.30;
pub const GOLDEN_SATURATION: f32 = 0.12;
/// The least share of the photo its usable sky covers for any of this to be read.
pub const MIN_SKY_SHARE: f32 = 0.01;
/// A sky with more than this share clipped says nothing of its colour.
pub const MAX_CLIPPED: f32 = 0.5;
/// Nor is a sky with more than this share clipped overcast for being grey: round a blown-out
/// glare (a sun in or near the view) the unclipped sky is whitish, so grey, whatever the
/// weather (the sun test set's sunrise views facing the sun, 28-49% clipped, read overcast;
/// the overcast Cityscapes demo's sky is 9% clipped).
pub const MAX_CLIPPED_GREY: f32 = 0.25;
const CLIPPED: u8 = 250;

/// What the sky's colour says of the weather.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Clearness {
    Clear,
    /// Warm and coloured: the sun is out and low (dawn, dusk).
    Golden,
    Overcast,
    /// Too little sky, too much of it clipped, or between blue, golden and grey (haze).
    #[default]
    Unknown,
}

/// What the sky says.
#[derive(Clone, Debug, PartialEq)]
pub struct SkyReading {
    /// Share of the photo that is usable sky (clipped or not).
    pub share: f32,
    /// Share of that sky clipped.
    pub clipped: f32,
    /// Median blue share and saturation of the unclipped sky (linear light).
    pub blue: f32,
    /// The blue share's spread: its 90th percentile less its 10th.
    pub blue_spread: f32,
    pub saturation: f32,
    pub clearness: Clearness,
}

impl SkyReading {
    /// One line for the provenance.
    pub fn note(&self) -> String {
        if self.share < MIN_SKY_SHARE {
            return format!(
                "{:.1}% of the photo is open sky: too little to read",
                100.0 * self.share
            );
        }
        let clearness = match self.clearness {
            Clearness::Clear => "clear",
            Clearness::Golden => "golden (a low sun)",
            Clearness::Overcast => "overcast",
            Clearness::Unknown => "neither clear nor overcast",
        };
        format!(
            "{:.0}% of the photo, {:.0}% of it clipped, blue share {:.2} (spread {:.3}), saturation {:.2}: {clearness}",
            100.0 * self.share,
            100.0 * self.clipped,
            self.blue,
            self.blue_spread,
            self.saturation
        )
    }
}

/// Reads the sky of `photo` (its label map `labels`).
pub fn read_sky(photo: &RgbImage, labels: &GrayImage) -> SkyReading {
    let (w, h) = photo.dimensions();
    let sky = Label::Sky.id();
    let is_sky = |x: i64, y: i64| {
        x < 0
            || y < 0
            || x >= w as i64
            || y >= h as i64
            || labels.get_pixel(x as u32, y as u32)[0] == sky
    };
    let (mut total, mut clipped) = (0usize, 0usize);
    let (mut blues, mut sats) = (Vec::new(), Vec::new());
    for y in 0..h {
        for x in 0..w {
            let (xi, yi) = (x as i64, y as i64);
            // Sky two pixels clear of anything else (the image's edge is no other thing).
            let inner = labels.get_pixel(x, y)[0] == sky
                && [(-2, 0), (2, 0), (0, -2), (0, 2)]
                    .iter()
                    .all(|&(dx, dy)| is_sky(xi + dx, yi + dy));
            if !inner {
                continue;
            }
            total += 1;
            let p = photo.get_pixel(x, y).0;
            if p.iter().all(|&c| c >= CLIPPED) {
                clipped += 1;
                continue;
            }
            let c = p.map(linear);
            blues.push(c[2] / (c[0] + c[1] + c[2]).max(1e-5));
            let (mx, mn) = (*p.iter().max().unwrap_or(&0), *p.iter().min().unwrap_or(&0));
            sats.push((mx - mn) as f32 / mx.max(1) as f32);
        }
    }
    let share = total as f32 / (w * h).max(1) as f32;
    let clipped_share = clipped as f32 / total.max(1) as f32;
    blues.sort_by(f32::total_cmp);
    let quantile = |q: f32| {
        let last = blues.len().saturating_sub(1);
        blues.get((q * last as f32).round() as usize).copied()
    };
    let blue = blues.get(blues.len() / 2).copied().unwrap_or(0.0);
    let blue_spread = quantile(0.9)
        .zip(quantile(0.1))
        .map_or(0.0, |(hi, lo)| hi - lo);
    let saturation = median(&mut sats).unwrap_or(0.0);
    let clearness = if share < MIN_SKY_SHARE || clipped_share > MAX_CLIPPED {
        Clearness::Unknown
    } else if blue >= CLEAR_BLUE
        || (blue_spread >= CLEAR_SPREAD && clipped_share <= MAX_CLIPPED_GREY && blue >= GOLDEN_BLUE)
    {
        Clearness::Clear
    } else if blue < GOLDEN_BLUE && saturation >= GOLDEN_SATURATION {
        Clearness::Golden
    } else if blue < GREY_BLUE
        && saturation < GREY_SATURATION
        && blue_spread < GREY_SPREAD
        && clipped_share <= MAX_CLIPPED_GREY
    {
        Clearness::Overcast
    } else {
        Clearness::Unknown
    };
    SkyReading {
        share,
        clipped: clipped_share,
        blue,
        blue_spread,
        saturation,
        clearness,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::{Luma, Rgb};

    /// A 200x150 photo whose upper 60 rows are sky of colour `sky` (with a little grain), the
    /// rest grey road.
    fn photo(sky: [u8; 3]) -> (RgbImage, GrayImage) {
        let (mut img, mut labels) = (
            RgbImage::from_pixel(200, 150, Rgb([110, 110, 110])),
            GrayImage::from_pixel(200, 150, Luma([Label::Drivable.id()])),
        );
        for y in 0..60 {
            for x in 0..200 {
                let grain = ((x * 7 + y * 13) % 5) as u8;
                img.put_pixel(x, y, Rgb(sky.map(|c| c.saturating_sub(grain))));
                labels.put_pixel(x, y, Luma([Label::Sky.id()]));
            }
        }
        (img, labels)
    }

    /// The pixels of `xs` by `ys` painted `rgb`.
    fn paint(img: &mut RgbImage, xs: std::ops::Range<u32>, ys: std::ops::Range<u32>, rgb: [u8; 3]) {
        for y in ys {
            for x in xs.clone() {
                img.put_pixel(x, y, Rgb(rgb));
            }
        }
    }

    /// The sky's top `rows` blown out white.
    fn clip_rows(img: &mut RgbImage, rows: u32) {
        paint(img, 0..img.width(), 0..rows, [255, 255, 255]);
    }

    #[test]
    fn a_blue_sky_is_clear_and_a_grey_one_overcast() {
        // Lund's deep blue, a pale blue over a park, an overcast grey, a warm dusk, a warm haze.
        for (rgb, want) in [
            ([90, 150, 225], Clearness::Clear),
            ([170, 200, 235], Clearness::Clear),
            ([206, 208, 210], Clearness::Overcast),
            ([230, 180, 150], Clearness::Golden),
            ([214, 200, 190], Clearness::Unknown),
        ] {
            let (img, labels) = photo(rgb);
            let r = read_sky(&img, &labels);
            assert_eq!(r.clearness, want, "{rgb:?}: {}", r.note());
            assert!((r.share - 60.0 / 150.0).abs() < 0.02, "{}", r.note());
        }
    }

    #[test]
    fn a_grey_sky_that_turns_blue_away_from_the_sun_is_clear() {
        // Toward a low sun a clear sky is whitened (its left 70% here, grey on the whole), away
        // from it blue: not one grey across, so not a cloud deck.
        let (mut img, labels) = photo([205, 208, 212]);
        paint(&mut img, 140..200, 0..60, [150, 180, 230]);
        let r = read_sky(&img, &labels);
        assert!(
            r.blue < GREY_BLUE && r.blue_spread > CLEAR_SPREAD,
            "{}",
            r.note()
        );
        assert_eq!(r.clearness, Clearness::Clear, "{}", r.note());
        // Whitened less (a hazier sky, its far side only a little bluer): neither.
        let (mut img, labels) = photo([205, 208, 212]);
        paint(&mut img, 140..200, 0..60, [196, 205, 222]);
        let r = read_sky(&img, &labels);
        assert!(
            r.blue_spread > GREY_SPREAD && r.blue_spread < CLEAR_SPREAD,
            "{}",
            r.note()
        );
        assert_eq!(r.clearness, Clearness::Unknown, "{}", r.note());
        // The same grey all across is overcast.
        let (img, labels) = photo([205, 208, 212]);
        let r = read_sky(&img, &labels);
        assert!(r.blue_spread < GREY_SPREAD, "{}", r.note());
        assert_eq!(r.clearness, Clearness::Overcast, "{}", r.note());
    }

    #[test]
    fn a_sky_mostly_clipped_or_too_small_says_nothing() {
        let (mut img, labels) = photo([206, 208, 210]);
        clip_rows(&mut img, 40);
        let r = read_sky(&img, &labels);
        assert!(r.clipped > 0.6, "{}", r.note());
        assert_eq!(r.clearness, Clearness::Unknown, "{}", r.note());
        // A third clipped (a glare) round whitish sky: not overcast; a blue sky so: clear.
        for (rgb, want) in [
            ([206, 208, 210], Clearness::Unknown),
            ([90, 150, 225], Clearness::Clear),
        ] {
            let (mut img, labels) = photo(rgb);
            clip_rows(&mut img, 20);
            let r = read_sky(&img, &labels);
            assert!(r.clipped > 0.3 && r.clipped < 0.4, "{}", r.note());
            assert_eq!(r.clearness, want, "{rgb:?}: {}", r.note());
        }

        let (img, _) = photo([90, 150, 225]);
        let no_sky = GrayImage::from_pixel(200, 150, Luma([Label::Building.id()]));
        let r = read_sky(&img, &no_sky);
        assert!(r.share == 0.0 && r.clearness == Clearness::Unknown);
    }

    #[test]
    fn the_skys_fringe_is_not_read() {
        // A blue sky whose fringe, two pixels deep along a roofline, is a grey facade's
        // mislabelled: the reading stays clear, and the fringe is not counted.
        let (mut img, labels) = photo([90, 150, 225]);
        paint(&mut img, 0..200, 58..60, [200, 200, 200]);
        let r = read_sky(&img, &labels);
        assert_eq!(r.clearness, Clearness::Clear, "{}", r.note());
        assert!((r.share - 58.0 / 150.0).abs() < 0.005, "{}", r.note());
    }
}
