//! The RK4 step and the Jacobian evaluations make no heap allocation (counting allocator).

use nalgebra::SVector;
use oc_runtime::integrator::{
    output_linearise, rhs_linearise, rk4_linearise, rk4_param_jacobian, rk4_step, Linearisation,
    OutputLinearisation,
};
use oc_runtime::model::Dynamics;

use crate::counting::allocations;

#[test]
fn rk4_and_jacobians_do_not_allocate() {
    use generated::bluerov2::{Model, NP, NU, NX, NY};
    let p = SVector::<f64, NP>::from_column_slice(&Model::PARAM_DEFAULTS);
    let mut x = SVector::<f64, NX>::from_element(0.1);
    let u = SVector::<f64, NU>::new(10.0, 5.0, -3.0, 1.0);
    let mut lin = Linearisation::<NX, NU>::default();
    let mut out = OutputLinearisation::<NX, NU, NY>::default();
    let before = allocations();
    let mut checksum = 0.0;
    for _ in 0..100 {
        x = rk4_step::<Model, NX, NU, NP>(&x, &u, &p, 0.05, 1);
        rk4_linearise::<Model, NX, NU, NP>(&x, &u, &p, 0.05, 1, &mut lin);
        let jp = rk4_param_jacobian::<Model, NX, NU, NP>(&x, &u, &p, 0.05, 1);
        let rl = rhs_linearise::<Model, NX, NU, NP>(&x, &u, &p);
        output_linearise::<Model, NX, NU, NP, NY, 12>(&x, &u, &p, &mut out);
        checksum += lin.a[(0, 6)] + jp[(6, 0)] + rl.dfdx[(0, 6)] + out.dydx[(0, 0)];
    }
    let after = allocations();
    assert!(checksum.is_finite());
    assert_eq!(after - before, 0, "heap allocations in RK4 / Jacobians");
}
