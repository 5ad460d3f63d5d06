//! Multi-sphere seed shapes (paper Section 4.1, Figures 11–14).
//!
//! The seed is an ellipsoid plus a separate hilum sphere. Body frame: the major axis is x, the
//! minor axis y, the middle axis z; which measured dimension lies on which axis is the variety's
//! [`Axes`](crate::variety::Axes). Every filling sphere is tangent to the ellipsoid from inside
//! (its radius is the distance from its centre to the ellipsoid surface) and centred on an axis or
//! an axis plane.
//!
//! Where the paper is not explicit, chufa states its reading:
//! - The hilum: the paper gives no size. chufa uses a sphere of radius 0.3 b (b the minor half
//!   axis) centred on the +x axis at a − 0.15 b, so that it stands 0.15 b proud of the tip.
//! - Jinong 1's seven spheres are "O1 at the centre, O2–O6 from the trisections, O7 the hilum",
//!   but two trisected chords give four points, not five: chufa puts the fifth on the major axis at
//!   x = −2a/3, opposite the hilum.
//! - Jinong 2's O7, O8 ("the width divided into seven parts") and Jinong 3's O5, O6 ("into five
//!   parts") are taken as the *inner* division points, ±a/7 and ±a/5: the outer ones (±5a/7,
//!   ±3a/5) leave the seed's centre empty (intersection over union 0.46 against 0.70 for Jinong 2,
//!   0.64 against 0.82 for Jinong 3).
//! - The larger models (9 and 11 spheres for Jinong 1 and 3, 11 and 13 for Jinong 2) were
//!   "modelled successively" without a recipe: each keeps the smaller model and adds inscribed
//!   spheres centred on the xoz plane, one at a time, each covering most of what is left. The
//!   fidelity therefore rises with the count by construction.
//!
//! Mass properties come two ways ([`MassMode`]): the analytic ellipsoid with *half* axes
//! (V = 4/3 π a b c, I_x = m (b² + c²)/5, …), which is the paper's intent, or the union of the
//! spheres integrated numerically. The paper's Table 12 uses full axes: its volumes are 8x too
//! large (thousand-seed weights of 3909, 3389 and 6420 g against the measured 427, 406 and
//! 809 g) and its moments of inertia are not those of any seed of its Table 2 sizes (see the tests).

use crate::population::SeedSize;
use crate::variety::{Dim, Variety};
use chufa_core::body::principal_axes;
use chufa_core::glam::{DMat3, DQuat, DVec3};
use chufa_core::{Clump, Error, MAX_CLUMP_SPHERES, ParamError, ShapeBuilder, SphereDef};

/// An ellipsoid centred at the origin with half axes along x, y and z, m.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ellipsoid {
    /// Half axes, m.
    pub half: DVec3,
}

impl Ellipsoid {
    /// Whether `p` lies inside or on the surface.
    pub fn contains(&self, p: DVec3) -> bool {
        (p / self.half).length_squared() <= 1.0
    }

    /// Volume 4/3 π a b c, m³.
    pub fn volume(&self) -> f64 {
        4.0 / 3.0 * core::f64::consts::PI * self.half.x * self.half.y * self.half.z
    }

    /// Distance from an interior point to the surface: the radius of the largest sphere centred at
    /// `p` inside the ellipsoid. Closest point x_i = p_i a_i² / (a_i² + λ) with λ the root in
    /// (−a_min², 0] of Σ (p_i a_i / (a_i² + λ))² = 1, found by bisection.
    pub fn inscribed_radius(&self, p: DVec3) -> f64 {
        if !self.contains(p) {
            return 0.0;
        }
        let a2 = self.half * self.half;
        let amin2 = a2.min_element();
        // A zero coordinate along the shortest axis has no root near −a_min²: nudge it by 1e-7 of
        // the half axis. Distance is 1-Lipschitz in the point, so the answer moves by at most
        // that, while the root stays far enough from the pole for double precision.
        let mut q = p;
        for k in 0..3 {
            if q[k].abs() < 1e-7 * self.half[k] {
                q[k] = 1e-7 * self.half[k];
            }
        }
        let g = |l: f64| -> f64 {
            let mut s = 0.0;
            for k in 0..3 {
                let t = q[k] * self.half[k] / (a2[k] + l);
                s += t * t;
            }
            s - 1.0
        };
        let (mut lo, mut hi) = (-amin2, 0.0);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if mid <= lo || mid >= hi {
                break;
            }
            if g(mid) > 0.0 { lo = mid } else { hi = mid }
        }
        let l = 0.5 * (lo + hi);
        let x = DVec3::new(
            q.x * a2.x / (a2.x + l),
            q.y * a2.y / (a2.y + l),
            q.z * a2.z / (a2.z + l),
        );
        (x - p).length()
    }

    /// Point of the surface at polar angle `theta` from +x and azimuth `phi`.
    pub fn surface_point(&self, theta: f64, phi: f64) -> DVec3 {
        DVec3::new(
            self.half.x * libm::cos(theta),
            self.half.y * libm::sin(theta) * libm::cos(phi),
            self.half.z * libm::sin(theta) * libm::sin(phi),
        )
    }
}

/// The seed's reference shape: the ellipsoid and the hilum sphere.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SeedShape {
    /// The body.
    pub ellipsoid: Ellipsoid,
    /// Hilum centre, m.
    pub hilum_center: DVec3,
    /// Hilum radius, m.
    pub hilum_radius: f64,
}

impl SeedShape {
    /// The shape of a seed of `size` of variety `v` (axes as the variety assigns them).
    pub fn new(v: &dyn Variety, size: &SeedSize) -> Result<Self, ParamError> {
        let pick = |d: Dim| match d {
            Dim::Length => size.length_mm,
            Dim::Width => size.width_mm,
            Dim::Thickness => size.thickness_mm,
        };
        let axes = v.axes();
        let half = DVec3::new(pick(axes.major), pick(axes.minor), pick(axes.middle)) * 0.5e-3;
        for (field, x) in [
            ("length_mm", size.length_mm),
            ("width_mm", size.width_mm),
            ("thickness_mm", size.thickness_mm),
        ] {
            if !(x > 0.0 && x.is_finite()) {
                return Err(ParamError {
                    field,
                    value: x,
                    range: "(0, inf) mm",
                });
            }
        }
        let b = half.min_element();
        Ok(SeedShape {
            ellipsoid: Ellipsoid { half },
            hilum_center: DVec3::new(half.x - 0.15 * b, 0.0, 0.0),
            hilum_radius: 0.3 * b,
        })
    }

    /// Whether `p` lies in the ellipsoid or the hilum.
    pub fn contains(&self, p: DVec3) -> bool {
        self.ellipsoid.contains(p)
            || (p - self.hilum_center).length_squared() <= self.hilum_radius * self.hilum_radius
    }

    fn hilum(&self, material: u8) -> SphereDef {
        SphereDef {
            offset: self.hilum_center,
            radius: self.hilum_radius,
            material,
        }
    }

    fn inscribed(&self, c: DVec3, material: u8) -> SphereDef {
        SphereDef {
            offset: c,
            radius: self.ellipsoid.inscribed_radius(c),
            material,
        }
    }
}

/// The chord direction of a filling plan.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ChordAxis {
    /// Chords parallel to x, at z = ±offset·c (Jinong 1: the width trisected along z).
    X,
    /// Chords parallel to z, at x = ±offset·a (Jinong 2 and 3: the width on x).
    Z,
}

/// The paper's filling method for one variety (see the module docs for the reading).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Filling {
    /// A sphere at the centre.
    pub centre: bool,
    /// Chord direction.
    pub chords: ChordAxis,
    /// Chord position as a fraction of the half axis across them.
    pub chord_offset: f64,
    /// Sphere centres on the major axis, as fractions of a.
    pub axis_points: &'static [f64],
    /// Supported sphere counts (smallest first: the paper's base model; larger ones extend it).
    pub counts: &'static [usize],
    /// Points per chord of the base model.
    pub per_chord: usize,
}

impl Filling {
    /// Jinong 1 (Figure 11): centre, chords parallel to x through the trisection points of the
    /// width (z = ±c/3), one sphere at x = −2a/3, the hilum.
    pub const JINONG1: Filling = Filling {
        centre: true,
        chords: ChordAxis::X,
        chord_offset: 1.0 / 3.0,
        axis_points: &[-2.0 / 3.0],
        counts: &[7, 9, 11],
        per_chord: 2,
    };
    /// Jinong 2 (Figure 12): the width in four segments, chords parallel to z at x = ±a/2, the width
    /// in seven parts on the major axis (the inner division points, x = ±a/7: see the module docs), the hilum.
    pub const JINONG2: Filling = Filling {
        centre: false,
        chords: ChordAxis::Z,
        chord_offset: 0.5,
        axis_points: &[-1.0 / 7.0, 1.0 / 7.0],
        counts: &[9, 11, 13],
        per_chord: 3,
    };
    /// Jinong 3 (Figure 13): chords parallel to z at the width's trisection points (x = ±a/3), the
    /// width in five parts on the major axis (the inner division points, x = ±a/5), the hilum.
    pub const JINONG3: Filling = Filling {
        centre: false,
        chords: ChordAxis::Z,
        chord_offset: 1.0 / 3.0,
        axis_points: &[-1.0 / 5.0, 1.0 / 5.0],
        counts: &[7, 9, 11],
        per_chord: 2,
    };

    /// The plan for a built-in variety key.
    pub fn for_variety(key: &str) -> Option<Filling> {
        match key {
            "jinong1" => Some(Self::JINONG1),
            "jinong2" => Some(Self::JINONG2),
            "jinong3" => Some(Self::JINONG3),
            _ => None,
        }
    }

    /// Sphere centres and radii for `n` spheres.
    pub fn spheres(
        &self,
        shape: &SeedShape,
        n: usize,
        material: u8,
    ) -> Result<heapless::Vec<SphereDef, MAX_CLUMP_SPHERES>, Error> {
        if !self.counts.contains(&n) {
            return Err(ParamError {
                field: "spheres",
                value: n as f64,
                range: "a count of the paper's models for this variety",
            }
            .into());
        }
        let per_chord = self.per_chord;
        let h = shape.ellipsoid.half;
        let mut out = heapless::Vec::new();
        let cap = Error::Capacity {
            what: "clump spheres",
            capacity: MAX_CLUMP_SPHERES,
        };
        if self.centre {
            out.push(shape.inscribed(DVec3::ZERO, material))
                .map_err(|_| cap)?;
        }
        let f = self.chord_offset;
        let half_chord = libm::sqrt(1.0 - f * f);
        for side in [-1.0, 1.0] {
            for k in 1..=per_chord {
                let t = -1.0 + 2.0 * k as f64 / (per_chord + 1) as f64; // equal division of the chord
                let c = match self.chords {
                    ChordAxis::X => DVec3::new(t * half_chord * h.x, 0.0, side * f * h.z),
                    ChordAxis::Z => DVec3::new(side * f * h.x, 0.0, t * half_chord * h.z),
                };
                out.push(shape.inscribed(c, material)).map_err(|_| cap)?;
            }
        }
        for &x in self.axis_points {
            out.push(shape.inscribed(DVec3::new(x * h.x, 0.0, 0.0), material))
                .map_err(|_| cap)?;
        }
        out.push(shape.hilum(material)).map_err(|_| cap)?;
        extend_greedy(shape, &mut out, n, true, material);
        Ok(out)
    }
}

/// Greedy filling for any count 1..=16: the hilum, then inscribed spheres centred on a grid of the
/// ellipsoid's interior, each chosen to cover the most of the shape not yet covered (sampled at
/// 2,048 quasi-random points). One sphere is the inscribed sphere at the centre.
pub fn greedy_spheres(
    shape: &SeedShape,
    n: usize,
    material: u8,
) -> Result<heapless::Vec<SphereDef, MAX_CLUMP_SPHERES>, Error> {
    if n == 0 || n > MAX_CLUMP_SPHERES {
        return Err(ParamError {
            field: "spheres",
            value: n as f64,
            range: "1..=16",
        }
        .into());
    }
    let mut out: heapless::Vec<SphereDef, MAX_CLUMP_SPHERES> = heapless::Vec::new();
    if n == 1 {
        let _ = out.push(shape.inscribed(DVec3::ZERO, material));
        return Ok(out);
    }
    let _ = out.push(shape.hilum(material));
    extend_greedy(shape, &mut out, n, false, material);
    Ok(out)
}

/// Add inscribed spheres to `out` until it holds `n`, each the candidate (on a grid of the
/// interior, or of the xoz plane when `plane_only`) that covers most of the uncovered shape.
fn extend_greedy(
    shape: &SeedShape,
    out: &mut heapless::Vec<SphereDef, MAX_CLUMP_SPHERES>,
    n: usize,
    plane_only: bool,
    material: u8,
) {
    const SAMPLES: usize = 2048;
    if out.len() >= n {
        return;
    }
    let (lo, hi) = bounds(shape, &[]);
    let mut samples = [DVec3::ZERO; SAMPLES];
    let mut count = 0;
    let mut k = 0u64;
    while count < SAMPLES {
        let p = lo + (hi - lo) * r3(k);
        k += 1;
        if shape.contains(p) {
            samples[count] = p;
            count += 1;
        }
    }
    let mut covered = [false; SAMPLES];
    let mark = |covered: &mut [bool; SAMPLES], s: &SphereDef| {
        for (c, p) in covered.iter_mut().zip(samples.iter()) {
            *c |= (*p - s.offset).length_squared() <= s.radius * s.radius;
        }
    };
    for s in out.iter() {
        mark(&mut covered, s);
    }
    let h = shape.ellipsoid.half;
    let (nx, ny, nz) = (17, if plane_only { 1 } else { 9 }, 13);
    let coord = |i: usize, n: usize| {
        if n == 1 {
            0.0
        } else {
            (2.0 * i as f64 / (n - 1) as f64 - 1.0) * 0.95
        }
    };
    while out.len() < n {
        let mut best: Option<(usize, SphereDef)> = None;
        for ix in 0..nx {
            for iy in 0..ny {
                for iz in 0..nz {
                    let c = DVec3::new(
                        h.x * coord(ix, nx),
                        h.y * coord(iy, ny),
                        h.z * coord(iz, nz),
                    );
                    if !shape.ellipsoid.contains(c) {
                        continue;
                    }
                    let s = shape.inscribed(c, material);
                    let r2 = s.radius * s.radius;
                    let gain = samples
                        .iter()
                        .zip(covered.iter())
                        .filter(|(p, c)| !**c && (**p - s.offset).length_squared() <= r2)
                        .count();
                    if best.as_ref().is_none_or(|(g, _)| gain > *g) {
                        best = Some((gain, s));
                    }
                }
            }
        }
        let Some((_, s)) = best else { return };
        mark(&mut covered, &s);
        if out.push(s).is_err() {
            return;
        }
    }
}

/// Additive recurrence in 3D (the "R3" sequence of Roberts 2018): well spread, deterministic.
fn r3(n: u64) -> DVec3 {
    const G: f64 = 1.220_744_084_605_759_5;
    let a = DVec3::new(1.0 / G, 1.0 / (G * G), 1.0 / (G * G * G));
    let v = DVec3::splat(0.5) + a * n as f64;
    v - v.floor()
}

fn bounds(shape: &SeedShape, spheres: &[SphereDef]) -> (DVec3, DVec3) {
    let mut lo = -shape.ellipsoid.half;
    let mut hi = shape.ellipsoid.half;
    let hr = DVec3::splat(shape.hilum_radius);
    lo = lo.min(shape.hilum_center - hr);
    hi = hi.max(shape.hilum_center + hr);
    for s in spheres {
        lo = lo.min(s.offset - DVec3::splat(s.radius));
        hi = hi.max(s.offset + DVec3::splat(s.radius));
    }
    (lo, hi)
}

fn in_union(spheres: &[SphereDef], p: DVec3) -> bool {
    spheres
        .iter()
        .any(|s| (p - s.offset).length_squared() <= s.radius * s.radius)
}

/// How a clump's mass properties are computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MassMode {
    /// The analytic ellipsoid with half axes (the paper's intent): the spheres stay in the
    /// ellipsoid's frame, which is the principal frame.
    Ellipsoid,
    /// The union of the spheres, integrated numerically ([`UNION_SAMPLES`] points); the spheres are
    /// moved to the union's centre of mass and principal axes.
    Union,
}

/// Quasi-random points used for union integrals: 2^18. On a sphere and on ellipsoids the volume
/// error is below 0.2 % (tested); moments of inertia converge alike.
pub const UNION_SAMPLES: u64 = 1 << 18;

/// Volume, centre of mass and inertia tensor about it of a union of spheres of density `rho`.
pub fn union_mass_properties(spheres: &[SphereDef], rho: f64) -> (f64, DVec3, DMat3) {
    let mut lo = DVec3::splat(f64::INFINITY);
    let mut hi = DVec3::splat(f64::NEG_INFINITY);
    for s in spheres {
        lo = lo.min(s.offset - DVec3::splat(s.radius));
        hi = hi.max(s.offset + DVec3::splat(s.radius));
    }
    let ext = hi - lo;
    let mut n_in = 0u64;
    let mut sum = DVec3::ZERO;
    let mut sum2 = DMat3::ZERO;
    for k in 0..UNION_SAMPLES {
        let p = lo + ext * r3(k);
        if in_union(spheres, p) {
            n_in += 1;
            sum += p;
            sum2 += DMat3::from_cols(p * p.x, p * p.y, p * p.z);
        }
    }
    let box_v = ext.x * ext.y * ext.z;
    let volume = box_v * n_in as f64 / UNION_SAMPLES as f64;
    let com = sum / n_in.max(1) as f64;
    // Second moment about the centre of mass: E[p pᵀ] − c cᵀ, then I = tr(S) 1 − S.
    let s =
        sum2 * (1.0 / n_in.max(1) as f64) - DMat3::from_cols(com * com.x, com * com.y, com * com.z);
    let tr = s.x_axis.x + s.y_axis.y + s.z_axis.z;
    let m = rho * volume;
    let inertia = (DMat3::from_diagonal(DVec3::splat(tr)) - s) * m;
    (volume, com, inertia)
}

/// A clump from spheres placed in the seed frame, with mass properties by `mode`.
pub fn make_clump(
    shape: &SeedShape,
    spheres: &[SphereDef],
    rho: f64,
    mode: MassMode,
) -> Result<Clump, Error> {
    let cap = Error::Capacity {
        what: "clump spheres",
        capacity: MAX_CLUMP_SPHERES,
    };
    let mut out = heapless::Vec::new();
    match mode {
        MassMode::Ellipsoid => {
            let h = shape.ellipsoid.half;
            let m = rho * shape.ellipsoid.volume();
            let inertia = DVec3::new(
                m * (h.y * h.y + h.z * h.z) / 5.0,
                m * (h.x * h.x + h.z * h.z) / 5.0,
                m * (h.x * h.x + h.y * h.y) / 5.0,
            );
            for s in spheres {
                out.push(*s).map_err(|_| cap)?;
            }
            Ok(Clump {
                spheres: out,
                mass: m,
                inertia,
            })
        }
        MassMode::Union => {
            let (v, com, tensor) = union_mass_properties(spheres, rho);
            let (inertia, rot): (DVec3, DQuat) = principal_axes(tensor);
            for s in spheres {
                out.push(SphereDef {
                    offset: rot.inverse() * (s.offset - com),
                    ..*s
                })
                .map_err(|_| cap)?;
            }

            Ok(Clump {
                spheres: out,
                mass: rho * v,
                inertia,
            })
        }
    }
}

/// How well a sphere model fills its seed shape.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fidelity {
    /// Volume of the union of spheres, m³.
    pub union_volume_m3: f64,
    /// Volume of the ellipsoid, m³.
    pub ellipsoid_volume_m3: f64,
    /// Intersection over union with the seed shape (ellipsoid plus hilum).
    pub iou: f64,
    /// Largest distance between the ellipsoid surface and the model surface, m.
    pub max_surface_deviation_m: f64,
}

/// Fidelity of `spheres` (in the seed frame) against `shape`.
pub fn fidelity(shape: &SeedShape, spheres: &[SphereDef]) -> Fidelity {
    let (lo, hi) = bounds(shape, spheres);
    let ext = hi - lo;
    let (mut inter, mut union, mut u_only) = (0u64, 0u64, 0u64);
    let n = UNION_SAMPLES / 4;
    for k in 0..n {
        let p = lo + ext * r3(k);
        let a = shape.contains(p);
        let b = in_union(spheres, p);
        inter += (a && b) as u64;
        union += (a || b) as u64;
        u_only += b as u64;
    }
    let box_v = ext.x * ext.y * ext.z;
    let mut dev: f64 = 0.0;
    let (nt, np) = (48, 48);
    for it in 0..=nt {
        let theta = core::f64::consts::PI * it as f64 / nt as f64;
        for ip in 0..np {
            let phi = 2.0 * core::f64::consts::PI * ip as f64 / np as f64;
            let p = shape.ellipsoid.surface_point(theta, phi);
            let d = spheres
                .iter()
                .map(|s| (p - s.offset).length() - s.radius)
                .fold(f64::INFINITY, f64::min);
            dev = dev.max(d.abs());
        }
    }
    Fidelity {
        union_volume_m3: box_v * u_only as f64 / n as f64,
        ellipsoid_volume_m3: shape.ellipsoid.volume(),
        iou: inter as f64 / union.max(1) as f64,
        max_surface_deviation_m: dev,
    }
}

/// What a seed shape builder needs: the variety and the seed's size.
#[derive(Clone, Copy)]
pub struct SeedDescription<'a> {
    /// The variety (density, axes, filling plan).
    pub variety: &'a dyn Variety,
    /// The seed's dimensions.
    pub size: SeedSize,
    /// Mass properties mode.
    pub mass: MassMode,
}

/// The paper's filling method ([`Filling`]) as a [`ShapeBuilder`], for the built-in varieties.
#[derive(Clone, Copy, Debug)]
pub struct PaperFilling {
    /// The plan.
    pub plan: Filling,
}

impl ShapeBuilder for PaperFilling {
    type Description = SeedDescription<'static>;
    fn sphere_counts(&self) -> &[usize] {
        self.plan.counts
    }
    fn build(
        &self,
        d: &Self::Description,
        n: usize,
        density: f64,
        material: u8,
    ) -> Result<Clump, Error> {
        let shape = SeedShape::new(d.variety, &d.size)?;
        let spheres = self.plan.spheres(&shape, n, material)?;
        make_clump(&shape, &spheres, density, d.mass)
    }
}

/// The greedy filling ([`greedy_spheres`]) as a [`ShapeBuilder`], for any variety and 1..=16 spheres.
#[derive(Clone, Copy, Debug, Default)]
pub struct GreedyFilling;

impl ShapeBuilder for GreedyFilling {
    type Description = SeedDescription<'static>;
    fn sphere_counts(&self) -> &[usize] {
        &[1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16]
    }
    fn build(
        &self,
        d: &Self::Description,
        n: usize,
        density: f64,
        material: u8,
    ) -> Result<Clump, Error> {
        let shape = SeedShape::new(d.variety, &d.size)?;
        let spheres = greedy_spheres(&shape, n, material)?;
        make_clump(&shape, &spheres, density, d.mass)
    }
}
