//! The Hopper's pose (the FMU's position outputs) as four capsules in world coordinates, x forward
//! and z up, from the body geometry of models/hopper/resources/hopper.xml.
//!
//! Every body frame of the MJCF sits at the origin, so the model's points are in one frame. With the
//! torso's centre of mass c = (0, 1.25) at world position p and torso pitch θ (about +y):
//!
//! ```text
//! world(q)  = p + R(θ) (q - c)                     R(θ)(x, z) = (x cos θ + z sin θ, -x sin θ + z cos θ)
//! joint j   : q ↦ h_j + R(-q_j) (q - h_j)          hinge at h_j, axis -y, angle q_j
//! foot point = world(thigh(leg(foot(q))))          each joint turns everything below it
//! ```

/// The FMU outputs a pose is read from, in [`Pose::from_outputs`] order.
pub const POSITION_OUTPUTS: [&str; 6] = [
    "torso.x",
    "torso.z",
    "torso.pitch",
    "joint.thigh_angle",
    "joint.leg_angle",
    "joint.foot_angle",
];

/// The torso's centre of mass in the model frame (the middle of its capsule).
const TORSO_CENTRE: Point = (0.0, 1.25);
/// Hinge points of the thigh, leg and foot joints in the model frame.
const HINGES: [Point; 3] = [(0.0, 1.05), (0.0, 0.6), (0.0, 0.1)];

/// A point (x, z) in metres.
pub type Point = (f64, f64);

/// One body part: a segment and its radius.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Capsule {
    /// One end.
    pub from: Point,
    /// The other end.
    pub to: Point,
    /// Radius in metres.
    pub radius: f64,
}

/// The capsules of the MJCF (torso, thigh, leg, foot), in the model frame.
const BODY: [Capsule; 4] = [
    Capsule {
        from: (0.0, 1.45),
        to: (0.0, 1.05),
        radius: 0.05,
    },
    Capsule {
        from: (0.0, 1.05),
        to: (0.0, 0.6),
        radius: 0.05,
    },
    Capsule {
        from: (0.0, 0.6),
        to: (0.0, 0.1),
        radius: 0.04,
    },
    Capsule {
        from: (-0.13, 0.1),
        to: (0.26, 0.1),
        radius: 0.06,
    },
];

/// Where the Hopper is: torso centre of mass, torso pitch and the three joint angles.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// Torso centre of mass (x, z).
    pub torso: Point,
    /// Torso pitch [rad].
    pub pitch: f64,
    /// Thigh, leg and foot joint angles [rad].
    pub joints: [f64; 3],
}

/// A planar rigid motion q ↦ R(angle) q + shift.
#[derive(Clone, Copy, Debug)]
struct Rigid {
    cos: f64,
    sin: f64,
    shift: Point,
}

impl Rigid {
    /// R(angle) about `centre`, then a shift: q ↦ centre + R (q - centre) + shift.
    fn rotation(angle: f64, centre: Point, shift: Point) -> Rigid {
        let (sin, cos) = angle.sin_cos();
        let turned = rotate(cos, sin, centre);
        Rigid {
            cos,
            sin,
            shift: (centre.0 - turned.0 + shift.0, centre.1 - turned.1 + shift.1),
        }
    }

    fn apply(&self, q: Point) -> Point {
        let r = rotate(self.cos, self.sin, q);
        (r.0 + self.shift.0, r.1 + self.shift.1)
    }

    /// `self` after `inner`: q ↦ self(inner(q)).
    fn after(&self, inner: &Rigid) -> Rigid {
        let (cos, sin) = (
            self.cos * inner.cos - self.sin * inner.sin,
            self.sin * inner.cos + self.cos * inner.sin,
        );
        Rigid {
            cos,
            sin,
            shift: self.apply(inner.shift),
        }
    }
}

/// R(θ)(x, z) with cos θ, sin θ given.
fn rotate(cos: f64, sin: f64, (x, z): Point) -> Point {
    (x * cos + z * sin, -x * sin + z * cos)
}

impl Pose {
    /// The pose from the values of [`POSITION_OUTPUTS`].
    pub fn from_outputs(values: &[f32]) -> Pose {
        let v = |i: usize| f64::from(values[i]);
        Pose {
            torso: (v(0), v(1)),
            pitch: v(2),
            joints: [v(3), v(4), v(5)],
        }
    }

    /// The four capsules (torso, thigh, leg, foot) in world coordinates.
    pub fn capsules(&self) -> [Capsule; 4] {
        // world(q) = p + R(θ)(q - c): a rotation about c, then a shift by p - c
        let world = Rigid::rotation(
            self.pitch,
            TORSO_CENTRE,
            (self.torso.0 - TORSO_CENTRE.0, self.torso.1 - TORSO_CENTRE.1),
        );
        let mut frame = world;
        let mut out = BODY;
        for (part, capsule) in out.iter_mut().enumerate() {
            if part > 0 {
                frame = frame.after(&Rigid::rotation(
                    -self.joints[part - 1],
                    HINGES[part - 1],
                    (0.0, 0.0),
                ));
            }
            *capsule = Capsule {
                from: frame.apply(capsule.from),
                to: frame.apply(capsule.to),
                radius: capsule.radius,
            };
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: Point, b: Point) -> bool {
        (a.0 - b.0).abs() < 1e-12 && (a.1 - b.1).abs() < 1e-12
    }

    #[test]
    fn upright_pose_is_the_model_shifted_to_the_torso() {
        let pose = Pose {
            torso: (2.0, 1.0),
            pitch: 0.0,
            joints: [0.0; 3],
        };
        for (drawn, model) in pose.capsules().iter().zip(&BODY) {
            assert!(
                close(drawn.from, (model.from.0 + 2.0, model.from.1 - 0.25)),
                "{drawn:?}"
            );
            assert!(
                close(drawn.to, (model.to.0 + 2.0, model.to.1 - 0.25)),
                "{drawn:?}"
            );
        }
    }

    #[test]
    fn joints_turn_everything_below_them_about_their_hinge() {
        let half_pi = std::f64::consts::FRAC_PI_2;
        // knee at -90 degrees: axis -y, so R(+90°) sends the shin (0, -0.5) from the knee to (-0.5, 0)
        let pose = Pose {
            torso: (0.0, 1.25),
            pitch: 0.0,
            joints: [0.0, -half_pi, 0.0],
        };
        let [torso, thigh, leg, foot] = pose.capsules();
        assert!(close(torso.from, BODY[0].from) && close(thigh.to, (0.0, 0.6)));
        assert!(
            close(leg.from, (0.0, 0.6)) && close(leg.to, (-0.5, 0.6)),
            "{leg:?}"
        );
        assert!(
            close(foot.from, (-0.5, 0.6 + 0.13)) && close(foot.to, (-0.5, 0.6 - 0.26)),
            "{foot:?}"
        );
        // pitch turns the whole body about the torso's centre of mass
        let pitched = Pose {
            pitch: half_pi,
            ..pose
        }
        .capsules();
        assert!(
            close(pitched[0].from, (0.2, 1.25)) && close(pitched[1].to, (-0.65, 1.25)),
            "{pitched:?}"
        );
    }
}
