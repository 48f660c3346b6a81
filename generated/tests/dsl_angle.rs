//! Angle states are declared in the model (`#[angle]`), and the observer wraps the innovation of
//! exactly those, whatever their names.
#![deny(warnings)]

use oc::estimation::EaobConfig;
use oc::model::Dynamics;

/// A turntable: a heading (an angle) and an unrelated state that happens to be called `theta`.
#[oc::model]
pub mod turntable {
    use oc::Scalar;

    /// Heading, its rate, and a temperature named `theta`.
    #[states]
    pub struct State<S> {
        /// Heading (rad).
        #[angle]
        pub heading: S,
        /// Turn rate (rad/s).
        pub rate: S,
        /// Temperature (K), not an angle.
        pub theta: S,
    }

    /// Torque.
    #[controls]
    pub struct Control<S> {
        /// Torque (N m).
        pub torque: S,
    }

    /// Inertia and an external torque.
    #[params]
    pub struct Params<S> {
        /// Inertia (kg m²).
        #[default(1.0)]
        pub inertia: S,
        /// External torque (N m).
        #[default(0.0)]
        pub torque_ext: S,
    }

    /// A rigid turntable; the temperature stays.
    pub fn dynamics<S: Scalar>(x: &State<S>, u: &Control<S>, p: &Params<S>) -> State<S> {
        State {
            heading: x.rate,
            rate: (u.torque + p.torque_ext) / p.inertia,
            theta: x.theta * 0.0,
        }
    }
}

#[test]
fn the_observer_wraps_the_declared_angles() {
    use turntable::{Model, NP, NU, NX};
    assert_eq!(Model::ANGLE_STATES, [true, false, false]);
    let config = EaobConfig::<NX, NP, 1, 3>::from_names::<Model, NU>(
        0.05,
        ["torque_ext"],
        &[],
        ["theta", "heading", "rate"],
    )
    .unwrap();
    assert_eq!(config.wrap_angle, [false, true, false]);
}

#[test]
fn every_model_declares_its_angles() {
    use generated::{bluerov2, bluerov2_plant, cart_pole, surface_vessel};
    let angles = |names: &[&str], flags: &[bool]| -> Vec<String> {
        names
            .iter()
            .zip(flags)
            .filter(|(_, a)| **a)
            .map(|(n, _)| n.to_string())
            .collect()
    };
    let rov = bluerov2::Model::ANGLE_STATES;
    assert_eq!(
        angles(&bluerov2::State::<f64>::NAMES, &rov),
        ["phi", "theta", "psi"]
    );
    let plant = bluerov2_plant::Model::ANGLE_STATES;
    assert_eq!(
        angles(&bluerov2_plant::State::<f64>::NAMES, &plant),
        ["phi", "theta", "psi"]
    );
    let pole = cart_pole::Model::ANGLE_STATES;
    assert_eq!(angles(&cart_pole::State::<f64>::NAMES, &pole), ["theta"]);
    let vessel = surface_vessel::Model::ANGLE_STATES;
    assert_eq!(
        angles(&surface_vessel::State::<f64>::NAMES, &vessel),
        ["psi"]
    );
}
