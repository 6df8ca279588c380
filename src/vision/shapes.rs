//! Brick shapes in the top view: which footprints a scene's bricks come in, and the fit of
//! a region's pixels with them. A 2x4 Duplo brick covers the footprint of two 2x2s in a
//! row, so the area count of [`super::regions`] sees it as two; here the region, or pairs
//! of its per-footprint clusters, are fitted with rows of whole footprints instead.
//!
//! What the top view cannot tell apart: two 2x2 bricks touching end to end in line cover
//! the same pixels as one 2x4 (the camera sees no seam between touching bricks of one
//! colour, and at 128 px a brick's studs are a pixel each), so where the scene declares
//! 2x4s such a pair is read as one. A row of three footprints is a 2x4 and a 2x2, and which
//! end holds the 2x2 is not seen: the longest pieces are laid from the end where the row
//! starts (its lower coordinate along its long side), a fixed choice. Shapes other than
//! rows of whole standard footprints are not fitted (they are counted by area as before).

use glam::Vec2;

/// A footprint the scene declares besides its standard brick: a row of `units` standard
/// footprints (a 2x4 is 2, a 2x6 3).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct RowShape {
    /// Standard footprints in the row (2 or more).
    pub(crate) units: u32,
    /// The brick's size, `[long, short, height]`, metres (its own x axis along the row).
    pub size_m: [f32; 3],
}

/// The shapes a perception fits regions with: the scene's standard brick, and rows of it.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Shapes {
    /// The standard brick's size `[x, y, z]`, metres.
    pub(crate) standard_m: [f32; 3],
    /// Row shapes, fewest units first.
    pub rows: Vec<RowShape>,
}

/// How far a declared size may be from a whole row of standard footprints to count as
/// one, metres (Duplo's 2x4 is 63.6 x 31.8 mm against a 32 mm 2x2).
const SIZE_TOLERANCE_M: f32 = 0.003;
/// The most standard footprints a row shape may hold (a 2x8).
const MAX_UNITS: u32 = 4;

impl Shapes {
    /// The standard brick alone (every region is fitted with 2x2 footprints).
    #[cfg(test)]
    pub(crate) fn standard(standard_m: [f32; 3]) -> Shapes {
        Shapes {
            standard_m,
            rows: Vec::new(),
        }
    }

    /// The standard brick and every size in `sizes` that is a row of 2 to 4 standard
    /// footprints (one standard footprint wide); other sizes are not fitted (they are seen
    /// by their area, as standard footprints).
    pub(crate) fn of_sizes(
        standard_m: [f32; 3],
        sizes: impl IntoIterator<Item = [f32; 3]>,
    ) -> Shapes {
        let side = standard_m[0].min(standard_m[1]);
        let mut rows: Vec<RowShape> = Vec::new();
        for s in sizes {
            let (long, short) = (s[0].max(s[1]), s[0].min(s[1]));
            let units = (long / side).round();
            if (short - side).abs() > SIZE_TOLERANCE_M
                || units < 2.0
                || units > MAX_UNITS as f32
                || (long - units * side).abs() > SIZE_TOLERANCE_M * units
            {
                continue;
            }
            let units = units as u32;
            if rows.iter().all(|r| r.units != units) {
                rows.push(RowShape {
                    units,
                    size_m: [long, short, s[2]],
                });
            }
        }
        rows.sort_by_key(|r| r.units);
        Shapes { standard_m, rows }
    }

    /// Whether the scene declares no shape besides the standard brick.
    pub(crate) fn only_standard(&self) -> bool {
        self.rows.is_empty()
    }

    /// The standard footprint's side, metres.
    fn side_m(&self) -> f32 {
        self.standard_m[0].min(self.standard_m[1])
    }

    /// The size of a row of `units` footprints: the declared shape's, the standard brick's
    /// for one.
    pub(crate) fn size_of(&self, units: u32) -> [f32; 3] {
        self.rows
            .iter()
            .find(|r| r.units == units)
            .map_or(self.standard_m, |r| r.size_m)
    }

    /// `n` footprints in a row split into the fewest pieces the scene declares (the
    /// longest first), each piece's units.
    pub(crate) fn split_row(&self, n: u32) -> Vec<u32> {
        // Fewest pieces by dynamic programming over the lengths 1 and the rows'.
        let lengths: Vec<u32> = std::iter::once(1)
            .chain(self.rows.iter().map(|r| r.units))
            .collect();
        let n = n as usize;
        let mut best: Vec<Option<(usize, u32)>> = vec![None; n + 1];
        best[0] = Some((0, 0));
        for k in 1..=n {
            for &l in &lengths {
                let l_us = l as usize;
                if l_us > k {
                    continue;
                }
                if let Some((count, _)) = best[k - l_us] {
                    let better = match best[k] {
                        None => true,
                        // Fewer pieces; at equal count the longer piece first.
                        Some((c, last)) => count + 1 < c || (count + 1 == c && l > last),
                    };
                    if better {
                        best[k] = Some((count + 1, l));
                    }
                }
            }
        }
        let mut pieces = Vec::new();
        let mut k = n;
        while k > 0 {
            let Some((_, l)) = best[k] else { break };
            pieces.push(l);
            k -= l as usize;
        }
        pieces.sort_unstable_by(|a, b| b.cmp(a));
        pieces
    }

    /// How many standard footprints in a row an outline on the table plane covers, with
    /// the row's axis: `Some` when its smallest rectangle is one footprint wide (within
    /// a third of a side), 2 or more whole footprints long (at most four of the longest
    /// declared shape's), and its outline fills it.
    pub(crate) fn row_of(&self, outline_m: &[[f32; 2]]) -> Option<Row> {
        let rect = min_area_rect(outline_m)?;
        let side = self.side_m();
        let units = (rect.long_m / side).round();
        let fill = polygon_area(outline_m) / (rect.long_m * rect.short_m).max(1e-12);
        let longest = self.rows.last().map_or(1, |r| r.units) * MAX_UNITS;
        (rect.short_m < side * 1.34
            && rect.short_m > side * 0.7
            && units >= 2.0
            && units <= longest as f32
            && (rect.long_m - units * side).abs() < 0.4 * side
            && fill > 0.85)
            .then_some(Row {
                rect,
                units: units as u32,
            })
    }
}

/// A region read as a row of standard footprints.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Row {
    /// Its smallest rectangle on the table plane.
    pub rect: Rect2,
    /// Footprints in it.
    pub(crate) units: u32,
}

/// A rectangle on the table plane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Rect2 {
    /// Centre, world frame, metres.
    pub centre_m: Vec2,
    /// Direction of its long side, degrees in 0-180.
    pub(crate) long_yaw_deg: f32,
    /// Long side, metres.
    pub(crate) long_m: f32,
    /// Short side, metres.
    pub(crate) short_m: f32,
}

impl Rect2 {
    /// Unit vector along the long side.
    pub(crate) fn axis(&self) -> Vec2 {
        let (s, c) = self.long_yaw_deg.to_radians().sin_cos();
        Vec2::new(c, s)
    }
}

/// The sine and cosine of each whole degree from 0 to 89, computed once: every region's
/// rectangle fit tries them all.
static WHOLE_DEGREES_SIN_COS: std::sync::LazyLock<[(f32, f32); 90]> =
    std::sync::LazyLock::new(|| std::array::from_fn(|deg| (deg as f32).to_radians().sin_cos()));

/// The smallest-area rectangle around `outline` (tried every degree), its long side's
/// direction in 0-180 degrees; `None` for fewer than three points.
pub(crate) fn min_area_rect(outline: &[[f32; 2]]) -> Option<Rect2> {
    if outline.len() < 3 {
        return None;
    }
    let mut best: Option<(f32, usize, [f32; 4])> = None;
    for (deg, &(s, c)) in WHOLE_DEGREES_SIN_COS.iter().enumerate() {
        let mut e = [
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::INFINITY,
            f32::NEG_INFINITY,
        ];
        for p in outline {
            let u = c * p[0] + s * p[1];
            let v = -s * p[0] + c * p[1];
            e = [e[0].min(u), e[1].max(u), e[2].min(v), e[3].max(v)];
        }
        let area = (e[1] - e[0]) * (e[3] - e[2]);
        if best.is_none_or(|b| area < b.0 - 1e-9) {
            best = Some((area, deg, e));
        }
    }
    let (_, deg, e) = best?;
    let (s, c) = WHOLE_DEGREES_SIN_COS[deg];
    let deg = deg as f32;
    let (u, v) = (Vec2::new(c, s), Vec2::new(-s, c));
    let centre_m = u * 0.5 * (e[0] + e[1]) + v * 0.5 * (e[2] + e[3]);
    let (eu, ev) = (e[1] - e[0], e[3] - e[2]);
    Some(if eu >= ev {
        Rect2 {
            centre_m,
            long_yaw_deg: deg,
            long_m: eu,
            short_m: ev,
        }
    } else {
        Rect2 {
            centre_m,
            long_yaw_deg: deg + 90.0,
            long_m: ev,
            short_m: eu,
        }
    })
}

/// Area of a simple polygon (shoelace), square metres.
fn polygon_area(poly: &[[f32; 2]]) -> f32 {
    let n = poly.len();
    if n < 3 {
        return 0.0;
    }
    0.5 * (0..n)
        .map(|i| Vec2::from(poly[i]).perp_dot(Vec2::from(poly[(i + 1) % n])))
        .sum::<f32>()
        .abs()
}

/// The pairs of clusters to merge into one brick of two footprints, as index pairs:
/// of every pair that `fits`, the most that share no cluster (searched exhaustively over
/// up to 16 fitting pairs, greedily in order beyond).
pub(crate) fn best_pairing(fitting: &[(usize, usize)]) -> Vec<(usize, usize)> {
    fn search(
        fitting: &[(usize, usize)],
        used: &mut Vec<usize>,
        chosen: &mut Vec<(usize, usize)>,
        best: &mut Vec<(usize, usize)>,
    ) {
        if chosen.len() > best.len() {
            *best = chosen.clone();
        }
        for (k, &(a, b)) in fitting.iter().enumerate() {
            if used.contains(&a) || used.contains(&b) {
                continue;
            }
            used.extend([a, b]);
            chosen.push((a, b));
            search(&fitting[k + 1..], used, chosen, best);
            chosen.pop();
            used.truncate(used.len() - 2);
        }
    }
    if fitting.len() > 16 {
        let mut used: Vec<usize> = Vec::new();
        let mut out = Vec::new();
        for &(a, b) in fitting {
            if !used.contains(&a) && !used.contains(&b) {
                used.extend([a, b]);
                out.push((a, b));
            }
        }
        return out;
    }
    let mut best = Vec::new();
    search(fitting, &mut Vec::new(), &mut Vec::new(), &mut best);
    best
}

/// The pixels of a region read as `row`, laid out as `pieces` (units each, from the row's
/// start): each pixel (placed on the table plane by `at`) to the piece, and to the
/// footprint, its place along the row falls in. Returns the pieces, their pixels and each
/// footprint's pixels.
pub(super) fn lay_row(
    row: &Row,
    pieces: &[u32],
    pixels: &[usize],
    at: &dyn Fn(usize) -> Vec2,
) -> (Vec<u32>, Vec<Vec<usize>>, Vec<Vec<usize>>) {
    let (axis, unit_m) = (row.rect.axis(), row.rect.long_m / row.units as f32);
    let start = row.rect.centre_m.dot(axis) - 0.5 * row.rect.long_m;
    let mut ends = Vec::with_capacity(pieces.len());
    let mut so_far = 0;
    for &units in pieces {
        so_far += units;
        ends.push(so_far as f32 * unit_m);
    }
    let mut members = vec![Vec::new(); pieces.len()];
    let mut units = vec![Vec::new(); row.units as usize];
    for &p in pixels {
        let along = at(p).dot(axis) - start;
        let k = ends
            .iter()
            .position(|&e| along < e)
            .unwrap_or(pieces.len().saturating_sub(1));
        if let Some(m) = members.get_mut(k) {
            m.push(p);
        }
        let u = ((along / unit_m).max(0.0) as usize).min(units.len().saturating_sub(1));
        if let Some(m) = units.get_mut(u) {
            m.push(p);
        }
    }
    (pieces.to_vec(), members, units)
}

/// Pixels' outline on the table plane and the stack levels they show.
pub(super) type OutlineAndLevels<'a> = dyn Fn(&[usize]) -> (Vec<[f32; 2]>, u32) + 'a;

/// The clusters of one region to merge in pairs into bricks of two footprints (a 2x4),
/// with each pair's long side's direction: pairs standing at one height whose union
/// `outline_and_levels` shows as a row of two footprints, the most that share no cluster.
pub(super) fn two_footprint_pairs(
    clusters: &[(Vec2, Vec<usize>)],
    shapes: &Shapes,
    outline_and_levels: &OutlineAndLevels,
) -> Vec<(usize, usize, f32)> {
    let levels: Vec<u32> = clusters
        .iter()
        .map(|(_, m)| outline_and_levels(m).1)
        .collect();
    let mut fitting = Vec::new();
    let mut yaws = Vec::new();
    for a in 0..clusters.len() {
        for b in a + 1..clusters.len() {
            if levels[a] != levels[b] {
                continue;
            }
            let union: Vec<usize> = clusters[a]
                .1
                .iter()
                .chain(&clusters[b].1)
                .copied()
                .collect();
            if let Some(row) = shapes.row_of(&outline_and_levels(&union).0) {
                if row.units == 2 {
                    fitting.push((a, b));
                    yaws.push(row.rect.long_yaw_deg);
                }
            }
        }
    }
    best_pairing(&fitting)
        .into_iter()
        .map(|(a, b)| {
            let k = fitting.iter().position(|&f| f == (a, b)).unwrap_or(0);
            (a, b, yaws[k])
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    const STD: [f32; 3] = [0.032, 0.032, 0.019];
    const TWO_BY_FOUR: [f32; 3] = [0.0636, 0.0318, 0.0192];

    #[test]
    fn rows_of_whole_footprints_are_shapes_and_others_are_not() {
        let s = Shapes::of_sizes(
            STD,
            [
                TWO_BY_FOUR,
                [0.0318, 0.0636, 0.0192],
                [0.05, 0.05, 0.019],
                STD,
            ],
        );
        assert_eq!(s.rows.len(), 1, "{s:?}");
        assert_eq!(s.rows[0].units, 2);
        assert_eq!(s.size_of(2), TWO_BY_FOUR);
        assert_eq!(s.size_of(1), STD);
        assert!(Shapes::of_sizes(STD, [STD]).only_standard());
    }

    #[test]
    fn a_row_splits_into_the_fewest_declared_pieces() {
        let s = Shapes::of_sizes(STD, [TWO_BY_FOUR]);
        assert_eq!(s.split_row(2), vec![2]);
        assert_eq!(s.split_row(3), vec![2, 1]);
        assert_eq!(s.split_row(8), vec![2, 2, 2, 2]);
        assert_eq!(Shapes::standard(STD).split_row(3), vec![1, 1, 1]);
        let six = Shapes::of_sizes(STD, [TWO_BY_FOUR, [0.0954, 0.0318, 0.0192]]);
        assert_eq!(six.split_row(5), vec![3, 2]);
    }

    #[test]
    fn the_smallest_rectangle_finds_the_long_side() {
        let rect = |yaw: f32| -> Vec<[f32; 2]> {
            let (s, c) = yaw.to_radians().sin_cos();
            let (u, v) = (Vec2::new(c, s) * 0.032, Vec2::new(-s, c) * 0.016);
            [-u - v, u - v, u + v, -u + v]
                .map(|p| (p + Vec2::new(0.1, 0.2)).to_array())
                .to_vec()
        };
        for yaw in [0.0, 30.0, 90.0, 135.0] {
            let r = min_area_rect(&rect(yaw)).unwrap();
            assert!(
                (r.long_m - 0.064).abs() < 1e-4 && (r.short_m - 0.032).abs() < 1e-4,
                "{r:?}"
            );
            assert!((r.long_yaw_deg - yaw).abs() < 0.5, "{yaw}: {r:?}");
            assert!(r.centre_m.distance(Vec2::new(0.1, 0.2)) < 1e-4);
            let row = Shapes::of_sizes(STD, [TWO_BY_FOUR])
                .row_of(&rect(yaw))
                .unwrap();
            assert_eq!(row.units, 2);
        }
    }

    #[test]
    fn the_pairing_takes_the_most_disjoint_pairs() {
        // A row of four halves: a-b, b-c and c-d all fit; a-b with c-d is the most.
        assert_eq!(
            best_pairing(&[(1, 2), (0, 1), (2, 3)]),
            vec![(0, 1), (2, 3)]
        );
        assert_eq!(best_pairing(&[]), vec![]);
    }
}
