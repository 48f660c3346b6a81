//! One module per subcommand of `oc`.

pub mod bench;
pub mod model;
pub mod robustness;
pub mod sim;
pub mod solve;
