//! The crate's tests, one module per topic, in one test binary. Against values computed by hand:
//! the plant's open-loop responses (`sim_plant`), the thrusters, the allocation, the
//! disturbances, the sensors and the references (`sim_thrusters`), the PID in the closed loop
//! with the loop's metrics (`sim_pid`). In the closed loop: the MPC controller through a solver
//! outage and a dropout (`mpc`).

mod mpc;
mod sim_pid;
mod sim_plant;
mod sim_thrusters;
mod thruster_rates;
