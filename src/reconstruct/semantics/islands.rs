//! Road islands: a patch the label map calls road with walkable ground all round it (a square's
//! shaded paving, a stain on a sidewalk) is no road: no car could drive onto it without
//! crossing the sidewalk. A real road leaves the view, or runs on to the distance, past parked
//! cars or into a building's shade; its patches touch the photo's edge or something other
//! than walkable ground.
//!
//! Steps ([`apply`]):
//! 1. The drivable pixels' 4-connected patches.
//! 2. Each patch's border: the pixels just outside it, and the photo's edge.
//! 3. A patch at least [`ENCLOSED`] of whose border is walkable ground becomes walkable.

use image::GrayImage;

use crate::scene::Label;

/// The least share of a patch's border that is walkable for the patch to be an island (a few
/// pixels of a pole or a person's removed outline may touch it).
pub const ENCLOSED: f32 = 0.9;

/// Makes the label map's road islands walkable (see the module docs); returns the pixels
/// changed.
pub fn apply(labels: &mut GrayImage) -> usize {
    let (w, h) = labels.dimensions();
    let (w, h) = (w as usize, h as usize);
    let (drivable, walkable_id) = (Label::Drivable.id(), Label::Walkable.id());
    let labels: &mut [u8] = labels;
    let mut seen = vec![false; w * h];
    let mut changed = 0;
    for start in 0..w * h {
        if seen[start] || labels[start] != drivable {
            continue;
        }
        // Flood fill one patch, counting its border by what lies there.
        let (mut pixels, mut stack) = (vec![start], vec![start]);
        let (mut border, mut walkable) = (0usize, 0usize);
        seen[start] = true;
        while let Some(i) = stack.pop() {
            for n in super::neighbours4(i, w, h) {
                // None: the photo's edge, where the road goes on beyond it.
                match n.map(|j| (j, labels[j])) {
                    Some((j, l)) if l == drivable => {
                        if !seen[j] {
                            seen[j] = true;
                            pixels.push(j);
                            stack.push(j);
                        }
                    }
                    other => {
                        border += 1;
                        walkable += usize::from(other.is_some_and(|(_, l)| l == walkable_id));
                    }
                }
            }
        }
        if walkable as f32 >= ENCLOSED * border as f32 {
            for &i in &pixels {
                labels[i] = walkable_id;
            }
            changed += pixels.len();
        }
    }
    changed
}

#[cfg(test)]
mod tests {
    use image::Luma;

    use super::*;

    fn map(rows: &[&str]) -> GrayImage {
        let (w, h) = (rows[0].len() as u32, rows.len() as u32);
        GrayImage::from_fn(w, h, |x, y| {
            let l = match rows[y as usize].as_bytes()[x as usize] {
                b'r' => Label::Drivable,
                b'w' => Label::Walkable,
                b'b' => Label::Building,
                b'o' => Label::Obstacle,
                _ => Label::Unknown,
            };
            Luma([l.id()])
        })
    }

    #[test]
    fn road_walled_in_by_walkable_ground_is_walkable_and_a_road_that_goes_on_is_not() {
        // A shaded patch on a square (left), and a road running to the bottom edge (right)
        // between sidewalks, a building beyond.
        let mut labels = map(&[
            "bbbbbbbbbbbbbbbb",
            "wwwwwwwwwwwrrrww",
            "wwrrrwwwwwwrrrww",
            "wwrrrrwwwwwrrrww",
            "wwwrrwwwwwwrrrww",
            "wwwwwwwwwwwrrrww",
        ]);
        let n = apply(&mut labels);
        assert_eq!(n, 9);
        let at = |x, y| Label::from_id(labels.get_pixel(x, y)[0]).unwrap();
        assert_eq!(at(3, 3), Label::Walkable);
        for y in 1..6 {
            assert_eq!(at(12, y), Label::Drivable, "row {y}");
        }
        // A patch against a wall or a parked car is not walled in by walkable ground.
        let mut labels = map(&["bbbbbbbb", "wwrrrrww", "wwrrrrww", "wwwwwwww"]);
        assert_eq!(apply(&mut labels), 0);
        let mut labels = map(&["wwwwwwww", "wwrrrroo", "wwrrrroo", "wwwwwwww"]);
        assert_eq!(apply(&mut labels), 0);
    }
}
