//! Exemplar-based hole filling: multi-scale PatchMatch (Barnes et al. 2009) inside the
//! completion scheme of Wexler, Shechtman and Irani (2007). It continues the textures around the
//! hole (paving, asphalt, facades) instead of blurring them.
//!
//! Steps: an image pyramid down to a hole a few patches across; at the coarsest level the hole
//! starts as its border's mean; at every level, a few rounds of (1) PatchMatch: for every patch
//! touching the hole, the most similar patch lying wholly outside it (random initialisation or
//! the coarser level's field, then propagation from neighbours and random search at shrinking
//! radii), and (2) voting: each hole pixel becomes the mean of what the patches covering it
//! propose. Only hole pixels ever change.

use glam::IVec2;
use image::RgbImage;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Patch side (odd) and radius.
const PATCH: i32 = 7;
const R: i32 = PATCH / 2;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InpaintParams {
    /// PatchMatch rounds (propagation + random search) per completion round.
    pub patchmatch_rounds: usize,
    /// Completion rounds (PatchMatch then voting) per level.
    pub em_rounds: usize,
    pub seed: u64,
}

impl Default for InpaintParams {
    fn default() -> Self {
        Self {
            patchmatch_rounds: 4,
            em_rounds: 3,
            seed: 1,
        }
    }
}

#[derive(Clone)]
struct Level {
    w: i32,
    h: i32,
    rgb: Vec<[f32; 3]>,
    hole: Vec<bool>,
    /// Whether a patch centred here lies wholly outside the hole and the image's edge.
    source: Vec<bool>,
}

impl Level {
    fn idx(&self, p: IVec2) -> usize {
        (p.y * self.w + p.x) as usize
    }

    fn inside(&self, p: IVec2) -> bool {
        p.x >= 0 && p.y >= 0 && p.x < self.w && p.y < self.h
    }

    fn compute_sources(&mut self) {
        // A summed-area table of the hole answers "any hole pixel in this patch?" in O(1).
        let (w, h) = (self.w as usize, self.h as usize);
        let mut sat = vec![0u32; (w + 1) * (h + 1)];
        for y in 0..h {
            for x in 0..w {
                sat[(y + 1) * (w + 1) + x + 1] = self.hole[y * w + x] as u32
                    + sat[y * (w + 1) + x + 1]
                    + sat[(y + 1) * (w + 1) + x]
                    - sat[y * (w + 1) + x];
            }
        }
        self.source = (0..w * h)
            .map(|k| {
                let (x, y) = ((k % w) as i32, (k / w) as i32);
                if x < R || y < R || x + R >= self.w || y + R >= self.h {
                    return false;
                }
                let (x0, y0, x1, y1) = (
                    (x - R) as usize,
                    (y - R) as usize,
                    (x + R + 1) as usize,
                    (y + R + 1) as usize,
                );
                sat[y1 * (w + 1) + x1] + sat[y0 * (w + 1) + x0]
                    - sat[y0 * (w + 1) + x1]
                    - sat[y1 * (w + 1) + x0]
                    == 0
            })
            .collect();
    }

    fn downsample(&self) -> Level {
        let (w, h) = ((self.w + 1) / 2, (self.h + 1) / 2);
        let mut rgb = vec![[0.0; 3]; (w * h) as usize];
        let mut hole = vec![false; (w * h) as usize];
        for y in 0..h {
            for x in 0..w {
                let mut sum = [0.0f32; 3];
                let mut n = 0.0;
                let mut any_hole = false;
                for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                    let p = IVec2::new(2 * x + dx, 2 * y + dy);
                    if !self.inside(p) {
                        continue;
                    }
                    let k = self.idx(p);
                    any_hole |= self.hole[k];
                    if !self.hole[k] {
                        for (s, v) in sum.iter_mut().zip(self.rgb[k]) {
                            *s += v;
                        }
                        n += 1.0;
                    }
                }
                let k = (y * w + x) as usize;
                hole[k] = any_hole;
                if n > 0.0 {
                    rgb[k] = sum.map(|s| s / n);
                }
            }
        }
        let mut l = Level {
            w,
            h,
            rgb,
            hole,
            source: Vec::new(),
        };
        l.compute_sources();
        l
    }
}

/// Sum of squared differences between the patches centred at `a` (in the current estimate) and
/// at `b` (a source patch), known pixels weighted 4 to the hole's 1, giving up once past `cap`.
fn distance(l: &Level, a: IVec2, b: IVec2, cap: f32) -> f32 {
    let mut d = 0.0;
    for dy in -R..=R {
        for dx in -R..=R {
            let pa = a + IVec2::new(dx, dy);
            if !l.inside(pa) {
                continue;
            }
            let ka = l.idx(pa);
            let (ca, cb) = (l.rgb[ka], l.rgb[l.idx(b + IVec2::new(dx, dy))]);
            // Known pixels count more than the hole's current guess: they are the truth.
            let weight = if l.hole[ka] { 1.0 } else { 4.0 };
            d += weight
                * ((ca[0] - cb[0]).powi(2) + (ca[1] - cb[1]).powi(2) + (ca[2] - cb[2]).powi(2));
        }
        if d > cap {
            return d;
        }
    }
    d
}

/// Fill `hole` (one flag per pixel, true = to fill) in `photo`. Pixels outside the hole are
/// returned unchanged. With no source patch anywhere (a hole that covers almost everything) the
/// hole takes its border's mean.
///
/// Each separate hole is filled from a window around it (the hole's box grown by its own size on
/// every side): nearby texture is the likeliest continuation, and the work then scales with the
/// holes, not the photo. Windows are filled on two threads, each with its own seeded generator,
/// so the result does not depend on the scheduling.
pub fn inpaint(photo: &RgbImage, hole: &[bool], p: &InpaintParams) -> RgbImage {
    let (w, h) = (photo.width(), photo.height());
    assert_eq!(hole.len(), (w * h) as usize);
    let windows = hole_windows(w, h, hole);
    let next = std::sync::atomic::AtomicUsize::new(0);
    let filled: Vec<(usize, RgbImage)> = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..2)
            .map(|_| {
                scope.spawn(|| {
                    let mut done = Vec::new();
                    loop {
                        let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        let Some(&(x0, y0, x1, y1)) = windows.get(i) else {
                            return done;
                        };
                        let crop =
                            image::imageops::crop_imm(photo, x0, y0, x1 - x0, y1 - y0).to_image();
                        let mask: Vec<bool> = (y0..y1)
                            .flat_map(|y| (x0..x1).map(move |x| (x, y)))
                            .map(|(x, y)| hole[(y * w + x) as usize])
                            .collect();
                        let params = InpaintParams {
                            seed: p.seed.wrapping_add(i as u64),
                            ..*p
                        };
                        done.push((i, fill_window(&crop, &mask, &params)));
                    }
                })
            })
            .collect();
        workers
            .into_iter()
            .flat_map(|t| t.join().unwrap_or_default())
            .collect()
    });
    let mut out = photo.clone();
    for (i, img) in filled {
        let (x0, y0, _, _) = windows[i];
        for (x, y, px) in img.enumerate_pixels() {
            let (gx, gy) = (x0 + x, y0 + y);
            if hole[(gy * w + gx) as usize] {
                out.put_pixel(gx, gy, *px);
            }
        }
    }
    out
}

/// Windows (x0, y0, x1, y1, exclusive) around the hole's connected pieces, each piece's box
/// grown by its larger side (at least 4 patches) and clipped to the image; overlapping windows
/// are merged, so every hole pixel lies in exactly one.
pub fn hole_windows(w: u32, h: u32, hole: &[bool]) -> Vec<(u32, u32, u32, u32)> {
    let (wi, hi) = (w as i64, h as i64);
    let mut boxes: Vec<(i64, i64, i64, i64)> =
        crate::infer::inpainting::connected_boxes(w, h, |k| hole[k])
            .into_iter()
            .map(|(lo, end)| {
                let (x0, y0, x1, y1) = (lo.x as i64, lo.y as i64, end.x as i64, end.y as i64);
                let grow = (x1 - x0).max(y1 - y0).max(4 * PATCH as i64);
                (
                    (x0 - grow).max(0),
                    (y0 - grow).max(0),
                    (x1 + grow).min(wi),
                    (y1 + grow).min(hi),
                )
            })
            .collect();
    // Merge overlapping windows until none overlap.
    let mut merged = true;
    while merged {
        merged = false;
        'outer: for i in 0..boxes.len() {
            for j in i + 1..boxes.len() {
                let (a, b) = (boxes[i], boxes[j]);
                if a.0 < b.2 && b.0 < a.2 && a.1 < b.3 && b.1 < a.3 {
                    boxes[i] = (a.0.min(b.0), a.1.min(b.1), a.2.max(b.2), a.3.max(b.3));
                    boxes.swap_remove(j);
                    merged = true;
                    break 'outer;
                }
            }
        }
    }
    boxes
        .into_iter()
        .map(|(x0, y0, x1, y1)| (x0 as u32, y0 as u32, x1 as u32, y1 as u32))
        .collect()
}

/// The completion of one window (see the module docs).
fn fill_window(photo: &RgbImage, hole: &[bool], p: &InpaintParams) -> RgbImage {
    let (w, h) = (photo.width() as i32, photo.height() as i32);
    if !hole.iter().any(|&x| x) {
        return photo.clone();
    }
    let mut base = Level {
        w,
        h,
        rgb: photo.pixels().map(|px| px.0.map(|c| c as f32)).collect(),
        hole: hole.to_vec(),
        source: Vec::new(),
    };
    base.compute_sources();
    // Pyramid down to a hole no more than a few patches across.
    let mut levels = vec![base];
    loop {
        let l = levels.last().expect("a level");
        let (mut lo, mut hi) = (IVec2::splat(i32::MAX), IVec2::splat(i32::MIN));
        for (k, &is) in l.hole.iter().enumerate() {
            if is {
                let q = IVec2::new(k as i32 % l.w, k as i32 / l.w);
                lo = lo.min(q);
                hi = hi.max(q);
            }
        }
        let extent = (hi - lo).max_element();
        let next_ok = l.w / 2 >= 3 * PATCH && l.h / 2 >= 3 * PATCH;
        if extent <= 2 * PATCH || !next_ok {
            break;
        }
        let next = l.downsample();
        if !next.source.iter().any(|&s| s) {
            break;
        }
        levels.push(next);
    }
    let mut rng = ChaCha8Rng::seed_from_u64(p.seed);
    // Coarsest level: the border's mean to start from.
    {
        let l = levels.last_mut().expect("a level");
        let (mut sum, mut n) = ([0.0f32; 3], 0.0f32);
        for k in 0..l.rgb.len() {
            if !l.hole[k] {
                for (s, v) in sum.iter_mut().zip(l.rgb[k]) {
                    *s += v;
                }
                n += 1.0;
            }
        }
        let mean = sum.map(|s| s / n.max(1.0));
        for k in 0..l.rgb.len() {
            if l.hole[k] {
                l.rgb[k] = mean;
            }
        }
    }
    let mut field: Option<(i32, Vec<IVec2>)> = None;
    for li in (0..levels.len()).rev() {
        // This level's estimate inside the hole from the coarser one.
        if li + 1 < levels.len() {
            let (finer, coarser) = levels.split_at_mut(li + 1);
            let (fine, coarse) = (&mut finer[li], &coarser[0]);
            for y in 0..fine.h {
                for x in 0..fine.w {
                    let k = fine.idx(IVec2::new(x, y));
                    if fine.hole[k] {
                        let q = IVec2::new((x / 2).min(coarse.w - 1), (y / 2).min(coarse.h - 1));
                        fine.rgb[k] = coarse.rgb[coarse.idx(q)];
                    }
                }
            }
        }
        let coarsest = li + 1 == levels.len();
        let l = &mut levels[li];
        let sources: Vec<IVec2> = (0..l.source.len())
            .filter(|&k| l.source[k])
            .map(|k| IVec2::new(k as i32 % l.w, k as i32 / l.w))
            .collect();
        if sources.is_empty() {
            continue;
        }
        // Targets: patch centres whose patch touches the hole.
        let targets: Vec<IVec2> = (0..l.h)
            .flat_map(|y| (0..l.w).map(move |x| IVec2::new(x, y)))
            .filter(|&q| {
                (-R..=R).any(|dy| {
                    (-R..=R).any(|dx| {
                        let r = q + IVec2::new(dx, dy);
                        l.inside(r) && l.hole[l.idx(r)]
                    })
                })
            })
            .collect();
        // Nearest-neighbour field: from the coarser level's (doubled) where there is one.
        let mut nnf: Vec<IVec2> = vec![IVec2::ZERO; (l.w * l.h) as usize];
        for &t in &targets {
            let guess = field.as_ref().map(|(cw, f)| {
                let c = IVec2::new(t.x / 2, t.y / 2);
                let cq = f[(c.y.min(f.len() as i32 / cw - 1) * cw + c.x.min(cw - 1)) as usize];
                cq * 2 + (t - c * 2)
            });
            let pick = match guess {
                Some(g) if l.inside(g) && l.source[l.idx(g)] => g,
                _ => sources[rng.random_range(0..sources.len())],
            };
            nnf[l.idx(t)] = pick;
        }
        if coarsest {
            // Start from random source patches voted into the hole rather than a flat colour:
            // a flat start matches flat patches best and would lose the texture's structure.
            vote(l, &targets, &nnf);
        }
        // The coarse levels settle the structure; the finest (most pixels, by far the most
        // work) only refines it, so it gets fewer rounds.
        let finest = li == 0 && !coarsest;
        let rounds = if coarsest {
            3 * p.em_rounds
        } else if finest {
            p.em_rounds.div_ceil(2)
        } else {
            p.em_rounds
        };
        let pm_rounds = if finest {
            p.patchmatch_rounds.div_ceil(2)
        } else {
            p.patchmatch_rounds
        };
        for _ in 0..rounds {
            let mut cost: Vec<f32> = targets
                .iter()
                .map(|&t| distance(l, t, nnf[l.idx(t)], f32::INFINITY))
                .collect();
            for round in 0..pm_rounds {
                let order: Box<dyn Iterator<Item = usize>> = if round % 2 == 0 {
                    Box::new(0..targets.len())
                } else {
                    Box::new((0..targets.len()).rev())
                };
                let step = if round % 2 == 0 { 1 } else { -1 };
                for ti in order {
                    let t = targets[ti];
                    let k = l.idx(t);
                    // Propagation: the neighbours' matches, shifted back.
                    for d in [IVec2::new(-step, 0), IVec2::new(0, -step)] {
                        let n = t + d;
                        if !l.inside(n) {
                            continue;
                        }
                        let cand = nnf[l.idx(n)] - d;
                        if l.inside(cand) && l.source[l.idx(cand)] && cand != nnf[k] {
                            let c = distance(l, t, cand, cost[ti]);
                            if c < cost[ti] {
                                cost[ti] = c;
                                nnf[k] = cand;
                            }
                        }
                    }
                    // Random search round the current match at halving radii.
                    let mut radius = l.w.max(l.h);
                    while radius >= 1 {
                        let cand = nnf[k]
                            + IVec2::new(
                                rng.random_range(-radius..=radius),
                                rng.random_range(-radius..=radius),
                            );
                        if l.inside(cand) && l.source[l.idx(cand)] {
                            let c = distance(l, t, cand, cost[ti]);
                            if c < cost[ti] {
                                cost[ti] = c;
                                nnf[k] = cand;
                            }
                        }
                        radius /= 2;
                    }
                }
            }
            vote(l, &targets, &nnf);
        }
        if li == 0 {
            // The last word at full resolution: each hole pixel copies the centre of its own
            // best-matching patch. The mean vote blurs where the matches disagree (steps, paving
            // joints); the copy keeps the texture's edges, and the earlier votes made the
            // matches agree with their neighbours.
            let copy: Vec<(usize, [f32; 3])> = targets
                .iter()
                .map(|&t| (l.idx(t), l.rgb[l.idx(nnf[l.idx(t)])]))
                .filter(|&(k, _)| l.hole[k])
                .collect();
            for (k, c) in copy {
                l.rgb[k] = c;
            }
        }
        field = Some((l.w, nnf));
    }
    let finest = &levels[0];
    let mut out = photo.clone();
    for (k, px) in out.pixels_mut().enumerate() {
        if hole[k] {
            px.0 = finest.rgb[k].map(|c| c.round().clamp(0.0, 255.0) as u8);
        }
    }
    out
}

/// Voting: every hole pixel becomes the weighted mean of what the patches over it propose; a
/// patch's vote counts 1.3^-d, d its centre's distance into the hole (Wexler et al.), so what the
/// hole's edge says grows inward instead of being outvoted by guesses from its middle.
fn vote(l: &mut Level, targets: &[IVec2], nnf: &[IVec2]) {
    let depth = hole_depth(l);
    let mut acc = vec![[0.0f32; 4]; (l.w * l.h) as usize];
    for &t in targets {
        let s = nnf[l.idx(t)];
        let weight = 1.3f32.powf(-depth[l.idx(t)]);
        for dy in -R..=R {
            for dx in -R..=R {
                let q = t + IVec2::new(dx, dy);
                if !l.inside(q) || !l.hole[l.idx(q)] {
                    continue;
                }
                let c = l.rgb[l.idx(s + IVec2::new(dx, dy))];
                let a = &mut acc[l.idx(q)];
                a[0] += weight * c[0];
                a[1] += weight * c[1];
                a[2] += weight * c[2];
                a[3] += weight;
            }
        }
    }
    for (k, a) in acc.iter().enumerate() {
        if l.hole[k] && a[3] > 0.0 {
            l.rgb[k] = [a[0] / a[3], a[1] / a[3], a[2] / a[3]];
        }
    }
}

/// Chessboard distance of every pixel to the nearest pixel outside the hole (0 outside).
fn hole_depth(l: &Level) -> Vec<f32> {
    let (w, h) = (l.w as usize, l.h as usize);
    let big = (w + h) as f32;
    let mut d: Vec<f32> = l.hole.iter().map(|&x| if x { big } else { 0.0 }).collect();
    for y in 0..h {
        for x in 0..w {
            let k = y * w + x;
            if x > 0 {
                d[k] = d[k].min(d[k - 1] + 1.0);
            }
            if y > 0 {
                d[k] = d[k].min(d[k - w] + 1.0);
            }
        }
    }
    for y in (0..h).rev() {
        for x in (0..w).rev() {
            let k = y * w + x;
            if x + 1 < w {
                d[k] = d[k].min(d[k + 1] + 1.0);
            }
            if y + 1 < h {
                d[k] = d[k].min(d[k + w] + 1.0);
            }
        }
    }
    d
}

/// The hole mask of boxes (min, max in pixels), each grown by `margin` of its size on every
/// side, clipped to the image.
pub fn box_mask(w: u32, h: u32, boxes: &[(glam::Vec2, glam::Vec2)], margin: f32) -> Vec<bool> {
    let mut mask = vec![false; (w * h) as usize];
    for &(lo, hi) in boxes {
        let grow = (hi - lo) * margin;
        let (lo, hi) = (lo - grow, hi + grow);
        let (x0, y0) = (lo.x.floor().max(0.0) as u32, lo.y.floor().max(0.0) as u32);
        let (x1, y1) = ((hi.x.ceil() as u32).min(w), (hi.y.ceil() as u32).min(h));
        for y in y0..y1 {
            for x in x0..x1 {
                mask[(y * w + x) as usize] = true;
            }
        }
    }
    mask
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Paving: light tiles 16 px with dark joints, and a little noise.
    fn paving(w: u32, h: u32) -> RgbImage {
        RgbImage::from_fn(w, h, |x, y| {
            let joint = x % 16 == 0 || y % 16 == 0;
            let n = ((x * 7919 + y * 104_729) % 13) as u8;
            if joint {
                image::Rgb([60 + n, 60 + n, 66 + n])
            } else {
                image::Rgb([170 + n, 165 + n, 150 + n])
            }
        })
    }

    #[test]
    fn a_hole_in_paving_is_filled_with_its_texture_not_a_blur() {
        let truth = paving(160, 120);
        let mask = box_mask(
            160,
            120,
            &[(glam::Vec2::new(60.0, 40.0), glam::Vec2::new(95.0, 80.0))],
            0.0,
        );
        let mut holed = truth.clone();
        for (k, px) in holed.pixels_mut().enumerate() {
            if mask[k] {
                px.0 = [255, 0, 0];
            }
        }
        let filled = inpaint(&holed, &mask, &InpaintParams::default());
        // Outside the hole: untouched.
        for (k, (a, b)) in filled.pixels().zip(holed.pixels()).enumerate() {
            if !mask[k] {
                assert_eq!(a, b);
            }
        }
        // Inside: the tiles' own texture, not a blur: pixel-to-pixel variation as strong as in
        // the paving around (a smooth fill has almost none), and the tile colour.
        let variation = |img: &RgbImage, inside: bool| {
            let (mut sum, mut n) = (0.0f32, 0.0f32);
            for y in 40..80u32 {
                for x in 60..94u32 {
                    let (xo, yo) = if inside { (x, y) } else { (x - 50, y) };
                    let a = img.get_pixel(xo, yo).0[1] as f32;
                    let b = img.get_pixel(xo + 1, yo).0[1] as f32;
                    sum += (a - b).abs();
                    n += 1.0;
                }
            }
            sum / n
        };
        let (inside, around) = (variation(&filled, true), variation(&truth, false));
        assert!(
            inside > 0.5 * around,
            "variation {inside} inside, {around} around"
        );
        let light = filled
            .pixels()
            .zip(&mask)
            .filter(|(p, m)| **m && p.0[1] > 150)
            .count() as f32
            / mask.iter().filter(|&&m| m).count() as f32;
        assert!(light > 0.7, "only {light} of the hole is tile-coloured");
        // And nothing of the red that was there.
        assert!(filled.pixels().all(|p| p.0 != [255, 0, 0]));
    }

    #[test]
    fn each_hole_gets_one_window_around_it() {
        let (w, h) = (400u32, 200u32);
        let mut hole = vec![false; (w * h) as usize];
        let mut cut = |x0: u32, y0: u32, x1: u32, y1: u32| {
            for y in y0..y1 {
                for x in x0..x1 {
                    hole[(y * w + x) as usize] = true;
                }
            }
        };
        cut(20, 20, 40, 50); // alone on the left
        cut(300, 100, 310, 110); // two close together on the right: one window
        cut(330, 100, 340, 110);
        let windows = hole_windows(w, h, &hole);
        assert_eq!(windows.len(), 2, "{windows:?}");
        let left = windows.iter().find(|b| b.0 == 0).expect("the left window");
        // Grown by the hole's larger side (30), clipped to the image.
        assert_eq!(*left, (0, 0, 70, 80));
        for (k, _) in hole.iter().enumerate().filter(|(_, h)| **h) {
            let (x, y) = (k as u32 % w, k as u32 / w);
            let n = windows
                .iter()
                .filter(|b| x >= b.0 && x < b.2 && y >= b.1 && y < b.3)
                .count();
            assert_eq!(n, 1, "pixel ({x}, {y}) in {n} windows");
        }
        assert!(hole_windows(w, h, &vec![false; (w * h) as usize]).is_empty());
    }

    #[test]
    fn boxes_grow_by_their_margin() {
        let m = box_mask(
            100,
            100,
            &[(glam::Vec2::new(40.0, 40.0), glam::Vec2::new(60.0, 60.0))],
            0.1,
        );
        assert!(m[38 * 100 + 38] && !m[37 * 100 + 37] && m[61 * 100 + 61] && !m[62 * 100 + 62]);
    }
}
