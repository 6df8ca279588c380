//! Meshes in model units: a unit box, and a Duplo 2x2 brick (body plus four studs) whose
//! body is the unit box; the renderer scales both by the brick size per instance.

use bytemuck::{Pod, Zeroable};

/// One vertex: position and outward normal, model frame.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub(crate) struct Vertex {
    /// Position.
    pub(crate) p_in_model: [f32; 3],
    /// Unit normal.
    pub(crate) n_in_model: [f32; 3],
}

/// Duplo stud radius as a share of the brick width (9.4 mm on a 32 mm brick).
pub(crate) const STUD_RADIUS: f32 = 0.147;
/// Stud height as a share of the brick height (4.5 mm on 19 mm).
pub const STUD_HEIGHT: f32 = 0.237;
/// Indices of the unit box's top (+z) face within [`unit_box`]'s index list.
pub(crate) const BOX_TOP_INDICES: std::ops::Range<u32> = 24..30;
/// Indices of the unit box within [`brick`]'s index list: the body comes first.
pub(crate) const BRICK_BODY_INDICES: std::ops::Range<u32> = 0..36;

/// Segments around each stud for images of `size_px`: about one segment per two pixels of
/// the stud's outline in the top view (its outline is about 8.5 px at 128 px), even, from
/// 4 to 16. Each stud triangle costs a software rasteriser its setup and a whole 4 x 4
/// block of fragment work however few pixels it covers: with 18 triangles a stud, the
/// studs cost lavapipe about as much as the brick bodies and the table together (measured
/// with a trivial fragment shader).
pub(crate) fn stud_segments(size_px: u32) -> usize {
    let outline_px = 8.5 * size_px as f32 / 128.0;
    (((outline_px / 4.0).round() as usize) * 2).clamp(4, 16)
}

/// The box [-0.5, 0.5]^3 with flat-shaded faces (24 vertices, 36 indices).
pub(crate) fn unit_box() -> (Vec<Vertex>, Vec<u32>) {
    let mut vertices = Vec::with_capacity(24);
    let mut indices = Vec::with_capacity(36);
    // (normal, u axis, v axis) with u x v = normal, so quads wind counter-clockwise.
    let faces: [([f32; 3], [f32; 3], [f32; 3]); 6] = [
        ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]),
        ([-1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]),
        ([0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]),
        ([0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]),
        ([0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
        ([0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]),
    ];
    for (n, u, v) in faces {
        let base = vertices.len() as u32;
        for (su, sv) in [(-0.5, -0.5), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.5)] {
            let p = [0, 1, 2].map(|k| 0.5 * n[k] + su * u[k] + sv * v[k]);
            vertices.push(Vertex {
                p_in_model: p,
                n_in_model: n,
            });
        }
        indices.extend([base, base + 1, base + 2, base, base + 2, base + 3]);
    }
    (vertices, indices)
}

/// A cylinder about z of diameter 1 and length 1 ([-0.5, 0.5] in every axis) with
/// `segments` sides (at least 3): smooth sides, flat caps.
pub(crate) fn unit_cylinder(segments: usize) -> (Vec<Vertex>, Vec<u32>) {
    let segments = segments.max(3);
    let mut vertices = Vec::new();
    let mut indices = Vec::new();
    let step = std::f32::consts::TAU / segments as f32;
    for s in 0..=segments {
        let (sn, c) = (s as f32 * step).sin_cos();
        for z in [-0.5, 0.5] {
            vertices.push(Vertex {
                p_in_model: [0.5 * c, 0.5 * sn, z],
                n_in_model: [c, sn, 0.0],
            });
        }
    }
    for s in 0..segments as u32 {
        let b = 2 * s;
        indices.extend([b, b + 2, b + 3, b, b + 3, b + 1]);
    }
    for (z, nz) in [(0.5f32, 1.0f32), (-0.5, -1.0)] {
        let cap = vertices.len() as u32;
        for s in 0..segments {
            let (sn, c) = (s as f32 * step).sin_cos();
            vertices.push(Vertex {
                p_in_model: [0.5 * c, 0.5 * sn, z],
                n_in_model: [0.0, 0.0, nz],
            });
        }
        for s in 1..segments as u32 - 1 {
            if nz > 0.0 {
                indices.extend([cap, cap + s, cap + s + 1]);
            } else {
                indices.extend([cap, cap + s + 1, cap + s]);
            }
        }
    }
    (vertices, indices)
}

/// A Duplo 2x2 brick: the unit box body and four studs on its top face at (+-0.25, +-0.25),
/// each a prism of `segments` sides (at least 3) with the area of the round stud, so that
/// a stud covers as many pixels as a round one would.
pub(crate) fn brick(segments: usize) -> (Vec<Vertex>, Vec<u32>) {
    let segments = segments.max(3);
    let (mut vertices, mut indices) = unit_box();
    let step = std::f32::consts::TAU / segments as f32;
    // A regular n-gon of circumradius r has area n/2 r^2 sin(2 pi / n).
    let radius = STUD_RADIUS * (std::f32::consts::PI / (0.5 * segments as f32 * step.sin())).sqrt();
    let z0 = 0.5;
    let z1 = 0.5 + STUD_HEIGHT;
    for (sx, sy) in [(-0.25, -0.25), (0.25, -0.25), (0.25, 0.25), (-0.25, 0.25)] {
        // Side wall: smooth radial normals, half a step off the corners so that a square
        // stud stands square to the brick.
        let side_base = vertices.len() as u32;
        for s in 0..=segments {
            let a = (s as f32 + 0.5) * step;
            let (c, sn) = (a.cos(), a.sin());
            for z in [z0, z1] {
                vertices.push(Vertex {
                    p_in_model: [sx + radius * c, sy + radius * sn, z],
                    n_in_model: [c, sn, 0.0],
                });
            }
        }
        for s in 0..segments as u32 {
            let b = side_base + 2 * s;
            indices.extend([b, b + 2, b + 3, b, b + 3, b + 1]);
        }
        // Cap: a fan from its first corner (n - 2 triangles).
        let cap = vertices.len() as u32;
        for s in 0..segments {
            let a = (s as f32 + 0.5) * step;
            vertices.push(Vertex {
                p_in_model: [sx + radius * a.cos(), sy + radius * a.sin(), z1],
                n_in_model: [0.0, 0.0, 1.0],
            });
        }
        for s in 1..segments as u32 - 1 {
            indices.extend([cap, cap + s, cap + s + 1]);
        }
    }
    (vertices, indices)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check_winding(vertices: &[Vertex], indices: &[u32]) {
        // Every triangle winds counter-clockwise seen from outside: its geometric normal
        // points the way of its vertex normals.
        for t in indices.chunks_exact(3) {
            let t = [t[0], t[1], t[2]];
            let p = t.map(|i| glam::Vec3::from(vertices[i as usize].p_in_model));
            let n = t.map(|i| glam::Vec3::from(vertices[i as usize].n_in_model));
            let g = (p[1] - p[0]).cross(p[2] - p[0]);
            assert!(
                g.dot(n[0] + n[1] + n[2]) > 0.0,
                "triangle {t:?} faces inwards"
            );
        }
    }

    #[test]
    fn box_and_brick_wind_outwards() {
        let (v, i) = unit_box();
        assert_eq!((v.len(), i.len()), (24, 36));
        check_winding(&v, &i);
        for n in [3, 4, 6, 16] {
            let (v, i) = brick(n);
            check_winding(&v, &i);
            assert!(v
                .iter()
                .all(|v| (glam::Vec3::from(v.n_in_model).length() - 1.0).abs() < 1e-5));
            // Body 12 triangles; each stud 2n wall and n - 2 cap triangles.
            assert_eq!(i.len(), 36 + 4 * 3 * (3 * n - 2));
        }
    }

    #[test]
    fn the_cylinder_winds_outwards() {
        for n in [3, 8, 12] {
            let (v, i) = unit_cylinder(n);
            check_winding(&v, &i);
            assert_eq!(i.len(), 3 * (2 * n + 2 * (n - 2)));
        }
    }

    #[test]
    fn named_index_ranges_are_the_faces_they_name() {
        let (v, i) = unit_box();
        for &k in &i[BOX_TOP_INDICES.start as usize..BOX_TOP_INDICES.end as usize] {
            assert_eq!(v[k as usize].n_in_model, [0.0, 0.0, 1.0]);
        }
        let (bv, bi) = brick(4);
        assert_eq!(&bv[..24], &v[..]);
        assert_eq!(
            &bi[BRICK_BODY_INDICES.start as usize..BRICK_BODY_INDICES.end as usize],
            &i[..]
        );
    }

    #[test]
    fn studs_have_the_area_of_a_round_stud_at_every_segment_count() {
        for n in [4, 6, 8, 16] {
            let (v, i) = brick(n);
            // The first stud's cap triangles follow the body and its wall.
            let cap_start = 36 + 6 * n;
            let area: f32 = i[cap_start..cap_start + 3 * (n - 2)]
                .chunks_exact(3)
                .map(|t| {
                    let p = [t[0], t[1], t[2]].map(|k| glam::Vec3::from(v[k as usize].p_in_model));
                    0.5 * (p[1] - p[0]).cross(p[2] - p[0]).length()
                })
                .sum();
            let round = std::f32::consts::PI * STUD_RADIUS * STUD_RADIUS;
            assert!(
                (area / round - 1.0).abs() < 1e-4,
                "{n} segments: {area} vs {round}"
            );
        }
    }

    #[test]
    fn stud_segments_grow_with_the_image() {
        assert_eq!(stud_segments(32), 4);
        assert_eq!(stud_segments(128), 4);
        assert_eq!(stud_segments(256), 8);
        assert_eq!(stud_segments(1024), 16);
        let mut last = 0;
        for size in 32..=1024 {
            let n = stud_segments(size);
            assert!(n >= last && n.is_multiple_of(2));
            last = n;
        }
    }
}
