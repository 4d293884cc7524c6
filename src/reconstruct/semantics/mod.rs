//! What the ground is: regions from the label map (or the classical free-space estimate), the road band, crosswalks, the photo's own people as evidence, road islands, and the special cases the label map misses (gravel, track beds, steps).

pub mod crosswalks;
pub mod evidence;
pub mod free_space;
pub mod gravel;
pub mod islands;
pub mod rails;
pub mod regions;
pub mod road;
pub mod steps;

/// The 4-neighbours of pixel `i` of a `w` x `h` image stored row-major (`None` past its edges).
pub(crate) fn neighbours4(i: usize, w: usize, h: usize) -> [Option<usize>; 4] {
    let (x, y) = (i % w, i / w);
    [
        (x > 0).then(|| i - 1),
        (x + 1 < w).then(|| i + 1),
        (y > 0).then(|| i - w),
        (y + 1 < h).then(|| i + w),
    ]
}
