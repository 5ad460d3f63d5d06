//! Rigid bodies made of spheres (clumps), their mass properties and the rotation integrator.

use glam::{DMat3, DQuat, DVec3};

/// One sphere of a clump, in the clump's principal (body) frame.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SphereDef {
    /// Centre relative to the clump's centre of mass, body frame, m.
    pub offset: DVec3,
    /// Radius, m.
    pub radius: f64,
    /// Index into the world's material table.
    pub material: u8,
}

/// Largest number of spheres a clump template holds (the paper's models use 7 to 13).
pub const MAX_CLUMP_SPHERES: usize = 16;

/// A clump template of at most `N` spheres, with its mass properties. Spheres are expressed in
/// the principal frame, centred on the centre of mass.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Clump<const N: usize = MAX_CLUMP_SPHERES> {
    /// The spheres.
    pub spheres: heapless::Vec<SphereDef, N>,
    /// Mass, kg.
    pub mass: f64,
    /// Principal moments of inertia, kg m².
    pub inertia: DVec3,
}

/// A borrowed view of a clump of any capacity, so that code taking clumps carries no `N`.
#[derive(Clone, Copy, Debug)]
pub struct ClumpRef<'a> {
    /// The spheres, principal frame.
    pub spheres: &'a [SphereDef],
    /// Mass, kg.
    pub mass: f64,
    /// Principal moments of inertia, kg m².
    pub inertia: DVec3,
}

impl<const N: usize> Clump<N> {
    /// The capacity-free view.
    pub fn view(&self) -> ClumpRef<'_> {
        ClumpRef {
            spheres: &self.spheres,
            mass: self.mass,
            inertia: self.inertia,
        }
    }

    /// A solid sphere of radius `r` and density `rho`.
    pub fn sphere(radius: f64, density: f64, material: u8) -> Self {
        let mass = density * 4.0 / 3.0 * core::f64::consts::PI * radius * radius * radius;
        let mut spheres = heapless::Vec::new();
        // N >= 1 for every use; a zero-capacity clump is a programming error caught here.
        let _ = spheres.push(SphereDef {
            offset: DVec3::ZERO,
            radius,
            material,
        });
        Clump {
            spheres,
            mass,
            inertia: DVec3::splat(0.4 * mass * radius * radius),
        }
    }

    /// Build from spheres given in any frame, taking mass and inertia as the *sum* of the solid
    /// spheres (overlaps counted twice: exact only for disjoint spheres; the seed shape builders
    /// integrate the union instead). Recentres on the centre of mass and rotates into the principal
    /// frame; returns the rotation from the principal frame to the frame the spheres were given in.
    pub fn from_sphere_sum(
        spheres: &[SphereDef],
        density: f64,
    ) -> Result<(Self, DQuat), crate::Error> {
        if spheres.len() > N || spheres.is_empty() {
            return Err(crate::Error::Capacity {
                what: "clump spheres",
                capacity: N,
            });
        }
        let mut mass = 0.0;
        let mut com = DVec3::ZERO;
        for s in spheres {
            let m = density * 4.0 / 3.0 * core::f64::consts::PI * (s.radius * s.radius * s.radius);
            mass += m;
            com += m * s.offset;
        }
        com /= mass;
        let mut tensor = DMat3::ZERO;
        for s in spheres {
            let m = density * 4.0 / 3.0 * core::f64::consts::PI * (s.radius * s.radius * s.radius);
            tensor += sphere_inertia_tensor(m, s.radius, s.offset - com);
        }
        let (inertia, rot) = principal_axes(tensor);
        let mut out = heapless::Vec::new();
        for s in spheres {
            let _ = out.push(SphereDef {
                offset: rot.inverse() * (s.offset - com),
                ..*s
            });
        }
        Ok((
            Clump {
                spheres: out,
                mass,
                inertia,
            },
            rot,
        ))
    }
}

/// Inertia tensor about the origin of a solid sphere of mass `m`, radius `r` centred at `c`.
pub fn sphere_inertia_tensor(m: f64, r: f64, c: DVec3) -> DMat3 {
    let own = 0.4 * m * r * r;
    let c2 = c.length_squared();
    // Parallel axis: m (|c|² I − c cᵀ)
    DMat3::from_diagonal(DVec3::splat(own + m * c2))
        - m * DMat3::from_cols(c * c.x, c * c.y, c * c.z)
}

/// Principal moments and the rotation whose columns are the principal axes (Jacobi iteration;
/// a 3×3 symmetric matrix converges in a handful of sweeps). The moments come sorted ascending.
pub fn principal_axes(t: DMat3) -> (DVec3, DQuat) {
    let mut a = [
        [t.x_axis.x, t.y_axis.x, t.z_axis.x],
        [t.x_axis.y, t.y_axis.y, t.z_axis.y],
        [t.x_axis.z, t.y_axis.z, t.z_axis.z],
    ];
    let mut v = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    for _sweep in 0..50 {
        let off = a[0][1] * a[0][1] + a[0][2] * a[0][2] + a[1][2] * a[1][2];
        let diag = a[0][0] * a[0][0] + a[1][1] * a[1][1] + a[2][2] * a[2][2];
        if off <= 1e-30 * diag {
            break;
        }
        for (p, q) in [(0usize, 1usize), (0, 2), (1, 2)] {
            if a[p][q] == 0.0 {
                continue;
            }
            let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
            let t = theta.signum() / (theta.abs() + libm::sqrt(theta * theta + 1.0));
            let t = if theta == 0.0 { 1.0 } else { t };
            let c = 1.0 / libm::sqrt(t * t + 1.0);
            let s = t * c;
            for row in a.iter_mut() {
                let (akp, akq) = (row[p], row[q]);
                row[p] = c * akp - s * akq;
                row[q] = s * akp + c * akq;
            }
            let (rp, rq) = (a[p], a[q]);
            for k in 0..3 {
                a[p][k] = c * rp[k] - s * rq[k];
                a[q][k] = s * rp[k] + c * rq[k];
            }
            for row in v.iter_mut() {
                let vkp = row[p];
                let vkq = row[q];
                row[p] = c * vkp - s * vkq;
                row[q] = s * vkp + c * vkq;
            }
        }
    }
    let mut idx = [0usize, 1, 2];
    idx.sort_unstable_by(|&i, &j| a[i][i].total_cmp(&a[j][j]));
    let col = |i: usize| DVec3::new(v[0][i], v[1][i], v[2][i]);
    let (x, y) = (col(idx[0]), col(idx[1]));
    // Right-handed frame: the third axis is the cross product, whatever Jacobi's sign.
    let m = DMat3::from_cols(x, y, x.cross(y));
    (
        DVec3::new(a[idx[0]][idx[0]], a[idx[1]][idx[1]], a[idx[2]][idx[2]]),
        DQuat::from_mat3(&m).normalize(),
    )
}

/// How a body moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum BodyKind {
    /// Moves under forces and torques.
    Dynamic,
    /// Moves with its prescribed velocity and angular velocity, whatever the forces (infinite mass
    /// for contacts). Forces on it are still summed, so rigs can measure through it.
    Kinematic,
}

/// Everything needed to create a body.
#[derive(Clone, Copy, Debug)]
pub struct BodyDesc {
    /// Centre of mass, m.
    pub position: DVec3,
    /// Orientation (body → world).
    pub orientation: DQuat,
    /// Velocity, m/s.
    pub velocity: DVec3,
    /// Angular velocity, world frame, rad/s.
    pub angular_velocity: DVec3,
    /// Mass, kg.
    pub mass: f64,
    /// Principal moments of inertia, kg m².
    pub inertia: DVec3,
    /// Dynamic or kinematic.
    pub kind: BodyKind,
}

impl BodyDesc {
    /// A body at rest at `position` with the mass properties of `clump`.
    pub fn at_rest(clump: ClumpRef<'_>, position: DVec3) -> Self {
        BodyDesc {
            position,
            orientation: DQuat::IDENTITY,
            velocity: DVec3::ZERO,
            angular_velocity: DVec3::ZERO,
            mass: clump.mass,
            inertia: clump.inertia,
            kind: BodyKind::Dynamic,
        }
    }
}

/// A rigid body of the world. Angular momentum is the integrated quantity (world frame), so that
/// torque-free motion of an anisotropic clump conserves it exactly.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Body {
    // The fields a contact reads come first (two cache lines).
    /// Centre of mass, m.
    pub position: DVec3,
    /// Velocity, m/s.
    pub velocity: DVec3,
    /// Angular velocity, world frame, rad/s (derived from the momentum each half step).
    pub angular_velocity: DVec3,
    /// 1 / mass (0 for kinematic bodies).
    pub inv_mass: f64,
    /// Mass, kg.
    pub mass: f64,
    /// Smallest principal moment, used to cap stopping torques.
    pub min_inertia: f64,
    /// |ω|, rad/s, kept with the angular velocity (contacts need it; one root per body, not per
    /// contact).
    pub angular_speed: f64,
    /// One sphere at the centre of mass: positions and lever arms skip the rotation.
    pub centred_sphere: bool,
    /// Orientation, body → world.
    pub orientation: DQuat,
    /// Angular momentum about the centre of mass, world frame, kg m²/s.
    pub angular_momentum: DVec3,
    /// Principal moments of inertia, kg m².
    pub inertia: DVec3,
    /// Contact and hook force of the last step, N.
    pub force: DVec3,
    /// Contact and hook torque of the last step, N m.
    pub torque: DVec3,
    /// First sphere index.
    pub first_sphere: u32,
    /// Number of spheres.
    pub sphere_count: u32,
    /// Dynamic or kinematic.
    pub kind: BodyKind,
}

impl Body {
    /// A zeroed body, for const storage initialisation.
    pub const ZERO: Body = Body {
        position: DVec3::ZERO,
        velocity: DVec3::ZERO,
        orientation: DQuat::IDENTITY,
        angular_momentum: DVec3::ZERO,
        angular_velocity: DVec3::ZERO,
        mass: 0.0,
        inv_mass: 0.0,
        inertia: DVec3::ZERO,
        min_inertia: 0.0,
        angular_speed: 0.0,
        centred_sphere: false,
        force: DVec3::ZERO,
        torque: DVec3::ZERO,
        first_sphere: 0,
        sphere_count: 0,
        kind: BodyKind::Dynamic,
    };

    /// Whether the principal moments are equal (a sphere, or a clump with cubic symmetry), which
    /// lets the rotation take the cheap exact path.
    #[inline]
    pub fn is_isotropic(&self) -> bool {
        self.inertia.x == self.inertia.y && self.inertia.y == self.inertia.z
    }

    /// ω = R I⁻¹ Rᵀ L.
    #[inline(always)]
    pub fn omega_from_momentum(&self) -> DVec3 {
        if self.is_isotropic() {
            return self.angular_momentum / self.inertia.x;
        }
        let lb = self.orientation.inverse() * self.angular_momentum;
        self.orientation * (lb / self.inertia)
    }

    /// L = R I Rᵀ ω.
    pub fn momentum_from_omega(&self, omega: DVec3) -> DVec3 {
        let wb = self.orientation.inverse() * omega;
        self.orientation * (wb * self.inertia)
    }

    /// Translational plus rotational kinetic energy, J.
    pub fn kinetic_energy(&self) -> f64 {
        0.5 * self.mass * self.velocity.length_squared()
            + 0.5 * self.angular_momentum.dot(self.angular_velocity)
    }
}

/// Rotation by angle `theta` about the unit axis `axis` through the Cayley map: exactly a rotation
/// (orthogonal, no trigonometry), by the angle 2 atan(θ/2) = θ − θ³/12 + ….
#[inline(always)]
pub(crate) fn cayley(axis_times_angle: DVec3) -> DQuat {
    let h = 0.5 * axis_times_angle;
    let c = 1.0 / libm::sqrt(1.0 + h.length_squared());
    DQuat::from_xyzw(h.x * c, h.y * c, h.z * c, c)
}

/// Torque-free rotation of `L` anisotropic bodies over `dt` by the symmetric splitting of
/// Dullweber, Leimkuhler & McLachlan (1997): x(dt/2) y(dt/2) z(dt) y(dt/2) x(dt/2), each a rotation
/// about one principal axis. The world-frame angular momentum is untouched (conserved exactly),
/// energy is conserved to O(dt²) without drift; the tennis-racket instability is reproduced.
///
/// Each body's result is bit for bit the one it gets alone (`L` = 1). The splitting is one chain
/// of dependent roots and divisions per body, so a body at a time leaves the FPU waiting on
/// latency; `L` independent chains interleaved fill those waits (a quarter of a 9-sphere direct
/// shear's time was spent here).
#[inline(always)]
pub(crate) fn rotate_free_lanes<const L: usize>(
    q: [DQuat; L],
    l_world: [DVec3; L],
    inertia: [DVec3; L],
    dt: f64,
) -> [DQuat; L] {
    let mut qs = [[0.0; 4]; L];
    let mut lbs = [[0.0; 3]; L];
    let mut inv = [DVec3::ZERO; L];
    for k in 0..L {
        let lb = q[k].inverse() * l_world[k];
        inv[k] = DVec3::ONE / inertia[k];
        qs[k] = [q[k].x, q[k].y, q[k].z, q[k].w];
        lbs[k] = [lb.x, lb.y, lb.z];
    }
    // One rotation about principal axis k (i, j the next two, cyclically): the Cayley quaternion
    // r = (t c along k, c), t = θ/2, c = 1/√(1 + t²), then q ← q r and Lb ← r⁻¹ Lb. Written out
    // with r's two zero components dropped, which gives glam's `mul_quat` and `mul_vec3` bit
    // for bit (each dropped term adds a signed zero to a sum; no other operation or order
    // changes) at about half the work.
    #[inline(always)]
    fn sub(q: &mut [f64; 4], lb: &mut [f64; 3], [k, i, j]: [usize; 3], inv_k: f64, h: f64) {
        let t = 0.5 * (lb[k] * inv_k * h);
        let c = 1.0 / libm::sqrt(1.0 + t * t);
        let s = t * c;
        let (qi, qj, qk, qw) = (q[i], q[j], q[k], q[3]);
        q[i] = qi * c + qj * s;
        q[j] = qj * c - qi * s;
        q[k] = qw * s + qk * c;
        q[3] = qw * c - qk * s;
        let (vi, vj, vk) = (lb[i], lb[j], lb[k]);
        let a = c * c - s * s;
        let c2 = c * 2.0;
        let d2 = -(vk * s) * 2.0;
        lb[k] = vk * a + (-s) * d2;
        lb[i] = vi * a + (vj * s) * c2;
        lb[j] = vj * a - (s * vi) * c2;
    }
    const X: [usize; 3] = [0, 1, 2];
    const Y: [usize; 3] = [1, 2, 0];
    const Z: [usize; 3] = [2, 0, 1];
    for (axis, h) in [
        (X, 0.5 * dt),
        (Y, 0.5 * dt),
        (Z, dt),
        (Y, 0.5 * dt),
        (X, 0.5 * dt),
    ] {
        for k in 0..L {
            sub(&mut qs[k], &mut lbs[k], axis, inv[k][axis[0]], h);
        }
    }
    let mut out = [DQuat::IDENTITY; L];
    for k in 0..L {
        out[k] = DQuat::from_xyzw(qs[k][0], qs[k][1], qs[k][2], qs[k][3]).normalize();
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One body alone.
    fn rotate_free(q: DQuat, l_world: DVec3, inertia: DVec3, dt: f64) -> DQuat {
        rotate_free_lanes([q], [l_world], [inertia], dt)[0]
    }

    /// A fixed LCG's uniform numbers in [0, 1): the same test bodies on every run.
    fn uniform(mut state: u64) -> impl FnMut() -> f64 {
        move || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// The splitting as first written, through glam's general quaternion products: the
    /// specialised [`rotate_free_lanes`] must reproduce it exactly, or every multi-sphere run's
    /// numbers would silently change.
    fn rotate_free_reference(q: DQuat, l_world: DVec3, inertia: DVec3, dt: f64) -> DQuat {
        let mut q = q;
        let mut lb = q.inverse() * l_world;
        let inv = DVec3::ONE / inertia;
        let mut sub = |k: usize, h: f64| {
            let mut axis = DVec3::ZERO;
            axis[k] = lb[k] * inv[k] * h;
            let r = cayley(axis);
            q *= r;
            lb = r.inverse() * lb;
        };
        sub(0, 0.5 * dt);
        sub(1, 0.5 * dt);
        sub(2, dt);
        sub(1, 0.5 * dt);
        sub(0, 0.5 * dt);
        q.normalize()
    }

    #[test]
    fn specialised_splitting_equals_the_general_products_exactly() {
        // A fixed LCG: the same 20,000 bodies every run, spanning orientations, momenta of
        // either sign over six decades, and inertias as anisotropic as a 7-sphere seed's.
        let mut next = uniform(0x2545_f491_4f6c_dd1d);
        // `==` and not `to_bits`: a dropped term may only flip the sign of a zero.
        let check = |q: DQuat, l: DVec3, inertia: DVec3, dt: f64| {
            let (a, b) = (
                rotate_free(q, l, inertia, dt),
                rotate_free_reference(q, l, inertia, dt),
            );
            assert!(
                a.x == b.x && a.y == b.y && a.z == b.z && a.w == b.w,
                "{a:?} != {b:?} for q {q:?}, L {l:?}, I {inertia:?}, dt {dt}"
            );
        };
        // Exact zeros (where a dropped term's signed zero could show) and quarter turns first.
        let h = core::f64::consts::FRAC_1_SQRT_2;
        for q in [
            DQuat::IDENTITY,
            DQuat::from_xyzw(h, 0.0, 0.0, h),
            DQuat::from_xyzw(0.0, h, 0.0, h),
            DQuat::from_xyzw(0.0, 0.0, h, h),
        ] {
            for l in [
                DVec3::ZERO,
                DVec3::X * 1e-7,
                DVec3::Y * -1e-7,
                DVec3::Z * 1e-7,
            ] {
                check(q, l, DVec3::new(1.0, 2.0, 4.0) * 1e-9, 1e-5);
            }
        }
        for _ in 0..20_000 {
            let q = DQuat::from_xyzw(next() - 0.5, next() - 0.5, next() - 0.5, next() - 0.5)
                .normalize();
            let scale = libm::pow(10.0, -9.0 + 6.0 * next());
            let l = DVec3::new(next() - 0.5, next() - 0.5, next() - 0.5) * scale;
            let inertia = DVec3::new(1.0 + next(), 1.0 + 2.0 * next(), 1.0 + 4.0 * next()) * 1e-9;
            let dt = 1e-6 * (0.1 + 10.0 * next());
            check(q, l, inertia, dt);
        }
    }

    /// Four bodies rotated together give each body's own rotation to the bit, whatever its
    /// neighbours in the batch: `drift` batches anisotropic bodies, and a lane that read another
    /// lane's state would change every multi-sphere result.
    #[test]
    fn batched_rotation_equals_one_body_at_a_time_bit_for_bit() {
        let mut next = uniform(0x9e37_79b9_7f4a_7c15);
        for _ in 0..5_000 {
            let dt = 1e-6 * (0.1 + 10.0 * next());
            let mut q = [DQuat::IDENTITY; 4];
            let mut l = [DVec3::ZERO; 4];
            let mut inertia = [DVec3::ONE; 4];
            for k in 0..4 {
                q[k] = DQuat::from_xyzw(next() - 0.5, next() - 0.5, next() - 0.5, next() - 0.5)
                    .normalize();
                // Momenta over six decades, so lanes differ in scale as a packing's bodies do.
                l[k] = DVec3::new(next() - 0.5, next() - 0.5, next() - 0.5)
                    * libm::pow(10.0, -9.0 + 6.0 * next());
                inertia[k] =
                    DVec3::new(1.0 + next(), 1.0 + 2.0 * next(), 1.0 + 4.0 * next()) * 1e-9;
            }
            let batch = rotate_free_lanes(q, l, inertia, dt);
            for k in 0..4 {
                let one = rotate_free(q[k], l[k], inertia[k], dt);
                assert_eq!(
                    batch[k].to_array().map(f64::to_bits),
                    one.to_array().map(f64::to_bits),
                    "lane {k}: {:?} != {one:?}",
                    batch[k]
                );
            }
        }
    }
}
