//! The EAOB step, the RLS update and the identifier update make no heap allocation.

use crate::common::groups::identification_groups;
use generated::bluerov2::{Model, NP, NU, NX};
use nalgebra::SVector;
use oc_runtime::estimation::{
    observer_config_for_groups, Eaob, Identifier, Rls, RlsSettings, VffSettings,
};
use oc_runtime::integrator::rk4_step;
use oc_runtime::model::Dynamics;

use crate::counting::allocations;

#[test]
fn eaob_step_rls_and_identifier_updates_do_not_allocate() {
    let groups = identification_groups();
    let cfg = observer_config_for_groups::<Model, NX, NU, NP, 4, 4>(0.05, &groups).unwrap();
    let mut obs = Eaob::<Model, NX, NU, NP, 4, 16, NX>::new(cfg).unwrap();
    let mut ids: [Identifier<4>; 4] = groups.map(|g| {
        Identifier::with_settings(g, RlsSettings::variable(VffSettings::default())).unwrap()
    });
    let mut rls_ff = Rls::<4>::new(RlsSettings::constant(0.98)).unwrap();
    let mut rls_vff = Rls::<4>::new(RlsSettings::variable(VffSettings::default())).unwrap();
    for k in 0..20 {
        let phi = SVector::<f64, 4>::new((k as f64).sin(), 0.3, -0.1, 1.0);
        rls_vff.update(&phi, 2.0 * phi[0]).unwrap();
        rls_ff.update(&phi, 2.0 * phi[0]).unwrap();
    }
    let u = SVector::<f64, NU>::new(10.0, 5.0, -3.0, 1.0);
    let mut z = SVector::<f64, NX>::from_element(0.01);
    let mut bad = z;
    bad[0] = f64::NAN;
    let p_true = SVector::<f64, NP>::from_column_slice(&Model::PARAM_DEFAULTS);
    let mut x_true = SVector::<f64, NX>::zeros();
    let before = allocations();
    for k in 0..200 {
        // Measurements of a simulated plant (the model with its default hydrodynamics).
        x_true = rk4_step::<Model, NX, NU, NP>(&x_true, &u, &p_true, 0.05, 10);
        z = x_true;
        obs.step(&u, Some(&z)).unwrap();
        if k % 2 == 0 {
            obs.step(&u, None).unwrap();
            x_true = rk4_step::<Model, NX, NU, NP>(&x_true, &u, &p_true, 0.05, 10);
        }
        let _ = obs.step(&u, Some(&bad)); // error path
        let mut outlier = z;
        outlier[6] = 1e10;
        obs.update(&outlier).unwrap(); // the gate's rejection path
        if k == 100 {
            for _ in 0..15 {
                obs.update(&outlier).unwrap(); // the recovery's inflation path
            }
        }
        let (x, p) = (obs.state(), obs.params());
        for id in ids.iter_mut() {
            id.update::<Model, NX, NU, NP>(&x, &u, &p).unwrap();
        }
        let phi = SVector::<f64, 4>::new((k as f64).sin(), 0.3, -0.1, 1.0);
        rls_ff.update(&phi, 2.0 * phi[0]).unwrap();
        // Out of range, regressor outlier, error outlier (the clipped F-test path of VFF).
        rls_ff.update(&phi, 1.7e308).unwrap();
        rls_ff
            .update(&SVector::<f64, 4>::new(1e9, 0.0, 0.0, 1.0), 0.0)
            .unwrap();
        rls_ff.update(&phi, 1e6).unwrap();
        rls_vff.update(&phi, 2.0 * phi[0]).unwrap();
        rls_vff.update(&phi, 1e6).unwrap();
    }
    let after = allocations();
    assert!(obs.disturbance().iter().all(|w| w.is_finite()));
    assert_eq!(after - before, 0, "heap allocations in the estimation step");
    // The gated paths were taken.
    assert!(obs.stats().rejected >= 200 && obs.stats().inflations > 0);
    assert!(obs.stats().accepted >= 200, "{:?}", obs.stats());
    assert!(rls_ff.stats().rejected >= 600, "{:?}", rls_ff.stats());
    assert!(rls_vff.stats().rejected >= 100, "{:?}", rls_vff.stats());
    // The counter does see this thread's allocations.
    let v = std::hint::black_box(vec![0u8; 64]);
    assert!(allocations() > after && v.len() == 64);
}
