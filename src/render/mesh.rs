//! Meshes in model units: a unit box, and a Duplo 2x2 brick (body plus four studs) whose
//! body is the unit box; the renderer scales both by the brick size per instance.

use bytemuck::{Pod, Zeroable};

/// One vertex: position and outward normal, model frame.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct Vertex {
    /// Position.
    pub p_in_model: [f32; 3],
    /// Unit normal.
    pub n_in_model: [f32; 3],
}

/// Duplo stud radius as a share of the brick width (9.4 mm on a 32 mm brick).
pub const STUD_RADIUS: f32 = 0.147;
/// Stud height as a share of the brick height (4.5 mm on 19 mm).
pub const STUD_HEIGHT: f32 = 0.237;
/// Segments around each stud.
pub const STUD_SEGMENTS: usize = 6;

/// The box [-0.5, 0.5]^3 with flat-shaded faces (24 vertices, 36 indices).
pub fn unit_box() -> (Vec<Vertex>, Vec<u32>) {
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

/// A Duplo 2x2 brick: the unit box body and four studs on its top face at (+-0.25, +-0.25).
pub fn brick() -> (Vec<Vertex>, Vec<u32>) {
    let (mut vertices, mut indices) = unit_box();
    for (sx, sy) in [(-0.25, -0.25), (0.25, -0.25), (0.25, 0.25), (-0.25, 0.25)] {
        let z0 = 0.5;
        let z1 = 0.5 + STUD_HEIGHT;
        // Side wall: smooth radial normals.
        let side_base = vertices.len() as u32;
        for s in 0..=STUD_SEGMENTS {
            let a = s as f32 / STUD_SEGMENTS as f32 * std::f32::consts::TAU;
            let (c, sn) = (a.cos(), a.sin());
            for z in [z0, z1] {
                vertices.push(Vertex {
                    p_in_model: [sx + STUD_RADIUS * c, sy + STUD_RADIUS * sn, z],
                    n_in_model: [c, sn, 0.0],
                });
            }
        }
        for s in 0..STUD_SEGMENTS as u32 {
            let b = side_base + 2 * s;
            indices.extend([b, b + 2, b + 3, b, b + 3, b + 1]);
        }
        // Cap: a fan around the centre.
        let cap_centre = vertices.len() as u32;
        vertices.push(Vertex {
            p_in_model: [sx, sy, z1],
            n_in_model: [0.0, 0.0, 1.0],
        });
        for s in 0..STUD_SEGMENTS {
            let a = s as f32 / STUD_SEGMENTS as f32 * std::f32::consts::TAU;
            vertices.push(Vertex {
                p_in_model: [sx + STUD_RADIUS * a.cos(), sy + STUD_RADIUS * a.sin(), z1],
                n_in_model: [0.0, 0.0, 1.0],
            });
        }
        for s in 0..STUD_SEGMENTS as u32 {
            let next = (s + 1) % STUD_SEGMENTS as u32;
            indices.extend([cap_centre, cap_centre + 1 + s, cap_centre + 1 + next]);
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
        let (v, i) = brick();
        check_winding(&v, &i);
        assert!(v
            .iter()
            .all(|v| (glam::Vec3::from(v.n_in_model).length() - 1.0).abs() < 1e-5));
    }
}
