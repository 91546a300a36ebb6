//! Solid–wall contact against the wall planes (spec §4), with parry3d-f64 shapes as the wall
//! geometry: each wall is a `HalfSpace` (its outward normal pointing into the channel) placed
//! by a pose, and a primary is a `Ball`. The contact law is the sphere–sphere one with the
//! wall as an infinitely large, infinitely heavy partner (R = R_i, m = m_i), moving with the
//! wall velocity (the top wall's U enters the relative velocity and so the friction).

use glam::DVec3;
use parry3d_f64::math::Pose;
use parry3d_f64::query;
use parry3d_f64::shape::{Ball, HalfSpace};

use crate::history::ContactState;
use crate::law::{Body, ContactLaw, PairForces};

/// A wall plane bounding the solids.
#[derive(Clone, Debug)]
pub struct WallPlane {
    /// The solid side of the wall: the half-space behind the plane, its normal pointing into the channel.
    pub shape: HalfSpace,
    /// Placement of the half-space.
    pub pose: Pose,
    /// Wall velocity, m/s.
    pub velocity: DVec3,
    /// Contact law of a primary against this wall.
    pub law: ContactLaw,
}

impl WallPlane {
    /// A wall through `point` whose normal `normal` points into the channel.
    pub fn new(point: DVec3, normal: DVec3, velocity: DVec3, law: ContactLaw) -> Self {
        // parry's HalfSpace is the region {x · n ≤ 0}: its outward normal is n. The wall
        // material fills the side opposite to the channel, so n points into the channel.
        Self {
            shape: HalfSpace::new(normal.normalize()),
            pose: Pose::from_translation(point),
            velocity,
            law,
        }
    }

    /// Signed gap between the sphere surface and the plane (m; negative = overlap).
    #[inline]
    pub fn gap(&self, centre: DVec3, radius: f64) -> f64 {
        (centre - self.pose.translation).dot(self.shape.normal) - radius
    }

    /// Contact of a primary with this wall: zero forces (and `state` cleared) when apart.
    pub fn contact(&self, state: &mut ContactState, centre: DVec3, body: &Body, dt: f64) -> PairForces {
        self.contact_within(state, centre, body, dt, self.law.reach(body.radius))
    }

    /// [`contact`](Self::contact) with the law's reach for this primary's radius given
    /// (`self.law.reach(body.radius)`, m): a JKR reach costs a cube root, and a stepper that
    /// tests every primary against every wall at each sub-step computes it once per primary.
    #[inline]
    pub fn contact_within(
        &self,
        state: &mut ContactState,
        centre: DVec3,
        body: &Body,
        dt: f64,
        reach: f64,
    ) -> PairForces {
        // Cheap rejection with the plane equation before the shape query.
        if self.gap(centre, body.radius) > reach {
            *state = ContactState::default();
            return PairForces::default();
        }
        let ball = Ball::new(body.radius);
        let Ok(Some(c)) = query::contact(
            &self.pose,
            &self.shape,
            &Pose::from_translation(centre),
            &ball,
            reach,
        ) else {
            *state = ContactState::default();
            return PairForces::default();
        };
        let delta = -c.dist;
        let Some(normal) = self.law.normal_contact_from(body.radius, delta, state) else {
            *state = ContactState::default();
            return PairForces::default();
        };
        state.touching = true;
        state.contact_radius = normal.contact_radius;
        // From the sphere (i) toward the wall (j).
        let n = -c.normal1;
        let wall = Body {
            velocity: self.velocity,
            angular_velocity: DVec3::ZERO,
            radius: f64::INFINITY,
            mass: f64::INFINITY,
        };
        let lever = body.radius - delta;
        self.law.forces_at(
            state,
            normal,
            n,
            lever,
            0.0,
            body.radius,
            body.mass,
            body,
            &wall,
            dt,
        )
    }
}
