//! Heap-backed storage for a [`World`](chufa_core::World): the workstation counterpart of
//! [`StaticStorage`](chufa_core::StaticStorage), allocated once, never grown during a run.

use chufa_core::{Body, Buffers, Pair, PairResult, Sphere, SphereAux, WallPair};

/// Capacities of a world.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Capacity {
    /// Bodies.
    pub bodies: usize,
    /// Spheres.
    pub spheres: usize,
    /// Listed sphere pairs.
    pub pairs: usize,
    /// Listed sphere–wall pairs.
    pub wall_pairs: usize,
    /// Grid cells.
    pub cells: usize,
}

impl Capacity {
    /// Room for `bodies` bodies of `spheres` spheres in all. The pair allowance (12 per sphere)
    /// is ample for dense packings of equal spheres with a 0.1 d skin (about 7 listed per sphere)
    /// and for clumps whose small spheres see more neighbours.
    pub fn for_particles(bodies: usize, spheres: usize) -> Self {
        Capacity {
            bodies,
            spheres,
            pairs: 12 * spheres + 64,
            wall_pairs: 4 * spheres + 64,
            cells: (8 * spheres).clamp(4096, 1 << 24),
        }
    }

    /// Bytes the buffers take.
    pub fn bytes(&self) -> usize {
        self.bodies * chufa_core::BYTES_PER_BODY
            + self.spheres * chufa_core::BYTES_PER_SPHERE
            + self.pairs * (chufa_core::BYTES_PER_PAIR + chufa_core::BYTES_PER_PAIR_PARALLEL)
            + self.wall_pairs * chufa_core::BYTES_PER_WALL_PAIR
            + (self.cells + 1) * 4
    }
}

/// Buffers on the heap, including those for parallel stepping.
pub struct HeapStorage {
    bodies: Vec<Body>,
    spheres: Vec<Sphere>,
    aux: Vec<SphereAux>,
    pairs: Vec<Pair>,
    pairs_back: Vec<Pair>,
    wall_pairs: Vec<WallPair>,
    wall_pairs_back: Vec<WallPair>,
    cells: Vec<u32>,
    pair_results: Vec<PairResult>,
    pair_active: Vec<bool>,
    cross: Vec<u32>,
}

impl HeapStorage {
    /// Allocate buffers of capacity `c`.
    pub fn new(c: Capacity) -> Self {
        HeapStorage {
            bodies: vec![Body::ZERO; c.bodies],
            spheres: vec![Sphere::ZERO; c.spheres],
            aux: vec![SphereAux::ZERO; c.spheres],
            pairs: vec![Pair::ZERO; c.pairs],
            pairs_back: vec![Pair::ZERO; c.pairs],
            wall_pairs: vec![WallPair::ZERO; c.wall_pairs],
            wall_pairs_back: vec![WallPair::ZERO; c.wall_pairs],
            cells: vec![0; c.cells + 1],
            pair_results: vec![PairResult::ZERO; c.pairs],
            pair_active: vec![false; c.pairs],
            cross: vec![0; c.pairs],
        }
    }

    /// Lend the buffers to a world.
    pub fn buffers(&mut self) -> Buffers<'_> {
        Buffers {
            bodies: &mut self.bodies,
            spheres: &mut self.spheres,
            aux: &mut self.aux,
            pairs: &mut self.pairs,
            pairs_back: &mut self.pairs_back,
            wall_pairs: &mut self.wall_pairs,
            wall_pairs_back: &mut self.wall_pairs_back,
            cells: &mut self.cells,
            pair_results: &mut self.pair_results,
            pair_active: &mut self.pair_active,
            cross: &mut self.cross,
        }
    }
}
