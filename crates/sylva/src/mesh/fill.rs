//! Parallel filling of a preallocated [`Mesh`]: items (branches, leafy
//! branches) own known vertex and index ranges, so blocks of items are written
//! on all cores into disjoint slices. The result does not depend on the
//! number of threads: every value depends only on its item.

use super::Mesh;
use glam::{Vec2, Vec3, Vec4};
use rayon::prelude::*;

/// Mutable views of a range of a mesh's vertex and index arrays.
pub(crate) struct Slices<'a> {
    pub positions: &'a mut [Vec3],
    pub normals: &'a mut [Vec3],
    pub uvs: &'a mut [Vec2],
    pub tangents: &'a mut [Vec4],
    pub joints: &'a mut [[u32; 2]],
    pub weights: &'a mut [[f32; 2]],
    pub indices: &'a mut [u32],
}

impl<'a> Slices<'a> {
    fn of(m: &'a mut Mesh) -> Self {
        Slices {
            positions: &mut m.positions,
            normals: &mut m.normals,
            uvs: &mut m.uvs,
            tangents: &mut m.tangents,
            joints: &mut m.joints,
            weights: &mut m.weights,
            indices: &mut m.indices,
        }
    }

    /// Splits after `v` vertices and `i` indices.
    fn split(self, v: usize, i: usize) -> (Self, Self) {
        let (p0, p1) = self.positions.split_at_mut(v);
        let (n0, n1) = self.normals.split_at_mut(v);
        let (u0, u1) = self.uvs.split_at_mut(v);
        // A mesh without tangents has none on either side.
        let (g0, g1) = if self.tangents.is_empty() {
            Default::default()
        } else {
            self.tangents.split_at_mut(v)
        };
        let (j0, j1) = self.joints.split_at_mut(v);
        let (w0, w1) = self.weights.split_at_mut(v);
        let (i0, i1) = self.indices.split_at_mut(i);
        (
            Slices {
                positions: p0,
                normals: n0,
                uvs: u0,
                tangents: g0,
                joints: j0,
                weights: w0,
                indices: i0,
            },
            Slices {
                positions: p1,
                normals: n1,
                uvs: u1,
                tangents: g1,
                joints: j1,
                weights: w1,
                indices: i1,
            },
        )
    }

    /// Writes vertex `k` of a slice with tangents (`g`: its tangent).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub fn vertex(
        &mut self,
        k: usize,
        p: Vec3,
        n: Vec3,
        uv: Vec2,
        g: Vec4,
        j: [u32; 2],
        w: [f32; 2],
    ) {
        self.positions[k] = p;
        self.normals[k] = n;
        self.uvs[k] = uv;
        self.tangents[k] = g;
        self.joints[k] = j;
        self.weights[k] = w;
    }

    /// Writes vertices `k..k + 4` of a slice without tangents, which share
    /// their normal `n` and node (weight 1): one bounds check and one block
    /// store per array.
    #[inline(always)]
    pub fn quad(&mut self, k: usize, p: [Vec3; 4], n: Vec3, uv: [Vec2; 4], node: u32) {
        self.positions[k..k + 4].copy_from_slice(&p);
        self.normals[k..k + 4].fill(n);
        self.uvs[k..k + 4].copy_from_slice(&uv);
        self.joints[k..k + 4].fill([node, node]);
        self.weights[k..k + 4].fill([1.0, 0.0]);
    }
}

impl Mesh {
    /// Makes this mesh `vertices` vertices and `triangles` triangles for a
    /// model to overwrite, reusing the allocations when all are large enough
    /// (no new pages to fault in; kept elements keep their old values), else
    /// allocating afresh like [`Mesh::zeroed`].
    pub fn reset(&mut self, vertices: usize, triangles: usize) {
        self.reset_with(vertices, triangles, true);
    }

    /// [`Mesh::reset`], with a tangent per vertex or (`tangents` false, for
    /// a mesh no normal map is applied to) none.
    pub fn reset_with(&mut self, vertices: usize, triangles: usize, tangents: bool) {
        let fits = self.positions.capacity() >= vertices
            && self.normals.capacity() >= vertices
            && self.uvs.capacity() >= vertices
            && (!tangents || self.tangents.capacity() >= vertices)
            && self.joints.capacity() >= vertices
            && self.weights.capacity() >= vertices
            && self.indices.capacity() >= 3 * triangles;
        if !fits {
            *self = Mesh::default();
            *self = Mesh::zeroed_with(vertices, triangles, tangents);
            return;
        }
        // Every element is overwritten by the models, so kept elements need
        // no zeroing: only a grown tail is written here.
        fn again<T: Clone>(v: &mut Vec<T>, n: usize, zero: T) {
            v.truncate(n);
            v.resize(n, zero);
        }
        again(&mut self.positions, vertices, Vec3::ZERO);
        again(&mut self.normals, vertices, Vec3::ZERO);
        again(&mut self.uvs, vertices, Vec2::ZERO);
        if tangents {
            again(&mut self.tangents, vertices, Vec4::ZERO);
        } else {
            self.tangents = Vec::new();
        }
        again(&mut self.joints, vertices, [0; 2]);
        again(&mut self.weights, vertices, [0.0; 2]);
        again(&mut self.indices, 3 * triangles, 0);
    }

    /// A mesh of `vertices` zeroed vertices and `triangles` zeroed triangles.
    ///
    /// Allocated zeroed (`calloc`): large arrays come as fresh zero pages, so
    /// the filling pass is the first to touch them (no separate zeroing pass).
    pub fn zeroed(vertices: usize, triangles: usize) -> Mesh {
        Mesh::zeroed_with(vertices, triangles, true)
    }

    /// [`Mesh::zeroed`], with or (`tangents` false) without tangents.
    pub fn zeroed_with(vertices: usize, triangles: usize, tangents: bool) -> Mesh {
        let v3 = || -> Vec<Vec3> { bytemuck::allocation::cast_vec(vec![[0f32; 3]; vertices]) };
        let m = Mesh {
            positions: v3(),
            normals: v3(),
            uvs: bytemuck::allocation::cast_vec(vec![[0f32; 2]; vertices]),
            tangents: bytemuck::allocation::zeroed_vec(if tangents { vertices } else { 0 }),
            joints: vec![[0; 2]; vertices],
            weights: vec![[0.0; 2]; vertices],
            indices: vec![0; 3 * triangles],
        };
        huge_pages(&m.positions);
        huge_pages(&m.normals);
        huge_pages(&m.uvs);
        huge_pages(&m.tangents);
        huge_pages(&m.joints);
        huge_pages(&m.weights);
        huge_pages(&m.indices);
        m
    }
}

/// Asks the kernel to back the whole 2 MiB pages inside `v`'s buffer with
/// transparent huge pages before anything touches them: one fault per
/// 2 MiB instead of 512, where faulting in fresh pages is most of the cost
/// of filling a large mesh. Only a hint (Linux with THP in `madvise` or
/// `always` mode); elsewhere, or when refused, nothing changes.
fn huge_pages<T>(v: &[T]) {
    #[cfg(target_os = "linux")]
    {
        const HUGE: usize = 2 << 20;
        let start = v.as_ptr() as usize;
        let end = start + std::mem::size_of_val(v);
        let (lo, hi) = (start.next_multiple_of(HUGE), end / HUGE * HUGE);
        if hi > lo {
            // SAFETY: [lo, hi) lies inside `v`'s allocation; MADV_HUGEPAGE
            // changes how its pages are backed, never their contents.
            unsafe {
                libc::madvise(lo as *mut libc::c_void, hi - lo, libc::MADV_HUGEPAGE);
            }
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = v;
}

/// Prefix sums: `off[i]` = sum of `count(j)` for `j < i`, `n + 1` entries.
pub(crate) fn prefix(n: usize, mut count: impl FnMut(usize) -> (u32, u32)) -> (Vec<u32>, Vec<u32>) {
    let (mut v, mut t) = (Vec::with_capacity(n + 1), Vec::with_capacity(n + 1));
    let (mut sv, mut st) = (0u32, 0u32);
    for i in 0..n {
        v.push(sv);
        t.push(st);
        let (a, b) = count(i);
        sv += a;
        st += b;
    }
    v.push(sv);
    t.push(st);
    (v, t)
}

/// Fills `mesh` (already sized to `voff[n]` vertices and `toff[n]` triangles)
/// by calling `f(item, slices, first_vertex)` for every item, in parallel
/// blocks; `slices` starts at the item's block, `first_vertex` is the
/// absolute index of the block's first vertex. Item `i` owns vertices
/// `voff[i]..voff[i+1]` and triangles `toff[i]..toff[i+1]`.
pub(crate) fn fill<F>(mesh: &mut Mesh, voff: &[u32], toff: &[u32], f: F)
where
    F: Fn(std::ops::Range<usize>, Slices<'_>, u32, u32) + Sync,
{
    let n = voff.len() - 1;
    if n == 0 {
        return;
    }
    // Blocks of about 8192 vertices, at least one item each.
    const TARGET: u32 = 8192;
    let mut blocks = Vec::new();
    let mut rest = Slices::of(mesh);
    let mut start = 0usize;
    while start < n {
        let mut end = start + 1;
        while end < n && voff[end] - voff[start] < TARGET {
            end += 1;
        }
        let (v, t) = (voff[end] - voff[start], toff[end] - toff[start]);
        let (head, tail) = rest.split(v as usize, 3 * t as usize);
        blocks.push((start..end, head, voff[start], toff[start]));
        rest = tail;
        start = end;
    }
    blocks
        .into_par_iter()
        .for_each(|(range, slices, v0, t0)| f(range, slices, v0, t0));
}
