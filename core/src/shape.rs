//! The [`ShapeBuilder`] trait: the spheres of a clump from a shape description, with two simple
//! builders here (the seed builders live in plugins).

use crate::body::{Clump, SphereDef};
use crate::error::{Error, ParamError, check};
use glam::DVec3;

/// Builds a clump (spheres and mass properties) from a description.
pub trait ShapeBuilder {
    /// What the builder needs to know about one particle (its sizes).
    type Description;
    /// The sphere counts this builder can make.
    fn sphere_counts(&self) -> &[usize];
    /// Build a clump of `spheres` spheres of `material` and `density` (kg/m³).
    fn build(
        &self,
        desc: &Self::Description,
        spheres: usize,
        density: f64,
        material: u8,
    ) -> Result<Clump, Error>;
}

/// Check a sphere count against a builder's list.
pub fn check_sphere_count<B: ShapeBuilder + ?Sized>(b: &B, n: usize) -> Result<(), Error> {
    if b.sphere_counts().contains(&n) {
        Ok(())
    } else {
        Err(ParamError {
            field: "spheres",
            value: n as f64,
            range: "a count the shape builder supports",
        }
        .into())
    }
}

/// A single solid sphere; the description is the diameter in m.
#[derive(Clone, Copy, Debug, Default)]
pub struct SolidSphere;

impl ShapeBuilder for SolidSphere {
    type Description = f64;
    fn sphere_counts(&self) -> &[usize] {
        &[1]
    }
    fn build(&self, d: &f64, spheres: usize, density: f64, material: u8) -> Result<Clump, Error> {
        check_sphere_count(self, spheres)?;
        check("diameter", *d, *d > 0.0, "(0, inf) m")?;
        check("density", density, density > 0.0, "(0, inf) kg/m^3")?;
        Ok(Clump::sphere(0.5 * d, density, material))
    }
}

/// A cubic-symmetric clump inside a sphere of the given diameter: one centre sphere of 0.6 r and
/// eight corner spheres of 0.4 r at (±0.3375 r)·(1,1,1), all within r. Mass and inertia are those of
/// the solid bounding sphere, so it swaps for [`SolidSphere`] in a benchmark with the same dynamics
/// scale and 9x the contacts to search. The description is the bounding diameter in m.
#[derive(Clone, Copy, Debug, Default)]
pub struct CubicClump;

impl ShapeBuilder for CubicClump {
    type Description = f64;
    fn sphere_counts(&self) -> &[usize] {
        &[9]
    }
    fn build(&self, d: &f64, spheres: usize, density: f64, material: u8) -> Result<Clump, Error> {
        check_sphere_count(self, spheres)?;
        check("diameter", *d, *d > 0.0, "(0, inf) m")?;
        check("density", density, density > 0.0, "(0, inf) kg/m^3")?;
        let r = 0.5 * d;
        let mut c = Clump::<{ crate::MAX_CLUMP_SPHERES }>::sphere(r, density, material);
        c.spheres[0].radius = 0.6 * r;
        let a = 0.3375 * r; // |a(1,1,1)| + 0.4 r = 0.9846 r < r
        for sx in [-1.0, 1.0] {
            for sy in [-1.0, 1.0] {
                for sz in [-1.0, 1.0] {
                    let _ = c.spheres.push(SphereDef {
                        offset: DVec3::new(sx, sy, sz) * a,
                        radius: 0.4 * r,
                        material,
                    });
                }
            }
        }
        Ok(c)
    }
}
