//! The simulated BlueROV2 against values computed by hand, one module per topic, in one test
//! binary: the plant's open-loop responses (`sim_plant`), the thrusters, the allocation, the
//! disturbances, the sensors and the references (`sim_thrusters`), and the PID in the closed
//! loop with the loop's metrics (`sim_pid`).

mod sim_pid;
mod sim_plant;
mod sim_thrusters;
