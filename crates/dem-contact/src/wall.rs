//! Solid–wall contact against the wall planes (model §4), with parry3d-f64 shapes as the wall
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
        // The ball–half-space contact in closed form: parry's query (`contact_by_query`, the
        // reference of the test below) measures the ball's support point along −n against
        // the plane, which is the gap of the plane equation, with the plane's normal. The
        // shape query cost 4.5 % of a run of the reference cell.
        let gap = self.gap(centre, body.radius);
        if gap > reach || gap.is_nan() {
            *state = ContactState::default();
            return PairForces::default();
        }
        let delta = -gap;
        let Some(normal) = self.law.normal_contact_from(body.radius, delta, state) else {
            *state = ContactState::default();
            return PairForces::default();
        };
        state.touching = true;
        state.contact_radius = normal.contact_radius;
        // From the sphere (i) toward the wall (j).
        let n = -self.shape.normal;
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
            (lever, 0.0),
            (body.radius, body.mass, self.law.pull_off_force(body.radius)),
            body,
            &wall,
            dt,
        )
    }
}

impl WallPlane {
    /// The gap (m) and the normal from the sphere toward the wall of parry's ball–half-space
    /// contact query within `reach`, `None` beyond: the reference for the closed form of
    /// [`contact_within`](Self::contact_within).
    pub fn contact_by_query(&self, centre: DVec3, radius: f64, reach: f64) -> Option<(f64, DVec3)> {
        let ball = Ball::new(radius);
        match query::contact(
            &self.pose,
            &self.shape,
            &Pose::from_translation(centre),
            &ball,
            reach,
        ) {
            Ok(Some(c)) => Some((c.dist, -c.normal1)),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The closed-form gap and normal equal parry's shape query to round-off, on both walls of
    /// a channel, for spheres from far inside to overlapping by half a radius.
    #[test]
    fn the_closed_form_contact_is_parrys_query() {
        let law = ContactLaw {
            model: crate::law::NormalModel::Hertz,
            e_eff: 1e5,
            gamma: 0.0,
            damping: 0.0,
            friction: 0.5,
            tangential_stiffness: 3e5,
            rolling_friction: 0.0,
            jkr_reference: None,
        };
        let walls = [
            WallPlane::new(DVec3::ZERO, DVec3::Y, DVec3::ZERO, law),
            WallPlane::new(
                DVec3::new(0.0, 2e-4, 0.0),
                -DVec3::Y,
                DVec3::new(0.075, 0.0, 0.0),
                law,
            ),
        ];
        let (radius, reach) = (3e-6, 1e-6);
        let mut seen = 0;
        for w in &walls {
            for k in 0..400 {
                let t = k as f64 / 400.0;
                let y = if w.shape.normal.y > 0.0 {
                    -1.5e-6 + 8e-6 * t
                } else {
                    2e-4 + 1.5e-6 - 8e-6 * t
                };
                let centre = DVec3::new(1e-5 * t, y, -3e-5 * t);
                let gap = w.gap(centre, radius);
                match w.contact_by_query(centre, radius, reach) {
                    Some((dist, normal)) => {
                        seen += 1;
                        assert!(gap <= reach);
                        assert!((dist - gap).abs() <= 1e-15 * radius, "{dist} vs {gap}");
                        assert!((normal - -w.shape.normal).length() <= 1e-15);
                    }
                    None => assert!(gap > reach, "query found nothing at gap {gap}"),
                }
            }
        }
        assert!(seen > 100 && seen < 800, "{seen} contacts");
    }
}
