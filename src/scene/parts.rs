//! Connected parts of a mask on a grid (an image, the BEV grid, the occluder's cells).

/// Call `f` with the row-major indices of each 8-connected part of the cells of a `w` x `h`
/// grid for which `is_set` holds, in order of each part's first cell.
pub fn for_each_part(w: u32, h: u32, is_set: impl Fn(usize) -> bool, mut f: impl FnMut(&[u32])) {
    let mut seen = vec![false; (w * h) as usize];
    let mut stack = Vec::new();
    let mut part = Vec::new();
    for start in 0..(w * h) {
        if seen[start as usize] || !is_set(start as usize) {
            continue;
        }
        part.clear();
        seen[start as usize] = true;
        stack.push(start);
        while let Some(i) = stack.pop() {
            part.push(i);
            let (px, py) = ((i % w) as i32, (i / w) as i32);
            for dy in -1i32..=1 {
                for dx in -1i32..=1 {
                    let (x, y) = (px + dx, py + dy);
                    if x < 0 || y < 0 || x >= w as i32 || y >= h as i32 {
                        continue;
                    }
                    let j = (y as u32 * w + x as u32) as usize;
                    if !seen[j] && is_set(j) {
                        seen[j] = true;
                        stack.push(j as u32);
                    }
                }
            }
        }
        f(&part);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parts_touching_at_a_corner_are_one_and_apart_are_two() {
        // 5 x 3:  X . . . X
        //         . X . . X
        //         . . . . .
        let set = [0usize, 4, 6, 9];
        let mut parts = Vec::new();
        for_each_part(
            5,
            3,
            |i| set.contains(&i),
            |p| {
                let mut p = p.to_vec();
                p.sort();
                parts.push(p)
            },
        );
        assert_eq!(parts, vec![vec![0, 6], vec![4, 9]]);
    }
}
