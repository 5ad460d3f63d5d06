//! Walls: infinite planes, finite rectangles, flat rings and inner cylinder surfaces, each with a material,
//! a prescribed translation and rotation, and the force and torque they receive.

use glam::DVec3;

/// The geometry of a wall.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum WallShape {
    /// Half-space boundary: spheres live on the side `normal` points to.
    Plane {
        /// A point of the plane, m.
        point: DVec3,
        /// Unit normal towards the particles.
        normal: DVec3,
    },
    /// A two-sided finite rectangle (edges and corners included).
    Rectangle {
        /// Centre, m.
        center: DVec3,
        /// Unit normal.
        normal: DVec3,
        /// Unit in-plane axis; the other is `normal × u`.
        u: DVec3,
        /// Half extents along `u` and along `normal × u`, m.
        half_extents: [f64; 2],
    },
    /// A two-sided flat ring (edges included): the flange of a shear box ring, whose hole the
    /// other ring's particles pass through.
    Annulus {
        /// Centre, m.
        center: DVec3,
        /// Unit normal.
        normal: DVec3,
        /// Radius of the hole, m.
        inner_radius: f64,
        /// Outer radius, m.
        outer_radius: f64,
    },
    /// The inside surface of a cylinder (particles inside), open at both ends.
    Cylinder {
        /// Centre of the axis segment, m.
        center: DVec3,
        /// Unit axis.
        axis: DVec3,
        /// Radius, m.
        radius: f64,
        /// Half the length along the axis, m.
        half_length: f64,
    },
}

/// Where a sphere centre sits relative to a wall surface.
#[derive(Clone, Copy, Debug)]
pub struct WallProximity {
    /// Unit normal from the wall towards the sphere centre.
    pub normal: DVec3,
    /// Distance from the surface to the centre (negative: the centre is behind a plane).
    pub distance: f64,
}

impl WallProximity {
    /// The proximity of `p` to the closest point `closest` of a flat, two-sided wall with unit
    /// `normal`, `p` lying at height `h` over its plane: along the offset, or (in the surface) to
    /// the side of the plane `p` is on. `size` scales the "in the surface" tolerance.
    #[inline]
    fn to_flat(p: DVec3, closest: DVec3, normal: DVec3, h: f64, size: f64) -> Self {
        let off = p - closest;
        let distance = off.length();
        let normal = if distance > 1e-12 * size {
            off / distance
        } else if h >= 0.0 {
            normal
        } else {
            -normal
        };
        WallProximity { normal, distance }
    }
}

impl WallShape {
    /// Check the geometry: finite, unit normals and axes, non-negative extents, a ring's inner
    /// radius below its outer one.
    pub fn check(&self) -> Result<(), crate::error::ParamError> {
        use crate::error::check;
        let unit = |field: &'static str, v: DVec3| {
            check(
                field,
                v.length(),
                v.is_finite() && (v.length() - 1.0).abs() < 1e-9,
                "a unit vector",
            )
        };
        let point =
            |field: &'static str, v: DVec3| check(field, v.x, v.is_finite(), "finite coordinates");
        match *self {
            WallShape::Plane { point: p, normal } => {
                point("plane point", p)?;
                unit("plane normal", normal).map(drop)
            }
            WallShape::Rectangle {
                center,
                normal,
                u,
                half_extents,
            } => {
                point("rectangle center", center)?;
                unit("rectangle normal", normal)?;
                unit("rectangle u", u)?;
                check(
                    "rectangle u . normal",
                    u.dot(normal),
                    u.dot(normal).abs() < 1e-9,
                    "0 (u in the plane)",
                )?;
                for h in half_extents {
                    check(
                        "rectangle half extent",
                        h,
                        h >= 0.0 && h.is_finite(),
                        "[0, inf) m",
                    )?;
                }
                Ok(())
            }
            WallShape::Annulus {
                center,
                normal,
                inner_radius,
                outer_radius,
            } => {
                point("annulus center", center)?;
                unit("annulus normal", normal)?;
                check(
                    "annulus inner radius",
                    inner_radius,
                    inner_radius >= 0.0 && inner_radius.is_finite(),
                    "[0, inf) m",
                )?;
                check(
                    "annulus outer radius",
                    outer_radius,
                    outer_radius >= inner_radius && outer_radius.is_finite(),
                    "[inner radius, inf) m",
                )
                .map(drop)
            }
            WallShape::Cylinder {
                center,
                axis,
                radius,
                half_length,
            } => {
                point("cylinder center", center)?;
                unit("cylinder axis", axis)?;
                check(
                    "cylinder radius",
                    radius,
                    radius > 0.0 && radius.is_finite(),
                    "(0, inf) m",
                )?;
                check(
                    "cylinder half length",
                    half_length,
                    half_length >= 0.0 && half_length.is_finite(),
                    "[0, inf) m",
                )
                .map(drop)
            }
        }
    }

    /// Proximity of a point, or `None` when the point cannot touch this wall (beyond a cylinder's
    /// ends, or more than `reach` behind a plane).
    #[inline]
    pub fn proximity(&self, p: DVec3, reach: f64) -> Option<WallProximity> {
        match *self {
            WallShape::Plane { point, normal } => {
                let distance = (p - point).dot(normal);
                (distance > -reach).then_some(WallProximity { normal, distance })
            }
            WallShape::Rectangle {
                center,
                normal,
                u,
                half_extents,
            } => {
                let v = normal.cross(u);
                let d = p - center;
                let a = d.dot(u).clamp(-half_extents[0], half_extents[0]);
                let b = d.dot(v).clamp(-half_extents[1], half_extents[1]);
                let closest = center + a * u + b * v;
                Some(WallProximity::to_flat(
                    p,
                    closest,
                    normal,
                    d.dot(normal),
                    half_extents[0] + half_extents[1],
                ))
            }
            WallShape::Annulus {
                center,
                normal,
                inner_radius,
                outer_radius,
            } => {
                let d = p - center;
                let h = d.dot(normal);
                let radial = d - h * normal;
                let rho = radial.length();
                // Closest point of the ring: the radial distance clamped to [inner, outer]; at
                // the axis every point of the inner edge is equally close, take any.
                let dir = if rho > 1e-12 * outer_radius {
                    radial / rho
                } else {
                    normal.any_orthonormal_vector()
                };
                let closest = center + dir * rho.clamp(inner_radius, outer_radius);
                Some(WallProximity::to_flat(p, closest, normal, h, outer_radius))
            }
            WallShape::Cylinder {
                center,
                axis,
                radius,
                half_length,
            } => {
                let d = p - center;
                let h = d.dot(axis);
                // Listed within `reach` of the open ends too, so that a sphere entering through an
                // end is already listed; `in_extent` decides contact.
                if h.abs() > half_length + reach {
                    return None;
                }
                let radial = d - h * axis;
                let rho = radial.length();
                if rho < 1e-300 || radius - rho <= -reach {
                    return None;
                }
                Some(WallProximity {
                    normal: -radial / rho,
                    distance: radius - rho,
                })
            }
        }
    }

    /// Whether a sphere centred at `p` can touch the surface (a cylinder's open ends bound it).
    #[inline]
    pub fn in_extent(&self, p: DVec3) -> bool {
        match *self {
            WallShape::Cylinder {
                center,
                axis,
                half_length,
                ..
            } => (p - center).dot(axis).abs() <= half_length,
            _ => true,
        }
    }

    /// The shape moved by `shift` and rotated by `rot` about `pivot`.
    pub fn moved(&self, shift: DVec3, rot: glam::DQuat, pivot: DVec3) -> WallShape {
        let tp = |x: DVec3| pivot + shift + rot * (x - pivot);
        match *self {
            WallShape::Plane { point, normal } => WallShape::Plane {
                point: tp(point),
                normal: (rot * normal).normalize(),
            },
            WallShape::Rectangle {
                center,
                normal,
                u,
                half_extents,
            } => WallShape::Rectangle {
                center: tp(center),
                normal: (rot * normal).normalize(),
                u: (rot * u).normalize(),
                half_extents,
            },
            WallShape::Annulus {
                center,
                normal,
                inner_radius,
                outer_radius,
            } => WallShape::Annulus {
                center: tp(center),
                normal: (rot * normal).normalize(),
                inner_radius,
                outer_radius,
            },
            WallShape::Cylinder {
                center,
                axis,
                radius,
                half_length,
            } => WallShape::Cylinder {
                center: tp(center),
                axis: (rot * axis).normalize(),
                radius,
                half_length,
            },
        }
    }

    /// Largest distance of the shape from `pivot` that matters for rotation bounds (planes are
    /// unbounded: any rotation of them counts as infinite displacement).
    fn reach_from(&self, pivot: DVec3) -> f64 {
        match *self {
            WallShape::Plane { .. } => f64::INFINITY,
            WallShape::Rectangle {
                center,
                half_extents,
                ..
            } => (center - pivot).length() + libm::hypot(half_extents[0], half_extents[1]),
            WallShape::Annulus {
                center,
                outer_radius,
                ..
            } => (center - pivot).length() + outer_radius,
            WallShape::Cylinder {
                center,
                radius,
                half_length,
                ..
            } => (center - pivot).length() + libm::hypot(radius, half_length),
        }
    }
}

/// A wall with its material, motion and the load it receives.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Wall {
    /// Geometry (current position).
    pub shape: WallShape,
    /// Material index.
    pub material: u8,
    /// Prescribed velocity, m/s.
    pub velocity: DVec3,
    /// Prescribed angular velocity about `pivot`, rad/s.
    pub angular_velocity: DVec3,
    /// Point the wall rotates about and torques are measured about; moves with the wall.
    pub pivot: DVec3,
    /// Force the particles exert on the wall in the last step, N.
    pub force: DVec3,
    /// Torque the particles exert on the wall about `pivot` in the last step, N m.
    pub torque: DVec3,
    /// Whether the wall takes part in contacts (rigs switch baffles off by this).
    pub enabled: bool,
    /// Upper bound of how far the surface moved since the last pair-list build, m.
    pub(crate) moved: f64,
}

impl Wall {
    /// A static wall of `shape` and `material`, pivot at the shape's reference point.
    pub fn new(shape: WallShape, material: u8) -> Self {
        let pivot = match shape {
            WallShape::Plane { point, .. } => point,
            WallShape::Rectangle { center, .. }
            | WallShape::Annulus { center, .. }
            | WallShape::Cylinder { center, .. } => center,
        };
        Wall {
            shape,
            material,
            velocity: DVec3::ZERO,
            angular_velocity: DVec3::ZERO,
            pivot,
            force: DVec3::ZERO,
            torque: DVec3::ZERO,
            enabled: true,
            moved: 0.0,
        }
    }

    /// An infinite plane through `point` with unit `normal` towards the particles.
    pub fn plane(point: DVec3, normal: DVec3, material: u8) -> Self {
        Wall::new(
            WallShape::Plane {
                point,
                normal: normal.normalize(),
            },
            material,
        )
    }

    /// Velocity of the wall surface at world point `x`.
    #[inline(always)]
    pub fn velocity_at(&self, x: DVec3) -> DVec3 {
        self.velocity + self.angular_velocity.cross(x - self.pivot)
    }

    /// Advance the prescribed motion by `dt`.
    pub(crate) fn advance(&mut self, dt: f64) {
        let shift = self.velocity * dt;
        let turn = self.angular_velocity * dt;
        if turn == DVec3::ZERO {
            if shift == DVec3::ZERO {
                return;
            }
            self.shape = self.shape.moved(shift, glam::DQuat::IDENTITY, self.pivot);
            self.moved += shift.length();
        } else {
            let rot = crate::body::cayley(turn);
            self.moved += shift.length() + turn.length() * self.shape.reach_from(self.pivot);
            self.shape = self.shape.moved(shift, rot, self.pivot);
        }
        self.pivot += shift;
    }
}
